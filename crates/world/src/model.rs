//! The `nlslam-world/1` world model: obstacles, rooms, doorways and objects.
//!
//! All coordinates are in the world frame (x right, y up), metres; angles in radians,
//! counter-clockwise from +x. A [`WorldObject`]'s footprint is a `size = [w, d]` box centred at
//! `position`, with its width along the object's own x axis, rotated by `yaw_rad`.

use crate::vocabulary::Vocabulary;
use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The format tag every world file carries.
pub const WORLD_FORMAT: &str = "nlslam-world/1";

/// A polygon: a closed ring of `[x, y]` vertices in metres, counter-clockwise or clockwise
/// (the ring is closed implicitly; do not repeat the first vertex).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Polygon(pub Vec<[f64; 2]>);

impl Polygon {
    /// Axis-aligned rectangle from its min and max corners (metres).
    pub fn rect(min: [f64; 2], max: [f64; 2]) -> Polygon {
        Polygon(vec![
            [min[0], min[1]],
            [max[0], min[1]],
            [max[0], max[1]],
            [min[0], max[1]],
        ])
    }

    /// Oriented box of size `[w, d]` centred at `c`, rotated by `yaw_rad`.
    pub fn oriented_box(c: [f64; 2], size: [f64; 2], yaw_rad: f64) -> Polygon {
        let (s, co) = yaw_rad.sin_cos();
        let (hw, hd) = (size[0] / 2.0, size[1] / 2.0);
        Polygon(
            [[-hw, -hd], [hw, -hd], [hw, hd], [-hw, hd]]
                .iter()
                .map(|[x, y]| [c[0] + co * x - s * y, c[1] + s * x + co * y])
                .collect(),
        )
    }

    /// Vertices as nalgebra points.
    pub fn points(&self) -> impl Iterator<Item = Point2<f64>> + '_ {
        self.0.iter().map(|&[x, y]| Point2::new(x, y))
    }

    /// Signed area (m²; positive when counter-clockwise).
    pub fn signed_area(&self) -> f64 {
        let n = self.0.len();
        (0..n)
            .map(|i| {
                let (a, b) = (self.0[i], self.0[(i + 1) % n]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum::<f64>()
            / 2.0
    }

    /// Whether the polygon is convex (collinear vertices allowed).
    pub fn is_convex(&self) -> bool {
        let n = self.0.len();
        let mut sign = 0.0f64;
        for i in 0..n {
            let (a, b, c) = (self.0[i], self.0[(i + 1) % n], self.0[(i + 2) % n]);
            let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
            if cross.abs() > 1e-12 {
                if sign != 0.0 && cross.signum() != sign {
                    return false;
                }
                sign = cross.signum();
            }
        }
        true
    }

    /// Whether `p` lies inside the polygon (even-odd rule; any simple polygon).
    pub fn contains(&self, p: Point2<f64>) -> bool {
        let n = self.0.len();
        let mut inside = false;
        let mut j = n.wrapping_sub(1);
        for i in 0..n {
            let (a, b) = (self.0[i], self.0[j]);
            if (a[1] > p.y) != (b[1] > p.y)
                && p.x < (b[0] - a[0]) * (p.y - a[1]) / (b[1] - a[1]) + a[0]
            {
                inside = !inside;
            }
            j = i;
        }
        inside
    }

    /// Axis-aligned bounds `(min, max)`, metres; `None` for an empty polygon.
    pub fn bounds(&self) -> Option<([f64; 2], [f64; 2])> {
        let mut it = self.0.iter();
        let first = *it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1])],
                [hi[0].max(p[0]), hi[1].max(p[1])],
            )
        }))
    }

    /// Mean of the vertices (metres).
    pub fn centroid(&self) -> Point2<f64> {
        let n = self.0.len().max(1) as f64;
        let s = self
            .0
            .iter()
            .fold([0.0, 0.0], |s, p| [s[0] + p[0], s[1] + p[1]]);
        Point2::new(s[0] / n, s[1] / n)
    }
}

