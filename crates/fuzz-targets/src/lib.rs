//! Fuzz targets: one function per parser of outside input.
//!
//! Each target takes arbitrary bytes, hands them to the real parser (the function the CLI
//! calls on a file's contents) and returns normally whether the parser says `Ok` or `Err`. It
//! panics only when the parser panics or when a property that must hold on `Ok` fails (a round
//! trip through the writer, a validated value that no longer validates). The afl binaries in
//! the top-level `fuzz/` folder call these functions; `tests/corpus.rs` replays every committed
//! corpus and regression input through them under `cargo test`.
//!
//! | target | parser | input bytes |
//! |---|---|---|
//! | `world_json` | `World::from_json_str` (`nlslam-world/1`) | the file |
//! | `ros_map` | `ros::parse_yaml` + `ros::decode_map` | the YAML, one NUL byte, the PGM/PNG image |
//! | `pose_graph` | `solver::io::parse` | a format selector byte (g2o, TORO, GTSAM, iSAM by `b % 4`), then the text |
//! | `instruction` | `language::parse` (the rule parser) | the instruction text |
//! | `llm_answer` | `language::import_llm_answer` | the answer text |
//! | `episodes_jsonl` | `episodes::parse_jsonl` | the file |
//! | `run_config` | `RunConfig::resolve_text` (`nlslam-config` file + `--set` overrides, derived keys, range checks) | a selector byte (JSON file, TOML file, `--set` lines by `b % 3`), then the text |
//! | `embeddings` | `TextEmbeddings::from_bytes` (`nlslam-embeddings/1`) | the file |
#![warn(missing_docs)]

use std::path::Path;

/// A fuzz target: arbitrary bytes in, a panic only on a bug.
pub type Target = fn(&[u8]);

/// Every target by name (the name is also the corpus folder, `fuzz/corpus/<name>/`).
pub const TARGETS: &[(&str, Target)] = &[
    ("world_json", world_json),
    ("ros_map", ros_map),
    ("pose_graph", pose_graph),
    ("instruction", instruction),
    ("llm_answer", llm_answer),
    ("episodes_jsonl", episodes_jsonl),
    ("run_config", run_config),
    ("embeddings", embeddings),
];

