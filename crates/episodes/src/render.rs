//! Rendering planned steps into English and into the matching gold language-inferred graph.
//!
//! Each [`Step`] adds exactly one waypoint (`w1`, `w2`, ...; `w0` is the start), one transition
//! into it and the relations of the landmarks it names, except a [`Clause::Stop`] without
//! motion, which only relates the last waypoint to the goal object. Landmarks get ids in order
//! of mention (`l0`, `l1`, ...).

use crate::reference::Reference;
use nlslam_language::{
    ActionKind, InferredGraph, LandmarkSpec, Relation, RelationKind, Transition,
};
use nlslam_seed::Rng;
use rand::RngExt;

/// What a forward run is anchored on.
#[derive(Debug, Clone, PartialEq)]
pub enum Forward {
    /// No landmark ("walk forward").
    Plain,
    /// To a landmark near the end of the run ("walk forward to the blue chair"), with the
    /// relation the waypoint has to it (`at` or `near`).
    To(Reference, RelationKind),
    /// Until a landmark ahead comes into view ("go forward until you see the piano").
    Until(Reference),
    /// With a landmark beside the waypoint (`true` = on the left).
    Side(Reference, bool),
    /// Past a landmark ("walk past the lamp").
    Past(Reference),
}

/// One clause of an instruction.
#[derive(Debug, Clone, PartialEq)]
pub enum Clause {
    /// Turn in place at the start (`TurnLeft`, `TurnRight` or `TurnAround`).
    Orient(ActionKind),
    /// A straight run.
    Forward(Forward),
    /// A turn, optionally at a landmark ("turn left at the sofa").
    Turn(ActionKind, Option<Reference>),
    /// Go through a door.
    Door(Reference),
    /// Stop at the goal object; `moving` when a final run leads there (a new waypoint), and the
    /// relation of the stop waypoint to the goal object (`at` or `near`).
    Stop {
        /// The goal object.
        goal: Reference,
        /// Whether the stop follows a run (adds a waypoint) or happens where the robot is.
        moving: bool,
        /// Relation of the stop waypoint to the goal object.
        relation: RelationKind,
    },
}

/// Further landmarks a clause names right after its main one, all related to the clause's
/// waypoint (the generator's `companion_prob`, `between_prob` and `past_group_max`).
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Companion {
    /// None: one landmark per clause (the train split).
    #[default]
    None,
    /// "stop at the table by the lamp": a landmark near the waypoint (relation `near`).
    By(Reference),
    /// "go through the door between the lamp and the shelf": the first on the waypoint's left,
    /// the second on its right (relation `between`, `other` = the second).
    Between(Reference, Reference),
    /// "walk past the sofa, the lamp and the plant": more landmarks passed before the waypoint
    /// (relation `past`), in passing order.
    Also(Vec<Reference>),
}

impl Companion {
    /// The references it names, in text order.
    pub fn references(&self) -> Vec<&Reference> {
        match self {
            Companion::None => vec![],
            Companion::By(r) => vec![r],
            Companion::Between(a, b) => vec![a, b],
            Companion::Also(v) => v.iter().collect(),
        }
    }

    /// The main phrase `phrase` followed by the companions' text ("table by the lamp").
    fn extend(&self, phrase: &str) -> String {
        match self {
            Companion::None => phrase.to_string(),
            Companion::By(r) => format!("{phrase} by the {}", r.phrase),
            Companion::Between(a, b) => {
                format!("{phrase} between the {} and the {}", a.phrase, b.phrase)
            }
            Companion::Also(v) => {
                let mut s = phrase.to_string();
                for (i, r) in v.iter().enumerate() {
                    s.push_str(if i + 1 == v.len() {
                        " and the "
                    } else {
                        ", the "
                    });
                    s.push_str(&r.phrase);
                }
                s
            }
        }
    }
}

/// A clause and the pose, world frame `[x_m, y_m, theta_rad]`, of the waypoint it ends at.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The clause.
    pub clause: Clause,
    /// Pose of the waypoint the clause ends at.
    pub pose: [f64; 3],
    /// Further landmarks named with the clause's main one.
    pub with: Companion,
}

impl Step {
    /// A step naming no companion.
    pub fn new(clause: Clause, pose: [f64; 3]) -> Step {
        Step {
            clause,
            pose,
            with: Companion::None,
        }
    }
}

