//! The inferred-graph spec: the four lists that both the offline parser and an LLM produce.
//!
//! JSON shape (documented in the crate README as a JSON schema):
//! ```json
//! {
//!   "waypoints":   ["w0", "w1", "w2"],
//!   "landmarks":   [{"id": "l0", "phrase": "blue chair", "category": "chair", "attributes": ["blue"]}],
//!   "transitions": [{"from": "w0", "to": "w1", "action": "forward"}],
//!   "relations":   [{"waypoint": "w1", "landmark": "l0", "relation": "at"}]
//! }
//! ```
//! `w0` is always the start waypoint (tied to the robot's start pose by the agent); the last
//! waypoint is where the robot must stop.

use serde::{Deserialize, Serialize};

/// A language-inferred graph, as the four lists of the paper (waypoints, landmarks,
/// waypoint-to-waypoint transition actions, waypoint-to-landmark spatial relations).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InferredGraph {
    /// Ordered waypoint ids; the first is the start, the last is the stop waypoint.
    pub waypoints: Vec<String>,
    /// Landmarks named by the instruction.
    pub landmarks: Vec<LandmarkSpec>,
    /// Transitions between consecutive waypoints, from action verbs.
    pub transitions: Vec<Transition>,
    /// Spatial relations between a waypoint and a landmark.
    pub relations: Vec<Relation>,
}

/// A landmark mentioned in the instruction (an inferred landmark node, in R²).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LandmarkSpec {
    /// Unique id within the graph (`"l0"`, `"l1"`, ...).
    pub id: String,
    /// The noun phrase as written, normalised to lower case (`"blue chair"`).
    pub phrase: String,
    /// Singular, lower-case head noun phrase (`"chair"`, `"coffee table"`).
    pub category: String,
    /// Colour / material / size words (`["blue"]`).
    #[serde(default)]
    pub attributes: Vec<String>,
    /// Ordinal when the instruction says "the second door" (1-based), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ordinal: Option<u32>,
}

/// A waypoint-to-waypoint transition, from an action verb.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Transition {
    /// Waypoint id the transition starts from.
    pub from: String,
    /// Waypoint id the transition ends at.
    pub to: String,
    /// The action.
    pub action: ActionKind,
}

/// A waypoint-to-landmark spatial relation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Relation {
    /// Waypoint id.
    pub waypoint: String,
    /// Landmark id.
    pub landmark: String,
    /// The relation, read as "the waypoint is <relation> the landmark"
    /// (e.g. `left_of`: the landmark is on the robot's left at the waypoint).
    pub relation: RelationKind,
    /// Second landmark id, for `between` only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub other: Option<String>,
}

/// Closed vocabulary of transition actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionKind {
    /// Move straight ahead (x > 0, y = 0, θ = 0).
    Forward,
    /// Turn left (θ = +90°), little translation.
    TurnLeft,
    /// Turn right (θ = −90°), little translation.
    TurnRight,
    /// Turn around (θ = 180°).
    TurnAround,
    /// Go through a door / doorway / opening.
    GoThrough,
    /// Go past something.
    Pass,
    /// Go to a named thing with no direction given (broad prior).
    GoTo,
}

/// Closed vocabulary of waypoint-landmark relations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RelationKind {
    /// The waypoint is at the landmark (small offset).
    At,
    /// The waypoint is near the landmark (larger offset).
    Near,
    /// The landmark is on the robot's left at the waypoint.
    LeftOf,
    /// The landmark is on the robot's right at the waypoint.
    RightOf,
    /// The waypoint is in front of the landmark (the landmark is ahead of the robot).
    InFrontOf,
    /// The landmark is behind the robot at the waypoint.
    Behind,
    /// The robot has passed the landmark at the waypoint.
    Past,
    /// The waypoint is between the landmark and `other`.
    Between,
}

/// Why an inferred graph is invalid: the first offending field, as a JSON path
/// (`transitions[2].to`), and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SpecError {
    /// The text is not JSON of the spec's shape (serde's message, with line and column).
    #[error("not an inferred graph: {0}")]
    Json(String),
    /// A field holds a value the spec forbids.
    #[error("{field}: {reason}")]
    Field {
        /// JSON path of the field, e.g. `transitions[2].to`.
        field: String,
        /// What is wrong, e.g. `unknown waypoint "w9"`.
        reason: String,
    },
}

