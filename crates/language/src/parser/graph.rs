//! Graph building: analysed clauses → waypoints, transitions, landmarks and relations (the
//! pipeline's step 4, [`super`]), landmark nouns grounded to the detector's labels.

use super::ParseOutput;
use super::ParserConfig;
use super::analysis::{Clause, Mention, Sub, Turn};
use super::noun_phrase::Np;
use super::prepositions::Prep;
use super::verbs::Verb;
use super::words::{Side, is_door_like};
use crate::embeddings::TextEmbeddings;
use crate::grounding::{Grounding, ground};
use crate::lexicon::NounKind;
use crate::spec::{ActionKind, InferredGraph, LandmarkSpec, Relation, RelationKind, Transition};

pub(super) struct Builder<'a> {
    cfg: &'a ParserConfig,
    labels: &'a [String],
    emb: &'a TextEmbeddings,
    graph: InferredGraph,
    pub(super) warnings: Vec<String>,
    last_landmark: Option<String>,
}

impl<'a> Builder<'a> {
    pub(super) fn new(
        cfg: &'a ParserConfig,
        labels: &'a [String],
        emb: &'a TextEmbeddings,
    ) -> Self {
        Self {
            cfg,
            labels,
            emb,
            graph: InferredGraph {
                waypoints: vec!["w0".into()],
                ..Default::default()
            },
            warnings: Vec::new(),
            last_landmark: None,
        }
    }

    fn last_wp(&self) -> String {
        self.graph
            .waypoints
            .last()
            .cloned()
            .unwrap_or_else(|| "w0".into())
    }

    fn new_waypoint(&mut self, action: ActionKind) -> String {
        let from = self.last_wp();
        let id = format!("w{}", self.graph.waypoints.len());
        self.graph.waypoints.push(id.clone());
        self.graph.transitions.push(Transition {
            from,
            to: id.clone(),
            action,
        });
        id
    }

    fn incoming(&self, wp: &str) -> Option<ActionKind> {
        self.graph
            .transitions
            .iter()
            .find(|t| t.to == wp)
            .map(|t| t.action)
    }

    fn has_relations(&self, wp: &str) -> bool {
        self.graph.relations.iter().any(|r| r.waypoint == wp)
    }

    /// The last waypoint, if a condition or stop may attach to it: not the start, not reached
    /// by a turn, and with no relation yet.
    fn attach_target(&self) -> Option<String> {
        let wp = self.last_wp();
        if wp == "w0"
            || self.incoming(&wp).is_some_and(ActionKind::is_turn)
            || self.has_relations(&wp)
        {
            return None;
        }
        Some(wp)
    }

    fn is_landmark(&self, np: &Np) -> bool {
        np.pronoun && self.last_landmark.is_some()
            || !np.pronoun
                && !np.category.is_empty()
                && (np.kind == NounKind::Landmark
                    || np.kind == NounKind::Region && self.cfg.regions_as_landmarks)
    }

    fn landmark_id(&mut self, np: &Np) -> Option<String> {
        if np.pronoun {
            return self.last_landmark.clone();
        }
        if !self.is_landmark(np) {
            return None;
        }
        // Reuse the most recent landmark with the same phrase and ordinal when it is already
        // related to the current waypoint ("walk to the table and stop at the table"); otherwise
        // a repeated phrase is a new landmark ("with the painting on your left, walk to the painting").
        if let Some(last) = &self.last_landmark {
            let wp = self.last_wp();
            if let Some(l) = self.graph.landmark(last) {
                let related = self.graph.relations_of(&wp).any(|r| r.landmark == *last);
                if related && l.phrase == np.phrase && l.ordinal == np.ordinal {
                    return Some(last.clone());
                }
            }
        }
        let id = format!("l{}", self.graph.landmarks.len());
        let category = self.ground(&np.category);
        self.graph.landmarks.push(LandmarkSpec {
            id: id.clone(),
            phrase: np.phrase.clone(),
            category,
            attributes: np.attributes.clone(),
            ordinal: np.ordinal,
        });
        self.last_landmark = Some(id.clone());
        Some(id)
    }