/// The rendered instruction with its gold graph, waypoint poses and landmark objects.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// The English instruction.
    pub text: String,
    /// The gold graph.
    pub gold: InferredGraph,
    /// Pose of each gold waypoint.
    pub waypoint_poses: Vec<[f64; 3]>,
    /// World object of each gold landmark.
    pub landmark_objects: Vec<u32>,
}

fn pick<'a>(rng: &mut Rng, options: &[&'a str]) -> &'a str {
    options[rng.random_range(0..options.len())]
}

fn side_word(left: bool) -> &'static str {
    if left { "left" } else { "right" }
}

fn turn_text(rng: &mut Rng, action: ActionKind, at: Option<&str>, terse: bool) -> String {
    let d = match action {
        ActionKind::TurnLeft => "left",
        ActionKind::TurnRight => "right",
        _ => {
            return match at {
                None => "turn around".into(),
                Some(x) => format!("turn around at the {x}"),
            };
        }
    };
    let options: &[&str] = match (at, terse) {
        (None, false) => &["turn {d}", "make a {d}", "take a {d}", "turn to the {d}"],
        (None, true) => &["turn {d}"],
        (Some(_), false) => &[
            "turn {d} at the {x}",
            "make a {d} at the {x}",
            "at the {x}, turn {d}",
            "when you reach the {x}, turn {d}",
            "take a {d} at the {x}",
        ],
        (Some(_), true) => &["turn {d} at the {x}", "at the {x}, turn {d}"],
    };
    pick(rng, options)
        .replace("{d}", d)
        .replace("{x}", at.unwrap_or(""))
}

fn forward_text(rng: &mut Rng, f: &Forward, with: &Companion, terse: bool) -> String {
    match f {
        Forward::Plain => pick(
            rng,
            if terse {
                &["walk forward", "go straight", "head straight"]
            } else {
                &[
                    "walk forward",
                    "go straight",
                    "move forward",
                    "continue straight ahead",
                    "head straight",
                ]
            },
        )
        .into(),
        Forward::To(r, _) => pick(
            rng,
            if terse {
                &["go to the {x}", "head to the {x}", "walk to the {x}"]
            } else {
                &[
                    "walk forward to the {x}",
                    "go straight to the {x}",
                    "move towards the {x}",
                    "head to the {x}",
                    "proceed to the {x}",
                    "continue to the {x}",
                    "walk up to the {x}",
                    "go to the {x}",
                ]
            },
        )
        .replace("{x}", &with.extend(&r.phrase)),
        Forward::Until(r) => pick(
            rng,
            &[
                "go forward until you see the {x}",
                "walk straight until you see the {x}",
                "move forward until you see the {x}",
                "continue until you see the {x}",
            ],
        )
        .replace("{x}", &r.phrase),
        Forward::Side(r, left) => pick(
            rng,
            if terse {
                &[
                    "walk with the {x} on your {d}",
                    "continue with the {x} on your {d}",
                ]
            } else {
                &[
                    "walk forward with the {x} on your {d}",
                    "go straight keeping the {x} on your {d}",
                    "continue with the {x} on your {d}",
                    "move ahead with the {x} to your {d}",
                ]
            },
        )
        .replace("{x}", &r.phrase)
        .replace("{d}", side_word(*left)),
        Forward::Past(r) => pick(
            rng,
            if terse {
                &["pass the {x}"]
            } else {
                &[
                    "walk past the {x}",
                    "go past the {x}",
                    "pass the {x}",
                    "continue past the {x}",
                    "move past the {x}",
                ]
            },
        )
        .replace("{x}", &with.extend(&r.phrase)),
    }
}

