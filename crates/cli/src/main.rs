//! `nlslam`: the command-line tool. A thin layer over the library crates: it parses arguments,
//! calls one library function per command, and reports errors once, here, on one line.
//!
//! Exit codes: 0 success, 2 bad input or failure (clap's usage errors are 2 as well). A closed
//! standard output (`nlslam eval ... | head`) ends the command quietly with 0, as ripgrep does:
//! stdout is written with [`outln!`] / [`out!`], which return the error instead of panicking
//! like `println!`.

/// `println!` to stdout that returns an `io::Result` (a closed pipe is an error, not a panic).
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)
    }};
}

/// `print!` to stdout that returns an `io::Result` (see [`outln!`]).
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout().lock(), $($arg)*)
    }};
}

mod cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Zero-shot object-centric instruction following (NL-SLAM) in a deterministic 2D world.
#[derive(Parser)]
#[command(name = "nlslam", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The main job: run every method on one split (default val_unseen; --split train|test) and print the table.
    Benchmark(cmd::benchmark::Args),
    /// Check, render or import worlds.
    #[command(subcommand)]
    World(cmd::world::WorldCommand),
    /// Run the simulator on a fixed action sequence and print trajectory, odometry, detections.
    Sim(cmd::sim::Args),
    /// Optimise a 2D pose graph / landmark SLAM file (g2o, TORO, GTSAM, iSAM formats).
    Solve(cmd::solve::Args),
    /// Parse instructions into language-inferred graphs.
    Parse(cmd::parse::Args),
    /// Count the co-occurrence prior of categories and room kinds over a split's worlds (train).
    Prior(cmd::prior::Args),
    /// Generate episodes (object-centric instructions from routes) over a folder of worlds.
    Generate(cmd::generate::Args),
    /// Run one episode with the NL-SLAM agent and print its outcome and metrics.
    Run(cmd::run::Args),
    /// Evaluate a method on a file of episodes, in parallel, resumable.
    Eval(cmd::eval::Args),
    /// Merge the outputs of sharded `eval` runs.
    Merge(cmd::merge::Args),
    /// Draw one episode of a run (world, paths, inferred graph) to SVG or PNG.
    Render(cmd::render::Args),
    /// Markdown tables and plots from one or more runs.
    Report(cmd::report::Args),
    /// Monte Carlo study over a grid of config values.
    Sweep(cmd::sweep::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Benchmark(a) => cmd::benchmark::run(a),
        Command::World(c) => cmd::world::run(c),
        Command::Sim(a) => cmd::sim::run(a),
        Command::Solve(a) => cmd::solve::run(a),
        Command::Parse(a) => cmd::parse::run(a),
        Command::Prior(a) => cmd::prior::run(a),
        Command::Generate(a) => cmd::generate::run(a),
        Command::Run(a) => cmd::run::run(a),
        Command::Eval(a) => cmd::eval::run(a),
        Command::Merge(a) => cmd::merge::run(a),
        Command::Render(a) => cmd::render::run(a),
        Command::Report(a) => cmd::report::run(a),
        Command::Sweep(a) => cmd::sweep::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the chain of causes joined by ": ".
            eprintln!("nlslam: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// Whether an error comes from writing to a closed pipe (the reader, e.g. `head`, is gone).
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
