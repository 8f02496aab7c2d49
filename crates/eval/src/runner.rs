//! The runner: episodes in parallel on a rayon pool, one seeded simulator and agent each,
//! results appended as they finish, resumable, shardable, mergeable.
//!
//! Per episode (in [`run_episode`]): build the [`Simulator`] on the world's shared geometry with
//! the episode's seeded streams, ask the [`Method`] for an agent, then observe → act → step
//! until `Stop` or [`EvalConfig::max_steps`](crate::config::EvalConfig::max_steps), timing each
//! `act` call (nanoseconds) and each `step`; then the metrics. The agent's own stage times
//! ([`nlslam_sim::Agent::stage_times_ns`]) and the runner's (`setup`, `simulator`, `metrics`)
//! go to `timings.jsonl` and sum into `metrics.json`'s `stage_profile`. Worlds are loaded once per world before the episodes start
//! and shared read-only (`Arc`); the hot loop takes no lock (one short lock per *finished*
//! episode, to append its line).
//!
//! Determinism: an episode's record depends only on (episode, world, config, method, run
//! seed), never on the thread that ran it or the order episodes finished in; the final
//! `episodes.jsonl` is sorted by episode index, so it is byte-identical for any `--threads`
//! and for a merged sharded run.

use crate::config::RunConfig;
use crate::error::EvalError;
use crate::record::{EpisodeRecord, TimingRecord};
use crate::rundir::{self, Appender, Line, RunIdentity, RunLock, Shard};
use crate::summary::{
    LatencySummary, MetricsSummary, StageProfile, latency_summary, stage_profile, summarise,
};
use nlslam_episodes::Episode;
use nlslam_rollout::{EnvWorld, InvalidEpisode, Method, WorldSource, elapsed_ns};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// One finished episode: its deterministic record and its timings.
#[derive(Debug, Clone)]
pub struct EpisodeOutput {
    /// The `episodes.jsonl` line.
    pub record: EpisodeRecord,
    /// The `timings.jsonl` line.
    pub timing: TimingRecord,
    /// The loop's output (`None` for an invalid episode): the TUM trajectories are written
    /// from it when the request asks for them.
    pub rollout: Option<nlslam_rollout::Rollout>,
}

/// Run episode number `index` of its file with `method`, through the one episode loop
/// ([`nlslam_rollout::run_episode`]). An episode that cannot be run as written becomes an
/// `invalid_episode` record (kept out of the metrics), not an error.
pub fn run_episode(
    index: usize,
    episode: &Episode,
    world: &dyn EnvWorld,
    method: &dyn Method,
    config: &RunConfig,
    run_seed: u64,
) -> EpisodeOutput {
    let t0 = Instant::now();
    match nlslam_rollout::run_episode(episode, world, method, config.episode_settings(), run_seed) {
        Ok(out) => {
            let r = &out.rollout;
            let mut stages_ns: Vec<(String, u64)> = vec![
                ("setup".to_string(), out.setup_ns),
                ("simulator".to_string(), r.simulator_ns),
            ];
            if out.agent_stages_ns.is_empty() {
                stages_ns.push(("agent".to_string(), r.step_ns.iter().sum()));
            } else {
                stages_ns.extend(
                    out.agent_stages_ns
                        .iter()
                        .map(|(n, ns)| (n.to_string(), *ns)),
                );
            }
            stages_ns.push(("metrics".to_string(), out.metrics_ns));
            let mut record = EpisodeRecord::new(
                index,
                &episode.id,
                &out.metrics,
                r.called_stop,
                r.path.clone(),
                episode.reference_path.clone(),
                episode.goal,
            );
            if out.setup_failure.is_some() {
                record.failure = Some(crate::record::Failure::AgentSetup);
            }
            let timing = TimingRecord {
                index,
                id: episode.id.clone(),
                episode_ns: elapsed_ns(t0),
                step_ns: out.rollout.step_ns.clone(),
                stages_ns,
            };
            EpisodeOutput {
                record,
                timing,
                rollout: Some(out.rollout),
            }
        }
        Err(InvalidEpisode { reason, .. }) => EpisodeOutput {
            record: EpisodeRecord::invalid(index, episode, &reason),
            timing: TimingRecord {
                index,
                id: episode.id.clone(),
                episode_ns: elapsed_ns(t0),
                step_ns: Vec::new(),
                stages_ns: vec![("setup".to_string(), elapsed_ns(t0))],
            },
            rollout: None,
        },
    }
}

