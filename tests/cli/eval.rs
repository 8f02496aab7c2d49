//! End-to-end tests of `nlslam eval`.
