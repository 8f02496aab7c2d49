//! Readers for 2D SLAM datasets (g2o, TORO, GTSAM text, iSAM text) and a g2o writer.
//!
//! | format | lines | noise numbers |
//! |---|---|---|
//! | [`Format::G2o`] | `VERTEX_SE2 id x y θ`, `EDGE_SE2 i j dx dy dθ I11 I12 I13 I22 I23 I33`, `VERTEX_XY id x y`, `EDGE_SE2_XY i j dx dy I11 I12 I22` | upper-triangular **information**, row-major |
//! | [`Format::Toro`] | `VERTEX2 id x y θ`, `EDGE2 i j dx dy dθ Ixx Ixy Iyy Iθθ Ixθ Iyθ` | **information**, TORO order |
//! | [`Format::GtsamText`] | `VERTEX2`, `EDGE2`/`ODOMETRY i j dx dy dθ c1..c6`, `BR i l β ρ σβ σρ`, `LANDMARK i l x y v1 v2 v3` | **covariance**; six numbers `(a,0,b,c,0,0)` TORO order, `(a,0,0,b,0,c)` g2o order (GTSAM `load2D` AUTO); `LANDMARK` becomes bearing-range with `σβ = √(v1/10)`, `σρ = √v1` (if `v1 = v3`, else 1, 1) |
//! | [`Format::IsamText`] | `EDGE2 i j dx dy dθ r11 r12 r13 r22 r23 r33`, `LANDMARK i l x y r11 r12 r22` | upper-triangular **square-root information** `R` (`Σ⁻¹ = RᵀR`); `LANDMARK` is the landmark's position in the pose frame |
//!
//! Poses are keyed [`Key::pose`]`(id)`, landmarks [`Key::landmark`]`(id)`. Poses without a vertex
//! line are initialised by composing the pose edges from the identity in file order (a pose seen
//! first as an edge's second end is `x_i · z`); landmarks without one at their first observation.

use crate::error::SolverError;
use crate::factor::{Factor, Measurement};
use crate::geometry::{Point2, Pose2};
use crate::graph::FactorGraph;
use crate::key::Key;
use crate::noise::Gaussian;
use crate::values::{Values, Variable};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

/// A dataset file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Format {
    /// g2o (`VERTEX_SE2`, `EDGE_SE2`, `VERTEX_XY`, `EDGE_SE2_XY`).
    G2o,
    /// TORO (`VERTEX2`, `EDGE2` with information).
    Toro,
    /// GTSAM text as `gtsam.load2D` reads it (`EDGE2`/`ODOMETRY` covariance, `BR`, `LANDMARK`).
    GtsamText,
    /// iSAM text (`EDGE2`, `LANDMARK` with square-root information).
    IsamText,
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Format, String> {
        match s {
            "g2o" => Ok(Format::G2o),
            "toro" => Ok(Format::Toro),
            "gtsam" => Ok(Format::GtsamText),
            "isam" => Ok(Format::IsamText),
            _ => Err(format!("unknown format `{s}` (g2o, toro, gtsam, isam)")),
        }
    }
}

/// A dataset read from a file: the factors it holds, initial values, and counts.
#[derive(Clone, Debug)]
pub struct Dataset {
    /// The factors of the file, in file order (no prior added).
    pub graph: FactorGraph,
    /// Initial values (from vertex lines, else dead reckoning / first observation).
    pub initial: Values,
    /// The format read.
    pub format: Format,
    /// The first pose key in the file (anchored by [`Dataset::anchor_first_pose`]).
    pub first_pose: Option<Key>,
    /// Number of poses.
    pub num_poses: usize,
    /// Number of landmarks.
    pub num_landmarks: usize,
}

impl Dataset {
    /// Adds a prior on the first pose at its initial value, with `sigmas` (x m, y m, θ rad), as
    /// GTSAM's examples do (they use 1e-3, 1e-3, 1e-4).
    pub fn anchor_first_pose(&mut self, sigmas: [f64; 3]) -> Result<(), SolverError> {
        let Some(k) = self.first_pose else {
            return Ok(());
        };
        let p = self.initial.pose(k).ok_or(SolverError::MissingVariable {
            factor: self.graph.len(),
            key: k,
        })?;
        self.graph
            .add(Factor::prior_pose2(k, p, Gaussian::from_sigmas(&sigmas)?))?;
        Ok(())
    }
}

