//! End-to-end tests of the `nlslam` binary: each runs the real executable in a temp dir.

mod benchmark;
mod common;
mod eval;
mod generate;
mod interop;
mod llm;
mod parse;
mod pipe;
mod prior;
mod run;
mod rundir;
mod sim;
mod solve;
mod sweep;
mod world;