/// Where a world came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GeneratorKind {
    /// Procedural house (see [`crate::generate`]).
    House,
    /// Procedural office (see [`crate::generate`]).
    Office,
    /// Imported from a ROS `map_server` map (see [`crate::ros`]), objects placed by the generator.
    RosImport,
    /// Written by hand.
    Manual,
}

/// Provenance of a world: which generator (and version) made it, from which seed or source.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Generator {
    /// What made the world.
    pub kind: GeneratorKind,
    /// Version of the generator or importer (e.g. `"nlslam-world-gen/1"`).
    pub version: String,
    /// Run seed of the generator / object placer, when one was used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Source file of an import (as given on the command line).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
}

/// A named room.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Room {
    /// Unique name ("kitchen", "bedroom_2").
    pub name: String,
    /// Room kind from [`Vocabulary::room_kinds`].
    pub kind: String,
    /// Floor outline (metres; any simple polygon).
    pub polygon: Polygon,
}

/// A doorway: an opening in a wall joining two rooms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Doorway {
    /// The opening, from one jamb to the other (metres).
    pub segment: [[f64; 2]; 2],
    /// Names of the two rooms it joins.
    pub rooms: [String; 2],
}

impl Doorway {
    /// Midpoint of the opening.
    pub fn center(&self) -> Point2<f64> {
        let [a, b] = self.segment;
        Point2::new((a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0)
    }

    /// Width of the opening (metres).
    pub fn width_m(&self) -> f64 {
        let [a, b] = self.segment;
        (b[0] - a[0]).hypot(b[1] - a[1])
    }
}

/// An object of the world: a landmark the detector can see and instructions can name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldObject {
    /// Unique id (the detector's ground-truth id).
    pub id: u32,
    /// Category from the vocabulary ("chair").
    pub category: String,
    /// Attribute words from the vocabulary ("blue", "wooden", "large").
    #[serde(default)]
    pub attributes: Vec<String>,
    /// Centre of the footprint, world frame, metres.
    pub position: [f64; 2],
    /// Orientation of the object's x axis, radians CCW from world +x.
    pub yaw_rad: f64,
    /// Footprint `[width, depth]`, metres (width along the object's x axis). Written `size` in
    /// the world file.
    #[serde(rename = "size")]
    pub size_m: [f64; 2],
    /// Name of the room the object stands in (empty when outside every room).
    #[serde(default)]
    pub room: String,
    /// Whether it blocks motion and line of sight.
    pub blocking: bool,
}

impl WorldObject {
    /// A point object: `category` at `position` (world frame, metres), no attributes, yaw 0,
    /// no footprint (`size_m = [0, 0]`), in no room, not blocking. It is all the detector reads
    /// of an object (id, category, attributes, position), for hand-built scenes and tests; set
    /// other fields with struct update syntax. [`World::validate`] refuses it in a world,
    /// whose objects have a footprint.
    pub fn point(id: u32, category: impl Into<String>, position: [f64; 2]) -> WorldObject {
        WorldObject {
            id,
            category: category.into(),
            attributes: Vec::new(),
            position,
            yaw_rad: 0.0,
            size_m: [0.0, 0.0],
            room: String::new(),
            blocking: false,
        }
    }

    /// Centre as a point.
    pub fn center(&self) -> Point2<f64> {
        Point2::new(self.position[0], self.position[1])
    }

    /// Footprint polygon.
    pub fn footprint(&self) -> Polygon {
        Polygon::oriented_box(self.position, self.size_m, self.yaw_rad)
    }

    /// Label text: attributes then category ("blue wooden chair").
    pub fn label(&self) -> String {
        let mut s = self.attributes.join(" ");
        if !s.is_empty() {
            s.push(' ');
        }
        s.push_str(&self.category);
        s
    }
}

/// A 2D world in the `nlslam-world/1` format.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct World {
    /// Always [`WORLD_FORMAT`].
    pub format: String,
    /// Name of the world ("house_03").
    pub name: String,
    /// Provenance.
    pub generator: Generator,
    /// Walls and other static obstacles: **convex** polygons (metres). Concave shapes are
    /// given as several convex pieces.
    pub obstacles: Vec<Polygon>,
    /// Named rooms.
    #[serde(default)]
    pub rooms: Vec<Room>,
    /// Doorways between rooms.
    #[serde(default)]
    pub doorways: Vec<Doorway>,
    /// Objects (landmarks).
    #[serde(default)]
    pub objects: Vec<WorldObject>,
}

