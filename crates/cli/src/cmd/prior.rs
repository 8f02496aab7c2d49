//! `nlslam prior`: the co-occurrence prior of categories and room kinds (the VLFM-like search's
//! semantic prior, `nlslam_baselines::prior`), counted over the worlds of one split's episodes.
//! The compiled-in prior is this command's output on the train split:
//! `nlslam prior --out crates/baselines/data/cooccurrence_train.json`.

use anyhow::Context;
use nlslam_baselines::prior::CooccurrencePrior;
use nlslam_world::World;
use std::collections::BTreeSet;
use std::path::PathBuf;

/// Arguments of `nlslam prior`.
#[derive(clap::Args)]
pub struct Args {
    /// Episodes whose worlds are counted (default: the train split, `instructions/oc2d.jsonl`).
    /// Count train worlds only: a prior from the worlds a method is scored on leaks them.
    #[arg(long, default_value = "instructions/oc2d.jsonl")]
    pub episodes: PathBuf,
    /// Folder of world files (default: `worlds/` beside the episode file's folder).
    #[arg(long)]
    pub worlds: Option<PathBuf>,
    /// The split name written in the prior's `source` (default `train`).
    #[arg(long, default_value = "train")]
    pub split: String,
    /// Where to write the prior (default: standard output). Written whole or not at all.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let episodes =
        nlslam_episodes::read_jsonl(&args.episodes).map_err(|e| anyhow::anyhow!("{e}"))?;
    let dir = args
        .worlds
        .clone()
        .unwrap_or_else(|| super::eval::default_worlds(&args.episodes));
    let names: BTreeSet<&str> = episodes.iter().map(|e| e.world.as_str()).collect();
    let worlds = names
        .iter()
        .map(|n| World::load(dir.join(n)).map_err(|e| anyhow::anyhow!("{e}")))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let prior = CooccurrencePrior::from_worlds(&args.split, &worlds);
    let text = prior.to_json_pretty();
    match &args.out {
        None => print!("{text}"),
        Some(path) => {
            let tmp = path.with_extension("json.tmp");
            std::fs::write(&tmp, &text).with_context(|| format!("{}", tmp.display()))?;
            std::fs::rename(&tmp, path).with_context(|| format!("{}", path.display()))?;
        }
    }
    Ok(())
}
