//! Aggregates over episodes: means of the VLN-CE metrics, seeded percentile-bootstrap intervals,
//! and step-latency quantiles.
//!
//! The bootstrap resamples episodes with replacement `B` times
//! ([`SummaryConfig::bootstrap_replicates`]); replicate `b` draws its indices from
//! `Stream::indexed(run_seed, b, Purpose::Bootstrap)`, so the interval is a pure function of the
//! run seed and the (ordered) set of episode records — identical for any thread count, and for a
//! sharded run once merged. The 95% interval is the [2.5%, 97.5%] percentile interval of the
//! replicate means (nearest-rank on the sorted replicates).
//!
//! Episodes of one world are not independent, so [`cluster_intervals`] and
//! [`paired_difference`] also give the **world-cluster bootstrap** (two stages): replicate `b`
//! draws as many worlds as there are, with replacement, then within each drawn world as many of
//! its episodes as it has, with replacement, from `Stream::new(run_seed, "world-bootstrap/b",
//! Purpose::Bootstrap)`; worlds are taken in name order, so the interval is again a pure function
//! of the seed and the records. It is wider than the per-episode interval whenever outcomes
//! cluster by world.

use crate::record::EpisodeRecord;
use nlslam_seed::{Purpose, Stream};
use rand::RngExt;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How aggregates are computed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SummaryConfig {
    /// Bootstrap replicates `B` for the intervals. Default 1000. 0 disables the intervals.
    pub bootstrap_replicates: usize,
    /// Confidence level of the intervals, in (0, 1). Default 0.95.
    pub confidence: f64,
}

impl Default for SummaryConfig {
    fn default() -> Self {
        SummaryConfig {
            bootstrap_replicates: 1000,
            confidence: 0.95,
        }
    }
}

/// The names of the aggregated metrics, in output order.
pub const METRIC_NAMES: [&str; 10] = [
    "SR", "SPL", "OSR", "nDTW", "SDTW", "NE", "TL", "steps", "SR@1m", "SPL@1m",
];

/// The per-episode values of each metric in [`METRIC_NAMES`] order.
fn values(r: &EpisodeRecord) -> [f64; 10] {
    let b = |x: bool| if x { 1.0 } else { 0.0 };
    [
        b(r.success),
        r.spl,
        b(r.oracle_success),
        r.ndtw,
        r.sdtw,
        r.ne,
        r.tl,
        r.steps as f64,
        b(r.success_1m),
        r.spl_1m,
    ]
}

/// A confidence interval `[lo, hi]`.
pub type Interval = [f64; 2];

/// Means and intervals over a set of episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricsSummary {
    /// Number of episodes.
    pub episodes: usize,
    /// Mean of each metric (name → value), names as in [`METRIC_NAMES`].
    pub means: BTreeMap<String, f64>,
    /// Bootstrap interval of each metric mean (empty when disabled or with no episodes).
    pub intervals: BTreeMap<String, Interval>,
    /// Mean SR − OSR gap is `OSR − SR`: the share of episodes that passed the goal but did
    /// not stop there.
    pub sr_osr_gap: f64,
}

/// Means and seeded bootstrap intervals of the metrics over `records`.
pub fn summarise(records: &[EpisodeRecord], run_seed: u64, cfg: &SummaryConfig) -> MetricsSummary {
    let n = records.len();
    let vals: Vec<[f64; 10]> = records.iter().map(values).collect();
    let mean_of = |idx: &mut dyn Iterator<Item = usize>| -> [f64; 10] {
        let mut s = [0.0; 10];
        let mut k = 0usize;
        for i in idx {
            for (a, v) in s.iter_mut().zip(vals[i].iter()) {
                *a += v;
            }
            k += 1;
        }
        s.map(|x| if k > 0 { x / k as f64 } else { f64::NAN })
    };
    let means = mean_of(&mut (0..n));
    let mut intervals = BTreeMap::new();
    if n > 0 && cfg.bootstrap_replicates > 0 {
        let b = cfg.bootstrap_replicates;
        let mut reps: Vec<[f64; 10]> = Vec::with_capacity(b);
        for rep in 0..b {
            let mut rng = Stream::indexed(run_seed, rep as u64, Purpose::Bootstrap);
            reps.push(mean_of(&mut (0..n).map(|_| rng.random_range(0..n))));
        }
        let alpha = (1.0 - cfg.confidence.clamp(0.0, 1.0)) / 2.0;
        for (m, name) in METRIC_NAMES.iter().enumerate() {
            let mut col: Vec<f64> = reps.iter().map(|r| r[m]).collect();
            col.sort_by(f64::total_cmp);
            intervals.insert(
                (*name).to_string(),
                [
                    quantile_sorted(&col, alpha),
                    quantile_sorted(&col, 1.0 - alpha),
                ],
            );
        }
    }
    let means_map: BTreeMap<String, f64> = METRIC_NAMES
        .iter()
        .zip(means.iter())
        .map(|(k, v)| ((*k).to_string(), *v))
        .collect();
    MetricsSummary {
        episodes: n,
        sr_osr_gap: means[2] - means[0],
        means: means_map,
        intervals,
    }
}