/// Guesses the format from the extension, then from the tags present (see the module docs):
/// `.g2o` → g2o, `.toro` → TORO; `ODOMETRY`/`BR` → GTSAM; `EDGE2` with `LANDMARK` → iSAM;
/// `EDGE2` in a `.graph` file → GTSAM; other `EDGE2` files → TORO.
pub fn detect_format(path: &Path, text: &str) -> Format {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    match ext {
        "g2o" => return Format::G2o,
        "toro" => return Format::Toro,
        _ => {}
    }
    let mut tags = std::collections::BTreeSet::new();
    for line in text.lines() {
        if let Some(t) = line.split_whitespace().next() {
            tags.insert(t);
        }
    }
    if tags.contains("VERTEX_SE2") || tags.contains("EDGE_SE2") {
        Format::G2o
    } else if tags.contains("ODOMETRY") || tags.contains("BR") {
        Format::GtsamText
    } else if tags.contains("LANDMARK") {
        Format::IsamText
    } else if ext == "graph" {
        Format::GtsamText
    } else {
        Format::Toro
    }
}

/// Reads a dataset file; `format = None` detects it.
pub fn read(path: &Path, format: Option<Format>) -> Result<Dataset, SolverError> {
    let text = std::fs::read_to_string(path).map_err(|source| SolverError::Io {
        path: path.display().to_string(),
        source,
    })?;
    let fmt = format.unwrap_or_else(|| detect_format(path, &text));
    parse(&text, fmt, &path.display().to_string())
}

struct Ctx<'a> {
    path: &'a str,
    line: usize,
}

impl Ctx<'_> {
    fn err(&self, msg: impl Into<String>) -> SolverError {
        SolverError::Parse {
            path: self.path.to_string(),
            line: self.line,
            msg: msg.into(),
        }
    }
    fn nums(&self, toks: &[&str], n: usize, tag: &str) -> Result<Vec<f64>, SolverError> {
        if toks.len() < n {
            return Err(self.err(format!("{tag}: expected {n} numbers, found {}", toks.len())));
        }
        let mut out = Vec::with_capacity(n);
        for (i, t) in toks[..n].iter().enumerate() {
            let v: f64 = t
                .parse()
                .map_err(|_| self.err(format!("{tag}: field {} `{t}` is not a number", i + 1)))?;
            if !v.is_finite() {
                return Err(self.err(format!("{tag}: field {} `{t}` is not finite", i + 1)));
            }
            out.push(v);
        }
        Ok(out)
    }
    fn id(&self, v: f64, tag: &str) -> Result<u64, SolverError> {
        if v < 0.0 || v.fract() != 0.0 || v > 1e15 {
            return Err(self.err(format!("{tag}: id {v} is not a non-negative integer")));
        }
        Ok(v as u64)
    }
    fn noise<T>(&self, r: Result<T, SolverError>) -> Result<T, SolverError> {
        r.map_err(|e| self.err(e.to_string()))
    }
}

fn sym3(a: [[f64; 3]; 3]) -> DMatrix<f64> {
    DMatrix::from_fn(3, 3, |i, j| a[i][j])
}

