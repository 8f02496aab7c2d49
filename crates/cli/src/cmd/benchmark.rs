//! `nlslam benchmark`: the main job. Runs every method on one split of the standard episode
//! sets, resumably, and prints the metrics table (also written with a plot to `--report`). A run
//! of the `test` split is appended to the committed log `results/test_runs.jsonl`.

use nlslam_eval::FileWorlds;
use nlslam_eval::write_report_with_worlds;
use nlslam_eval::{
    METHODS, Run, RunConfig, RunRequest, evaluate_together, method_by_name, method_with_text,
};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The committed log every `--split test` run is appended to (one JSON object a line).
pub const TEST_LOG: &str = "results/test_runs.jsonl";
/// The fingerprint of the default configuration the committed test results were made with.
/// A default change must update it on purpose (`tests/cli/benchmark.rs` checks it).
pub const DEFAULTS_FINGERPRINT: &str = "results/defaults.fingerprint";

/// The standard splits (see `instructions/README.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Split {
    /// `instructions/oc2d.jsonl`: the 14 worlds every default was chosen on.
    Train,
    /// `instructions/val_unseen.jsonl`: unseen worlds for decisions (the default).
    ValUnseen,
    /// `instructions/test.jsonl`: unseen worlds for the final tables, run with frozen defaults;
    /// each run is logged in `results/test_runs.jsonl`.
    Test,
}

impl Split {
    /// The split's name as written in reports and logs.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::ValUnseen => "val_unseen",
            Split::Test => "test",
        }
    }
    /// The split's episode file, relative to the repository root.
    pub fn episodes(self) -> &'static str {
        match self {
            Split::Train => "instructions/oc2d.jsonl",
            Split::ValUnseen => "instructions/val_unseen.jsonl",
            Split::Test => "instructions/test.jsonl",
        }
    }
}

/// Arguments of `nlslam benchmark`.
#[derive(clap::Args)]
pub struct Args {
    /// The split to run: its episode file is `instructions/oc2d.jsonl` (train),
    /// `instructions/val_unseen.jsonl` or `instructions/test.jsonl`. A `test` run is appended to
    /// `results/test_runs.jsonl` (commit, config fingerprint, date, metrics).
    #[arg(
        long,
        value_enum,
        default_value = "val-unseen",
        conflicts_with = "episodes"
    )]
    pub split: Split,
    /// Another episode file instead of a split.
    #[arg(long)]
    pub episodes: Option<PathBuf>,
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
    /// any prefix covers every world.
    #[arg(long, default_value_t = 0)]
    pub limit: usize,
    /// Where the run directories go (resumable: a rerun skips finished episodes); default
    /// `target/nlslam-benchmark/<split>`.
    #[arg(long)]
    pub runs: Option<PathBuf>,
    /// Where the table (README.md) and plot (metrics.svg) go; default `results/benchmark/<split>`.
    #[arg(long)]
    pub report: Option<PathBuf>,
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
    let split = args.episodes.is_none().then_some(args.split);
    let label = split.map_or("custom", Split::name);
    let episodes = args
        .episodes
        .clone()
        .unwrap_or_else(|| PathBuf::from(args.split.episodes()));
    if !episodes.exists() {
        anyhow::bail!(
            "{}: not found (run from the repository root, or pass --episodes)",
            episodes.display()
        );
    }
    let runs = args
        .runs
        .clone()
        .unwrap_or_else(|| PathBuf::from("target/nlslam-benchmark").join(label));
    let report = args
        .report
        .clone()
        .unwrap_or_else(|| PathBuf::from("results/benchmark").join(label));
    let config = RunConfig::resolve(args.config.as_deref(), &super::eval::overrides(&args.set)?)?;
    // The source tree as the run found it: read before the run rewrites its tracked report and
    // appends to the tracked log (read after, every run would look dirty).
    let dirty = source_dirty();
    let methods: Vec<String> = if args.methods.is_empty() {
        METHODS.iter().map(|s| s.to_string()).collect()
    } else {
        args.methods.clone()
    };
    let worlds = FileWorlds {
        dir: args
            .worlds
            .clone()
            .unwrap_or_else(|| super::eval::default_worlds(&episodes)),
        grid: config.eval.grid.clone(),
    };
    // Every method is built (and so every name checked) before the first episode runs.
    for name in &methods {
        method_by_name(name, &config)?;
    }
    let text = super::eval::load_text(&config)?;
    let built = methods
        .iter()
        .map(|name| method_with_text(name, &config, text.clone()).map(|m| (name, m)))
        .collect::<Result<Vec<_>, _>>()?;
    let requests: Vec<RunRequest> = built
        .iter()
        .map(|(name, _)| RunRequest {
            episodes_file: episodes.clone(),
            method: name.to_string(),
            seed: args.seed,
            threads: args.threads.max(1),
            out: runs.join(name),
            shard: None,
            limit: (args.limit > 0).then_some(args.limit),
            repair: false,
            tum: None,
        })
        .collect();
    let together: Vec<Run<'_>> = requests
        .iter()
        .zip(&built)
        .map(|(request, (_, method))| Run {
            request,
            config: &config,
            method: method.as_ref(),
        })
        .collect();
    // Every method on one pool, episode by episode: one tail, and each world's geodesic field
    // to a goal computed once for all methods.
    let bar = nlslam_eval::indicatif::ProgressBar::new(0);
    bar.set_style(
        nlslam_eval::indicatif::ProgressStyle::with_template(
            "{pos}/{len} episode runs [{elapsed_precise}, eta {eta}]",
        )
        .unwrap_or_else(|_| nlslam_eval::indicatif::ProgressStyle::default_bar()),
    );
    let reports = evaluate_together(&together, &worlds, &|d, t| {
        bar.set_length(t as u64);
        bar.set_position(d as u64);
    })?;
    bar.finish_and_clear();
    super::eval::report_text(&text);
    let mut dirs = Vec::new();
    let mut invalid = Vec::new();
    let mut summaries = Vec::new();
    for (req, r) in requests.iter().zip(reports) {
        let name = &req.method;
        eprintln!(
            "{name}: {} episodes ({} run now, {:.1} episodes/s of its share of the pool) -> {}",
            r.metrics.episodes,
            r.ran,
            r.metrics.episodes_per_s,
            req.out.display()
        );
        summaries.push((name.to_string(), r.metrics.clone()));
        if !r.invalid.is_empty() {
            invalid.push((req.out.clone(), r));
        }
        dirs.push(req.out.clone());
    }
    let command = std::iter::once("nlslam".to_string())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    let table = write_report_with_worlds(&dirs, &report, &command, Some(&episodes))?;
    if split == Some(Split::Test) {
        let line = test_log_line(&args, &config, &episodes, &summaries, &command, dirty)?;
        append_line(Path::new(TEST_LOG), &line)?;
        eprintln!("test run logged in {TEST_LOG}");
    }
    outln!(
        "{label} benchmark: {} (seed {}, {} threads, map {}, text encoder {}{})\n",
        episodes.display(),
        args.seed,
        args.threads,
        config.map_setting(),
        text.info().summary(),
        if args.limit > 0 {
            format!(", first {} episodes; --limit 0 for all", args.limit)
        } else {
            String::new()
        }
    )?;
    out!("{table}")?;
    outln!("\nreport: {}/README.md", report.display())?;
    for (out, r) in &invalid {
        super::eval::check_invalid(r, args.allow_invalid, out)?;
    }
    Ok(())
}

