//! `nlslam merge`: join the output directories of a sharded `eval` into one.

use nlslam_eval::merge;
use nlslam_eval::metrics_table;
use std::path::PathBuf;

/// Arguments of `nlslam merge`.
#[derive(clap::Args)]
pub struct Args {
    /// The shard directories (every shard 0..N of one run, each once).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output directory: gets exactly the files an unsharded run writes.
    #[arg(long)]
    pub out: PathBuf,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let m = merge(&args.dirs, &args.out)?;
    outln!(
        "{}: merged {} shards, {} episodes",
        args.out.display(),
        args.dirs.len(),
        m.episodes
    )?;
    out!("{}", metrics_table(&[(m.method.clone(), m)]))?;
    Ok(())
}