/// Parses dataset text in `format`; `path` names the source in errors.
pub fn parse(text: &str, format: Format, path: &str) -> Result<Dataset, SolverError> {
    let mut graph = FactorGraph::new();
    let mut vertices = Values::new();
    let mut first_pose: Option<Key> = None;
    let mut pose_ids = std::collections::BTreeSet::new();
    let mut landmark_ids = std::collections::BTreeSet::new();
    let mut ctx = Ctx { path, line: 0 };
    for (ln, line) in text.lines().enumerate() {
        ctx.line = ln + 1;
        let toks: Vec<&str> = line.split_whitespace().collect();
        let Some(&tag) = toks.first() else { continue };
        if tag.starts_with('#') {
            continue;
        }
        let rest = &toks[1..];
        let mut note_pose = |k: Key, first: &mut Option<Key>| {
            pose_ids.insert(k);
            if first.is_none() {
                *first = Some(k);
            }
        };
        match (format, tag) {
            (Format::G2o, "VERTEX_SE2") | (_, "VERTEX2") | (Format::GtsamText, "VERTEX") => {
                let v = ctx.nums(rest, 4, tag)?;
                let k = Key::pose(ctx.id(v[0], tag)?);
                note_pose(k, &mut first_pose);
                vertices
                    .insert_pose(k, Pose2::new(v[1], v[2], v[3]))
                    .map_err(|e| ctx.err(e.to_string()))?;
            }
            (Format::G2o, "VERTEX_XY") => {
                let v = ctx.nums(rest, 3, tag)?;
                let k = Key::landmark(ctx.id(v[0], tag)?);
                landmark_ids.insert(k);
                vertices
                    .insert_point(k, Point2::new(v[1], v[2]))
                    .map_err(|e| ctx.err(e.to_string()))?;
            }
            (Format::G2o, "EDGE_SE2") | (Format::Toro, "EDGE2") => {
                let v = ctx.nums(rest, 11, tag)?;
                let (a, b) = (Key::pose(ctx.id(v[0], tag)?), Key::pose(ctx.id(v[1], tag)?));
                note_pose(a, &mut first_pose);
                note_pose(b, &mut first_pose);
                let info = if format == Format::G2o {
                    sym3([[v[5], v[6], v[7]], [v[6], v[8], v[9]], [v[7], v[9], v[10]]])
                } else {
                    // Ixx Ixy Iyy Itt Ixt Iyt
                    sym3([[v[5], v[6], v[9]], [v[6], v[7], v[10]], [v[9], v[10], v[8]]])
                };
                let noise = ctx.noise(Gaussian::from_information(&info))?;
                add(
                    &mut graph,
                    &ctx,
                    Factor::between_pose2(a, b, Pose2::new(v[2], v[3], v[4]), noise),
                )?;
            }
            (Format::G2o, "EDGE_SE2_XY") => {
                let v = ctx.nums(rest, 7, tag)?;
                let (a, l) = (
                    Key::pose(ctx.id(v[0], tag)?),
                    Key::landmark(ctx.id(v[1], tag)?),
                );
                note_pose(a, &mut first_pose);
                landmark_ids.insert(l);
                let info = DMatrix::from_row_slice(2, 2, &[v[4], v[5], v[5], v[6]]);
                let noise = ctx.noise(Gaussian::from_information(&info))?;
                add(
                    &mut graph,
                    &ctx,
                    Factor::pose_point(a, l, Point2::new(v[2], v[3]), noise),
                )?;
            }
            (Format::GtsamText, "EDGE2") | (Format::GtsamText, "ODOMETRY") => {
                let v = ctx.nums(rest, 11, tag)?;
                let (a, b) = (Key::pose(ctx.id(v[0], tag)?), Key::pose(ctx.id(v[1], tag)?));
                note_pose(a, &mut first_pose);
                note_pose(b, &mut first_pose);
                let c = &v[5..11];
                let cov = if c[0] != 0.0
                    && c[1] == 0.0
                    && c[2] != 0.0
                    && c[3] != 0.0
                    && c[4] == 0.0
                    && c[5] == 0.0
                {
                    // TORO order: xx xy yy tt xt yt
                    sym3([[c[0], c[1], c[4]], [c[1], c[2], c[5]], [c[4], c[5], c[3]]])
                } else if c[0] != 0.0
                    && c[1] == 0.0
                    && c[2] == 0.0
                    && c[3] != 0.0
                    && c[4] == 0.0
                    && c[5] != 0.0
                {
                    sym3([[c[0], c[1], c[2]], [c[1], c[3], c[4]], [c[2], c[4], c[5]]])
                } else {
                    return Err(ctx.err(format!(
                        "{tag}: unrecognised covariance layout (GTSAM load2D AUTO)"
                    )));
                };
                let noise = ctx.noise(Gaussian::from_covariance(&cov))?;
                add(
                    &mut graph,
                    &ctx,
                    Factor::between_pose2(a, b, Pose2::new(v[2], v[3], v[4]), noise),
                )?;
            }
            (Format::GtsamText, "BR") => {
                let v = ctx.nums(rest, 6, tag)?;
                let (a, l) = (
                    Key::pose(ctx.id(v[0], tag)?),
                    Key::landmark(ctx.id(v[1], tag)?),
                );
                note_pose(a, &mut first_pose);
                landmark_ids.insert(l);
                let noise = ctx.noise(Gaussian::from_sigmas(&[v[4], v[5]]))?;
                add(
                    &mut graph,
                    &ctx,
                    Factor::range_bearing(a, l, v[2], v[3], noise),
                )?;
            }
            (Format::GtsamText, "LANDMARK") => {
                let v = ctx.nums(rest, 7, tag)?;
                let (a, l) = (
                    Key::pose(ctx.id(v[0], tag)?),
                    Key::landmark(ctx.id(v[1], tag)?),
                );
                note_pose(a, &mut first_pose);
                landmark_ids.insert(l);
                let (sb, sr) = if v[4] == v[6] {
                    ((v[4] / 10.0).sqrt(), v[4].sqrt())
                } else {
                    (1.0, 1.0)
                };
                let noise = ctx.noise(Gaussian::from_sigmas(&[sb, sr]))?;
                let (x, y) = (v[2], v[3]);
                add(
                    &mut graph,
                    &ctx,
                    Factor::range_bearing(a, l, y.atan2(x), x.hypot(y), noise),
                )?;
            }
            (Format::IsamText, "EDGE2") => {
                let v = ctx.nums(rest, 11, tag)?;
                let (a, b) = (Key::pose(ctx.id(v[0], tag)?), Key::pose(ctx.id(v[1], tag)?));
                note_pose(a, &mut first_pose);
                note_pose(b, &mut first_pose);
                let r = sym3([[v[5], v[6], v[7]], [0.0, v[8], v[9]], [0.0, 0.0, v[10]]]);
                let noise = ctx.noise(Gaussian::from_sqrt_information(&r))?;
                add(
                    &mut graph,
                    &ctx,
                    Factor::between_pose2(a, b, Pose2::new(v[2], v[3], v[4]), noise),
                )?;
            }
            (Format::IsamText, "LANDMARK") => {
                let v = ctx.nums(rest, 7, tag)?;
                let (a, l) = (
                    Key::pose(ctx.id(v[0], tag)?),
                    Key::landmark(ctx.id(v[1], tag)?),
                );
                note_pose(a, &mut first_pose);
                landmark_ids.insert(l);
                let r = DMatrix::from_row_slice(2, 2, &[v[4], v[5], 0.0, v[6]]);
                let noise = ctx.noise(Gaussian::from_sqrt_information(&r))?;
                add(
                    &mut graph,
                    &ctx,
                    Factor::pose_point(a, l, Point2::new(v[2], v[3]), noise),
                )?;
            }
            (_, "FIX") => {}
            _ => return Err(ctx.err(format!("unknown tag `{tag}` for format {format:?}"))),
        }
    }
    let initial = initialize(&graph, vertices);
    Ok(Dataset {
        num_poses: pose_ids.len(),
        num_landmarks: landmark_ids.len(),
        graph,
        initial,
        format,
        first_pose,
    })
}