/// What `nlslam eval` was asked to do.
#[derive(Debug, Clone)]
pub struct RunRequest {
    /// The episode file (`instructions/*.jsonl`).
    pub episodes_file: PathBuf,
    /// Method name (`--method`).
    pub method: String,
    /// Run seed (`--seed`).
    pub seed: u64,
    /// Worker threads (`--threads`), at least 1.
    pub threads: usize,
    /// Output directory (`--out`).
    pub out: PathBuf,
    /// Optional slice (`--shard K/N`).
    pub shard: Option<Shard>,
    /// Only the first `limit` episodes of the file (before sharding).
    pub limit: Option<usize>,
    /// Rewrite a damaged directory to its valid records before resuming (`--repair`).
    pub repair: bool,
    /// Write each episode's true and estimated trajectories (TUM format, [`crate::write_tum`]) into
    /// this folder (`--tum DIR`).
    pub tum: Option<PathBuf>,
}

/// `metrics.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricsFile {
    /// Method name.
    pub method: String,
    /// Run seed.
    pub seed: u64,
    /// Episodes aggregated.
    pub episodes: usize,
    /// Means (`SR`, `SPL`, `OSR`, `nDTW`, `SDTW`, `NE`, `TL`, `steps`, `SR@1m`, `SPL@1m`).
    #[serde(flatten)]
    pub means: BTreeMap<String, f64>,
    /// `OSR − SR`.
    pub sr_osr_gap: f64,
    /// Bootstrap intervals of each mean (level in `config.eval.summary.confidence`),
    /// resampling episodes.
    pub ci95: BTreeMap<String, [f64; 2]>,
    /// World-cluster bootstrap intervals of each mean (worlds resampled, then episodes within
    /// them): episodes of one world are not independent, so these are the intervals to quote.
    /// Empty when the episodes' worlds are unknown (a merge whose episode file is not found).
    #[serde(default)]
    pub ci95_world: BTreeMap<String, [f64; 2]>,
    /// Number of distinct worlds among the valid episodes (0 when unknown).
    #[serde(default)]
    pub worlds: usize,
    /// Agent step latency, fractional microseconds (not deterministic).
    pub step_latency_us: LatencySummary,
    /// Where the episodes' time went, per stage (not deterministic; empty for runs whose
    /// timings predate stage times).
    #[serde(default)]
    pub stage_profile: StageProfile,
    /// Episodes finished per second of wall time by the last invocation (not deterministic;
    /// for a merged run, the sum over shards).
    pub episodes_per_s: f64,
    /// Worker threads of the last invocation (for a merged run, the sum over shards).
    pub threads: usize,
    /// The source tree the last invocation ran in: `git rev-parse HEAD` of the working
    /// directory, with `-dirty` when tracked files differed from it (`None` outside a
    /// repository). Not deterministic.
    #[serde(default)]
    pub source_commit: Option<String>,
    /// Episodes recorded as `invalid_episode` (their start, goal or reference path cannot be
    /// run as written): counted here, left out of every mean and interval.
    #[serde(default)]
    pub invalid_episodes: usize,
    /// What made the phrase vectors (see [`RunIdentity::text_encoder`]).
    #[serde(default)]
    pub text_encoder: Option<nlslam_language::EncoderInfo>,
    /// The full configuration.
    pub config: RunConfig,
}

/// The outcome of an invocation.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// Episodes run by this invocation.
    pub ran: usize,
    /// Episodes skipped because the directory already had them.
    pub skipped: usize,
    /// The directory's invalid episodes (id, reason), in episode order: dataset bugs, left
    /// out of the metrics. The CLI fails the run on any unless `--allow-invalid`.
    pub invalid: Vec<(String, String)>,
    /// What `--repair` dropped, when it was asked for.
    pub repaired: Option<rundir::RepairReport>,
    /// The aggregates written to `metrics.json`.
    pub metrics: MetricsFile,
}

