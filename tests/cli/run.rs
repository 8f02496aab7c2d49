//! End-to-end tests of `nlslam run`.