/// Per-episode values of metric `name` (one of [`METRIC_NAMES`]); `None` for an unknown name.
pub fn metric_values(records: &[EpisodeRecord], name: &str) -> Option<Vec<f64>> {
    let m = METRIC_NAMES.iter().position(|n| *n == name)?;
    Some(records.iter().map(|r| values(r)[m]).collect())
}

/// Indices of records grouped by cluster (world) name, groups in name order.
fn groups(clusters: &[&str]) -> Vec<Vec<usize>> {
    let mut by: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (i, c) in clusters.iter().enumerate() {
        by.entry(c).or_default().push(i);
    }
    by.into_values().collect()
}

/// The record indices of world-cluster replicate `rep` (see the module docs).
fn cluster_replicate(groups: &[Vec<usize>], run_seed: u64, rep: usize) -> Vec<usize> {
    let mut rng = Stream::new(
        run_seed,
        &format!("world-bootstrap/{rep}"),
        Purpose::Bootstrap,
    );
    let k = groups.len();
    let mut out = Vec::new();
    for _ in 0..k {
        let g = &groups[rng.random_range(0..k)];
        out.extend((0..g.len()).map(|_| g[rng.random_range(0..g.len())]));
    }
    out
}

/// The record indices of per-episode replicate `rep` (the draws of [`summarise`]).
fn episode_replicate(n: usize, run_seed: u64, rep: usize) -> Vec<usize> {
    let mut rng = Stream::indexed(run_seed, rep as u64, Purpose::Bootstrap);
    (0..n).map(|_| rng.random_range(0..n)).collect()
}

/// The percentile interval of the mean of `vals` over `replicates` index sets.
fn percentile_interval(
    vals: &[f64],
    replicates: impl Iterator<Item = Vec<usize>>,
    confidence: f64,
) -> Interval {
    let mut means: Vec<f64> = replicates
        .map(|idx| idx.iter().map(|&i| vals[i]).sum::<f64>() / idx.len().max(1) as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    let alpha = (1.0 - confidence.clamp(0.0, 1.0)) / 2.0;
    [
        quantile_sorted(&means, alpha),
        quantile_sorted(&means, 1.0 - alpha),
    ]
}

/// World-cluster bootstrap intervals of every metric mean over `records`, `clusters[i]` being
/// the world of `records[i]` (empty when the bootstrap is disabled, there are no records, or
/// the lengths differ).
pub fn cluster_intervals(
    records: &[EpisodeRecord],
    clusters: &[&str],
    run_seed: u64,
    cfg: &SummaryConfig,
) -> BTreeMap<String, Interval> {
    let mut out = BTreeMap::new();
    if records.is_empty() || records.len() != clusters.len() || cfg.bootstrap_replicates == 0 {
        return out;
    }
    let g = groups(clusters);
    for name in METRIC_NAMES {
        let vals = metric_values(records, name).unwrap_or_default();
        let reps = (0..cfg.bootstrap_replicates).map(|b| cluster_replicate(&g, run_seed, b));
        out.insert(
            name.to_string(),
            percentile_interval(&vals, reps, cfg.confidence),
        );
    }
    out
}

/// The paired difference `mean(b − a)` over matched episodes, with its per-episode and
/// world-cluster bootstrap intervals.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PairedDifference {
    /// Matched episodes.
    pub episodes: usize,
    /// Worlds they come from.
    pub worlds: usize,
    /// Mean of `b − a`.
    pub mean: f64,
    /// Per-episode bootstrap interval.
    pub episode_interval: Interval,
    /// World-cluster bootstrap interval.
    pub cluster_interval: Interval,
}