fn add(graph: &mut FactorGraph, ctx: &Ctx, f: Factor) -> Result<(), SolverError> {
    graph.add(f).map(|_| ()).map_err(|e| ctx.err(e.to_string()))
}

/// Completes `values`: poses by composing pose edges in file order from the identity,
/// landmarks at their first observation.
fn initialize(graph: &FactorGraph, mut values: Values) -> Values {
    for f in graph.factors() {
        if let Measurement::BetweenPose2(z) = f.measurement {
            let k = f.keys();
            let (a, b) = (k[0], k[1]);
            match (values.pose(a), values.pose(b)) {
                (Some(pa), None) => values.set(b, Variable::Pose2(pa.compose(&z))),
                (None, Some(pb)) => values.set(a, Variable::Pose2(pb.compose(&z.inverse()))),
                (None, None) => {
                    values.set(a, Variable::Pose2(Pose2::identity()));
                    values.set(b, Variable::Pose2(z));
                }
                _ => {}
            }
        }
    }
    for f in graph.factors() {
        let k = f.keys();
        if k.len() != 2 {
            continue;
        }
        let local = match f.measurement {
            Measurement::PosePoint { x, y } | Measurement::WaypointLandmark { x, y } => {
                Point2::new(x, y)
            }
            Measurement::RangeBearing {
                bearing_rad,
                range_m,
            } => Point2::new(range_m * bearing_rad.cos(), range_m * bearing_rad.sin()),
            _ => continue,
        };
        // A pose seen only through landmark observations starts at the identity, also when
        // its landmark already has a value (it used to be left without one).
        if !values.contains(k[0]) {
            values.set(k[0], Variable::Pose2(Pose2::identity()));
        }
        if values.contains(k[1]) {
            continue;
        }
        let x = values.pose(k[0]).unwrap_or_default();
        let p = x.transform_from(&local);
        values.set(k[1], Variable::Point2 { x: p.x, y: p.y });
    }
    values
}

