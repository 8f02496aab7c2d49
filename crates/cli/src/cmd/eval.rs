//! `nlslam eval`: evaluate a method on a file of episodes, in parallel, resumable.

use anyhow::Context;
use nlslam_config::Override;
use nlslam_eval::FileWorlds;
use nlslam_eval::profile_table;
use nlslam_eval::{RunConfig, RunRequest, Shard, evaluate, llm_graph_sources, method_with_answers};
use nlslam_eval::{metrics_table, world_cluster_table};
use std::path::PathBuf;

/// Arguments of `nlslam eval`.
#[derive(clap::Args)]
pub struct Args {
    /// Episode file (JSON Lines, e.g. instructions/oc2d.jsonl).
    #[arg(long)]
    pub episodes: PathBuf,
    /// Method: oracle (more as they land; an unknown name lists them).
    #[arg(long)]
    pub method: String,
    /// Config file (.json or .toml) over the defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override a config key: dotted path (sim.detector.fov_deg=120) or alias (detector=oracle).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Run seed: every random stream is keyed by (seed, episode id, purpose).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Output directory (created; an existing one of the same run is resumed).
    #[arg(long)]
    pub out: PathBuf,
    /// Run only the K-th of N deterministic slices (0-based K: episodes with index % N == K).
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Only the first N episodes of the file (before sharding).
    #[arg(long)]
    pub limit: Option<usize>,
    /// Folder of the world files named by the episodes (default: `worlds/` beside the episode
    /// file's folder, e.g. `instructions/../worlds`).
    #[arg(long)]
    pub worlds: Option<PathBuf>,
    /// Rewrite a damaged output directory to its valid records (drops unparseable lines,
    /// conflicting duplicates and records of other episode files), then resume the run.
    #[arg(long)]
    pub repair: bool,
    /// Also write each episode's true and estimated trajectories in TUM format
    /// (`DIR/<id>.true.tum`, `DIR/<id>.est.tum`: `timestamp x y z qx qy qz qw`, one line per
    /// step, timestamp = step × 1 s) for evo and other SLAM tools.
    #[arg(long, value_name = "DIR")]
    pub tum: Option<PathBuf>,
    /// Exit 0 even when some episodes are invalid (their start, goal or reference path cannot
    /// be run as written). They are recorded as `invalid_episode` and left out of the metrics
    /// either way; by default the run then fails, so that a dataset bug never lowers SR silently.
    #[arg(long)]
    pub allow_invalid: bool,
    /// Cached LLM answers for `--set parser=llm` (JSON Lines `{id, answer}`, written by
    /// `nlslam parse --llm`): an episode without a valid answer falls back to the rule parser,
    /// with a warning; the run reports how many used which (`DIR/graph_sources.json`).
    #[arg(long, value_name = "FILE")]
    pub llm_answers: Option<PathBuf>,
}

/// Fail on invalid episodes unless they are allowed: one line per episode on stderr, then an
/// error naming how many.
pub fn check_invalid(
    report: &nlslam_eval::RunReport,
    allow_invalid: bool,
    out: &std::path::Path,
) -> anyhow::Result<()> {
    if report.invalid.is_empty() {
        return Ok(());
    }
    for (id, reason) in report.invalid.iter().take(10) {
        eprintln!("nlslam: invalid episode {id}: {reason}");
    }
    if report.invalid.len() > 10 {
        eprintln!("nlslam: ... and {} more", report.invalid.len() - 10);
    }
    if allow_invalid {
        return Ok(());
    }
    anyhow::bail!(
        "{}: {} invalid episode(s), recorded as invalid_episode and left out of the metrics; fix the episode file or pass --allow-invalid",
        out.display(),
        report.invalid.len()
    )
}

/// Parse `--set` values.
pub fn overrides(set: &[String]) -> anyhow::Result<Vec<Override>> {
    Ok(set
        .iter()
        .map(|s| Override::parse(s))
        .collect::<Result<_, _>>()?)
}

