//! End-to-end tests of `nlslam sim`.
