//! Diagnostics of a GNC run on a file of the outlier benchmark: `gnc_probe OUTLIERS.g2o CLEAN.g2o`
//! (both from `examples/outliers.rs`). Prints how the weights split between the true closures
//! (the clean file's edges) and the wrong ones (appended after them) and the ATE against the
//! clean optimum, for each `GncParams` given as JSON after the files (default `{}`).
use nlslam_solver::*;
use std::time::Instant;

fn positions(v: &Values, n: usize) -> Vec<(f64, f64)> {
    (0..n as u64)
        .map(|i| {
            let p = v.pose(Key::pose(i)).unwrap();
            (p.x, p.y)
        })
        .collect()
}

fn ate(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| (p.0 - q.0).powi(2) + (p.1 - q.1).powi(2))
        .sum();
    (s / a.len() as f64).sqrt()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    set_sequential();
    let args: Vec<String> = std::env::args().collect();
    let mut ds = io::read(std::path::Path::new(&args[1]), None)?;
    let mut clean = io::read(std::path::Path::new(&args[2]), None)?;
    let n_clean = clean.graph.len();
    ds.anchor_first_pose([1e-3, 1e-3, 1e-4])?;
    clean.anchor_first_pose([1e-3, 1e-3, 1e-4])?;
    let n = ds.num_poses;
    let reference = LevenbergMarquardt::default().optimize(&clean.graph, &clean.initial)?;
    let rp = positions(&reference.values, n);
    let mut diam = 0.0f64;
    for i in 0..n {
        for j in 0..n {
            diam = diam.max(((rp[i].0 - rp[j].0).powi(2) + (rp[i].1 - rp[j].1).powi(2)).sqrt());
        }
    }
    println!(
        "clean optimum error {:.6} ({} it), diameter ≈ {diam:.2} m",
        reference.final_error, reference.iterations
    );
    let f = ds.graph.factors();
    let wrong = |i: usize| i >= n_clean && i + 1 < f.len();
    let known: Vec<bool> = f
        .iter()
        .map(|x| KnownInliers::PriorsAndOdometry.contains(x))
        .collect();
    let sets: Vec<String> = if args.len() > 3 {
        args[3..].to_vec()
    } else {
        vec!["{}".into()]
    };
    for set in sets {
        let params: GncParams = serde_json::from_str(&set)?;
        let t = Instant::now();
        let r = Gnc::new(params).optimize(&ds.graph, &ds.initial)?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let (mut kept_wrong, mut lost_true, mut frac) = (0, 0, 0);
        for (i, &k) in known.iter().enumerate() {
            if k {
                continue;
            }
            let w = r.weights[i];
            if w > 1e-4 && w < 1.0 - 1e-4 {
                frac += 1;
            }
            if wrong(i) && w >= 0.5 {
                kept_wrong += 1;
            }
            if !wrong(i) && w < 0.5 {
                lost_true += 1;
            }
        }
        let a = ate(&positions(&r.values, n), &rp);
        println!(
            "{set}: {:?} mu {:.3e} it {} ({}) recheck {} {ms:.0} ms: ATE {a:.4} m ({:.3} % diam); kept wrong {kept_wrong}, lost true {lost_true}, fractional {frac}",
            r.termination,
            r.mu,
            r.iterations,
            r.inner_iterations,
            r.recheck_rounds,
            100.0 * a / diam
        );
    }
    Ok(())
}
