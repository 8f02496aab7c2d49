//! End-to-end tests of `nlslam world`.
