//! End-to-end tests of `nlslam generate`.
