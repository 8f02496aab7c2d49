//! `nlslam benchmark`: the main job. Runs every method on the standard episode set, resumably,
//! and prints the metrics table (also written with a plot to `--report`).

use nlslam_eval::env::FileWorlds;
use nlslam_eval::report::write_report_with_worlds;
use nlslam_eval::{METHODS, RunConfig, RunRequest, evaluate, method_by_name};
use std::path::PathBuf;

/// Arguments of `nlslam benchmark`.
#[derive(clap::Args)]
pub struct Args {
    /// The standard episode set.
    #[arg(long, default_value = "instructions/oc2d.jsonl")]
    pub episodes: PathBuf,
    /// Methods, comma-separated (default: all).
    #[arg(long, value_delimiter = ',')]
    pub methods: Vec<String>,
    /// Run seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Only the first N episodes (0, the default: all). The generator interleaves worlds, so
    /// any prefix covers every world. With the default sensed map, all 1,400 episodes × 4 methods
    /// take roughly 13 min on 2 cores (estimated from 200 episodes per method), about 1 min
    /// with `--set map=known` (`navigation.map`).
    #[arg(long, default_value_t = 0)]
    pub limit: usize,
    /// Where the run directories go (resumable: a rerun skips finished episodes).
    #[arg(long, default_value = "target/nlslam-benchmark")]
    pub runs: PathBuf,
    /// Where the table (README.md) and plot (metrics.svg) go.
    #[arg(long, default_value = "results/benchmark")]
    pub report: PathBuf,
    /// Folder of world files (default: `worlds/` beside the episode file's folder).
    #[arg(long)]
    pub worlds: Option<PathBuf>,
    /// Override a config key for every method (see `nlslam eval --set`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Config file (.json or .toml) over the defaults, for every method.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Exit 0 even when some episodes are invalid (see `nlslam eval --allow-invalid`).
    #[arg(long)]
    pub allow_invalid: bool,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    if !args.episodes.exists() {
        anyhow::bail!(
            "{}: not found (run from the repository root, or pass --episodes)",
            args.episodes.display()
        );
    }
    let config = RunConfig::resolve(args.config.as_deref(), &super::eval::overrides(&args.set)?)?;
    let methods: Vec<String> = if args.methods.is_empty() {
        METHODS.iter().map(|s| s.to_string()).collect()
    } else {
        args.methods.clone()
    };
    let worlds = FileWorlds {
        dir: args
            .worlds
            .clone()
            .unwrap_or_else(|| super::eval::default_worlds(&args.episodes)),
        grid: config.eval.grid.clone(),
    };
    // Every method is built (and so every name checked) before the first episode runs.
    let built = methods
        .iter()
        .map(|name| method_by_name(name, &config).map(|m| (name, m)))
        .collect::<Result<Vec<_>, _>>()?;
    let mut dirs = Vec::new();
    let mut invalid = Vec::new();
    for (name, method) in &built {
        let out = args.runs.join(name);
        let req = RunRequest {
            episodes_file: args.episodes.clone(),
            method: name.to_string(),
            seed: args.seed,
            threads: args.threads.max(1),
            out: out.clone(),
            shard: None,
            limit: (args.limit > 0).then_some(args.limit),
            repair: false,
        };
        let bar = nlslam_eval::indicatif::ProgressBar::new(0);
        bar.set_style(
            nlslam_eval::indicatif::ProgressStyle::with_template(&format!(
                "{name:>10} {{pos}}/{{len}} [{{elapsed_precise}}, eta {{eta}}]"
            ))
            .unwrap_or_else(|_| nlslam_eval::indicatif::ProgressStyle::default_bar()),
        );
        let r = evaluate(&req, &config, method.as_ref(), &worlds, &|d, t| {
            bar.set_length(t as u64);
            bar.set_position(d as u64);
        })?;
        bar.finish_and_clear();
        eprintln!(
            "{name}: {} episodes ({} run now, {:.1} episodes/s) -> {}",
            r.metrics.episodes,
            r.ran,
            r.metrics.episodes_per_s,
            out.display()
        );
        if !r.invalid.is_empty() {
            invalid.push((out.clone(), r));
        }
        dirs.push(out);
    }
    let command = std::iter::once("nlslam".to_string())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    let table = write_report_with_worlds(&dirs, &args.report, &command, Some(&args.episodes))?;
    outln!(
        "oc2d benchmark: {} (seed {}, {} threads{})\n",
        args.episodes.display(),
        args.seed,
        args.threads,
        if args.limit > 0 {
            format!(", first {} episodes; --limit 0 for all", args.limit)
        } else {
            String::new()
        }
    )?;
    out!("{table}")?;
    outln!("\nreport: {}/README.md", args.report.display())?;
    for (out, r) in &invalid {
        super::eval::check_invalid(r, args.allow_invalid, out)?;
    }
    Ok(())
}