/// An [`InferredGraph`] that passed [`InferredGraph::validate`], with its names resolved to
/// list indices: what the estimator consumes, so that the graph is checked once, by one rule,
/// at the language → estimator boundary. Made by [`InferredGraph::into_valid`] or `TryFrom`;
/// reads as the graph it wraps (`Deref`).
#[derive(Debug, Clone, PartialEq)]
pub struct ValidGraph {
    graph: InferredGraph,
    transitions: Vec<IndexedTransition>,
    relations: Vec<IndexedRelation>,
}

/// A transition of a [`ValidGraph`]: waypoint indices, `to == from + 1`, at most one per `from`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IndexedTransition {
    /// Index of the source waypoint in the waypoint order.
    pub from: usize,
    /// Index of the target waypoint (`from + 1`).
    pub to: usize,
    /// The action between them.
    pub action: ActionKind,
}

/// A relation of a [`ValidGraph`]: waypoint and landmark indices (into the graph's lists).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IndexedRelation {
    /// Index of the waypoint.
    pub waypoint: usize,
    /// Index of the landmark.
    pub landmark: usize,
    /// The relation.
    pub relation: RelationKind,
    /// Index of the second landmark: `Some` exactly for `between`.
    pub other: Option<usize>,
}

impl ValidGraph {
    /// The graph.
    pub fn graph(&self) -> &InferredGraph {
        &self.graph
    }

    /// The graph, unwrapped.
    pub fn into_graph(self) -> InferredGraph {
        self.graph
    }

    /// The transitions, in list order.
    pub fn indexed_transitions(&self) -> &[IndexedTransition] {
        &self.transitions
    }

    /// The relations, in list order.
    pub fn indexed_relations(&self) -> &[IndexedRelation] {
        &self.relations
    }
}

impl std::ops::Deref for ValidGraph {
    type Target = InferredGraph;
    fn deref(&self) -> &InferredGraph {
        &self.graph
    }
}

impl TryFrom<InferredGraph> for ValidGraph {
    type Error = SpecError;
    fn try_from(graph: InferredGraph) -> Result<ValidGraph, SpecError> {
        graph.into_valid()
    }
}

fn field_err(field: impl Into<String>, reason: impl Into<String>) -> SpecError {
    SpecError::Field {
        field: field.into(),
        reason: reason.into(),
    }
}

impl ActionKind {
    /// Every action, in declaration order.
    pub const ALL: [ActionKind; 7] = [
        ActionKind::Forward,
        ActionKind::TurnLeft,
        ActionKind::TurnRight,
        ActionKind::TurnAround,
        ActionKind::GoThrough,
        ActionKind::Pass,
        ActionKind::GoTo,
    ];

    /// The snake_case name used in JSON and in the factor table (`"turn_left"`).
    pub fn as_str(self) -> &'static str {
        match self {
            ActionKind::Forward => "forward",
            ActionKind::TurnLeft => "turn_left",
            ActionKind::TurnRight => "turn_right",
            ActionKind::TurnAround => "turn_around",
            ActionKind::GoThrough => "go_through",
            ActionKind::Pass => "pass",
            ActionKind::GoTo => "go_to",
        }
    }

    /// Whether this action is a turn in place (`turn_left`, `turn_right`, `turn_around`).
    pub fn is_turn(self) -> bool {
        matches!(
            self,
            ActionKind::TurnLeft | ActionKind::TurnRight | ActionKind::TurnAround
        )
    }
}

impl RelationKind {
    /// Every relation, in declaration order.
    pub const ALL: [RelationKind; 8] = [
        RelationKind::At,
        RelationKind::Near,
        RelationKind::LeftOf,
        RelationKind::RightOf,
        RelationKind::InFrontOf,
        RelationKind::Behind,
        RelationKind::Past,
        RelationKind::Between,
    ];

    /// The snake_case name used in JSON and in the factor table (`"left_of"`).
    pub fn as_str(self) -> &'static str {
        match self {
            RelationKind::At => "at",
            RelationKind::Near => "near",
            RelationKind::LeftOf => "left_of",
            RelationKind::RightOf => "right_of",
            RelationKind::InFrontOf => "in_front_of",
            RelationKind::Behind => "behind",
            RelationKind::Past => "past",
            RelationKind::Between => "between",
        }
    }
}

