//! Phase timings of one Gauss-Newton iteration: `profile FILE [repeat]`. `prepare` (checks,
//! AMD ordering, symbolic analysis) and `values` (the result `Values`) are paid once per solve,
//! the rest once per iteration.
fn main() -> Result<(), Box<dyn std::error::Error>> {
    nlslam_solver::set_sequential();
    let args: Vec<String> = std::env::args().collect();
    let mut ds = nlslam_solver::io::read(std::path::Path::new(&args[1]), None)?;
    ds.anchor_first_pose([1e-3, 1e-3, 1e-4])?;
    let n: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(5);
    let mut best = [f64::INFINITY; 6];
    for _ in 0..n {
        let p = nlslam_solver::optimizer::profile_phases(&ds.graph, &ds.initial)?;
        for i in 0..6 {
            best[i] = best[i].min(p[i]);
        }
    }
    println!(
        "prepare {:.3} linearize {:.3} factorize {:.3} solve {:.3} error {:.3} values {:.3} (ms, best of {n})",
        best[0], best[1], best[2], best[3], best[4], best[5]
    );
    Ok(())
}
