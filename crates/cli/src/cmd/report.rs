//! `nlslam report`: markdown tables and plots from one or more run directories.

use nlslam_eval::write_report_with_worlds;
use std::path::PathBuf;

/// Arguments of `nlslam report`.
#[derive(clap::Args)]
pub struct Args {
    /// Run directories (outputs of `nlslam eval` or `nlslam merge`).
    #[arg(required = true)]
    pub runs: Vec<PathBuf>,
    /// Output folder: gets README.md (table, runs, command), metrics.svg and episodes.csv (one
    /// row per episode and run, VLN-CE metric names as columns).
    #[arg(long)]
    pub out: PathBuf,
    /// The episode file the runs ran: adds world-cluster bootstrap intervals and paired
    /// differences (each episode's world is read from it).
    #[arg(long)]
    pub episodes: Option<PathBuf>,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let command = std::iter::once("nlslam".to_string())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    let table =
        write_report_with_worlds(&args.runs, &args.out, &command, args.episodes.as_deref())?;
    out!("{table}")?;
    outln!(
        "{}: README.md, metrics.svg, episodes.csv",
        args.out.display()
    )?;
    Ok(())
}