impl std::fmt::Display for ActionKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::fmt::Display for RelationKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl InferredGraph {
    /// Parse a graph from JSON text and [`validate`](Self::validate) it.
    ///
    /// ```
    /// # use nlslam_language::InferredGraph;
    /// let err = InferredGraph::from_json_str(
    ///     r#"{"waypoints":["w0","w1"],"landmarks":[],
    ///         "transitions":[{"from":"w0","to":"w9","action":"forward"}],"relations":[]}"#,
    /// ).unwrap_err();
    /// assert_eq!(err.to_string(), r#"transitions[0].to: unknown waypoint "w9""#);
    /// ```
    pub fn from_json_str(text: &str) -> Result<Self, SpecError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| SpecError::Json(e.to_string()))?;
        let graph = Self::from_json_value(&value)?;
        graph.validate()?;
        Ok(graph)
    }

    /// Convert a JSON value, naming the offending field on a shape error
    /// (`landmarks[1]: missing field `category``); does not [`validate`](Self::validate).
    pub fn from_json_value(value: &serde_json::Value) -> Result<Self, SpecError> {
        let obj = value.as_object().ok_or_else(|| {
            SpecError::Json(
                "expected a JSON object with keys waypoints, landmarks, transitions, relations"
                    .into(),
            )
        })?;
        const KEYS: [&str; 4] = ["waypoints", "landmarks", "transitions", "relations"];
        if let Some(k) = obj.keys().find(|k| !KEYS.contains(&k.as_str())) {
            return Err(field_err(
                k.clone(),
                "unknown field (expected waypoints, landmarks, transitions, relations)",
            ));
        }
        fn list<T: serde::de::DeserializeOwned>(
            obj: &serde_json::Map<String, serde_json::Value>,
            key: &str,
        ) -> Result<Vec<T>, SpecError> {
            let v = obj
                .get(key)
                .ok_or_else(|| field_err(key, "missing field"))?;
            let arr = v
                .as_array()
                .ok_or_else(|| field_err(key, format!("expected a list, got {v}")))?;
            arr.iter()
                .enumerate()
                .map(|(i, e)| {
                    serde_json::from_value(e.clone())
                        .map_err(|err| field_err(format!("{key}[{i}]"), err.to_string()))
                })
                .collect()
        }
        Ok(InferredGraph {
            waypoints: list(obj, "waypoints")?,
            landmarks: list(obj, "landmarks")?,
            transitions: list(obj, "transitions")?,
            relations: list(obj, "relations")?,
        })
    }

    /// The graph as compact JSON (one line), keys `waypoints`, `landmarks`, `transitions`,
    /// `relations`.
    pub fn to_json_string(&self) -> String {
        // Serialising plain strings, enums and vectors cannot fail.
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Check the spec's invariants and report the first offending field:
    /// ids are non-empty and unique; at least one waypoint if anything else is present;
    /// every transition joins known waypoints and `to` comes right after `from` in the
    /// waypoint order (one transition per consecutive pair at most); every relation names a
    /// known waypoint and landmark; `between` has a known `other` landmark different from
    /// `landmark`, and no other relation has one; landmark `category` and `phrase` are non-empty,
    /// lower case, and `category` has no leading/trailing space; ordinals are ≥ 1.
    pub fn validate(&self) -> Result<(), SpecError> {
        self.indexed().map(|_| ())
    }

    /// The graph checked by [`InferredGraph::validate`]'s rules, as the indexed
    /// [`ValidGraph`] the estimator consumes.
    pub fn into_valid(self) -> Result<ValidGraph, SpecError> {
        let (transitions, relations) = self.indexed()?;
        Ok(ValidGraph {
            graph: self,
            transitions,
            relations,
        })
    }

    /// The one implementation of the spec's rules ([`InferredGraph::validate`]): the first
    /// offending field, or the transitions and relations with their names resolved to indices.
    fn indexed(&self) -> Result<(Vec<IndexedTransition>, Vec<IndexedRelation>), SpecError> {
        let mut waypoint_index = std::collections::BTreeMap::new();
        for (i, w) in self.waypoints.iter().enumerate() {
            let field = format!("waypoints[{i}]");
            if w.trim().is_empty() {
                return Err(field_err(field, "empty waypoint id"));
            }
            if waypoint_index.insert(w.as_str(), i).is_some() {
                return Err(field_err(field, format!("duplicate waypoint id \"{w}\"")));
            }
        }
        if self.waypoints.is_empty()
            && !(self.landmarks.is_empty()
                && self.transitions.is_empty()
                && self.relations.is_empty())
        {
            return Err(field_err(
                "waypoints",
                "no waypoints but other lists are non-empty",
            ));
        }
        let mut landmark_ids = std::collections::BTreeMap::new();
        for (i, l) in self.landmarks.iter().enumerate() {
            let f = |name: &str| format!("landmarks[{i}].{name}");
            if l.id.trim().is_empty() {
                return Err(field_err(f("id"), "empty landmark id"));
            }
            if waypoint_index.contains_key(l.id.as_str()) {
                return Err(field_err(
                    f("id"),
                    format!("\"{}\" is also a waypoint id", l.id),
                ));
            }
            if landmark_ids.insert(l.id.as_str(), i).is_some() {
                return Err(field_err(
                    f("id"),
                    format!("duplicate landmark id \"{}\"", l.id),
                ));
            }
            for (name, value) in [("phrase", &l.phrase), ("category", &l.category)] {
                if value.trim().is_empty() {
                    return Err(field_err(f(name), "empty"));
                }
                if value.trim() != value {
                    return Err(field_err(
                        f(name),
                        format!("leading or trailing space in \"{value}\""),
                    ));
                }
                if value.chars().any(|c| c.is_uppercase()) {
                    return Err(field_err(f(name), format!("not lower case: \"{value}\"")));
                }
            }
            for (k, a) in l.attributes.iter().enumerate() {
                if a.trim().is_empty() || a.chars().any(|c| c.is_uppercase()) {
                    return Err(field_err(
                        format!("landmarks[{i}].attributes[{k}]"),
                        format!("attribute must be a non-empty lower-case word, got \"{a}\""),
                    ));
                }
            }
            if l.ordinal == Some(0) {
                return Err(field_err(f("ordinal"), "ordinals are 1-based, got 0"));
            }
        }
        let mut transitions = Vec::with_capacity(self.transitions.len());
        for (i, t) in self.transitions.iter().enumerate() {
            let from = waypoint_index
                .get(t.from.as_str())
                .copied()
                .ok_or_else(|| {
                    field_err(
                        format!("transitions[{i}].from"),
                        format!("unknown waypoint \"{}\"", t.from),
                    )
                })?;
            let to = waypoint_index.get(t.to.as_str()).copied().ok_or_else(|| {
                field_err(
                    format!("transitions[{i}].to"),
                    format!("unknown waypoint \"{}\"", t.to),
                )
            })?;
            if to != from + 1 {
                return Err(field_err(
                    format!("transitions[{i}].to"),
                    format!(
                        "\"{}\" does not follow \"{}\" in the waypoint order",
                        t.to, t.from
                    ),
                ));
            }
            if self.transitions[..i].iter().any(|p| p.from == t.from) {
                return Err(field_err(
                    format!("transitions[{i}].from"),
                    format!("second transition out of \"{}\"", t.from),
                ));
            }
            transitions.push(IndexedTransition {
                from,
                to,
                action: t.action,
            });
        }
        let mut relations = Vec::with_capacity(self.relations.len());
        for (i, r) in self.relations.iter().enumerate() {
            let Some(&waypoint) = waypoint_index.get(r.waypoint.as_str()) else {
                return Err(field_err(
                    format!("relations[{i}].waypoint"),
                    format!("unknown waypoint \"{}\"", r.waypoint),
                ));
            };
            let Some(&landmark) = landmark_ids.get(r.landmark.as_str()) else {
                return Err(field_err(
                    format!("relations[{i}].landmark"),
                    format!("unknown landmark \"{}\"", r.landmark),
                ));
            };
            let other = match (&r.other, r.relation) {
                (None, RelationKind::Between) => {
                    return Err(field_err(
                        format!("relations[{i}].other"),
                        "`between` needs a second landmark",
                    ));
                }
                (Some(o), RelationKind::Between) => {
                    let Some(&other) = landmark_ids.get(o.as_str()) else {
                        return Err(field_err(
                            format!("relations[{i}].other"),
                            format!("unknown landmark \"{o}\""),
                        ));
                    };
                    if *o == r.landmark {
                        return Err(field_err(
                            format!("relations[{i}].other"),
                            format!("same landmark as `landmark` (\"{o}\")"),
                        ));
                    }
                    Some(other)
                }
                (Some(_), rel) => {
                    return Err(field_err(
                        format!("relations[{i}].other"),
                        format!("only `between` takes a second landmark, not `{rel}`"),
                    ));
                }
                (None, _) => None,
            };
            relations.push(IndexedRelation {
                waypoint,
                landmark,
                relation: r.relation,
                other,
            });
        }
        Ok((transitions, relations))
    }

    /// The landmark with this id, if any.
    pub fn landmark(&self, id: &str) -> Option<&LandmarkSpec> {
        self.landmarks.iter().find(|l| l.id == id)
    }

    /// Index of a waypoint id in the waypoint order, if present.
    pub fn waypoint_index(&self, id: &str) -> Option<usize> {
        self.waypoints.iter().position(|w| w == id)
    }

    /// The relations attached to one waypoint, in list order.
    pub fn relations_of<'a>(
        &'a self,
        waypoint: &'a str,
    ) -> impl Iterator<Item = &'a Relation> + 'a {
        self.relations
            .iter()
            .filter(move |r| r.waypoint == waypoint)
    }

    /// The stop waypoint (the last), if any.
    pub fn stop_waypoint(&self) -> Option<&str> {
        self.waypoints.last().map(String::as_str)
    }

    /// Whether the graph is empty (no waypoints).
    pub fn is_empty(&self) -> bool {
        self.waypoints.is_empty()
    }
}