/// The text of one step; `terse_prob` is the probability of its shortest templates (drawn only
/// when positive, so the default keeps the train split's draws).
fn clause_text(rng: &mut Rng, st: &Step, terse_prob: f64) -> String {
    let terse = terse_prob > 0.0 && rng.random::<f64>() < terse_prob;
    let with = &st.with;
    match &st.clause {
        Clause::Orient(a) => {
            let t = turn_text(rng, *a, None, terse);
            if rng.random::<f64>() < 0.3 && !terse {
                format!("first {t}")
            } else {
                t
            }
        }
        Clause::Forward(f) => forward_text(rng, f, with, terse),
        Clause::Turn(a, r) => {
            let x = r.as_ref().map(|r| with.extend(&r.phrase));
            turn_text(rng, *a, x.as_deref(), terse)
        }
        Clause::Door(r) => pick(
            rng,
            if terse {
                &["go through the {x}", "walk through the {x}"]
            } else {
                &[
                    "go through the {x}",
                    "walk through the {x}",
                    "pass through the {x}",
                    "head through the {x}",
                    "exit through the {x}",
                    "proceed through the {x}",
                ]
            },
        )
        .replace("{x}", &with.extend(&r.phrase)),
        Clause::Stop {
            goal,
            moving,
            relation,
        } => {
            let options: &[&str] = match (relation, moving, terse) {
                (RelationKind::Near, _, true) => &["stop near the {x}"],
                (RelationKind::Near, _, false) => &[
                    "stop next to the {x}",
                    "stop near the {x}",
                    "wait next to the {x}",
                ],
                (_, _, true) => &["stop at the {x}", "wait at the {x}"],
                // "stop by the chair by the rug" reads badly.
                (_, true, false) if matches!(with, Companion::By(_)) => &[
                    "stop at the {x}",
                    "walk to the {x} and stop",
                    "stop when you reach the {x}",
                    "go to the {x} and stop",
                    "wait at the {x}",
                ],
                (_, false, false) if matches!(with, Companion::By(_)) => {
                    &["stop at the {x}", "wait at the {x}"]
                }
                (_, true, false) => &[
                    "stop at the {x}",
                    "stop by the {x}",
                    "walk to the {x} and stop",
                    "stop when you reach the {x}",
                    "go to the {x} and stop",
                    "wait at the {x}",
                ],
                (_, false, false) => &["stop at the {x}", "stop by the {x}", "wait at the {x}"],
            };
            pick(rng, options).replace("{x}", &with.extend(&goal.phrase))
        }
    }
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().collect::<String>() + c.as_str(),
        None => String::new(),
    }
}

/// Render `steps` (in route order) into text and the gold graph, with the default templates.
pub fn render(steps: &[Step], start_pose: [f64; 3], rng: &mut Rng) -> Rendered {
    render_with(steps, start_pose, 0.0, rng)
}

