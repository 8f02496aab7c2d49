//! `nlslam generate`: episodes (object-centric instructions from routes) over a folder of worlds,
//! written as JSON Lines, with the paper's Table I statistics printed on stdout.

use anyhow::Context;
use nlslam_episodes::{
    AmbiguityStats, DatasetStats, EpisodeGeneratorConfig, NavWorld, WorldMap, generate_set,
    write_jsonl,
};
use nlslam_world::GridConfig;
use std::path::PathBuf;

/// Arguments of `nlslam generate`.
#[derive(clap::Args)]
pub struct Args {
    /// Folder of world files (`*.json`, used in file-name order, round robin).
    #[arg(long)]
    pub worlds: PathBuf,
    /// Use the worlds of `WORLDS/SPLIT/` (`val_unseen`, `test`), named `SPLIT/FILE` in the
    /// episodes so that `eval` finds them under `WORLDS`; without it, the files of `WORLDS`
    /// itself (the train split).
    #[arg(long)]
    pub split: Option<String>,
    /// Number of episodes.
    #[arg(long)]
    pub episodes: usize,
    /// Run seed (every episode draws from the stream keyed by this seed and its id).
    #[arg(long)]
    pub seed: u64,
    /// Output JSON Lines file (written atomically).
    #[arg(long)]
    pub out: PathBuf,
    /// Episode id prefix: ids are `PREFIX-00000`, `PREFIX-00001`, ...
    #[arg(long, default_value = "oc2d")]
    pub prefix: String,
    /// Generator config file (JSON or TOML) overriding the defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one generator config key (`max_path_m=9`, `reference.ambiguous_share=0.3`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Also write the statistics table (markdown) to this file.
    #[arg(long)]
    pub stats_md: Option<PathBuf>,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut cfg = EpisodeGeneratorConfig::default();
    if let Some(path) = &args.config {
        cfg = nlslam_config::load_file(path, &cfg)?;
    }
    let sets = args
        .set
        .iter()
        .map(|s| nlslam_config::Override::parse(s))
        .collect::<Result<Vec<_>, _>>()?;
    cfg = nlslam_config::apply(&cfg, &sets, &[])?;
    cfg.validate()?;
    if args.episodes == 0 {
        anyhow::bail!("--episodes: must be at least 1");
    }
    let split = args.split.as_deref().unwrap_or("");
    if split.contains(['/', '\\']) || split == ".." {
        anyhow::bail!("--split {split:?}: must be a folder name under --worlds");
    }
    let maps = WorldMap::load_split(&args.worlds, split, &GridConfig::default())?;
    let worlds: Vec<&dyn NavWorld> = maps.iter().map(|m| m as &dyn NavWorld).collect();
    let episodes = generate_set(&worlds, args.episodes, args.seed, &args.prefix, &cfg)?;
    write_jsonl(&args.out, &episodes)?;
    let stats = DatasetStats::compute(&episodes, &cfg.actions);
    let by_name = maps
        .iter()
        .map(|m| (m.name().to_string(), m as &dyn NavWorld))
        .collect();
    let ambiguity =
        AmbiguityStats::compute(&episodes, &by_name, nlslam_world::Vocabulary::builtin());
    let mut table = stats.table_markdown(&format!("{} (ours, seed {})", args.prefix, args.seed));
    table.push_str(&format!("\n{}\n", ambiguity.summary()));
    if let Some(md) = &args.stats_md {
        let tmp = md.with_extension("md.tmp");
        std::fs::write(&tmp, &table)
            .and_then(|_| std::fs::rename(&tmp, md))
            .with_context(|| md.display().to_string())?;
    }
    outln!(
        "wrote {} episodes to {}",
        episodes.len(),
        args.out.display()
    )?;
    outln!("{}", stats.summary())?;
    outln!()?;
    out!("{table}")?;
    Ok(())
}
