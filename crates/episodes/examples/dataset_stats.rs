//! Generate episodes over a folder of worlds and print the statistics and a few instructions
//! (for tuning the generator without the CLI):
//! `cargo run --release -p nlslam-episodes --example dataset_stats -- worlds 300 1`
use nlslam_episodes::{DatasetStats, EpisodeGeneratorConfig, NavWorld, WorldMap, generate_set};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let dir = args.get(1).map_or("worlds", String::as_str);
    let n: usize = args.get(2).map_or(Ok(300), |s| s.parse())?;
    let seed: u64 = args.get(3).map_or(Ok(1), |s| s.parse())?;
    let maps = WorldMap::load_dir(std::path::Path::new(dir), &Default::default())?;
    let worlds: Vec<&dyn NavWorld> = maps.iter().map(|m| m as &dyn NavWorld).collect();
    let cfg = EpisodeGeneratorConfig::default();
    let eps = generate_set(&worlds, n, seed, "oc2d", &cfg)?;
    for e in eps.iter().take(10) {
        println!("[{}] {} {:?}", e.world, e.instruction, e.tags);
    }
    println!("{}", DatasetStats::compute(&eps, &cfg.actions).summary());
    Ok(())
}