/// Paired difference of two methods' per-episode values `a[i]`, `b[i]` on the same episode
/// (world `clusters[i]`); `None` when empty or the lengths differ.
pub fn paired_difference(
    a: &[f64],
    b: &[f64],
    clusters: &[&str],
    run_seed: u64,
    cfg: &SummaryConfig,
) -> Option<PairedDifference> {
    let n = a.len();
    if n == 0 || b.len() != n || clusters.len() != n {
        return None;
    }
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| y - x).collect();
    let g = groups(clusters);
    let reps = cfg.bootstrap_replicates.max(1);
    Some(PairedDifference {
        episodes: n,
        worlds: g.len(),
        mean: d.iter().sum::<f64>() / n as f64,
        episode_interval: percentile_interval(
            &d,
            (0..reps).map(|r| episode_replicate(n, run_seed, r)),
            cfg.confidence,
        ),
        cluster_interval: percentile_interval(
            &d,
            (0..reps).map(|r| cluster_replicate(&g, run_seed, r)),
            cfg.confidence,
        ),
    })
}

/// Nearest-rank quantile `q ∈ [0, 1]` of sorted values (NaN when empty).
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// Step-latency quantiles of the agent's `act` call, microseconds (fractional: measured in
/// nanoseconds, so a 1.234 µs step reads 1.234, not 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LatencySummary {
    /// Median, µs.
    pub p50: f64,
    /// 90th percentile, µs.
    pub p90: f64,
    /// 99th percentile, µs.
    pub p99: f64,
    /// Maximum, µs.
    pub max: f64,
    /// Mean, µs (absent in `metrics.json` files written before it existed: read as 0).
    #[serde(default)]
    pub mean: f64,
    /// Number of steps measured.
    pub steps: usize,
}

/// Nanoseconds per microsecond.
const NS_PER_US: f64 = 1e3;
/// Nanoseconds per second.
const NS_PER_S: f64 = 1e9;

/// Quantiles (nearest rank) and mean of all per-step latencies given in nanoseconds, reported in
/// microseconds; zeros when there are none.
pub fn latency_summary(step_ns: &mut [u64]) -> LatencySummary {
    step_ns.sort_unstable();
    let q = |p: f64| -> f64 {
        if step_ns.is_empty() {
            0.0
        } else {
            let rank = (p * step_ns.len() as f64).ceil() as usize;
            step_ns[rank.clamp(1, step_ns.len()) - 1] as f64 / NS_PER_US
        }
    };
    let total: u128 = step_ns.iter().map(|&x| u128::from(x)).sum();
    let mean = if step_ns.is_empty() {
        0.0
    } else {
        // Rounded to the nanosecond, like the quantiles.
        (total as f64 / step_ns.len() as f64).round() / NS_PER_US
    };
    LatencySummary {
        p50: q(0.5),
        p90: q(0.9),
        p99: q(0.99),
        max: step_ns.last().map_or(0.0, |&x| x as f64 / NS_PER_US),
        mean,
        steps: step_ns.len(),
    }
}

/// One row of a [`StageProfile`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageRow {
    /// Stage name (`simulator`, `sensing`, …, `metrics`).
    pub stage: String,
    /// Wall-clock time in the stage summed over all episodes, seconds.
    pub total_s: f64,
    /// Share of the summed episode time, in [0, 1].
    pub share: f64,
    /// Mean time per agent step, microseconds (`total_s` / steps).
    pub mean_us_per_step: f64,
}

/// Where an episode's time goes, summed over a run's episodes (wall clock: not deterministic).
///
/// Stages are the runner's `setup` (simulator and agent construction), `simulator`
/// (`Simulator::step`), the agent's own stages ([`nlslam_sim::Agent::stage_times_ns`]; a single
/// `agent` row — the summed `act` time — for methods that report none) and the runner's
/// `metrics` (geodesic field and metrics). The last row, `unattributed`, is the episode time
/// no stage accounts for (the loop itself, observation copies, time the agent does not
/// attribute), so the shares sum to 1.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StageProfile {
    /// Summed episode wall time, seconds.
    pub episode_s: f64,
    /// Agent steps summed over the episodes.
    pub steps: usize,
    /// Episodes whose timings carried stages (older `timings.jsonl` lines carry none).
    pub episodes: usize,
    /// The stages, in first-seen order.
    pub stages: Vec<StageRow>,
}

/// The name of the profile row that holds episode time no stage accounts for.
pub const UNATTRIBUTED: &str = "unattributed";