/// A problem with a world, naming the file and/or field.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// Reading or writing failed.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        error: std::io::Error,
    },
    /// The JSON is malformed or does not match the format.
    #[error("{0}")]
    Parse(String),
    /// A field holds an invalid value.
    #[error("{field}: {problem}")]
    Invalid {
        /// Path of the field, e.g. `objects[3].position`.
        field: String,
        /// What is wrong.
        problem: String,
    },
    /// An error inside a named file.
    #[error("{}: {error}", path.display())]
    InFile {
        /// The file.
        path: PathBuf,
        /// The error.
        error: Box<WorldError>,
    },
}

fn invalid(field: impl Into<String>, problem: impl Into<String>) -> WorldError {
    WorldError::Invalid {
        field: field.into(),
        problem: problem.into(),
    }
}

fn check_point(field: &str, p: [f64; 2]) -> Result<(), WorldError> {
    if p[0].is_finite() && p[1].is_finite() {
        Ok(())
    } else {
        Err(invalid(field, format!("non-finite coordinate {:?}", p)))
    }
}

fn check_polygon(field: &str, poly: &Polygon, convex: bool) -> Result<(), WorldError> {
    if poly.0.len() < 3 {
        return Err(invalid(
            field,
            format!("{} vertices, need at least 3", poly.0.len()),
        ));
    }
    for (i, &p) in poly.0.iter().enumerate() {
        check_point(&format!("{field}[{i}]"), p)?;
    }
    if poly.signed_area().abs() < 1e-9 {
        return Err(invalid(field, "zero area"));
    }
    if convex && !poly.is_convex() {
        return Err(invalid(field, "not convex (split it into convex pieces)"));
    }
    Ok(())
}

impl World {
    /// An empty world with the given name and provenance.
    pub fn new(name: impl Into<String>, generator: Generator) -> World {
        World {
            format: WORLD_FORMAT.to_string(),
            name: name.into(),
            generator,
            obstacles: Vec::new(),
            rooms: Vec::new(),
            doorways: Vec::new(),
            objects: Vec::new(),
        }
    }

    /// Parse and validate a world from JSON text.
    pub fn from_json_str(s: &str) -> Result<World, WorldError> {
        // Check the format tag first so that a future version gets a clear message.
        let v: serde_json::Value = serde_json::from_str(s)
            .map_err(|e| WorldError::Parse(format!("malformed JSON: {e}")))?;
        match v.get("format").and_then(|f| f.as_str()) {
            Some(WORLD_FORMAT) => {}
            Some(other) => {
                return Err(invalid(
                    "format",
                    format!("unknown format version {other:?}, expected {WORLD_FORMAT:?}"),
                ));
            }
            None => {
                return Err(invalid(
                    "format",
                    format!("missing, expected {WORLD_FORMAT:?}"),
                ));
            }
        }
        let w: World = serde_json::from_value(v).map_err(|e| WorldError::Parse(e.to_string()))?;
        w.validate()?;
        Ok(w)
    }

