//! `nlslam render`: draw one episode of a run (world, reference path, agent path, goal; with an
//! agent trace, the inferred waypoints and landmarks with 2σ ellipses) to SVG, or to PNG (the
//! same picture without text labels: no font ships with the repository).

use anyhow::{Context, bail};
use nlslam_agent::{TRACE_FORMAT, TraceFile};
use nlslam_eval::{EpisodePicture, render_episode, render_episode_png};
use nlslam_eval::{read_identity, read_records, write_atomic};
use nlslam_world::World;
use std::path::PathBuf;

/// Arguments of `nlslam render`.
#[derive(clap::Args)]
pub struct Args {
    /// Run directory (output of `nlslam eval`).
    #[arg(long)]
    pub run: Option<PathBuf>,
    /// Episode id (with --run).
    #[arg(long)]
    pub id: Option<String>,
    /// Agent trace (`nlslam run --trace FILE`): adds inferred waypoints and landmarks; alone, it
    /// also gives the paths.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// Trace steps to draw the estimates of, comma-separated (default: the last step).
    #[arg(long, value_delimiter = ',')]
    pub steps: Vec<usize>,
    /// Episode file (default: the one recorded in the run's run.json).
    #[arg(long)]
    pub episodes: Option<PathBuf>,
    /// Folder of world files (default: `worlds/` beside the episode file's folder).
    #[arg(long)]
    pub worlds: Option<PathBuf>,
    /// Output picture: `.svg` (with labels) or `.png` (same picture, no text).
    #[arg(long)]
    pub out: PathBuf,
}

/// Run the command.
pub fn run(args: Args) -> anyhow::Result<()> {
    let png = match args
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("svg") => false,
        Some("png") => true,
        _ => bail!(
            "--out {}: the picture format comes from the extension, .svg or .png",
            args.out.display()
        ),
    };
    let trace: Option<TraceFile> = match &args.trace {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| p.display().to_string())?;
            let t: TraceFile =
                serde_json::from_str(&text).with_context(|| format!("{}", p.display()))?;
            if t.format != TRACE_FORMAT {
                bail!(
                    "{}: format `{}`, expected `{TRACE_FORMAT}`",
                    p.display(),
                    t.format
                );
            }
            Some(t)
        }
        None => None,
    };
    // Paths, goal and world name: from the run's record, else from the trace.
    let (reference, path, goal, id, world_name, episodes_file) = match (&args.run, &trace) {
        (Some(dir), _) => {
            let id = args.id.clone().context("--run needs --id")?;
            let ident = read_identity(dir)?
                .with_context(|| format!("{}: no run.json (not a run directory)", dir.display()))?;
            let rec = read_records(dir)?
                .into_iter()
                .map(|l| l.value)
                .find(|r| r.id == id)
                .with_context(|| format!("{}: no episode `{id}`", dir.display()))?;
            let file = args
                .episodes
                .clone()
                .unwrap_or_else(|| PathBuf::from(&ident.episodes_file));
            let eps = nlslam_episodes::read_jsonl(&file)?;
            let ep = eps
                .iter()
                .find(|e| e.id == id)
                .with_context(|| format!("{}: no episode `{id}`", file.display()))?;
            (
                rec.reference_path,
                rec.path,
                rec.goal,
                id,
                ep.world.clone(),
                Some(file),
            )
        }
        (None, Some(t)) => (
            t.reference_path.clone(),
            t.path.clone(),
            t.goal,
            t.episode.clone(),
            t.world.clone(),
            args.episodes.clone(),
        ),
        (None, None) => bail!("give --run DIR --id ID, or --trace FILE"),
    };
    let worlds = args
        .worlds
        .clone()
        .or_else(|| episodes_file.as_deref().map(super::eval::default_worlds))
        .unwrap_or_else(|| PathBuf::from("worlds"));
    let wpath = worlds.join(&world_name);
    let world = World::load(&wpath).with_context(|| format!("world {}", wpath.display()))?;
    let pic = EpisodePicture {
        reference_path: &reference,
        path: &path,
        goal,
        trace: trace.as_ref(),
        steps: &args.steps,
    };
    if png {
        let (bytes, _) = render_episode_png(&world, &pic)
            .map_err(|e| anyhow::anyhow!("{}: drawing the PNG: {e}", args.out.display()))?;
        write_atomic(&args.out, &bytes)?;
    } else {
        write_atomic(&args.out, render_episode(&world, &pic).as_bytes())?;
    }
    outln!("{}: episode {id} in {world_name}", args.out.display())?;
    Ok(())
}
