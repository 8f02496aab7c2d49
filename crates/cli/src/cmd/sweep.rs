//! `nlslam sweep`: a Monte Carlo study over a grid of config values × run seeds, each cell one
//! resumable evaluation (see `nlslam_eval::sweep`).

use anyhow::Context;
use nlslam_config::Override;
use nlslam_eval::FileWorlds;
use nlslam_eval::RunConfig;
use nlslam_eval::{SweepAxis, SweepRequest, run_sweep};
use std::io::Write as _;
use std::path::PathBuf;

/// Arguments of `nlslam sweep`.
#[derive(clap::Args)]
pub struct Args {
    /// Episode file (JSON Lines, e.g. instructions/oc2d.jsonl).
    #[arg(long)]
    pub episodes: PathBuf,
    /// Method, as for `nlslam eval`.
    #[arg(long)]
    pub method: String,
    /// A swept key and its values: KEY=V1,V2,... (repeatable; the cells are the Cartesian
    /// product). Keys are config paths or aliases, as for --set.
    #[arg(long = "grid", value_name = "KEY=V1,V2,...", required = true)]
    pub grid: Vec<String>,
    /// Seeds per grid point: the run seeds --seed, --seed + 1, ..., --seed + K − 1.
    #[arg(long, default_value_t = 1)]
    pub seeds: usize,
    /// First run seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output directory (cells/ with one run directory per cell, sweep.csv, plots).
    #[arg(long)]
    pub out: PathBuf,
    /// Worker threads of each cell's evaluation (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Only the first N episodes of the file.
    #[arg(long)]
    pub limit: Option<usize>,
    /// Base config file (.json or .toml) over the defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override a config key in every cell (applied before the cell's own values).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Folder of the world files named by the episodes.
    #[arg(long, default_value = "worlds")]
    pub worlds: PathBuf,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.threads == Some(0) {
        anyhow::bail!("--threads must be at least 1");
    }
    let sets: Vec<Override> = args
        .set
        .iter()
        .map(|s| Override::parse(s))
        .collect::<Result<_, _>>()?;
    let axes: Vec<SweepAxis> = args
        .grid
        .iter()
        .map(|g| SweepAxis::parse(g))
        .collect::<Result<_, _>>()?;
    // The base config decides the grid parameters of the world files.
    let base = RunConfig::resolve(args.config.as_deref(), &sets)?;
    let req = SweepRequest {
        episodes_file: args.episodes.clone(),
        method: args.method.clone(),
        axes,
        seeds: args.seeds,
        first_seed: args.seed,
        out: args.out.clone(),
        threads: args
            .threads
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        limit: args.limit,
        config_file: args.config.clone(),
        sets,
    };
    let worlds = FileWorlds {
        dir: args.worlds.clone(),
        grid: base.eval.grid.clone(),
    };
    let report = run_sweep(&req, &worlds, &|done, total| {
        if done == total {
            eprint!("\rall cells: {done}/{total} episode runs done{:20}\n", "");
        } else {
            eprint!("\rall cells: {done}/{total} episode runs");
        }
        let _ = std::io::stderr().flush();
    })
    .with_context(|| format!("sweep {}", args.episodes.display()))?;
    for line in &report.text_notes {
        eprintln!("text encoder: {line}");
    }
    outln!(
        "{}: {} cells ({} run now, {} already complete)",
        args.out.display(),
        report.cells.len(),
        report.ran,
        report.skipped
    )?;
    let keys: Vec<&str> = req.axes.iter().map(|a| a.key.as_str()).collect();
    outln!(
        "| {} | seed | episodes | SR | SPL | OSR | nDTW |",
        keys.join(" | ")
    )?;
    outln!("|{}", "---|".repeat(keys.len() + 6))?;
    for c in &report.cells {
        let vals: Vec<&str> = c.cell.values.iter().map(|(_, v)| v.as_str()).collect();
        let m: Vec<String> = c
            .metrics
            .iter()
            .map(|(_, mean, ci)| format!("{mean:.3} [{:.3}, {:.3}]", ci[0], ci[1]))
            .collect();
        outln!(
            "| {} | {} | {} | {} |",
            vals.join(" | "),
            c.cell.seed,
            c.episodes,
            m.join(" | ")
        )?;
    }
    for p in &report.outputs {
        outln!("wrote {}", p.display())?;
    }
    Ok(())
}