/// Sum the per-episode stage times `(episode_ns, steps, stages_ns)` into a profile. Episodes
/// without stages are left out (their time would all be unattributed).
pub fn stage_profile<'a>(
    episodes: impl IntoIterator<Item = (u64, usize, &'a [(String, u64)])>,
) -> StageProfile {
    let mut order: Vec<String> = Vec::new();
    let mut sums: std::collections::HashMap<String, u128> = std::collections::HashMap::new();
    let (mut episode_ns, mut steps, mut n, mut attributed) = (0u128, 0usize, 0usize, 0u128);
    for (ep_ns, ep_steps, stages) in episodes {
        if stages.is_empty() {
            continue;
        }
        n += 1;
        episode_ns += u128::from(ep_ns);
        steps += ep_steps;
        for (name, ns) in stages {
            let e = sums.entry(name.clone()).or_insert_with(|| {
                order.push(name.clone());
                0
            });
            *e += u128::from(*ns);
            attributed += u128::from(*ns);
        }
    }
    if n == 0 {
        return StageProfile::default();
    }
    order.push(UNATTRIBUTED.to_string());
    sums.insert(
        UNATTRIBUTED.to_string(),
        episode_ns.saturating_sub(attributed),
    );
    let row = |name: &String| {
        let ns = sums[name] as f64;
        StageRow {
            stage: name.clone(),
            total_s: ns / NS_PER_S,
            share: if episode_ns > 0 {
                ns / episode_ns as f64
            } else {
                0.0
            },
            mean_us_per_step: if steps > 0 {
                ns / steps as f64 / NS_PER_US
            } else {
                0.0
            },
        }
    };
    StageProfile {
        episode_s: episode_ns as f64 / NS_PER_S,
        steps,
        episodes: n,
        stages: order.iter().map(row).collect(),
    }
}