/// The identity of a request, for `run.json`.
fn identity(
    req: &RunRequest,
    config: &RunConfig,
    method: &dyn Method,
    bytes: &[u8],
    total: usize,
) -> RunIdentity {
    RunIdentity {
        text_encoder: method.text_embeddings().map(|t| t.info().clone()),
        format: rundir::RUN_FORMAT.to_string(),
        method: req.method.clone(),
        seed: req.seed,
        episodes_file: req.episodes_file.display().to_string(),
        episodes_hash: rundir::fnv1a_hex(bytes),
        episodes_total: total,
        shard: req.shard,
        config_fingerprint: config.fingerprint(),
        config: config.clone(),
    }
}

/// Run (or resume) an evaluation into `req.out`. `progress(done, total)` is called after each
/// finished episode (from worker threads).
pub fn evaluate(
    req: &RunRequest,
    config: &RunConfig,
    method: &dyn Method,
    worlds: &dyn WorldSource,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<RunReport, EvalError> {
    let run = Run {
        request: req,
        config,
        method,
    };
    let mut reports = evaluate_together(&[run], worlds, progress)?;
    Ok(reports.pop().expect("one report per run"))
}

/// One evaluation of [`evaluate_together`]: a request, its resolved config and its method.
#[derive(Clone, Copy)]
pub struct Run<'a> {
    /// What to run and where to write it.
    pub request: &'a RunRequest,
    /// The run's resolved configuration.
    pub config: &'a RunConfig,
    /// The method under evaluation.
    pub method: &'a dyn Method,
}

/// A run made ready: its directory owned, its episodes read, what is left to do.
struct Prepared {
    episodes: Vec<Episode>,
    id: RunIdentity,
    _lock: RunLock,
    todo: Vec<usize>,
    skipped: usize,
    repaired: Option<rundir::RepairReport>,
    /// Summed wall time of this run's episodes in this invocation (ns).
    episode_ns: std::sync::atomic::AtomicU64,
}

/// Open (or resume) the run directory of `req`: identity checked or written, `--repair`
/// applied, torn lines cut, the episodes still to run listed.
fn prepare(
    req: &RunRequest,
    config: &RunConfig,
    method: &dyn Method,
) -> Result<Prepared, EvalError> {
    let bytes =
        std::fs::read(&req.episodes_file).map_err(|e| EvalError::io(&req.episodes_file, e))?;
    let episodes = nlslam_episodes::read_jsonl(&req.episodes_file)?;
    let id = identity(req, config, method, &bytes, episodes.len());
    std::fs::create_dir_all(&req.out).map_err(|e| EvalError::io(&req.out, e))?;
    // One process owns the directory from here to the end (released on drop, or by the OS
    // when the process dies).
    let lock = RunLock::acquire(&req.out)?;
    if let Some(existing) = rundir::read_identity(&req.out)? {
        if let Some((field, a, b)) = existing.mismatch(&id) {
            return Err(EvalError::RunMismatch {
                dir: req.out.clone(),
                field,
                existing: a,
                requested: b,
            });
        }
    } else {
        rundir::write_identity(&req.out, &id)?;
    }
    let repaired = if req.repair {
        let ids: Vec<String> = episodes.iter().map(|e| e.id.clone()).collect();
        Some(rundir::repair(&req.out, &ids)?)
    } else {
        None
    };
    // Resume: keep every finished record, cut torn last lines. A record of another episode
    // file (an index past its end, or an id that is not the episode at that index) means the
    // directory is damaged: `--repair` rewrites it.
    let ep_path = req.out.join(rundir::EPISODES_FILE);
    let tm_path = req.out.join(rundir::TIMINGS_FILE);
    let (done, ep_len) = rundir::read_lines::<EpisodeRecord>(&ep_path)?;
    let (_, tm_len) = rundir::read_lines::<TimingRecord>(&tm_path)?;
    for l in &done {
        if episodes.get(l.value.index).map(|e| e.id.as_str()) != Some(l.value.id.as_str()) {
            return Err(EvalError::Malformed {
                path: ep_path.clone(),
                line: l.line,
                message: format!(
                    "record of episode `{}` at index {} does not match the episode file (run `nlslam eval --repair`)",
                    l.value.id, l.value.index
                ),
            });
        }
    }
    rundir::truncate_to(&ep_path, ep_len)?;
    rundir::truncate_to(&tm_path, tm_len)?;
    let finished: BTreeSet<String> = done.iter().map(|l| l.value.id.clone()).collect();

    let limit = req.limit.unwrap_or(usize::MAX);
    let selected: Vec<usize> = (0..episodes.len().min(limit))
        .filter(|i| req.shard.is_none_or(|s| s.contains(*i)))
        .collect();
    let todo: Vec<usize> = selected
        .iter()
        .copied()
        .filter(|i| !finished.contains(&episodes[*i].id))
        .collect();
    let skipped = selected.len() - todo.len();
    Ok(Prepared {
        episodes,
        id,
        _lock: lock,
        todo,
        skipped,
        repaired,
        episode_ns: std::sync::atomic::AtomicU64::new(0),
    })
}