/// Writes `values` and the between / pose-point factors of `graph` as g2o, atomically (a
/// temporary file in the same directory, then a rename). Poses keep their index as g2o id;
/// landmarks get `1 + max pose id + index`. Priors, range-bearing and other factors have no
/// g2o 2D tag and are skipped; returns how many were skipped.
pub fn write_g2o(path: &Path, graph: &FactorGraph, values: &Values) -> Result<usize, SolverError> {
    let io = |source| SolverError::Io {
        path: path.display().to_string(),
        source,
    };
    let max_pose = values
        .iter()
        .filter(|(_, v)| matches!(v, Variable::Pose2(_)))
        .map(|(k, _)| k.index())
        .max()
        .map(|m| m + 1)
        .unwrap_or(0);
    let mut ids: BTreeMap<Key, u64> = BTreeMap::new();
    let mut used = std::collections::BTreeSet::new();
    let mut out = String::new();
    for (k, v) in values.iter() {
        if let Variable::Pose2(p) = v {
            let id = k.index();
            if !used.insert(id) {
                return Err(SolverError::DuplicateKey(k));
            }
            ids.insert(k, id);
            out.push_str(&format!(
                "VERTEX_SE2 {id} {:.17e} {:.17e} {:.17e}\n",
                p.x, p.y, p.theta
            ));
        }
    }
    for (k, v) in values.iter() {
        if let Variable::Point2 { x, y } = v {
            let id = max_pose + k.index();
            if !used.insert(id) {
                return Err(SolverError::DuplicateKey(k));
            }
            ids.insert(k, id);
            out.push_str(&format!("VERTEX_XY {id} {x:.17e} {y:.17e}\n"));
        }
    }
    let mut skipped = 0;
    for f in graph.factors() {
        let k = f.keys();
        let info = f.noise.information();
        let id = |key: &Key| ids.get(key).copied();
        match (f.measurement, k.len()) {
            (Measurement::BetweenPose2(z), 2) => {
                let (Some(a), Some(b)) = (id(&k[0]), id(&k[1])) else {
                    skipped += 1;
                    continue;
                };
                out.push_str(&format!(
                    "EDGE_SE2 {a} {b} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}\n",
                    z.x, z.y, z.theta, info[(0, 0)], info[(0, 1)], info[(0, 2)], info[(1, 1)], info[(1, 2)], info[(2, 2)]
                ));
            }
            (Measurement::PosePoint { x, y }, 2) => {
                let (Some(a), Some(b)) = (id(&k[0]), id(&k[1])) else {
                    skipped += 1;
                    continue;
                };
                out.push_str(&format!(
                    "EDGE_SE2_XY {a} {b} {x:.17e} {y:.17e} {:.17e} {:.17e} {:.17e}\n",
                    info[(0, 0)],
                    info[(0, 1)],
                    info[(1, 1)]
                ));
            }
            _ => skipped += 1,
        }
    }
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("out.g2o");
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let res = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(out.as_bytes())?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = res {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(skipped)
}
