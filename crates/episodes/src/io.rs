//! Episode files (JSON Lines, one [`Episode`] per line) and episode validation.

use crate::episode::Episode;
use crate::nav::NavWorld;
use crate::route::{dist, polyline_length};
use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A problem with an episode file or an episode.
#[derive(Debug, thiserror::Error)]
pub enum EpisodeError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A line is not valid UTF-8 or not a valid episode.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What serde said (it names the field and column).
        message: String,
    },
    /// An episode is inconsistent.
    #[error("{location}episode {id}: {field}: {problem}")]
    Invalid {
        /// `"FILE:LINE: "` when known, else empty.
        location: String,
        /// Episode id.
        id: String,
        /// Offending field (`reference_path[12]`).
        field: String,
        /// What is wrong.
        problem: String,
    },
}

impl EpisodeError {
    fn invalid(e: &Episode, field: impl Into<String>, problem: impl Into<String>) -> Self {
        EpisodeError::Invalid {
            location: String::new(),
            id: e.id.clone(),
            field: field.into(),
            problem: problem.into(),
        }
    }

    fn at(self, path: &Path, line: usize) -> Self {
        match self {
            EpisodeError::Invalid {
                id, field, problem, ..
            } => EpisodeError::Invalid {
                location: format!("{}:{line}: ", path.display()),
                id,
                field,
                problem,
            },
            e => e,
        }
    }
}

/// Read a JSON Lines episode file. Blank lines are skipped. Each episode is checked for internal
/// consistency ([`check_episode`]) and ids must be unique; errors name the file, line and field.
pub fn read_jsonl(path: impl AsRef<Path>) -> Result<Vec<Episode>, EpisodeError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| EpisodeError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_jsonl(&bytes, path)
}

/// Parse the bytes of a JSON Lines episode file as [`read_jsonl`] does; `path` names the file
/// in errors.
pub fn parse_jsonl(bytes: &[u8], path: &Path) -> Result<Vec<Episode>, EpisodeError> {
    let mut out = Vec::new();
    let mut ids = BTreeSet::new();
    for (i, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line = i + 1;
        let perr = |message: String| EpisodeError::Parse {
            path: path.to_path_buf(),
            line,
            message,
        };
        let text = std::str::from_utf8(raw).map_err(|e| perr(format!("invalid UTF-8: {e}")))?;
        if text.trim().is_empty() {
            continue;
        }
        let ep: Episode = serde_json::from_str(text).map_err(|e| perr(e.to_string()))?;
        check_episode(&ep).map_err(|e| e.at(path, line))?;
        if !ids.insert(ep.id.clone()) {
            return Err(EpisodeError::invalid(&ep, "id", "duplicate id in file").at(path, line));
        }
        out.push(ep);
    }
    Ok(out)
}

