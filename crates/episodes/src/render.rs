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

/// A clause and the pose, world frame `[x_m, y_m, theta_rad]`, of the waypoint it ends at.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The clause.
    pub clause: Clause,
    /// Pose of the waypoint the clause ends at.
    pub pose: [f64; 3],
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

fn turn_text(rng: &mut Rng, action: ActionKind, at: Option<&str>) -> String {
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
    match at {
        None => pick(
            rng,
            &["turn {d}", "make a {d}", "take a {d}", "turn to the {d}"],
        )
        .replace("{d}", d),
        Some(x) => pick(
            rng,
            &[
                "turn {d} at the {x}",
                "make a {d} at the {x}",
                "at the {x}, turn {d}",
                "when you reach the {x}, turn {d}",
                "take a {d} at the {x}",
            ],
        )
        .replace("{d}", d)
        .replace("{x}", x),
    }
}

fn forward_text(rng: &mut Rng, f: &Forward) -> String {
    match f {
        Forward::Plain => pick(
            rng,
            &[
                "walk forward",
                "go straight",
                "move forward",
                "continue straight ahead",
                "head straight",
            ],
        )
        .into(),
        Forward::To(r, _) => pick(
            rng,
            &[
                "walk forward to the {x}",
                "go straight to the {x}",
                "move towards the {x}",
                "head to the {x}",
                "proceed to the {x}",
                "continue to the {x}",
                "walk up to the {x}",
                "go to the {x}",
            ],
        )
        .replace("{x}", &r.phrase),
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
            &[
                "walk forward with the {x} on your {d}",
                "go straight keeping the {x} on your {d}",
                "continue with the {x} on your {d}",
                "move ahead with the {x} to your {d}",
            ],
        )
        .replace("{x}", &r.phrase)
        .replace("{d}", side_word(*left)),
        Forward::Past(r) => pick(
            rng,
            &[
                "walk past the {x}",
                "go past the {x}",
                "pass the {x}",
                "continue past the {x}",
                "move past the {x}",
            ],
        )
        .replace("{x}", &r.phrase),
    }
}

fn clause_text(rng: &mut Rng, c: &Clause) -> String {
    match c {
        Clause::Orient(a) => {
            let t = turn_text(rng, *a, None);
            if rng.random::<f64>() < 0.3 {
                format!("first {t}")
            } else {
                t
            }
        }
        Clause::Forward(f) => forward_text(rng, f),
        Clause::Turn(a, r) => turn_text(rng, *a, r.as_ref().map(|r| r.phrase.as_str())),
        Clause::Door(r) => pick(
            rng,
            &[
                "go through the {x}",
                "walk through the {x}",
                "pass through the {x}",
                "head through the {x}",
                "exit through the {x}",
                "proceed through the {x}",
            ],
        )
        .replace("{x}", &r.phrase),
        Clause::Stop {
            goal,
            moving,
            relation,
        } => {
            let options: &[&str] = match (relation, moving) {
                (RelationKind::Near, _) => &[
                    "stop next to the {x}",
                    "stop near the {x}",
                    "wait next to the {x}",
                ],
                (_, true) => &[
                    "stop at the {x}",
                    "stop by the {x}",
                    "walk to the {x} and stop",
                    "stop when you reach the {x}",
                    "go to the {x} and stop",
                    "wait at the {x}",
                ],
                (_, false) => &["stop at the {x}", "stop by the {x}", "wait at the {x}"],
            };
            pick(rng, options).replace("{x}", &goal.phrase)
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

/// Render `steps` (in route order) into text and the gold graph.
pub fn render(steps: &[Step], start_pose: [f64; 3], rng: &mut Rng) -> Rendered {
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
        clauses.push(clause_text(rng, &st.clause));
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
                waypoint,
                landmark,
                relation,
                other: None,
            });
        }
    }
    // Join clauses with varied connectors.
    let mut text = String::new();
    let mut new_sentence = true;
    let mut last_and = false;
    for (i, c) in clauses.iter().enumerate() {
        if i > 0 {
            let r: f64 = rng.random();
            let conn = if r < 0.3 {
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
            },
            Step {
                clause: Clause::Turn(ActionKind::TurnRight, None),
                pose: [2.0, 0.0, -1.57],
            },
            Step {
                clause: Clause::Stop {
                    goal: r(5, "wooden table", "table"),
                    moving: true,
                    relation: RelationKind::At,
                },
                pose: [2.0, -2.0, -1.57],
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
            },
            Step {
                clause: Clause::Stop {
                    goal: r(2, "sofa", "sofa"),
                    moving: false,
                    relation: RelationKind::At,
                },
                pose: [1.2, 0.0, 0.0],
            },
        ];
        let mut rng = Stream::new(0, "u", Purpose::EpisodeGen);
        let out = render(&steps, [0.0, 0.0, 0.0], &mut rng);
        assert_eq!(out.gold.waypoints.len(), 2);
        assert_eq!(out.gold.relations.len(), 2);
        assert_eq!(out.gold.relations[1].waypoint, "w1");
        assert_eq!(out.waypoint_poses.len(), 2);
    }
}