/// Default worlds folder of an episode file: `<its folder>/../worlds`.
pub fn default_worlds(episodes: &std::path::Path) -> PathBuf {
    episodes
        .parent()
        .map(|p| p.join("..").join("worlds"))
        .unwrap_or_else(|| PathBuf::from("worlds"))
}

/// The run's phrase vectors (`text` section), loaded once: the warning of `text.encoder =
/// auto` without a model, and the encoder that makes the figures, go to stderr.
pub fn load_text(
    config: &RunConfig,
) -> anyhow::Result<std::sync::Arc<nlslam_language::TextEmbeddings>> {
    let loaded = config.text.load()?;
    if let Some(w) = &loaded.warning {
        eprintln!("{w}");
    }
    eprintln!("text encoder: {}", loaded.embeddings.info().summary());
    Ok(loaded.embeddings)
}

/// One stderr line on what the run's encoder did (nothing for a plain table), and the vector
/// cache written with what it says (`text.cache_dir`).
pub fn report_text(text: &nlslam_language::TextEmbeddings) {
    if text.has_encoder() {
        let s = text.encoder_stats();
        eprintln!(
            "text encoder: {} phrases prepared up front, {} met later, {} lookups answered from memory, {} failures, {:.2} s in the encoder (with the vector cache below)",
            s.precomputed,
            s.lazily_encoded,
            s.cache_hits,
            s.errors,
            s.encode_ns as f64 * 1e-9
        );
    }
    if let Some(line) = text.flush_encoder() {
        eprintln!("text encoder: {line}");
    }
}

/// Default thread count: the machine's parallelism.
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    // The whole configuration is resolved and checked before anything is written.
    let config = RunConfig::resolve(args.config.as_deref(), &overrides(&args.set)?)?;
    let answers = match &args.llm_answers {
        Some(path) => {
            if config.eval.inferred_graph != nlslam_rollout::GraphSource::Llm {
                anyhow::bail!(
                    "--llm-answers {} is read only with --set parser=llm (eval.inferred_graph = llm)",
                    path.display()
                );
            }
            Some(std::sync::Arc::new(nlslam_language::LlmAnswers::from_file(
                path,
            )?))
        }
        None => None,
    };
    // Every name is checked before the model loads.
    method_with_answers(
        &args.method,
        &config,
        nlslam_language::TextEmbeddings::builtin_shared(),
        answers.clone(),
    )?;
    let text = load_text(&config)?;
    let method = method_with_answers(&args.method, &config, text.clone(), answers.clone())?;
    let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
    if args.threads == Some(0) {
        anyhow::bail!("--threads must be at least 1");
    }
    let req = RunRequest {
        episodes_file: args.episodes.clone(),
        method: args.method.clone(),
        seed: args.seed,
        threads: args.threads.unwrap_or_else(default_threads),
        out: args.out.clone(),
        shard,
        limit: args.limit,
        repair: args.repair,
        tum: args.tum.clone(),
    };
    let worlds = FileWorlds {
        dir: args
            .worlds
            .clone()
            .unwrap_or_else(|| default_worlds(&args.episodes)),
        grid: config.eval.grid.clone(),
    };
    let bar = nlslam_eval::indicatif::ProgressBar::new(0);
    bar.set_style(
        nlslam_eval::indicatif::ProgressStyle::with_template(
            "{spinner} {pos}/{len} episodes [{elapsed_precise}, eta {eta}] {per_sec}",
        )
        .unwrap_or_else(|_| nlslam_eval::indicatif::ProgressStyle::default_bar()),
    );
    let report = evaluate(&req, &config, method.as_ref(), &worlds, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })
    .with_context(|| format!("eval {}", args.episodes.display()))?;
    report_text(&text);
    bar.finish_and_clear();
    if let Some(r) = &report.repaired {
        outln!(
            "repaired {}: kept {} records; dropped {} malformed, {} duplicate, {} foreign lines and {} timing lines",
            args.out.display(),
            r.kept,
            r.malformed.len(),
            r.duplicates.len(),
            r.foreign.len(),
            r.timings_dropped
        )?;
    }
    if let Some(a) = &answers {
        report_graph_sources(&args, a)?;
    }
    let m = &report.metrics;
    let l = &m.step_latency_us;
    outln!(
        "{}: {} episodes run, {} already done; {} in total, {:.1} episodes/s on {} threads",
        args.out.display(),
        report.ran,
        report.skipped,
        m.episodes,
        m.episodes_per_s,
        m.threads,
    )?;
    outln!(
        "agent step latency: p50 {:.2} µs, p90 {:.2} µs, p99 {:.2} µs, max {:.1} µs, mean {:.2} µs over {} steps",
        l.p50,
        l.p90,
        l.p99,
        l.max,
        l.mean,
        l.steps
    )?;
    let runs = [(args.method.clone(), m.clone())];
    out!("{}", metrics_table(&runs))?;
    let clustered = world_cluster_table(&runs);
    if !clustered.is_empty() {
        outln!("\nintervals resampling worlds, then episodes within them:\n")?;
        out!("{clustered}")?;
    }
    let profile = profile_table(&m.stage_profile);
    if !profile.is_empty() {
        outln!(
            "\nwhere the time went ({} episodes, {} steps):\n",
            m.stage_profile.episodes,
            m.stage_profile.steps
        )?;
        out!("{profile}")?;
    }
    check_invalid(&report, args.allow_invalid, &args.out)
}