/// Write episodes as JSON Lines, atomically: to a temporary file in the same folder, then
/// renamed over `path`, so a reader never sees a half-written file.
pub fn write_jsonl(path: impl AsRef<Path>, episodes: &[Episode]) -> Result<(), EpisodeError> {
    let path = path.as_ref();
    let io = |source| EpisodeError::Io {
        path: path.to_path_buf(),
        source,
    };
    nlslam_world::model::write_file_atomic(path, |w| {
        for e in episodes {
            serde_json::to_writer(&mut *w, e)?;
            w.write_all(b"\n")?;
        }
        Ok(())
    })
    .map_err(io)
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Largest allowed gap between consecutive reference path points, metres (0.25 m spacing plus
/// slack for the 0.1 mm rounding of coordinates in files).
pub const MAX_REFERENCE_STEP_M: f64 = 0.25 + 1e-3;

/// Step at which [`validate_in_world`] sweeps the robot disc along the reference path, metres.
pub const DISC_SWEEP_STEP_M: f64 = 0.02;

/// World-free consistency of an episode: finite numbers, a reference path from `start` to
/// `goal` with gaps of at most [`MAX_REFERENCE_STEP_M`], a valid gold graph whose waypoint poses
/// and landmark objects (when present) match its lists.
pub fn check_episode(e: &Episode) -> Result<(), EpisodeError> {
    let bad = |f: &str, p: String| Err(EpisodeError::invalid(e, f, p));
    if e.id.is_empty() {
        return bad("id", "empty".into());
    }
    if !e.start.is_finite() {
        return bad("start", format!("not finite: {:?}", e.start.to_array()));
    }
    if !finite(&e.goal) {
        return bad("goal", format!("not finite: {:?}", e.goal));
    }
    if e.reference_path.len() < 2 {
        return bad("reference_path", "fewer than 2 points".into());
    }
    for (i, p) in e.reference_path.iter().enumerate() {
        if !finite(p) {
            return bad(
                &format!("reference_path[{i}]"),
                format!("not finite: {p:?}"),
            );
        }
    }
    let first = e.reference_path[0];
    if dist(first, e.start.position()) > 1e-6 {
        return bad(
            "reference_path[0]",
            format!("{first:?} is not the start {:?}", e.start.to_array()),
        );
    }
    let last = e.reference_path[e.reference_path.len() - 1];
    if dist(last, e.goal) > 1e-6 {
        return bad(
            &format!("reference_path[{}]", e.reference_path.len() - 1),
            format!("{last:?} is not the goal {:?}", e.goal),
        );
    }
    for (i, w) in e.reference_path.windows(2).enumerate() {
        let d = dist(w[0], w[1]);
        if d > MAX_REFERENCE_STEP_M {
            return bad(
                &format!("reference_path[{}]", i + 1),
                format!("{d:.3} m from the previous point (more than 0.25 m)"),
            );
        }
    }
    validate_gold(e)?;
    if !e.gold_waypoint_poses.is_empty() && e.gold_waypoint_poses.len() != e.gold.waypoints.len() {
        return bad(
            "gold_waypoint_poses",
            format!(
                "{} poses for {} waypoints",
                e.gold_waypoint_poses.len(),
                e.gold.waypoints.len()
            ),
        );
    }
    if e.gold_waypoint_poses.iter().any(|p| !p.is_finite()) {
        return bad("gold_waypoint_poses", "not finite".into());
    }
    if !e.gold_landmark_objects.is_empty()
        && e.gold_landmark_objects.len() != e.gold.landmarks.len()
    {
        return bad(
            "gold_landmark_objects",
            format!(
                "{} objects for {} landmarks",
                e.gold_landmark_objects.len(),
                e.gold.landmarks.len()
            ),
        );
    }
    Ok(())
}

/// Structural checks of the gold graph: unique ids, transitions and relations that name
/// existing waypoints/landmarks.
fn validate_gold(e: &Episode) -> Result<(), EpisodeError> {
    let g = &e.gold;
    let bad = |f: String, p: String| Err(EpisodeError::invalid(e, f, p));
    if g.waypoints.is_empty() {
        return bad("gold.waypoints".into(), "empty (w0 is required)".into());
    }
    let wps: BTreeSet<&str> = g.waypoints.iter().map(String::as_str).collect();
    if wps.len() != g.waypoints.len() {
        return bad("gold.waypoints".into(), "duplicate waypoint id".into());
    }
    let lms: BTreeSet<&str> = g.landmarks.iter().map(|l| l.id.as_str()).collect();
    if lms.len() != g.landmarks.len() {
        return bad("gold.landmarks".into(), "duplicate landmark id".into());
    }
    for (i, t) in g.transitions.iter().enumerate() {
        for (f, w) in [("from", &t.from), ("to", &t.to)] {
            if !wps.contains(w.as_str()) {
                return bad(
                    format!("gold.transitions[{i}].{f}"),
                    format!("unknown waypoint {w:?}"),
                );
            }
        }
    }
    for (i, r) in g.relations.iter().enumerate() {
        if !wps.contains(r.waypoint.as_str()) {
            return bad(
                format!("gold.relations[{i}].waypoint"),
                format!("unknown waypoint {:?}", r.waypoint),
            );
        }
        for l in std::iter::once(&r.landmark).chain(r.other.as_ref()) {
            if !lms.contains(l.as_str()) {
                return bad(
                    format!("gold.relations[{i}].landmark"),
                    format!("unknown landmark {l:?}"),
                );
            }
        }
    }
    Ok(())
}

/// Validate an episode against its world: [`check_episode`], plus a navigable start, a goal
/// reachable from it, every reference path point navigable, the robot disc free by the
/// simulator's geometry ([`NavWorld::disc_free`]) at the start and all along the reference path
/// (the goal is its last point), a reference path no shorter than
/// the geodesic distance (minus `slack_m`, for grid discretisation) and no longer than
/// `1.25 ×` it plus `slack_m`, and gold landmark objects / the goal object present in the world.
pub fn validate_in_world(
    e: &Episode,
    world: &dyn NavWorld,
    slack_m: f64,
) -> Result<(), EpisodeError> {
    validate_in_world_with(e, world, slack_m, PathCheck::Exact)
}

/// How much of an episode [`validate_in_world_with`] checks against the simulator's geometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PathCheck {
    /// The robot disc at the start and swept along the whole reference path.
    Exact,
    /// The robot disc at the start only (the reference path on the planning grid): how the
    /// train split `instructions/oc2d.jsonl` was generated.
    StartOnly,
}

/// [`validate_in_world`] with the reference path's exact-geometry sweep chosen by `check`.
pub fn validate_in_world_with(
    e: &Episode,
    world: &dyn NavWorld,
    slack_m: f64,
    check: PathCheck,
) -> Result<(), EpisodeError> {
    check_episode(e)?;
    let bad = |f: &str, p: String| Err(EpisodeError::invalid(e, f, p));
    if e.world != world.name() {
        return bad(
            "world",
            format!("{:?} checked against world {:?}", e.world, world.name()),
        );
    }
    let start = e.start.position();
    if !world.is_navigable(start) {
        return bad("start", format!("{start:?} is not navigable"));
    }
    // The simulator's own geometry: the robot disc at the start, along every reference segment
    // (swept at `DISC_SWEEP_STEP_M`) and at the goal must be free.
    if !world.disc_free(start) {
        return bad(
            "start",
            format!("{start:?} puts the robot disc inside an obstacle (simulator geometry)"),
        );
    }
    let sweep = if check == PathCheck::Exact {
        &e.reference_path[..]
    } else {
        &[]
    };
    for (i, w) in sweep.windows(2).enumerate() {
        let n = (dist(w[0], w[1]) / DISC_SWEEP_STEP_M).ceil().max(1.0) as usize;
        for k in 1..=n {
            let t = k as f64 / n as f64;
            let p = [
                w[0][0] + t * (w[1][0] - w[0][0]),
                w[0][1] + t * (w[1][1] - w[0][1]),
            ];
            if !world.disc_free(p) {
                return bad(
                    &format!("reference_path[{}]", i + 1),
                    format!(
                        "the robot disc collides at {p:?} on the way from the previous point \
                         (simulator geometry)"
                    ),
                );
            }
        }
    }
    let Some(field) = world.distance_field(start) else {
        return bad("start", format!("{start:?}: no distance field"));
    };
    let Some(d) = field.distance_m(e.goal) else {
        return bad(
            "goal",
            format!("{:?} is not reachable from the start", e.goal),
        );
    };
    for (i, p) in e.reference_path.iter().enumerate() {
        if !world.is_navigable(*p) {
            return bad(
                &format!("reference_path[{i}]"),
                format!("{p:?} is not navigable"),
            );
        }
    }
    let l = polyline_length(&e.reference_path);
    if l < d - slack_m || l > 1.25 * d + slack_m {
        return bad(
            "reference_path",
            format!("length {l:.2} m inconsistent with the geodesic distance {d:.2} m"),
        );
    }
    let ids: BTreeSet<u32> = world.objects().iter().map(|o| o.id).collect();
    if !ids.contains(&e.goal_object) {
        return bad(
            "goal_object",
            format!("no object {} in {}", e.goal_object, e.world),
        );
    }
    for (i, o) in e.gold_landmark_objects.iter().enumerate() {
        if !ids.contains(o) {
            return bad(
                &format!("gold_landmark_objects[{i}]"),
                format!("no object {o} in {}", e.world),
            );
        }
    }
    Ok(())
}
