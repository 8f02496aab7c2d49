//! One module per subcommand: each defines its clap `Args` and a `run` that calls the libraries.

pub mod benchmark;
pub mod eval;
pub mod generate;
pub mod merge;
pub mod parse;
pub mod prior;
pub mod render;
pub mod report;
pub mod run;
pub mod sim;
pub mod solve;
pub mod sweep;
pub mod world;