    /// Load and validate a world file; errors name the file.
    pub fn load(path: impl AsRef<Path>) -> Result<World, WorldError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|error| WorldError::Io {
            path: path.to_path_buf(),
            error,
        })?;
        World::from_json_str(&text).map_err(|e| WorldError::InFile {
            path: path.to_path_buf(),
            error: Box::new(e),
        })
    }

    /// JSON text of the world: indented, with short arrays (points, boxes) kept on one line.
    pub fn to_json_string(&self) -> String {
        let v = serde_json::to_value(self).expect("World serialises");
        let mut out = String::new();
        write_json(&v, 0, &mut out);
        out.push('\n');
        out
    }

    /// Write the world atomically: a temporary file in the same folder, then a rename, so a
    /// failure never leaves a half-written file.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), WorldError> {
        write_atomic(path.as_ref(), self.to_json_string().as_bytes())
    }

    /// Check every field: format tag, finite numbers, polygon shapes, unique ids and room names,
    /// known categories/attributes/room kinds, positive sizes, doorway room references.
    pub fn validate(&self) -> Result<(), WorldError> {
        if self.format != WORLD_FORMAT {
            return Err(invalid(
                "format",
                format!(
                    "unknown format version {:?}, expected {WORLD_FORMAT:?}",
                    self.format
                ),
            ));
        }
        let voc = Vocabulary::builtin();
        for (i, p) in self.obstacles.iter().enumerate() {
            check_polygon(&format!("obstacles[{i}]"), p, true)?;
        }
        let mut room_names = BTreeSet::new();
        for (i, r) in self.rooms.iter().enumerate() {
            if r.name.is_empty() || !room_names.insert(r.name.as_str()) {
                return Err(invalid(
                    format!("rooms[{i}].name"),
                    format!("empty or duplicate {:?}", r.name),
                ));
            }
            if !voc.room_kinds.contains(&r.kind) {
                return Err(invalid(
                    format!("rooms[{i}].kind"),
                    format!("unknown room kind {:?}", r.kind),
                ));
            }
            check_polygon(&format!("rooms[{i}].polygon"), &r.polygon, false)?;
        }
        for (i, d) in self.doorways.iter().enumerate() {
            for (k, &p) in d.segment.iter().enumerate() {
                check_point(&format!("doorways[{i}].segment[{k}]"), p)?;
            }
            if d.width_m() <= 0.0 {
                return Err(invalid(format!("doorways[{i}].segment"), "zero width"));
            }
            for (k, r) in d.rooms.iter().enumerate() {
                if !room_names.contains(r.as_str()) {
                    return Err(invalid(
                        format!("doorways[{i}].rooms[{k}]"),
                        format!("unknown room {r:?}"),
                    ));
                }
            }
        }
        let mut ids = BTreeSet::new();
        for (i, o) in self.objects.iter().enumerate() {
            let f = |s: &str| format!("objects[{i}].{s}");
            if !ids.insert(o.id) {
                return Err(invalid(f("id"), format!("duplicate id {}", o.id)));
            }
            let Some(cat) = voc.category(&o.category) else {
                return Err(invalid(
                    f("category"),
                    format!("unknown category {:?}", o.category),
                ));
            };
            let _ = cat;
            for (k, a) in o.attributes.iter().enumerate() {
                if voc.attribute_kind(a).is_none() {
                    return Err(invalid(
                        format!("objects[{i}].attributes[{k}]"),
                        format!("unknown attribute {a:?}"),
                    ));
                }
            }
            if !(o.position[0].is_finite() && o.position[1].is_finite()) {
                return Err(invalid(
                    f("position"),
                    if o.position.iter().any(|x| x.is_nan()) {
                        "NaN".to_string()
                    } else {
                        "not finite".to_string()
                    },
                ));
            }
            if !o.yaw_rad.is_finite() {
                return Err(invalid(f("yaw_rad"), "not finite"));
            }
            if !(o.size_m[0].is_finite()
                && o.size_m[1].is_finite()
                && o.size_m[0] > 0.0
                && o.size_m[1] > 0.0)
            {
                return Err(invalid(
                    f("size"),
                    format!("must be positive and finite, got {:?}", o.size_m),
                ));
            }
            if !o.room.is_empty() && !room_names.contains(o.room.as_str()) {
                return Err(invalid(f("room"), format!("unknown room {:?}", o.room)));
            }
        }
        Ok(())
    }

    /// Axis-aligned bounds of everything in the world `(min, max)`, metres; `None` when empty.
    pub fn bounds(&self) -> Option<(Point2<f64>, Point2<f64>)> {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        let mut add = |p: [f64; 2]| {
            lo = [lo[0].min(p[0]), lo[1].min(p[1])];
            hi = [hi[0].max(p[0]), hi[1].max(p[1])];
        };
        self.obstacles
            .iter()
            .flat_map(|p| &p.0)
            .for_each(|&p| add(p));
        self.rooms
            .iter()
            .flat_map(|r| &r.polygon.0)
            .for_each(|&p| add(p));
        for o in &self.objects {
            o.footprint().0.into_iter().for_each(&mut add);
        }
        (lo[0] <= hi[0]).then(|| (Point2::new(lo[0], lo[1]), Point2::new(hi[0], hi[1])))
    }

    /// The object with id `id`.
    pub fn object(&self, id: u32) -> Option<&WorldObject> {
        self.objects.iter().find(|o| o.id == id)
    }

    /// The room containing `p` (the first one, if rooms overlap).
    pub fn room_at(&self, p: Point2<f64>) -> Option<&Room> {
        self.rooms.iter().find(|r| r.polygon.contains(p))
    }

    /// Distinct categories with their object counts, sorted by name.
    pub fn category_counts(&self) -> std::collections::BTreeMap<String, usize> {
        let mut m = std::collections::BTreeMap::new();
        for o in &self.objects {
            *m.entry(o.category.clone()).or_insert(0) += 1;
        }
        m
    }

    /// Footprint direction of an object's x axis (unit vector).
    pub fn heading(yaw_rad: f64) -> Vector2<f64> {
        Vector2::new(yaw_rad.cos(), yaw_rad.sin())
    }
}