/// Run (or resume) several evaluations on one thread pool (the largest `threads` of their
/// requests), each into its own directory exactly as [`evaluate`] would write it: the
/// episodes of all runs are interleaved (episode 0 of every run, then episode 1, …), so the
/// pool has one tail instead of one per run and a world's geodesic field to one goal serves
/// every run of that episode. Every directory is owned and checked before the first episode
/// starts. `progress(done, total)` counts the episodes of all runs.
///
/// `metrics.json`'s `episodes_per_s` of a run that shared the pool is its episodes over its
/// share of the pool's time (the summed wall time of its episodes divided by the threads); a
/// run alone gets episodes over wall time, as before.
pub fn evaluate_together(
    runs: &[Run<'_>],
    worlds: &dyn WorldSource,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<RunReport>, EvalError> {
    use std::sync::atomic::Ordering::Relaxed;
    let prepared: Vec<Prepared> = runs
        .iter()
        .map(|r| prepare(r.request, r.config, r.method))
        .collect::<Result<_, _>>()?;
    // Episode-major: job k of every run, then job k + 1.
    let longest = prepared.iter().map(|p| p.todo.len()).max().unwrap_or(0);
    let jobs: Vec<(usize, usize)> = (0..longest)
        .flat_map(|k| {
            prepared
                .iter()
                .enumerate()
                .filter_map(move |(r, p)| p.todo.get(k).map(|&i| (r, i)))
        })
        .collect();
    let threads = runs
        .iter()
        .map(|r| r.request.threads.max(1))
        .max()
        .unwrap_or(1);

    // faer's own parallelism only slows factorisations down when episodes already use every core.
    nlslam_solver::set_sequential();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| EvalError::ThreadPool(e.to_string()))?;
    let t0 = Instant::now();
    let total = jobs.len();
    pool.install(|| -> Result<(), EvalError> {
        // Worlds once each, in parallel, in a stable map.
        let names: BTreeSet<&str> = jobs
            .iter()
            .map(|&(r, i)| prepared[r].episodes[i].world.as_str())
            .collect();
        let loaded: Vec<(String, Arc<dyn EnvWorld>)> = names
            .into_par_iter()
            .map(|n| worlds.load(n).map(|w| (n.to_string(), w)))
            .collect::<Result<_, _>>()?;
        let world_of: BTreeMap<String, Arc<dyn EnvWorld>> = loaded.into_iter().collect();
        // Every phrase the methods will compare, encoded once, in batches, before any episode.
        encode_up_front(runs, &prepared, &jobs, &world_of)?;
        let appenders = runs
            .iter()
            .map(|r| Appender::open(&r.request.out).map(Mutex::new))
            .collect::<Result<Vec<_>, _>>()?;
        let counter = std::sync::atomic::AtomicUsize::new(0);
        jobs.par_iter().try_for_each(|&(r, i)| {
            let Run { config, method, .. } = runs[r];
            let p = &prepared[r];
            let ep = &p.episodes[i];
            let world = &world_of[ep.world.as_str()];
            // A panic in a method's code becomes this episode's error, not a torn-down pool;
            // the episodes finished so far stay in the directory.
            let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                run_episode(i, ep, world.as_ref(), method, config, runs[r].request.seed)
            }))
            .map_err(|p| {
                let msg = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_else(|| "unknown panic".into());
                EvalError::Episode {
                    episode: ep.id.clone(),
                    message: format!("{} panicked: {msg}", method.name()),
                }
            })?;
            p.episode_ns.fetch_add(out.timing.episode_ns, Relaxed);
            if let (Some(dir), Some(rollout)) = (&runs[r].request.tum, &out.rollout) {
                crate::tum::write_tum(dir, &ep.id, rollout)?;
            }
            appenders[r]
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .append(&out.record, &out.timing)?;
            let n = counter.fetch_add(1, Relaxed) + 1;
            progress(n, total);
            Ok(())
        })
    })?;
    let wall_s = t0.elapsed().as_secs_f64();
    let shared = runs.len() > 1;
    let finish = |(run, p): (&Run<'_>, &Prepared)| -> Result<RunReport, EvalError> {
        let req = run.request;
        let ran = p.todo.len();
        let busy_s = if shared {
            p.episode_ns.load(Relaxed) as f64 * 1e-9 / threads as f64
        } else {
            wall_s
        };
        let previous = read_metrics(&req.out).ok();
        let episodes_per_s = if ran > 0 && busy_s > 0.0 {
            ran as f64 / busy_s
        } else {
            previous.as_ref().map_or(0.0, |m| m.episodes_per_s)
        };
        // A resume that ran nothing keeps the tree the episodes were run in.
        let source = match previous.and_then(|m| m.source_commit) {
            Some(c) if ran == 0 => Some(c),
            _ => source_commit(),
        };
        let world_of: BTreeMap<String, String> = p
            .episodes
            .iter()
            .map(|e| (e.id.clone(), e.world.clone()))
            .collect();
        let metrics = finalize(
            &req.out,
            &p.id,
            episodes_per_s,
            req.threads.max(1),
            Some(&world_of),
            source,
        )?;
        let invalid = rundir::read_records(&req.out)?
            .into_iter()
            .filter_map(|l| {
                l.value
                    .invalid_reason
                    .clone()
                    .map(|reason| (l.value.id.clone(), reason))
            })
            .collect();
        Ok(RunReport {
            ran,
            skipped: p.skipped,
            invalid,
            repaired: p.repaired.clone(),
            metrics,
        })
    };
    // The runs' summaries (bootstraps) in parallel too.
    pool.install(|| {
        runs.par_iter()
            .zip(prepared.par_iter())
            .map(finish)
            .collect::<Result<Vec<_>, _>>()
    })
}