    /// The detector label a landmark noun stands for (or the noun), with a warning saying how.
    fn ground(&mut self, noun: &str) -> String {
        if !self.cfg.grounding.enabled {
            return noun.to_string();
        }
        let g = ground(noun, &self.cfg.grounding, self.labels, self.emb);
        match &g {
            Grounding::Label | Grounding::Written { .. } => {}
            Grounding::Nearest {
                label,
                similarity,
                margin,
                via_head,
            } => self.warnings.push(format!(
                "\"{noun}\" grounded to \"{label}\" (cosine {similarity:.2}, lead {margin:.2}{})",
                if *via_head { ", by its head word" } else { "" }
            )),
            Grounding::SameHead { label } => self.warnings.push(format!(
                "\"{noun}\" grounded to \"{label}\" (the only label with its head word)"
            )),
            Grounding::Kept { nearest } => self.warnings.push(match nearest {
                Some((l, s, m)) => format!(
                    "\"{noun}\" not grounded: nearest label \"{l}\" (cosine {s:.2}, lead {m:.2}) below the threshold"
                ),
                None => format!("\"{noun}\" not grounded: no encoder vector"),
            }),
        }
        g.category(noun).to_string()
    }

    fn relate(&mut self, wp: &str, m: &Mention, relation: RelationKind) {
        let Some(l) = self.landmark_id(&m.np) else {
            return;
        };
        let (relation, other) = if relation == RelationKind::Between {
            match m.other.as_ref().and_then(|o| self.landmark_id(o)) {
                Some(o) if o != l => (RelationKind::Between, Some(o)),
                _ => (RelationKind::Near, None),
            }
        } else {
            (relation, None)
        };
        self.last_landmark = Some(l.clone());
        let r = Relation {
            waypoint: wp.to_string(),
            landmark: l,
            relation,
            other,
        };
        if !self.graph.relations.contains(&r) {
            self.graph.relations.push(r);
        }
    }