/// A markdown table of a profile: stage, total seconds, share of episode time, mean µs per
/// step. Empty when the profile has no episodes.
pub fn profile_table(p: &StageProfile) -> String {
    if p.episodes == 0 {
        return String::new();
    }
    let mut s =
        String::from("| stage | total (s) | share | mean per step (µs) |\n|---|---:|---:|---:|\n");
    for r in &p.stages {
        s.push_str(&format!(
            "| {} | {:.3} | {:.1} % | {:.2} |\n",
            r.stage,
            r.total_s,
            100.0 * r.share,
            r.mean_us_per_step
        ));
    }
    s.push_str(&format!(
        "| episode (all) | {:.3} | 100.0 % | {:.2} |\n",
        p.episode_s,
        if p.steps > 0 {
            p.episode_s * NS_PER_S / p.steps as f64 / NS_PER_US
        } else {
            0.0
        }
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(success: bool, spl: f64) -> EpisodeRecord {
        EpisodeRecord {
            success,
            oracle_success: true,
            spl,
            success_1m: success,
            spl_1m: spl,
            ..EpisodeRecord::placeholder("x")
        }
    }

    #[test]
    fn means_and_gap() {
        let rs = vec![
            rec(true, 0.5),
            rec(false, 0.0),
            rec(true, 1.0),
            rec(false, 0.0),
        ];
        let s = summarise(&rs, 1, &SummaryConfig::default());
        assert_eq!(s.episodes, 4);
        assert_eq!(s.means["SR"], 0.5);
        assert_eq!(s.means["SPL"], 0.375);
        assert_eq!(s.means["OSR"], 1.0);
        assert_eq!(s.sr_osr_gap, 0.5);
        let [lo, hi] = s.intervals["SR"];
        assert!(lo <= 0.5 && 0.5 <= hi && lo >= 0.0 && hi <= 1.0);
        assert_eq!(
            s.intervals["OSR"],
            [1.0, 1.0],
            "a constant has a zero-width interval"
        );
        // Deterministic in the seed, sensitive to it.
        assert_eq!(s, summarise(&rs, 1, &SummaryConfig::default()));
    }

    /// Coverage of the 95% bootstrap interval of a Bernoulli(0.3) mean over many seeded
    /// data sets: should be near 95% (percentile bootstrap, n = 200).
    #[test]
    fn bootstrap_coverage() {
        let cfg = SummaryConfig {
            bootstrap_replicates: 300,
            confidence: 0.95,
        };
        let p = 0.3;
        let trials = 120;
        let mut covered = 0;
        for t in 0..trials {
            let mut rng = Stream::indexed(99, t, Purpose::Other("coverage-data"));
            let rs: Vec<EpisodeRecord> = (0..200)
                .map(|_| rec(rng.random::<f64>() < p, 0.0))
                .collect();
            let s = summarise(&rs, t, &cfg);
            let [lo, hi] = s.intervals["SR"];
            if lo <= p && p <= hi {
                covered += 1;
            }
        }
        let rate = covered as f64 / trials as f64;
        // Binomial sd at 0.95 over 120 trials ≈ 0.02: accept [0.87, 1.0].
        assert!(rate >= 0.87, "coverage {rate}");
    }

    /// 10 worlds of 20 episodes, all successes in 5 worlds and all failures in the others: the
    /// per-episode interval ignores the clustering (about ±0.07), the world-cluster one does not.
    #[test]
    fn world_clusters_widen_the_interval_when_outcomes_cluster() {
        let names: Vec<String> = (0..10).map(|w| format!("w{w}")).collect();
        let mut rs = Vec::new();
        let mut clusters = Vec::new();
        for (w, name) in names.iter().enumerate() {
            for _ in 0..20 {
                rs.push(rec(w < 5, 0.0));
                clusters.push(name.as_str());
            }
        }
        let cfg = SummaryConfig::default();
        let per_episode = summarise(&rs, 3, &cfg).intervals["SR"];
        let clustered = cluster_intervals(&rs, &clusters, 3, &cfg)["SR"];
        let width = |i: Interval| i[1] - i[0];
        assert!(clustered[0] <= 0.5 && 0.5 <= clustered[1], "{clustered:?}");
        assert!(width(per_episode) < 0.2, "{per_episode:?}");
        assert!(width(clustered) > 0.4, "{clustered:?}");
        assert_eq!(clustered, cluster_intervals(&rs, &clusters, 3, &cfg)["SR"]);
        // Mismatched lengths give nothing rather than a wrong interval.
        assert!(cluster_intervals(&rs, &clusters[1..], 3, &cfg).is_empty());
    }

    #[test]
    fn paired_difference_of_a_constant_shift_is_exact() {
        let a: Vec<f64> = (0..40).map(|i| (i % 3) as f64 / 2.0).collect();
        let b: Vec<f64> = a.iter().map(|x| x + 0.25).collect();
        let clusters: Vec<&str> = (0..40).map(|i| if i < 20 { "a" } else { "b" }).collect();
        let d = paired_difference(&a, &b, &clusters, 5, &SummaryConfig::default()).unwrap();
        assert_eq!((d.episodes, d.worlds), (40, 2));
        assert!((d.mean - 0.25).abs() < 1e-12);
        for i in [d.episode_interval, d.cluster_interval] {
            assert!(
                (i[0] - 0.25).abs() < 1e-12 && (i[1] - 0.25).abs() < 1e-12,
                "{i:?}"
            );
        }
        assert!(paired_difference(&a, &b[1..], &clusters, 5, &SummaryConfig::default()).is_none());
    }

    #[test]
    fn quantiles() {
        // 1.001 µs .. 100.1 µs in nanoseconds: fractional microseconds survive.
        let mut v: Vec<u64> = (1..=100).rev().map(|k| k * 1_001).collect();
        let l = latency_summary(&mut v);
        assert_eq!(
            (l.p50, l.p90, l.p99, l.max, l.steps),
            (50.05, 90.09, 99.099, 100.1, 100)
        );
        assert_eq!(l.mean, 50.551);
        let z = latency_summary(&mut []);
        assert_eq!((z.max, z.mean, z.steps), (0.0, 0.0, 0));
        assert_eq!(quantile_sorted(&[1.0, 2.0, 3.0, 4.0], 0.025), 1.0);
        assert_eq!(quantile_sorted(&[1.0, 2.0, 3.0, 4.0], 0.975), 4.0);
    }

    #[test]
    fn profile_sums_stages_and_keeps_the_rest_unattributed() {
        let a = vec![("simulator".to_string(), 100u64), ("sensing".into(), 300)];
        let b = vec![("simulator".to_string(), 50u64), ("sensing".into(), 50)];
        let p = stage_profile([
            (1_000u64, 10usize, a.as_slice()),
            (500, 5, b.as_slice()),
            (9_999, 7, &[][..]), // an old-format line: left out
        ]);
        assert_eq!((p.episodes, p.steps), (2, 15));
        assert!((p.episode_s - 1.5e-6).abs() < 1e-18);
        let names: Vec<&str> = p.stages.iter().map(|r| r.stage.as_str()).collect();
        assert_eq!(names, ["simulator", "sensing", UNATTRIBUTED]);
        let share: f64 = p.stages.iter().map(|r| r.share).sum();
        assert!((share - 1.0).abs() < 1e-12);
        assert!((p.stages[0].share - 0.1).abs() < 1e-12);
        assert!((p.stages[1].mean_us_per_step - 350.0 / 15.0 / 1e3).abs() < 1e-12);
        assert!((p.stages[2].total_s - 1_000e-9).abs() < 1e-15);
        let t = profile_table(&p);
        assert_eq!(t.lines().count(), 2 + 3 + 1, "{t}");
        assert!(t.contains("| sensing |"), "{t}");
        assert_eq!(stage_profile(std::iter::empty()), StageProfile::default());
        assert!(profile_table(&StageProfile::default()).is_empty());
    }
}
