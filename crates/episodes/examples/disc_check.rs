use nalgebra::Point2;
use nlslam_world::{Scene, World};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let eps = nlslam_episodes::read_jsonl(&a[1]).unwrap();
    let dir = std::path::Path::new(&a[2]);
    let mut scenes = std::collections::BTreeMap::new();
    let (mut bad_start, mut bad_path, mut worst) = (0, 0, 0.0f64);
    for e in &eps {
        let s = scenes
            .entry(e.world.clone())
            .or_insert_with(|| Scene::new(&World::load(dir.join(&e.world)).unwrap()));
        // largest radius r<=0.18 free, by bisection
        let clear = |p: [f64; 2]| {
            let (mut lo, mut hi) = (0.0, 0.18);
            if !s.disc_collides(Point2::new(p[0], p[1]), 0.18) {
                return 0.18;
            }
            for _ in 0..20 {
                let m = 0.5 * (lo + hi);
                if s.disc_collides(Point2::new(p[0], p[1]), m) {
                    hi = m
                } else {
                    lo = m
                }
            }
            lo
        };
        if clear([e.start[0], e.start[1]]) < 0.18 {
            bad_start += 1;
        }
        let mut m = 0.18f64;
        for w in e.reference_path.windows(2) {
            for k in 0..=12 {
                let t = k as f64 / 12.0;
                m = m.min(clear([
                    w[0][0] + t * (w[1][0] - w[0][0]),
                    w[0][1] + t * (w[1][1] - w[0][1]),
                ]));
            }
        }
        if m < 0.18 {
            bad_path += 1;
            worst = worst.max(0.18 - m);
        }
    }
    println!(
        "{} episodes: start collides {bad_start}, path collides {bad_path}, worst penetration {:.4} m",
        eps.len(),
        worst
    );
}