/// Write `bytes` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WorldError> {
    use std::io::Write as _;
    write_file_atomic(path, |w| w.write_all(bytes)).map_err(|error| WorldError::Io {
        path: path.to_path_buf(),
        error,
    })
}

/// Temporary files made by [`write_file_atomic`] in this process, for unique names.
static ATOMIC_TMP_COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Write a file atomically, the one implementation the workspace shares: `write` fills a
/// temporary file in the same folder (`.NAME.tmp-PID-N`, buffered), which is flushed, synced to
/// disk and renamed over `path`, so a reader (or a resumed run after a kill) sees the old file
/// or the new one, never half of one. On error the temporary file is removed and `path` is
/// untouched.
pub fn write_file_atomic(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let file_name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other("not a file path"))?;
    let n = ATOMIC_TMP_COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(
        ".{}.tmp-{}-{n}",
        file_name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        write(&mut w)?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Short values stay on one line; longer arrays/objects are expanded with one-space indents.
fn write_json(v: &serde_json::Value, indent: usize, out: &mut String) {
    use serde_json::Value;
    const INLINE_MAX: usize = 100;
    let compact = compact_sorted(v);
    if compact.len() + indent <= INLINE_MAX || !matches!(v, Value::Array(_) | Value::Object(_)) {
        out.push_str(&compact);
        return;
    }
    let pad = " ".repeat(indent + 1);
    match v {
        Value::Array(items) => {
            out.push_str("[\n");
            for (i, x) in items.iter().enumerate() {
                out.push_str(&pad);
                write_json(x, indent + 1, out);
                out.push_str(if i + 1 < items.len() { ",\n" } else { "\n" });
            }
            out.push_str(&" ".repeat(indent));
            out.push(']');
        }
        Value::Object(map) => {
            out.push_str("{\n");
            // Keys sorted here, whatever map type serde_json was built with.
            let mut entries: Vec<_> = map.iter().collect();
            entries.sort_by(|a, b| a.0.cmp(b.0));
            let len = entries.len();
            for (i, (k, x)) in entries.into_iter().enumerate() {
                out.push_str(&pad);
                out.push_str(&Value::String(k.clone()).to_string());
                out.push_str(": ");
                write_json(x, indent + 1, out);
                out.push_str(if i + 1 < len { ",\n" } else { "\n" });
            }
            out.push_str(&" ".repeat(indent));
            out.push('}');
        }
        _ => unreachable!(),
    }
}

fn compact_sorted(v: &serde_json::Value) -> String {
    use serde_json::Value;
    match v {
        Value::Array(items) => {
            let parts: Vec<String> = items.iter().map(compact_sorted).collect();
            format!("[{}]", parts.join(","))
        }
        Value::Object(map) => {
            let mut entries: Vec<_> = map.iter().collect();
            entries.sort_by(|a, b| a.0.cmp(b.0));
            let parts: Vec<String> = entries
                .into_iter()
                .map(|(k, x)| format!("{}:{}", Value::String(k.clone()), compact_sorted(x)))
                .collect();
            format!("{{{}}}", parts.join(","))
        }
        other => other.to_string(),
    }
}
