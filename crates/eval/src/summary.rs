//! Aggregates over episodes: means of the VLN-CE metrics, seeded percentile-bootstrap intervals,
//! and step-latency quantiles.
//!
//! The bootstrap resamples episodes with replacement `B` times
//! ([`SummaryConfig::bootstrap_replicates`]); replicate `b` draws its indices from
//! `Stream::indexed(run_seed, b, Purpose::Bootstrap)`, so the interval is a pure function of the
//! run seed and the (ordered) set of episode records — identical for any thread count, and for a
//! sharded run once merged. The 95% interval is the [2.5%, 97.5%] percentile interval of the
//! replicate means (nearest-rank on the sorted replicates).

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

/// Nearest-rank quantile `q ∈ [0, 1]` of sorted values (NaN when empty).
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// Step-latency quantiles of the agent's `act` call, microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LatencySummary {
    /// Median.
    pub p50: u64,
    /// 90th percentile.
    pub p90: u64,
    /// 99th percentile.
    pub p99: u64,
    /// Maximum.
    pub max: u64,
    /// Number of steps measured.
    pub steps: usize,
}

/// Quantiles of all per-step latencies (µs); zeros when there are none.
pub fn latency_summary(step_us: &mut [u64]) -> LatencySummary {
    step_us.sort_unstable();
    let q = |p: f64| -> u64 {
        if step_us.is_empty() {
            0
        } else {
            let rank = (p * step_us.len() as f64).ceil() as usize;
            step_us[rank.clamp(1, step_us.len()) - 1]
        }
    };
    LatencySummary {
        p50: q(0.5),
        p90: q(0.9),
        p99: q(0.99),
        max: step_us.last().copied().unwrap_or(0),
        steps: step_us.len(),
    }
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

    #[test]
    fn quantiles() {
        let mut v: Vec<u64> = (1..=100).rev().collect();
        let l = latency_summary(&mut v);
        assert_eq!(
            (l.p50, l.p90, l.p99, l.max, l.steps),
            (50, 90, 99, 100, 100)
        );
        assert_eq!(latency_summary(&mut []).max, 0);
        assert_eq!(quantile_sorted(&[1.0, 2.0, 3.0, 4.0], 0.025), 1.0);
        assert_eq!(quantile_sorted(&[1.0, 2.0, 3.0, 4.0], 0.975), 4.0);
    }
}