/// [`render`], each clause taking its shortest templates with probability `terse_prob` (the
/// generator's `terse_prob`; 0 draws nothing and gives [`render`]'s text). With `terse_prob`
/// > 0, clauses are also joined by ", " or ". " (5 % ", then ", no " and ").
pub fn render_with(
    steps: &[Step],
    start_pose: [f64; 3],
    terse_prob: f64,
    rng: &mut Rng,
) -> Rendered {
    let mut g = InferredGraph {
        waypoints: vec!["w0".into()],
        ..Default::default()
    };
    let mut poses = vec![start_pose];
    let mut objects: Vec<u32> = Vec::new();
    let mut add_landmark = |g: &mut InferredGraph, r: &Reference| -> String {
        if let Some(i) = objects.iter().position(|&o| o == r.object_id) {
            return g.landmarks[i].id.clone();
        }
        let id = format!("l{}", g.landmarks.len());
        g.landmarks.push(LandmarkSpec {
            id: id.clone(),
            phrase: r.phrase.clone(),
            category: r.category.clone(),
            attributes: r.attributes.clone(),
            ordinal: None,
        });
        objects.push(r.object_id);
        id
    };
    let mut clauses: Vec<String> = Vec::new();
    for st in steps {
        clauses.push(clause_text(rng, st, terse_prob));
        let (action, rel): (Option<ActionKind>, Option<(&Reference, RelationKind)>) =
            match &st.clause {
                Clause::Orient(a) => (Some(*a), None),
                Clause::Forward(f) => match f {
                    Forward::Plain => (Some(ActionKind::Forward), None),
                    Forward::To(r, k) => (Some(ActionKind::Forward), Some((r, *k))),
                    Forward::Until(r) => (
                        Some(ActionKind::Forward),
                        Some((r, RelationKind::InFrontOf)),
                    ),
                    Forward::Side(r, left) => (
                        Some(ActionKind::Forward),
                        Some((
                            r,
                            if *left {
                                RelationKind::LeftOf
                            } else {
                                RelationKind::RightOf
                            },
                        )),
                    ),
                    Forward::Past(r) => (Some(ActionKind::Pass), Some((r, RelationKind::Past))),
                },
                Clause::Turn(a, r) => (Some(*a), r.as_ref().map(|r| (r, RelationKind::Near))),
                Clause::Door(r) => (Some(ActionKind::GoThrough), Some((r, RelationKind::At))),
                Clause::Stop {
                    goal,
                    moving,
                    relation,
                } => (
                    moving.then_some(ActionKind::Forward),
                    Some((goal, *relation)),
                ),
            };
        if let Some(action) = action {
            let from = g.waypoints.last().cloned().unwrap_or_else(|| "w0".into());
            let to = format!("w{}", g.waypoints.len());
            g.waypoints.push(to.clone());
            g.transitions.push(Transition { from, to, action });
            poses.push(st.pose);
        }
        if let Some((r, relation)) = rel {
            let landmark = add_landmark(&mut g, r);
            let waypoint = g.waypoints.last().cloned().unwrap_or_else(|| "w0".into());
            g.relations.push(Relation {
                waypoint: waypoint.clone(),
                landmark,
                relation,
                other: None,
            });
            // The companions relate to the same waypoint.
            let (landmarks, relation): (Vec<&Reference>, RelationKind) = match &st.with {
                Companion::None => (vec![], RelationKind::Near),
                Companion::By(c) => (vec![c], RelationKind::Near),
                Companion::Also(v) => (v.iter().collect(), RelationKind::Past),
                Companion::Between(a, b) => {
                    let (a, b) = (add_landmark(&mut g, a), add_landmark(&mut g, b));
                    g.relations.push(Relation {
                        waypoint: waypoint.clone(),
                        landmark: a,
                        relation: RelationKind::Between,
                        other: Some(b),
                    });
                    (vec![], RelationKind::Near)
                }
            };
            for c in landmarks {
                let landmark = add_landmark(&mut g, c);
                g.relations.push(Relation {
                    waypoint: waypoint.clone(),
                    landmark,
                    relation,
                    other: None,
                });
            }
        }
    }
    // Join clauses with varied connectors.
    let mut text = String::new();
    let mut new_sentence = true;
    let mut last_and = false;
    for (i, c) in clauses.iter().enumerate() {
        if i > 0 {
            let r: f64 = rng.random();
            // Terse instructions (`terse_prob` > 0) mostly join clauses without a word.
            let conn = if terse_prob > 0.0 {
                if r < 0.05 {
                    ", then "
                } else if r < 0.55 {
                    ", "
                } else {
                    ". "
                }
            } else if r < 0.3 {
                ", then "
            } else if r < 0.5 {
                ", "
            } else if r < 0.65 && !last_and {
                " and "
            } else {
                ". "
            };
            last_and = conn == " and ";
            new_sentence = conn == ". ";
            text.push_str(conn);
        }
        if new_sentence {
            text.push_str(&capitalise(c));
        } else {
            text.push_str(c);
        }
    }
    text.push('.');
    Rendered {
        text,
        gold: g,
        waypoint_poses: poses,
        landmark_objects: objects,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nlslam_seed::{Purpose, Stream};

    fn r(id: u32, phrase: &str, category: &str) -> Reference {
        Reference {
            object_id: id,
            phrase: phrase.into(),
            category: category.into(),
            attributes: phrase
                .strip_suffix(category)
                .unwrap()
                .split_whitespace()
                .map(String::from)
                .collect(),
            ambiguous: false,
            multi_instance: false,
            lookalike: false,
        }
    }

    #[test]
    fn paper_example_graph() {
        // "go forward to the piano. turn right. stop at the table"
        let steps = vec![
            Step {
                clause: Clause::Forward(Forward::To(r(3, "piano", "piano"), RelationKind::At)),
                pose: [2.0, 0.0, 0.0],
                with: Companion::None,
            },
            Step {
                clause: Clause::Turn(ActionKind::TurnRight, None),
                pose: [2.0, 0.0, -1.57],
                with: Companion::None,
            },
            Step {
                clause: Clause::Stop {
                    goal: r(5, "wooden table", "table"),
                    moving: true,
                    relation: RelationKind::At,
                },
                pose: [2.0, -2.0, -1.57],
                with: Companion::None,
            },
        ];
        let mut rng = Stream::new(0, "t", Purpose::EpisodeGen);
        let out = render(&steps, [0.0, 0.0, 0.0], &mut rng);
        let g = &out.gold;
        assert_eq!(g.waypoints, ["w0", "w1", "w2", "w3"]);
        let acts: Vec<ActionKind> = g.transitions.iter().map(|t| t.action).collect();
        assert_eq!(
            acts,
            [
                ActionKind::Forward,
                ActionKind::TurnRight,
                ActionKind::Forward
            ]
        );
        assert_eq!(g.landmarks.len(), 2);
        assert_eq!(g.landmarks[1].attributes, ["wooden"]);
        assert_eq!(g.relations[1].waypoint, "w3");
        assert_eq!(out.waypoint_poses.len(), 4);
        assert_eq!(out.landmark_objects, [3, 5]);
        assert!(out.text.contains("piano") && out.text.trim_end_matches('.').ends_with("table"));
        assert!(out.text.contains("right"));
        assert!(out.text.chars().next().unwrap().is_uppercase());
    }

    #[test]
    fn stop_without_motion_relates_last_waypoint() {
        let steps = vec![
            Step {
                clause: Clause::Door(r(1, "door", "door")),
                pose: [1.0, 0.0, 0.0],
                with: Companion::None,
            },
            Step {
                clause: Clause::Stop {
                    goal: r(2, "sofa", "sofa"),
                    moving: false,
                    relation: RelationKind::At,
                },
                pose: [1.2, 0.0, 0.0],
                with: Companion::None,
            },
        ];
        let mut rng = Stream::new(0, "u", Purpose::EpisodeGen);
        let out = render(&steps, [0.0, 0.0, 0.0], &mut rng);
        assert_eq!(out.gold.waypoints.len(), 2);
        assert_eq!(out.gold.relations.len(), 2);
        assert_eq!(out.gold.relations[1].waypoint, "w1");
        assert_eq!(out.waypoint_poses.len(), 2);
    }

    #[test]
    fn companions_add_landmarks_to_the_clause_waypoint() {
        let steps = vec![
            Step {
                clause: Clause::Forward(Forward::Past(r(1, "sofa", "sofa"))),
                pose: [1.0, 0.0, 0.0],
                with: Companion::Also(vec![r(2, "lamp", "lamp"), r(3, "red plant", "plant")]),
            },
            Step {
                clause: Clause::Door(r(4, "door", "door")),
                pose: [2.0, 0.0, 0.0],
                with: Companion::Between(r(5, "shelf", "shelf"), r(6, "bench", "bench")),
            },
            Step {
                clause: Clause::Stop {
                    goal: r(7, "chair", "chair"),
                    moving: true,
                    relation: RelationKind::At,
                },
                pose: [3.0, 0.0, 0.0],
                with: Companion::By(r(8, "rug", "rug")),
            },
        ];
        let mut rng = Stream::new(0, "c", Purpose::EpisodeGen);
        let out = render_with(&steps, [0.0, 0.0, 0.0], 1.0, &mut rng);
        let t = &out.text;
        assert!(t.contains("sofa, the lamp and the red plant"), "{t}");
        assert!(t.contains("door between the shelf and the bench"), "{t}");
        assert!(t.contains("chair by the rug"), "{t}");
        let g = &out.gold;
        assert_eq!(g.landmarks.len(), 8);
        assert_eq!(out.landmark_objects, [1, 2, 3, 4, 5, 6, 7, 8]);
        let rel: Vec<String> = g
            .relations
            .iter()
            .map(|r| {
                format!(
                    "{} {} {} {}",
                    r.waypoint,
                    r.landmark,
                    r.relation.as_str(),
                    r.other.as_deref().unwrap_or("-")
                )
            })
            .collect();
        assert_eq!(
            rel,
            [
                "w1 l0 past -",
                "w1 l1 past -",
                "w1 l2 past -",
                "w2 l3 at -",
                "w2 l4 between l5",
                "w3 l6 at -",
                "w3 l7 near -"
            ]
        );
        // The rule parser reads the same landmarks and relations.
        let parsed = nlslam_language::parse(t).unwrap().graph;
        let cats = |g: &InferredGraph| -> Vec<String> {
            g.landmarks.iter().map(|l| l.category.clone()).collect()
        };
        assert_eq!(cats(&parsed), cats(g), "{t}");
        let kinds = |g: &InferredGraph| -> Vec<RelationKind> {
            g.relations.iter().map(|r| r.relation).collect()
        };
        assert_eq!(kinds(&parsed), kinds(g), "{t}");
    }
}