    fn landmark_mentions<'c>(&self, c: &'c Clause) -> Vec<&'c Mention> {
        c.mentions
            .iter()
            .filter(|m| self.is_landmark(&m.np))
            .collect()
    }

    pub(super) fn clause(&mut self, c: &Clause) {
        match c.sub {
            Sub::None => self.main_clause(c),
            Sub::Until => {
                let lms = self.landmark_mentions(c);
                if lms.is_empty() {
                    return;
                }
                let wp = self
                    .attach_target()
                    .unwrap_or_else(|| self.new_waypoint(ActionKind::Forward));
                for m in lms {
                    let rel = relation_for(m, default_relation(c.verb));
                    self.relate(&wp, m, rel);
                }
            }
            Sub::When | Sub::After | Sub::Before => {
                let lms = self.landmark_mentions(c);
                if lms.is_empty() {
                    // "once you enter the kitchen": an entry with no object
                    if matches!(c.verb, Some(Verb::Enter) | Some(Verb::Exit)) {
                        self.new_waypoint(ActionKind::GoThrough);
                    }
                    return;
                }
                let (action, default) = match (c.sub, c.verb) {
                    (Sub::After, Some(Verb::Reach)) => (ActionKind::GoTo, RelationKind::At),
                    (Sub::After, _) | (_, Some(Verb::Pass)) => {
                        (ActionKind::Pass, RelationKind::Past)
                    }
                    (Sub::Before, _) => (ActionKind::Forward, RelationKind::InFrontOf),
                    (_, Some(Verb::See)) => (ActionKind::Forward, RelationKind::InFrontOf),
                    (_, Some(Verb::Enter) | Some(Verb::Exit)) => {
                        (ActionKind::GoThrough, RelationKind::At)
                    }
                    _ => (ActionKind::GoTo, RelationKind::At),
                };
                let wp = self
                    .attach_target()
                    .unwrap_or_else(|| self.new_waypoint(action));
                for m in lms {
                    let rel = relation_for(m, default);
                    self.relate(&wp, m, rel);
                }
            }
        }
    }

    fn main_clause(&mut self, c: &Clause) {
        let lms = self.landmark_mentions(c);
        let verb = c.verb;
        match verb {
            Some(Verb::Stop) | Some(Verb::Task) => {
                if lms.is_empty() {
                    return;
                }
                let wp = self
                    .stop_target(&lms)
                    .unwrap_or_else(|| self.new_waypoint(ActionKind::GoTo));
                for m in lms {
                    self.relate(&wp, m, relation_for(m, RelationKind::At));
                }
            }
            // "With the fireplace behind you, …", "Facing the TV, …", "the mirror will be on your
            // right": a description of where the robot already is
            None if !c.mentions.is_empty()
                && c.turn.is_none()
                && !c.forward
                && c.mentions.iter().all(|m| {
                    matches!(m.prep, Prep::With | Prep::Facing) || m.side.is_some() || m.behind
                }) =>
            {
                let wp = self.last_wp();
                for m in lms {
                    self.relate(&wp, m, relation_for(m, RelationKind::Near));
                }
            }
            Some(Verb::See) => {
                let wp = self.last_wp();
                for m in lms {
                    self.relate(&wp, m, relation_for(m, RelationKind::InFrontOf));
                }
            }
            Some(Verb::Turn) | None if c.turn.is_some() => self.turn_clause(c, &lms),
            None if lms.is_empty() => {
                if c.forward {
                    self.new_waypoint(ActionKind::Forward);
                }
                // any other verbless, landmark-less clause ("to the end of the hall") adds nothing
            }
            _ => {
                if c.turn.is_some() && c.verb != Some(Verb::Pass) {
                    self.turn_only(c);
                }
                if c.back && self.incoming(&self.last_wp()) != Some(ActionKind::TurnAround) {
                    self.new_waypoint(ActionKind::TurnAround);
                }
                self.motion(c, &lms);
            }
        }
    }

    fn stop_target(&self, lms: &[&Mention]) -> Option<String> {
        let wp = self.last_wp();
        if wp == "w0" || self.incoming(&wp).is_some_and(ActionKind::is_turn) {
            return None;
        }
        if !self.has_relations(&wp) {
            return Some(wp);
        }
        // attach to a waypoint already related to the same landmark ("… to the table, and stop at it")
        let same = lms.iter().any(|m| {
            m.np.pronoun
                || self.graph.relations_of(&wp).any(|r| {
                    self.graph
                        .landmark(&r.landmark)
                        .is_some_and(|l| l.phrase == m.np.phrase && l.ordinal == m.np.ordinal)
                })
        });
        same.then_some(wp)
    }

    fn turn_only(&mut self, c: &Clause) -> String {
        let action = match c.turn {
            Some(Turn::Left) => ActionKind::TurnLeft,
            Some(Turn::Right) => ActionKind::TurnRight,
            _ => ActionKind::TurnAround,
        };
        self.new_waypoint(action)
    }

    fn turn_clause(&mut self, c: &Clause, lms: &[&Mention]) {
        // before the turn: "turn right at the sofa", "turn left at the bed between the lamp and
        // the desk" (a `between` after an anchor describes the same place)
        let anchored = lms
            .iter()
            .any(|m| matches!(m.prep, Prep::At | Prep::Near | Prep::On));
        let pre: Vec<&Mention> = lms
            .iter()
            .copied()
            .filter(|m| {
                matches!(m.prep, Prep::At | Prep::Near | Prep::On)
                    || anchored && m.prep == Prep::Between
            })
            .collect();
        if !pre.is_empty() {
            let wp = self
                .attach_target()
                .unwrap_or_else(|| self.new_waypoint(ActionKind::Forward));
            for m in &pre {
                let rel = match m.prep {
                    Prep::At => RelationKind::At,
                    Prep::Between => RelationKind::Between,
                    _ => RelationKind::Near,
                };
                self.relate(&wp, m, rel);
            }
        }
        let turn_wp = self.turn_only(c);
        // facing after the turn: "turn left towards the window", "with the sofa on your left"
        for m in lms.iter().filter(|m| {
            matches!(
                m.prep,
                Prep::Towards
                    | Prep::Facing
                    | Prep::To
                    | Prep::With
                    | Prep::InFrontOf
                    | Prep::Direct
            )
        }) {
            let rel = match (m.prep, m.side) {
                (_, Some(Side::Left)) => RelationKind::LeftOf,
                (_, Some(Side::Right)) => RelationKind::RightOf,
                (Prep::With, None) => RelationKind::Near,
                _ => RelationKind::InFrontOf,
            };
            self.relate(&turn_wp, m, rel);
        }
        // after the turn: through a door, past a sofa, down the hall, into a room
        let post: Vec<&Mention> = c
            .mentions
            .iter()
            .filter(|m| {
                matches!(
                    m.prep,
                    Prep::Through
                        | Prep::Into
                        | Prep::OutOf
                        | Prep::Past
                        | Prep::Around
                        | Prep::UpDown
                        | Prep::Along
                        | Prep::Across
                        | Prep::Beyond
                ) || m.prep == Prep::Between && !anchored
            })
            .collect();
        if let Some(first) = post.first() {
            let action = match first.prep {
                Prep::Through | Prep::Into | Prep::OutOf => ActionKind::GoThrough,
                Prep::Past | Prep::Around => ActionKind::Pass,
                _ => ActionKind::Forward,
            };
            let wp = self.new_waypoint(action);
            for m in post {
                if self.is_landmark(&m.np) {
                    self.relate(&wp, m, relation_for(m, RelationKind::At));
                }
            }
        } else if c.forward {
            self.new_waypoint(ActionKind::Forward);
        }
    }

    fn motion(&mut self, c: &Clause, lms: &[&Mention]) {
        let door_through = c.mentions.iter().any(|m| {
            matches!(m.prep, Prep::Through) && m.np.kind != NounKind::Region
                || matches!(m.prep, Prep::Into | Prep::OutOf | Prep::Direct)
                    && (is_door_like(&m.np.category)
                        || m.np.kind == NounKind::Region && m.prep != Prep::Direct)
        });
        let action = if matches!(c.verb, Some(Verb::Enter) | Some(Verb::Exit)) || door_through {
            ActionKind::GoThrough
        } else if c.verb == Some(Verb::Pass)
            || c.mentions
                .iter()
                .any(|m| matches!(m.prep, Prep::Past | Prep::Around))
        {
            ActionKind::Pass
        } else if c.forward {
            ActionKind::Forward
        } else if lms.iter().any(|m| {
            matches!(
                m.prep,
                Prep::To
                    | Prep::Towards
                    | Prep::At
                    | Prep::Direct
                    | Prep::Near
                    | Prep::InFrontOf
                    | Prep::Between
            )
        }) {
            ActionKind::GoTo
        } else {
            ActionKind::Forward
        };
        let wp = self.new_waypoint(action);
        let default = match c.verb {
            Some(Verb::Pass) => RelationKind::Past,
            _ => RelationKind::At,
        };
        for m in lms {
            self.relate(&wp, m, relation_for(m, default));
        }
    }

    pub(super) fn finish(mut self) -> ParseOutput {
        if self.graph.landmarks.is_empty() {
            self.warnings.push("no landmark recognised".into());
        }
        if self.graph.transitions.is_empty() {
            self.warnings.push("no action recognised".into());
        }
        debug_assert_eq!(
            self.graph.validate(),
            Ok(()),
            "parser produced an invalid graph"
        );
        ParseOutput {
            graph: self.graph,
            warnings: self.warnings,
        }
    }
}