/// Under `parser = llm`: which episodes used the cached LLM answer and which fell back to the
/// rule parser (a warning each, the first 10 on stderr), printed and written to
/// `OUT/graph_sources.json`.
fn report_graph_sources(args: &Args, answers: &nlslam_language::LlmAnswers) -> anyhow::Result<()> {
    use nlslam_rollout::LlmGraphOrigin;
    let episodes = nlslam_episodes::read_jsonl(&args.episodes)?;
    let mut ids: Vec<&str> = episodes.iter().map(|e| e.id.as_str()).collect();
    if let Some(n) = args.limit {
        ids.truncate(n);
    }
    if let Some(s) = args.shard.as_deref().map(Shard::parse).transpose()? {
        ids = ids
            .into_iter()
            .enumerate()
            .filter(|(i, _)| i % s.count == s.index)
            .map(|(_, id)| id)
            .collect();
    }
    let sources = llm_graph_sources(ids, answers);
    let (mut llm, mut missing, mut invalid) = (0usize, Vec::new(), Vec::new());
    for (id, o) in &sources {
        match o {
            LlmGraphOrigin::Llm => llm += 1,
            LlmGraphOrigin::RulesMissing => missing.push(id.clone()),
            LlmGraphOrigin::RulesInvalid(e) => invalid.push((id.clone(), e.clone())),
        }
    }
    let mut shown = 0;
    for id in &missing {
        if shown < 10 {
            eprintln!("nlslam: warning: episode {id}: no LLM answer, the rule parser's graph used");
        }
        shown += 1;
    }
    for (id, e) in &invalid {
        if shown < 10 {
            eprintln!(
                "nlslam: warning: episode {id}: invalid LLM answer ({e}), the rule parser's graph used"
            );
        }
        shown += 1;
    }
    if shown > 10 {
        eprintln!(
            "nlslam: ... and {} more episodes on the rule parser",
            shown - 10
        );
    }
    outln!(
        "graphs: {llm} episodes from the cached LLM answers, {} from the rule parser ({} without an answer, {} with an invalid one)",
        missing.len() + invalid.len(),
        missing.len(),
        invalid.len()
    )?;
    let json = serde_json::json!({
        "llm_answers": args.llm_answers.as_ref().map(|p| p.display().to_string()),
        "llm": llm,
        "rules": missing.len() + invalid.len(),
        "missing": missing,
        "invalid": invalid.iter().map(|(id, e)| serde_json::json!({"id": id, "reason": e})).collect::<Vec<_>>(),
    });
    let path = args.out.join("graph_sources.json");
    nlslam_world::model::write_atomic(&path, format!("{json:#}\n").as_bytes())?;
    Ok(())
}
