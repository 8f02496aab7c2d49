//! `nlslam world ...`: check, render, import and generate worlds.
//!
//! * `check FILE` validates a world and prints a JSON summary (objects, categories, navigable
//!   area, components) on the default grid (`--set grid.resolution_m=0.1` etc. to change it).
//! * `render FILE --out F.svg` draws it (`--set style.px_per_m=80`).
//! * `import-ros MAP.yaml --out FILE.json [--seed S]` imports a ROS `map_server` map and places
//!   objects (`--set import.max_rooms=8`, `--set import.furniture.objects_per_m2=0.2`).
//! * `generate --kind house|office --seed S --out FILE.json [--name N]` makes a procedural world
//!   (`--set generator.rooms_max=6`); the shipped `worlds/*.json` are regenerated this way.
//!
//! Outputs are written atomically: a failure never leaves a partial file.

use anyhow::Context;
use nlslam_config::Override;
use nlslam_world::{
    GridConfig, ImportConfig, LayoutKind, NavigableGrid, RenderStyle, World, WorldGeneratorConfig,
    WorldSvg, generate, import_ros, source_relative_to,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// World subcommands.
#[derive(clap::Subcommand)]
pub enum WorldCommand {
    /// Validate a world file and print a JSON summary.
    Check {
        /// World file (`nlslam-world/1` JSON).
        file: PathBuf,
        /// Grid override `grid.KEY=VALUE` (repeatable): resolution_m, robot_radius_m, ...
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Draw a world to SVG.
    Render {
        /// World file.
        file: PathBuf,
        /// Output SVG file.
        #[arg(long)]
        out: PathBuf,
        /// Style override `style.KEY=VALUE` (repeatable): px_per_m, object_labels, ...
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Import a ROS map_server map (YAML + PGM/PNG) as a world with placed objects.
    ImportRos {
        /// The map's YAML file.
        yaml: PathBuf,
        /// Output world file.
        #[arg(long)]
        out: PathBuf,
        /// Seed of the object placement.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Import override `import.KEY=VALUE` (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Generate a procedural house or office.
    Generate {
        /// `house` or `office`.
        #[arg(long, default_value = "house")]
        kind: String,
        /// Generator seed.
        #[arg(long)]
        seed: u64,
        /// Output world file.
        #[arg(long)]
        out: PathBuf,
        /// World name (default: the output file's stem).
        #[arg(long)]
        name: Option<String>,
        /// Generator override `generator.KEY=VALUE` (repeatable), e.g. `generator.rooms_max=6`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
}

#[derive(Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
struct CheckRoot {
    grid: GridConfig,
}

#[derive(Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
struct RenderRoot {
    style: RenderStyle,
}

#[derive(Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
struct ImportRoot {
    import: ImportConfig,
}

#[derive(Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
struct GenerateRoot {
    generator: WorldGeneratorConfig,
}

fn overrides<T: Serialize + serde::de::DeserializeOwned>(
    root: &T,
    set: &[String],
) -> anyhow::Result<T> {
    let o = set
        .iter()
        .map(|s| Override::parse(s))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(nlslam_config::apply(root, &o, &[])?)
}

/// The world error already names the file; chaining its cause would print it twice.
fn load(path: &Path) -> anyhow::Result<World> {
    World::load(path).map_err(|e| anyhow::anyhow!("{e}"))
}

/// Summary printed by `world check`.
#[derive(Serialize)]
struct Summary {
    file: String,
    name: String,
    format: String,
    generator: nlslam_world::Generator,
    bounds_m: [[f64; 2]; 2],
    obstacles: usize,
    rooms: usize,
    doorways: usize,
    objects: usize,
    blocking_objects: usize,
    categories: std::collections::BTreeMap<String, usize>,
    grid_resolution_m: f64,
    robot_radius_m: f64,
    navigable_area_m2: f64,
    components: usize,
    largest_component_m2: f64,
}

fn round2(x: f64) -> f64 {
    (x * 100.0).round() / 100.0
}

/// Run the command.
pub fn run(cmd: WorldCommand) -> anyhow::Result<()> {
    match cmd {
        WorldCommand::Check { file, set } => {
            let grid = overrides(&CheckRoot::default(), &set)?.grid;
            let world = load(&file)?;
            let nav = NavigableGrid::from_world(&world, &grid)
                .with_context(|| file.display().to_string())?;
            let (lo, hi) = world
                .bounds()
                .map(|(a, b)| ([a.x, a.y], [b.x, b.y]))
                .unwrap_or_default();
            let cell = grid.resolution_m * grid.resolution_m;
            let largest = nav
                .largest_component()
                .map_or(0, |l| nav.component_sizes()[l as usize]);
            let s = Summary {
                file: file.display().to_string(),
                name: world.name.clone(),
                format: world.format.clone(),
                generator: world.generator.clone(),
                bounds_m: [lo, hi],
                obstacles: world.obstacles.len(),
                rooms: world.rooms.len(),
                doorways: world.doorways.len(),
                objects: world.objects.len(),
                blocking_objects: world.objects.iter().filter(|o| o.blocking).count(),
                categories: world.category_counts(),
                grid_resolution_m: grid.resolution_m,
                robot_radius_m: grid.robot_radius_m,
                navigable_area_m2: round2(nav.navigable_area_m2()),
                components: nav.num_components(),
                largest_component_m2: round2(largest as f64 * cell),
            };
            outln!("{}", serde_json::to_string_pretty(&s)?)?;
            Ok(())
        }
        WorldCommand::Render { file, out, set } => {
            let style = overrides(&RenderRoot::default(), &set)?.style;
            if out.extension().is_none_or(|e| e != "svg") {
                anyhow::bail!("--out {}: only .svg output is supported", out.display());
            }
            let world = load(&file)?;
            WorldSvg::new(&world, &style)
                .save(&out)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            Ok(())
        }
        WorldCommand::ImportRos {
            yaml,
            out,
            seed,
            set,
        } => {
            let config = overrides(&ImportRoot::default(), &set)?.import;
            let mut world = import_ros(&yaml, seed, &config).map_err(|e| anyhow::anyhow!("{e}"))?;
            // Relative to the world file, never absolute (issue 11).
            world.generator.source = Some(source_relative_to(&out, &yaml));
            world.save(&out).map_err(|e| anyhow::anyhow!("{e}"))?;
            Ok(())
        }
        WorldCommand::Generate {
            kind,
            seed,
            out,
            name,
            set,
        } => {
            let kind: LayoutKind = kind
                .parse()
                .map_err(|e: String| anyhow::anyhow!("--kind: {e}"))?;
            let root = GenerateRoot {
                generator: WorldGeneratorConfig::for_kind(kind),
            };
            let config = overrides(&root, &set)?.generator;
            let name = match name {
                Some(n) => n,
                None => out
                    .file_stem()
                    .map(|s| s.to_string_lossy().to_string())
                    .context("--out: not a file name")?,
            };
            let world = generate(&name, seed, &config)?;
            world.save(&out).map_err(|e| anyhow::anyhow!("{e}"))?;
            Ok(())
        }
    }
}
