//! The outlier loop-closure benchmark's generator: adds wrong loop closures to pose graphs.
//!
//! ```sh
//! cargo run --release -p nlslam-solver --example outliers -- OUT_DIR [--seed S] [FILE.g2o ...]
//! ```
//!
//! For each input (default M3500, INTEL and CSAIL from `../shared/data/posegraphs/`), each
//! kind and each outlier rate `p` ∈ {10, 30, 50} %, writes `OUT_DIR/{name}_{kind}_{p}.g2o`:
//! the file's vertices and edges plus `round(p / (1 − p) · n)` wrong loop closures, `n` the
//! number of true loop closures in the file (between factors of non-consecutive poses), so
//! that `p` is the fraction of wrong closures among all loop closures. Every wrong closure
//! carries the information matrix of the file's first true loop closure. Kinds:
//!
//! - `uniform`: two poses drawn uniformly (at least 2 apart in index), the measurement a
//!   random relative pose (x, y uniform in ±5 m, θ uniform in ±π);
//! - `local`: a pose `i` drawn uniformly and `j = i − d`, `d` uniform in 2..=20 (close in
//!   time), random measurement as above;
//! - `grouped`: groups of 10 mutually consistent wrong closures `a+k → b+k`, k = 0..9, for
//!   random `a`, `b` at least 20 apart: one wrong relative pose `W` (as above) between `a`
//!   and `b`, and each member's measurement `(T_a⁻¹T_{a+k})⁻¹ · W · T_b⁻¹T_{b+k}` with the
//!   relative poses composed from the file's odometry, so the group agrees with itself and
//!   with the odometry (the hard case for outlier rejection).
//!
//! Also writes `OUT_DIR/{name}_clean.g2o` (the input rewritten by the same writer). Every draw
//! comes from an `nlslam-seed` stream keyed by (seed, `{name}_{kind}_{p}`, "outliers").

use nlslam_seed::{Purpose, Stream};
use nlslam_solver::io::{self, Dataset};
use nlslam_solver::{Factor, FactorGraph, Key, Measurement, Pose2};
use rand::RngExt;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

const RATES: [u32; 3] = [10, 30, 50];
const KINDS: [&str; 3] = ["uniform", "local", "grouped"];
const GROUP: u64 = 10;

fn random_measurement(rng: &mut nlslam_seed::Rng) -> Pose2 {
    Pose2::new(
        rng.random_range(-5.0..5.0),
        rng.random_range(-5.0..5.0),
        rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
    )
}

fn is_odometry(f: &Factor) -> bool {
    let k = f.keys();
    k.len() == 2 && k[1].index() == k[0].index() + 1 && k[0].symbol() == k[1].symbol()
}

struct Base {
    name: String,
    ds: Dataset,
    poses: Vec<u64>,
    /// Odometry measurement i → i+1 by i.
    odometry: HashMap<u64, Pose2>,
    closures: usize,
    closure_noise: nlslam_solver::Gaussian,
}

fn load(path: &Path) -> Result<Base, String> {
    let ds = io::read(path, None).map_err(|e| e.to_string())?;
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .ok_or_else(|| format!("{}: no file name", path.display()))?
        .to_string();
    let mut odometry = HashMap::new();
    let mut closures = 0;
    let mut closure_noise = None;
    for f in ds.graph.factors() {
        if let Measurement::BetweenPose2(m) = f.measurement {
            if is_odometry(f) {
                odometry.insert(f.keys()[0].index(), m);
            } else {
                closures += 1;
                closure_noise.get_or_insert(f.noise);
            }
        }
    }
    let closure_noise = closure_noise
        .ok_or_else(|| format!("{}: no loop closure to copy noise from", path.display()))?;
    let mut poses: Vec<u64> = ds
        .initial
        .keys()
        .filter(|k| ds.initial.pose(*k).is_some())
        .map(|k| k.index())
        .collect();
    poses.sort_unstable();
    Ok(Base {
        name,
        ds,
        poses,
        odometry,
        closures,
        closure_noise,
    })
}