/// `git rev-parse HEAD` of the working directory, `-dirty` appended when tracked files differ
/// from it; `None` without git or outside a repository.
pub fn source_commit() -> Option<String> {
    let head = git(&["rev-parse", "HEAD"])?;
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"])?;
    Some(if dirty.is_empty() {
        head
    } else {
        format!("{head}-dirty")
    })
}

/// `git ARGS` in the current directory, trimmed; `None` when git or the repository is missing.
pub fn git(args: &[&str]) -> Option<String> {
    let out = std::process::Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// Read `metrics.json` of a run directory.
pub fn read_metrics(dir: &Path) -> Result<MetricsFile, EvalError> {
    let path = dir.join(rundir::METRICS_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| EvalError::io(&path, e))?;
    serde_json::from_str(&text).map_err(|e| EvalError::Malformed {
        path,
        line: 0,
        message: e.to_string(),
    })
}

/// Sort the records and timings of `dir` by episode index (atomic rewrite), then compute and
/// write `metrics.json` from the records as written. `world_of` (episode id → world) gives the
/// clusters of the world-cluster intervals; `source_commit` is recorded as given.
pub fn finalize(
    dir: &Path,
    id: &RunIdentity,
    episodes_per_s: f64,
    threads: usize,
    world_of: Option<&BTreeMap<String, String>>,
    source_commit: Option<String>,
) -> Result<MetricsFile, EvalError> {
    let ep_path = dir.join(rundir::EPISODES_FILE);
    let tm_path = dir.join(rundir::TIMINGS_FILE);
    let records = rundir::sort_unique(rundir::read_records(dir)?, |r| r.index, &ep_path)?;
    rundir::write_lines(&ep_path, &records)?;
    let timings = rundir::sort_timings(rundir::read_timings(dir)?);
    rundir::write_lines(&tm_path, &timings)?;
    let mut metrics = metrics_file(id, &records, &timings, episodes_per_s, threads, world_of)?;
    metrics.source_commit = source_commit;
    let mut text = serde_json::to_string_pretty(&metrics).expect("plain data serialises");
    text.push('\n');
    rundir::write_atomic(&dir.join(rundir::METRICS_FILE), text.as_bytes())?;
    Ok(metrics)
}

fn metrics_file(
    id: &RunIdentity,
    records: &[Line<EpisodeRecord>],
    timings: &[Line<TimingRecord>],
    episodes_per_s: f64,
    threads: usize,
    world_of: Option<&BTreeMap<String, String>>,
) -> Result<MetricsFile, EvalError> {
    // Aggregate from the text as written (parsed back), so that a resumed, a merged and a
    // straight run all aggregate exactly the same numbers.
    // Invalid episodes (dataset bugs) are counted, never averaged.
    let recs: Vec<EpisodeRecord> = records
        .iter()
        .filter(|l| !l.value.is_invalid())
        .map(|l| l.value.clone())
        .collect();
    let invalid_episodes = records.len() - recs.len();
    let s: MetricsSummary = summarise(&recs, id.seed, &id.config.eval.summary);
    let clusters: Option<Vec<&str>> = world_of.and_then(|w| {
        recs.iter()
            .map(|r| w.get(&r.id).map(String::as_str))
            .collect()
    });
    let (ci95_world, worlds) = match &clusters {
        Some(c) => (
            crate::summary::cluster_intervals(&recs, c, id.seed, &id.config.eval.summary),
            c.iter().collect::<BTreeSet<_>>().len(),
        ),
        None => (BTreeMap::new(), 0),
    };
    let mut steps: Vec<u64> = timings
        .iter()
        .flat_map(|t| t.value.step_ns.iter().copied())
        .collect();
    let profile = stage_profile(timings.iter().map(|t| {
        (
            t.value.episode_ns,
            t.value.step_ns.len(),
            &t.value.stages_ns[..],
        )
    }));
    Ok(MetricsFile {
        method: id.method.clone(),
        seed: id.seed,
        episodes: s.episodes,
        means: s.means,
        sr_osr_gap: s.sr_osr_gap,
        ci95: s.intervals,
        ci95_world,
        worlds,
        step_latency_us: latency_summary(&mut steps),
        stage_profile: profile,
        episodes_per_s,
        threads,
        source_commit: None,
        invalid_episodes,
        text_encoder: id.text_encoder.clone(),
        config: id.config.clone(),
    })
}

/// The phrases the runs' methods will compare (see [`crate::text::run_phrases`]), encoded in
/// batches by each distinct encoder-backed table before the first episode.
fn encode_up_front(
    runs: &[Run<'_>],
    prepared: &[Prepared],
    jobs: &[(usize, usize)],
    world_of: &BTreeMap<String, Arc<dyn EnvWorld>>,
) -> Result<(), EvalError> {
    let mut done: Vec<*const nlslam_language::TextEmbeddings> = Vec::new();
    for run in runs {
        let Some(text) = run.method.text_embeddings() else {
            continue;
        };
        if !text.has_encoder() || done.contains(&(text as *const _)) {
            continue;
        }
        done.push(text as *const _);
        // The episodes of every run that shares this table.
        let episodes: Vec<&Episode> = jobs
            .iter()
            .filter(|(q, _)| {
                runs[*q]
                    .method
                    .text_embeddings()
                    .is_some_and(|t| std::ptr::eq(t, text))
            })
            .map(|&(q, i)| &prepared[q].episodes[i])
            .collect();
        let failed = |e: String| EvalError::Text(format!("{}: {e}", text.info().summary()));
        // the parser's grounding first (labels and nouns), then what the methods compare
        let grounding = crate::text::grounding_phrases(&episodes, run.config);
        text.precompute(&grounding, run.config.text.batch)
            .map_err(failed)?;
        let phrases = crate::text::run_phrases(&episodes, world_of, run.config, text);
        text.precompute(&phrases, run.config.text.batch)
            .map_err(failed)?;
    }
    Ok(())
}

/// Join the directories of a sharded run into `out`: the same `episodes.jsonl`,
/// `timings.jsonl`, `run.json` (with `shard: null`) and `metrics.json` as an unsharded run
/// (timing fields aside). Every shard `0..N` must be present exactly once, all with the same
/// identity.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<MetricsFile, EvalError> {
    if dirs.is_empty() {
        return Err(EvalError::Merge("no shard directories given".into()));
    }
    let mut ids = Vec::new();
    for d in dirs {
        let id = rundir::read_identity(d)?.ok_or_else(|| {
            EvalError::Merge(format!(
                "{}: no {} (not a run directory)",
                d.display(),
                rundir::RUN_FILE
            ))
        })?;
        ids.push(id);
    }
    let count = ids[0].shard.map_or(1, |s| s.count);
    let mut seen = BTreeMap::new();
    for (d, id) in dirs.iter().zip(&ids) {
        let mut a = id.clone();
        let mut b = ids[0].clone();
        a.shard = None;
        b.shard = None;
        if let Some((field, x, y)) = a.mismatch(&b) {
            return Err(EvalError::Merge(format!(
                "{} differs from {} in {field} ({x} vs {y})",
                d.display(),
                dirs[0].display()
            )));
        }
        let shard = id.shard.ok_or_else(|| {
            EvalError::Merge(format!(
                "{} is not a shard (run.json has shard null)",
                d.display()
            ))
        })?;
        if shard.count != count {
            return Err(EvalError::Merge(format!(
                "{} is shard {shard}, others are of {count}",
                d.display()
            )));
        }
        if let Some(prev) = seen.insert(shard.index, d.clone()) {
            return Err(EvalError::Merge(format!(
                "shard {shard} given twice ({} and {})",
                prev.display(),
                d.display()
            )));
        }
    }
    if let Some(missing) = (0..count).find(|k| !seen.contains_key(k)) {
        return Err(EvalError::Merge(format!(
            "shard {missing}/{count} is missing"
        )));
    }
    let mut records = Vec::new();
    let mut timings = Vec::new();
    let mut rate = 0.0;
    let mut threads = 0;
    for d in dirs {
        records.extend(rundir::read_records(d)?);
        timings.extend(rundir::read_timings(d)?);
        if let Ok(m) = read_metrics(d) {
            rate += m.episodes_per_s;
            threads += m.threads;
        }
    }
    std::fs::create_dir_all(out).map_err(|e| EvalError::io(out, e))?;
    let _lock = RunLock::acquire(out)?;
    let mut id = ids[0].clone();
    id.shard = None;
    if let Some(existing) = rundir::read_identity(out)?
        && let Some((field, a, b)) = existing.mismatch(&id)
    {
        return Err(EvalError::RunMismatch {
            dir: out.to_path_buf(),
            field,
            existing: a,
            requested: b,
        });
    }
    let ep_path = out.join(rundir::EPISODES_FILE);
    let records = rundir::sort_unique(records, |r| r.index, &ep_path)?;
    let timings = rundir::sort_timings(timings);
    rundir::write_identity(out, &id)?;
    rundir::write_lines(&ep_path, &records)?;
    rundir::write_lines(&out.join(rundir::TIMINGS_FILE), &timings)?;
    // The worlds of the episodes, when the episode file is still where the shards read it.
    let world_of: Option<BTreeMap<String, String>> = std::fs::read(&id.episodes_file)
        .ok()
        .filter(|b| rundir::fnv1a_hex(b) == id.episodes_hash)
        .and_then(|_| nlslam_episodes::read_jsonl(Path::new(&id.episodes_file)).ok())
        .map(|eps| eps.into_iter().map(|e| (e.id, e.world)).collect());
    finalize(
        out,
        &id,
        rate,
        threads.max(1),
        world_of.as_ref(),
        source_commit(),
    )
}