fn default_relation(verb: Option<Verb>) -> RelationKind {
    match verb {
        Some(Verb::See) => RelationKind::InFrontOf,
        Some(Verb::Pass) => RelationKind::Past,
        _ => RelationKind::At,
    }
}

/// The relation a mention implies, `default` for a direct object.
fn relation_for(m: &Mention, default: RelationKind) -> RelationKind {
    let base = match m.prep {
        Prep::Direct => default,
        Prep::To
        | Prep::At
        | Prep::Through
        | Prep::Into
        | Prep::OutOf
        | Prep::UpDown
        | Prep::On => RelationKind::At,
        Prep::Towards | Prep::Facing | Prep::InFrontOf => RelationKind::InFrontOf,
        Prep::Near | Prep::Behind | Prep::Along | Prep::Across | Prep::Beyond => RelationKind::Near,
        Prep::Past | Prep::Around => RelationKind::Past,
        Prep::Between => RelationKind::Between,
        Prep::With => RelationKind::Near,
    };
    if m.behind {
        return RelationKind::Behind;
    }
    match (base, m.side) {
        (RelationKind::Near | RelationKind::InFrontOf, Some(Side::Left)) => RelationKind::LeftOf,
        (RelationKind::Near | RelationKind::InFrontOf, Some(Side::Right)) => RelationKind::RightOf,
        _ => base,
    }
}
