//! End-to-end tests of `nlslam solve`.
