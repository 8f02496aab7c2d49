//! End-to-end tests of `nlslam parse`.