/// Relative pose `T_a⁻¹ T_{a+k}` composed from the odometry, if every edge is there.
fn odometry_chain(base: &Base, a: u64, k: u64) -> Option<Pose2> {
    let mut t = Pose2::identity();
    for i in a..a + k {
        t = t.compose(base.odometry.get(&i)?);
    }
    Some(t)
}

fn wrong_closures(
    base: &Base,
    kind: &str,
    count: usize,
    rng: &mut nlslam_seed::Rng,
) -> Vec<Factor> {
    let n = base.poses.len() as u64;
    let key = |i: u64| Key::pose(base.poses[i as usize]);
    let noise = base.closure_noise;
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        match kind {
            "uniform" => {
                let i = rng.random_range(2..n);
                let j = rng.random_range(0..i - 1);
                out.push(Factor::between_pose2(
                    key(j),
                    key(i),
                    random_measurement(rng),
                    noise,
                ));
            }
            "local" => {
                let i = rng.random_range(20..n);
                let j = i - rng.random_range(2..=20);
                out.push(Factor::between_pose2(
                    key(j),
                    key(i),
                    random_measurement(rng),
                    noise,
                ));
            }
            _ => {
                let a = rng.random_range(0..n - GROUP);
                let b = rng.random_range(0..n - GROUP);
                let w = random_measurement(rng);
                if a.abs_diff(b) < 2 * GROUP {
                    continue;
                }
                let (pa, pb) = (base.poses[a as usize], base.poses[b as usize]);
                for k in 0..GROUP {
                    if out.len() == count {
                        break;
                    }
                    let (Some(ta), Some(tb)) =
                        (odometry_chain(base, pa, k), odometry_chain(base, pb, k))
                    else {
                        break;
                    };
                    let m = ta.inverse().compose(&w).compose(&tb);
                    out.push(Factor::between_pose2(
                        Key::pose(pa + k),
                        Key::pose(pb + k),
                        m,
                        noise,
                    ));
                }
            }
        }
    }
    out
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let out_dir = PathBuf::from(args.next().ok_or(
        "usage: outliers OUT_DIR [--seed S] [FILE.g2o ...] (default M3500, INTEL, CSAIL)",
    )?);
    let mut seed = 1u64;
    let mut files = Vec::new();
    while let Some(a) = args.next() {
        if a == "--seed" {
            let v = args.next().ok_or("--seed needs a value")?;
            seed = v
                .parse()
                .map_err(|_| format!("--seed {v}: not an integer"))?;
        } else {
            files.push(PathBuf::from(a));
        }
    }
    if files.is_empty() {
        let data = nlslam_shared_data::path("posegraphs");
        files = ["M3500.g2o", "intel.g2o", "csail.g2o"]
            .iter()
            .map(|f| data.join(f))
            .collect();
    }
    std::fs::create_dir_all(&out_dir).map_err(|e| format!("{}: {e}", out_dir.display()))?;
    for path in &files {
        let base = load(path)?;
        let clean = out_dir.join(format!("{}_clean.g2o", base.name));
        io::write_g2o(&clean, &base.ds.graph, &base.ds.initial).map_err(|e| e.to_string())?;
        for kind in KINDS {
            for p in RATES {
                let id = format!("{}_{kind}_{p}", base.name);
                let mut rng = Stream::new(seed, &id, Purpose::Other("outliers"));
                let frac = f64::from(p) / 100.0;
                let count = (frac / (1.0 - frac) * base.closures as f64).round() as usize;
                let mut g: FactorGraph = base.ds.graph.clone();
                for f in wrong_closures(&base, kind, count, &mut rng) {
                    g.add(f).map_err(|e| e.to_string())?;
                }
                let file = out_dir.join(format!("{id}.g2o"));
                io::write_g2o(&file, &g, &base.ds.initial).map_err(|e| e.to_string())?;
                println!(
                    "{} {} true closures + {count} wrong ({kind}, {p} %)",
                    file.display(),
                    base.closures
                );
            }
        }
    }
    Ok(())
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("outliers: {e}");
            std::process::ExitCode::from(2)
        }
    }
}
