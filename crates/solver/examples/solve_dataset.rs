//! Solve one dataset and print a JSON line (the same keys as `nlslam solve --json`); useful when
//! the full CLI is not built. Usage: `solve_dataset FILE [lm|gn] [repeat]`.
use nlslam_solver::{GaussNewton, LevenbergMarquardt, io};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    nlslam_solver::set_sequential();
    let args: Vec<String> = std::env::args().collect();
    let path = std::path::PathBuf::from(
        args.get(1)
            .ok_or("usage: solve_dataset FILE [lm|gn] [repeat]")?,
    );
    let method = args.get(2).map(|s| s.as_str()).unwrap_or("lm").to_string();
    let repeat: usize = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(1);
    let mut ds = io::read(&path, None)?;
    ds.anchor_first_pose([1e-3, 1e-3, 1e-4])?;
    let mut times = vec![];
    let mut res = None;
    for _ in 0..repeat.max(1) {
        let t = Instant::now();
        let r = if method == "gn" {
            GaussNewton::default().optimize(&ds.graph, &ds.initial)?
        } else {
            LevenbergMarquardt::default().optimize(&ds.graph, &ds.initial)?
        };
        times.push(t.elapsed().as_secs_f64() * 1e3);
        res = Some(r);
    }
    let r = res.ok_or("no run")?;
    eprintln!(
        "{:?}",
        times
            .iter()
            .map(|t| (t * 100.0).round() / 100.0)
            .collect::<Vec<_>>()
    );
    times.sort_by(f64::total_cmp);
    println!(
        "{{\"file\":{:?},\"poses\":{},\"landmarks\":{},\"edges\":{},\"initial_error\":{},\"final_error\":{},\"iterations\":{},\"linear_solves\":{},\"termination\":\"{:?}\",\"solve_ms\":{}}}",
        path.display().to_string(),
        ds.num_poses,
        ds.num_landmarks,
        ds.graph.len() - 1,
        r.initial_error,
        r.final_error,
        r.iterations,
        r.linear_solves,
        r.termination,
        times[times.len() / 2]
    );
    Ok(())
}
