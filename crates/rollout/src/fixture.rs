//! Synthetic episodes in `room:WxH` worlds ([`RoomWorld`](crate::RoomWorld)s, resolved by
//! [`RoomWorlds`](crate::RoomWorlds)), for tests that must not depend on world files: a straight
//! reference path from a random start to a random goal in an empty room, at 0.25 m spacing, with
//! a one-transition gold graph. Only with the `testing` feature (not part of the API).

use crate::world::MARGIN_M;
use nlslam_episodes::Episode;
use nlslam_language::{ActionKind, InferredGraph, Transition};
use nlslam_seed::{Purpose, Stream};
use nlslam_sim::Pose2;
use rand::RngExt;

/// Reference path spacing, metres (the episode format's).
const SPACING_M: f64 = 0.25;

/// `n` seeded episodes in the room world `room:WxH`, ids `room-0000`, ...
pub fn room_episodes(width_m: f64, height_m: f64, n: usize, seed: u64) -> Vec<Episode> {
    let world = format!("room:{width_m}x{height_m}");
    (0..n)
        .map(|i| {
            let id = format!("room-{i:04}");
            let mut rng = Stream::new(seed, &id, Purpose::EpisodeGen);
            let mut pt = || {
                [
                    rng.random_range(MARGIN_M..width_m - MARGIN_M),
                    rng.random_range(MARGIN_M..height_m - MARGIN_M),
                ]
            };
            let (start, goal) = (pt(), pt());
            let theta: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let len = (goal[0] - start[0]).hypot(goal[1] - start[1]);
            let k = (len / SPACING_M).ceil().max(1.0) as usize;
            let reference_path = (0..=k)
                .map(|j| {
                    let t = j as f64 / k as f64;
                    [
                        start[0] + t * (goal[0] - start[0]),
                        start[1] + t * (goal[1] - start[1]),
                    ]
                })
                .collect();
            Episode {
                id,
                world: world.clone(),
                start: Pose2::from([start[0], start[1], theta]),
                goal_object: 0,
                goal,
                reference_path,
                instruction: "go to the goal".into(),
                gold: InferredGraph {
                    waypoints: vec!["w0".into(), "w1".into()],
                    landmarks: vec![],
                    transitions: vec![Transition {
                        from: "w0".into(),
                        to: "w1".into(),
                        action: ActionKind::GoTo,
                    }],
                    relations: vec![],
                },
                tags: vec![],
                gold_waypoint_poses: vec![],
                gold_landmark_objects: vec![],
            }
        })
        .collect()
}