/// The target called `name`.
pub fn target(name: &str) -> Option<Target> {
    TARGETS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// World JSON: on `Ok`, the world written by `to_json_string` reads back equal.
pub fn world_json(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(world) = nlslam_world::World::from_json_str(text) {
        let again = nlslam_world::World::from_json_str(&world.to_json_string())
            .expect("a valid world's JSON reads back");
        assert_eq!(again, world, "world JSON round trip");
    }
}

/// Byte that separates the YAML from the image in a `ros_map` input.
pub const ROS_SEPARATOR: u8 = 0;

/// Build a `ros_map` input from a YAML text and image bytes.
pub fn ros_map_input(yaml: &[u8], image: &[u8]) -> Vec<u8> {
    let mut v = Vec::with_capacity(yaml.len() + 1 + image.len());
    v.extend_from_slice(yaml);
    v.push(ROS_SEPARATOR);
    v.extend_from_slice(image);
    v
}

/// ROS `map_server` YAML + image: on `Ok`, the cell counts add up to the map size and the
/// obstacle rectangles cover exactly the non-free cells.
pub fn ros_map(data: &[u8]) {
    use nlslam_world::ros;
    let (yaml, image) = match data.iter().position(|&b| b == ROS_SEPARATOR) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    let Ok(text) = std::str::from_utf8(yaml) else {
        return;
    };
    let path = Path::new("fuzz/map.yaml");
    let Ok(parsed) = ros::parse_yaml(path, text) else {
        return;
    };
    let Ok(map) = ros::decode_map(path, parsed, image, 0.05) else {
        return;
    };
    let (free, occupied, unknown) = map.counts();
    assert_eq!(free + occupied + unknown, map.width * map.height);
    let covered: usize = map
        .obstacle_rectangles()
        .iter()
        .map(|(x0, y0, x1, y1)| (x1 - x0) * (y1 - y0))
        .sum();
    assert_eq!(
        covered,
        occupied + unknown,
        "rectangles cover the blocked cells"
    );
    let world = map.to_world_geometry("fuzz", "map.yaml", 0);
    assert_eq!(world.obstacles.len(), map.obstacle_rectangles().len());
}

/// g2o / TORO / GTSAM / iSAM text: on `Ok`, every factor's variables have initial values and
/// the pose and landmark counts match the values; a small graph is also optimised (a few
/// Levenberg-Marquardt iterations), which must not panic whatever the numbers.
pub fn pose_graph(data: &[u8]) {
    use nlslam_solver::io::{Format, parse};
    use nlslam_solver::{LevenbergMarquardt, LevenbergMarquardtParams, Variable};
    let Some((&selector, rest)) = data.split_first() else {
        return;
    };
    let format = [
        Format::G2o,
        Format::Toro,
        Format::GtsamText,
        Format::IsamText,
    ][usize::from(selector % 4)];
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let Ok(mut ds) = parse(text, format, "fuzz") else {
        return;
    };
    for f in ds.graph.factors() {
        for k in f.keys() {
            assert!(ds.initial.get(*k).is_some(), "factor key {k:?} has a value");
        }
    }
    let poses = ds
        .initial
        .iter()
        .filter(|(_, v)| matches!(v, Variable::Pose2(_)))
        .count();
    assert_eq!(poses, ds.num_poses, "pose count");
    assert_eq!(
        ds.initial.iter().count() - poses,
        ds.num_landmarks,
        "landmark count"
    );
    if ds.graph.len() <= 64 && ds.anchor_first_pose([1e-3, 1e-3, 1e-4]).is_ok() {
        let mut params = LevenbergMarquardtParams::default();
        params.stopping.max_iterations = 5;
        let _ = LevenbergMarquardt::new(params).optimize(&ds.graph, &ds.initial);
    }
}

/// Instruction text through the rule parser: on `Ok`, the graph validates and reads back
/// equal from its JSON.
pub fn instruction(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(out) = nlslam_language::parse(text) {
        out.graph.validate().expect("the parser's graph is valid");
        let again = nlslam_language::InferredGraph::from_json_str(&out.graph.to_json_string())
            .expect("the parser's graph reads back");
        assert_eq!(again, out.graph, "instruction graph JSON round trip");
    }
}

/// An LLM's answer: on `Ok`, the imported graph reads back equal from its JSON.
pub fn llm_answer(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(graph) = nlslam_language::import_llm_answer(text) {
        let again = nlslam_language::import_llm_answer(&graph.to_json_string())
            .expect("an imported graph reads back");
        assert_eq!(again, graph, "LLM answer round trip");
    }
}

/// Episode JSON Lines: on `Ok`, the episodes written one per line read back equal.
pub fn episodes_jsonl(data: &[u8]) {
    let path = Path::new("fuzz.jsonl");
    if let Ok(episodes) = nlslam_episodes::parse_jsonl(data, path) {
        let mut text = String::new();
        for e in &episodes {
            text.push_str(&serde_json::to_string(e).expect("an episode serialises"));
            text.push('\n');
        }
        let again = nlslam_episodes::parse_jsonl(text.as_bytes(), path)
            .expect("written episodes read back");
        assert_eq!(again, episodes, "episode JSONL round trip");
    }
}

/// A run config as `nlslam eval --config F --set K=V` resolves it
/// ([`nlslam_eval::RunConfig::resolve_text`]: file, overrides with the run's aliases, derived
/// keys, range checks). On `Ok`, the resolved config written as a JSON config file resolves to
/// itself.
pub fn run_config(data: &[u8]) {
    use nlslam_config::Override;
    use nlslam_eval::RunConfig;
    let Some((&selector, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let config = match selector % 3 {
        0 => RunConfig::resolve_text(Some((Path::new("fuzz.json"), text)), &[]),
        1 => RunConfig::resolve_text(Some((Path::new("fuzz.toml"), text)), &[]),
        _ => text
            .lines()
            .map(Override::parse)
            .collect::<Result<Vec<_>, _>>()
            .and_then(|sets| RunConfig::resolve_text(None, &sets)),
    };
    if let Ok(config) = config {
        let json = serde_json::to_string(&config).expect("a config serialises");
        let again = RunConfig::resolve_text(Some((Path::new("again.json"), &json)), &[])
            .expect("a resolved config reads back");
        assert_eq!(again, config, "config JSON round trip");
    }
}

/// An embedding table: on `Ok`, its bytes read back to the same table (vectors within 1e-6),
/// and embedding a
/// phrase gives a finite unit vector (or none for an empty table).
pub fn embeddings(data: &[u8]) {
    use nlslam_language::TextEmbeddings;
    let Ok(table) = TextEmbeddings::from_bytes(data, "fuzz") else {
        return;
    };
    let again = TextEmbeddings::from_bytes(&table.to_bytes(), "again").expect("reads back");
    assert_eq!(again.phrases(), table.phrases());
    assert_eq!(again.dim(), table.dim());
    // Reading renormalises every vector, so a written table reads back equal to the last
    // f32 bit or so (the first afl run found bit-exact equality too strict), not bit-exact.
    for p in table.phrases().iter().take(4) {
        let (a, b) = (
            again.get(p).expect("same phrases"),
            table.get(p).expect("in table"),
        );
        assert!(
            a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-6),
            "vector of {p:?}: {a:?} vs {b:?}"
        );
    }
    for phrase in ["blue chair", "chairs", "the tall wooden table"] {
        let v = table.embed(phrase);
        let norm: f64 = v.vector.iter().map(|x| f64::from(*x).powi(2)).sum();
        assert!(
            v.vector.iter().all(|x| x.is_finite()) && (norm == 0.0 || (norm - 1.0).abs() < 1e-3),
            "embedding of {phrase:?}: norm² {norm}"
        );
    }
}