/// One record of the test-run log: when, from which commit, with which configuration (and
/// whether it is the committed default), on which episodes, and the headline metrics.
fn test_log_line(
    args: &Args,
    config: &RunConfig,
    episodes: &Path,
    summaries: &[(String, nlslam_eval::MetricsFile)],
    command: &str,
    dirty: Option<bool>,
) -> anyhow::Result<String> {
    let fingerprint = config.fingerprint();
    let committed = std::fs::read_to_string(DEFAULTS_FINGERPRINT)
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| !l.starts_with('#'))
                .map(|l| l.trim().to_string())
        });
    let defaults = committed.as_deref() == Some(fingerprint.as_str());
    if !defaults {
        eprintln!(
            "warning: the configuration ({fingerprint}) is not the committed default \
             ({DEFAULTS_FINGERPRINT}: {}); the log records it as such",
            committed.as_deref().unwrap_or("missing")
        );
    }
    let methods: serde_json::Map<String, serde_json::Value> = summaries
        .iter()
        .map(|(name, m)| {
            (
                name.clone(),
                serde_json::json!({
                    "episodes": m.episodes,
                    "worlds": m.worlds,
                    "SR": m.means.get("SR"),
                    "SPL": m.means.get("SPL"),
                    "OSR": m.means.get("OSR"),
                    "nDTW": m.means.get("nDTW"),
                    "ci95_world": m.ci95_world,
                    "text_encoder": m.text_encoder,
                }),
            )
        })
        .collect();
    let record = serde_json::json!({
        "date_utc": utc_now(),
        "commit": nlslam_eval::git(&["rev-parse", "HEAD"]),
        "dirty": dirty,
        "config_fingerprint": fingerprint,
        "committed_defaults": defaults,
        "map": config.map_setting(),
        "episodes_file": episodes.display().to_string(),
        "episodes_hash": nlslam_eval::fnv1a_hex(&std::fs::read(episodes)?),
        "limit": args.limit,
        "seed": args.seed,
        "command": command,
        "methods": methods,
    });
    Ok(serde_json::to_string(&record)?)
}

/// Appends one line to `path` in a single write (a reader never sees half a record), synced.
/// Whether tracked files differ from `HEAD` (`None` outside a git work tree).
fn source_dirty() -> Option<bool> {
    nlslam_eval::git(&["status", "--porcelain", "--untracked-files=no"]).map(|s| !s.is_empty())
}

fn append_line(path: &Path, line: &str) -> anyhow::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    f.write_all(format!("{line}\n").as_bytes())?;
    f.sync_all()?;
    Ok(())
}

/// The current UTC time as `YYYY-MM-DDTHH:MM:SSZ` (proleptic Gregorian, from the system clock).
fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Days since 1970-01-01 to a civil date (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}