impl LandmarkSpec {
    /// The text used for similarity lookups: the attributes then the category
    /// (`"blue chair"`), whatever word order the instruction used.
    pub fn similarity_phrase(&self) -> String {
        let mut s = String::new();
        for a in &self.attributes {
            s.push_str(a);
            s.push(' ');
        }
        s.push_str(&self.category);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn piano() -> InferredGraph {
        InferredGraph::from_json_str(
            r#"{"waypoints":["w0","w1","w2"],
                "landmarks":[{"id":"l0","phrase":"piano","category":"piano","attributes":[]},
                             {"id":"l1","phrase":"red sofa","category":"sofa","attributes":["red"]}],
                "transitions":[{"from":"w0","to":"w1","action":"forward"},{"from":"w1","to":"w2","action":"turn_right"}],
                "relations":[{"waypoint":"w1","landmark":"l0","relation":"at"},
                             {"waypoint":"w2","landmark":"l0","relation":"between","other":"l1"}]}"#,
        )
        .unwrap()
    }

    fn err_of(edit: impl Fn(&mut serde_json::Value)) -> String {
        let mut v = serde_json::to_value(piano()).unwrap();
        edit(&mut v);
        InferredGraph::from_json_str(&v.to_string())
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn json_round_trip() {
        let g = piano();
        assert_eq!(
            InferredGraph::from_json_str(&g.to_json_string()).unwrap(),
            g
        );
        assert!(g.to_json_string().starts_with(r#"{"waypoints":"#));
    }

    #[test]
    fn first_offending_field_is_named() {
        use serde_json::json;
        assert_eq!(
            err_of(|v| v["transitions"][1]["to"] = json!("w9")),
            r#"transitions[1].to: unknown waypoint "w9""#
        );
        assert_eq!(
            err_of(|v| v["transitions"][1]["from"] = json!("w0")),
            r#"transitions[1].to: "w2" does not follow "w0" in the waypoint order"#
        );
        assert_eq!(
            err_of(|v| v["relations"][0]["landmark"] = json!("l7")),
            r#"relations[0].landmark: unknown landmark "l7""#
        );
        assert_eq!(
            err_of(|v| v["relations"][1]["other"] = json!("l0")),
            r#"relations[1].other: same landmark as `landmark` ("l0")"#
        );
        assert!(
            err_of(|v| v["relations"][0]["other"] = json!("l1"))
                .starts_with("relations[0].other: only `between`")
        );
        assert!(
            err_of(|v| v["relations"][1]
                .as_object_mut()
                .unwrap()
                .remove("other")
                .map(|_| ())
                .unwrap())
            .starts_with("relations[1].other")
        );
        assert_eq!(
            err_of(|v| v["waypoints"][2] = json!("w1")),
            r#"waypoints[2]: duplicate waypoint id "w1""#
        );
        assert_eq!(
            err_of(|v| v["landmarks"][1]["id"] = json!("l0")),
            r#"landmarks[1].id: duplicate landmark id "l0""#
        );
        assert_eq!(
            err_of(|v| v["landmarks"][0]["category"] = json!("Piano")),
            r#"landmarks[0].category: not lower case: "Piano""#
        );
        assert_eq!(
            err_of(|v| v["landmarks"][0]["category"] = json!("")),
            "landmarks[0].category: empty"
        );
        assert_eq!(
            err_of(|v| v["landmarks"][0]["ordinal"] = json!(0)),
            "landmarks[0].ordinal: ordinals are 1-based, got 0"
        );
        assert!(
            err_of(|v| v["transitions"][0]["action"] = json!("fly"))
                .starts_with("transitions[0]: unknown variant `fly`")
        );
        assert!(
            err_of(|v| v["relations"][0]["relation"] = json!("on"))
                .starts_with("relations[0]: unknown variant `on`")
        );
        assert!(err_of(|v| v["landmarks"] = json!(3)).starts_with("landmarks: expected a list"));
        assert!(
            err_of(|v| {
                v.as_object_mut().unwrap().remove("relations");
            })
            .starts_with("relations: missing field")
        );
        assert!(err_of(|v| v["extra"] = json!(1)).starts_with("extra: unknown field"));
        assert!(
            err_of(|v| v["landmarks"][0]
                .as_object_mut()
                .unwrap()
                .remove("phrase")
                .map(|_| ())
                .unwrap())
            .contains("landmarks[0]: missing field `phrase`")
        );
        assert!(
            InferredGraph::from_json_str("[1,2")
                .unwrap_err()
                .to_string()
                .starts_with("not an inferred graph")
        );
        assert!(InferredGraph::from_json_str("[]").is_err());
    }

    #[test]
    fn helpers() {
        let g = piano();
        assert_eq!(g.landmark("l1").unwrap().similarity_phrase(), "red sofa");
        assert_eq!(g.waypoint_index("w2"), Some(2));
        assert_eq!(g.relations_of("w1").count(), 1);
        assert_eq!(g.stop_waypoint(), Some("w2"));
        assert!(InferredGraph::default().validate().is_ok());
        assert_eq!(ActionKind::ALL.len(), 7);
        assert_eq!(
            serde_json::to_string(&RelationKind::InFrontOf).unwrap(),
            "\"in_front_of\""
        );
        for a in ActionKind::ALL {
            assert_eq!(serde_json::to_string(&a).unwrap(), format!("\"{a}\""));
        }
        for r in RelationKind::ALL {
            assert_eq!(serde_json::to_string(&r).unwrap(), format!("\"{r}\""));
        }
    }
}

#[cfg(test)]
mod schema_tests {
    use super::*;

    /// `data/inferred_graph.schema.json` lists exactly the actions and relations of the enums.
    #[test]
    fn schema_file_matches_the_enums() {
        let schema: serde_json::Value =
            serde_json::from_str(include_str!("../data/inferred_graph.schema.json")).unwrap();
        let names = |ptr: &str| -> Vec<String> {
            schema
                .pointer(ptr)
                .unwrap()
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_str().unwrap().to_string())
                .collect()
        };
        let actions: Vec<String> = ActionKind::ALL.iter().map(|a| a.to_string()).collect();
        let relations: Vec<String> = RelationKind::ALL.iter().map(|r| r.to_string()).collect();
        assert_eq!(
            names("/properties/transitions/items/properties/action/enum"),
            actions
        );
        assert_eq!(
            names("/properties/relations/items/properties/relation/enum"),
            relations
        );
    }
}
