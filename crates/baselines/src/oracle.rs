//! The `oracle` baseline: the upper bound of the benchmark. It follows the episode's
//! ground-truth reference path with the **true** pose (`Observation::true_pose`, privileged) and
//! stops at the goal, so it must score SR = 1 on every valid episode; it is the runner's
//! end-to-end test method.
//!
//! Control: the robot tracks its progress along the reference path (index of the farthest
//! reference point it has come within [`OracleConfig::reached_m`] of, never going back). With a
//! geodesic [`Navigator`] (the runner always gives one) it navigates to the reference point
//! [`OracleConfig::stride_points`]–`2·stride_points` points ahead of its progress (so targets
//! change rarely and the navigator's distance fields are reused), around corners and door jambs
//! that a straight line would cut. Without one it does pure pursuit: it aims at the first later
//! reference point at least [`OracleConfig::lookahead_m`] away, turns toward it when the heading
//! error exceeds half of [`OracleConfig::turn_deg`], and goes forward otherwise. Either way it
//! stops as soon as it is within [`OracleConfig::stop_radius_m`] of the goal, having passed
//! every reference point.
//!
//! Frames: world frame, metres, radians counter-clockwise from +x.

use nlslam_geometry::{Pose2, wrap_angle};
use nlslam_nav::{NavDecision, Navigator};
use nlslam_sim::{Action, Agent, Observation};
use serde::{Deserialize, Serialize};

/// Parameters of the oracle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OracleConfig {
    /// Distance ahead along the reference path of the point the robot aims at, metres.
    /// Default 0.5 (two forward steps).
    pub lookahead_m: f64,
    /// A reference point counts as reached within this distance, metres. Default 0.3.
    pub reached_m: f64,
    /// Stop within this distance of the goal, metres. Default 0.3 (well inside the 1.0 m strict
    /// success distance; more than half a 0.25 m forward step, so it cannot orbit the goal).
    pub stop_radius_m: f64,
    /// The robot's turn step, degrees (the simulator's `sim.robot.turn_deg`). Default 15.
    pub turn_deg: f64,
    /// Navigator targets are reference points on multiples of this index stride, 1–2 strides
    /// ahead of the progress. Default 4 (1 m at the 0.25 m reference spacing).
    pub stride_points: usize,
}

impl Default for OracleConfig {
    fn default() -> Self {
        OracleConfig {
            lookahead_m: 0.5,
            reached_m: 0.3,
            stop_radius_m: 0.3,
            turn_deg: 15.0,
            stride_points: 4,
        }
    }
}

impl OracleConfig {
    /// Check every value is in range (keys named `oracle.*`).
    pub fn validate(&self) -> Result<(), crate::BaselineError> {
        let positive = [
            ("lookahead_m", self.lookahead_m),
            ("reached_m", self.reached_m),
            ("stop_radius_m", self.stop_radius_m),
            ("turn_deg", self.turn_deg),
        ];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(crate::BaselineError::BadConfig {
                    key: format!("oracle.{k}"),
                    reason: format!("must be finite and positive, got {v}"),
                });
            }
        }
        if self.stride_points == 0 {
            return Err(crate::BaselineError::BadConfig {
                key: "oracle.stride_points".into(),
                reason: "must be at least 1".into(),
            });
        }
        Ok(())
    }
}

/// Follows a reference path with the true pose; see the module docs.
#[derive(Debug, Clone)]
pub struct OracleAgent {
    /// The true pose, handed over by the episode loop before every step.
    truth: Option<Pose2>,
    config: OracleConfig,
    navigator: Option<Navigator>,
    path: Vec<[f64; 2]>,
    goal: [f64; 2],
    /// Index of the farthest reference point reached so far.
    progress: usize,
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

impl OracleAgent {
    /// An oracle for a reference path (world frame, metres) ending near `goal`. The goal is
    /// appended as the last point to track, so an empty path means "go straight to the goal".
    pub fn new(reference_path: &[[f64; 2]], goal: [f64; 2], config: OracleConfig) -> Self {
        let mut path = reference_path.to_vec();
        if path.last() != Some(&goal) {
            path.push(goal);
        }
        OracleAgent {
            truth: None,
            config,
            navigator: None,
            path,
            goal,
            progress: 0,
        }
    }

    /// Navigate between reference points with a geodesic navigator (fed the true pose).
    pub fn with_navigator(mut self, navigator: Navigator) -> Self {
        self.navigator = Some(navigator);
        self
    }

    /// Index of the farthest reference point reached so far.
    pub fn progress(&self) -> usize {
        self.progress
    }

    /// The decision at true pose `[x_m, y_m, theta_rad]`; `collided` is the bump sensor of the
    /// last action.
    pub fn decide(&mut self, pose: Pose2, collided: bool) -> Action {
        let p = pose.position();
        // Advance progress over every later point already within reach (the path may loop, so
        // only look a bounded window ahead: points within a lookahead of arc length).
        let last = self.path.len() - 1;
        let mut i = self.progress;
        let mut j = self.progress;
        let mut arc = 0.0;
        // The window reaches the navigator's current target as well.
        let stride = self.config.stride_points.max(1);
        let target_k = ((self.progress + stride) / stride + 1) * stride;
        while j < last && (arc <= self.config.lookahead_m + self.config.reached_m || j < target_k) {
            arc += dist(self.path[j], self.path[j + 1]);
            j += 1;
            if dist(p, self.path[j]) <= self.config.reached_m {
                i = j;
            }
        }
        self.progress = i;
        let r = self.config.stop_radius_m;
        if self.progress == last && dist(p, self.goal) <= r {
            return Action::Stop;
        }
        // A goal the robot cannot get within `stop_radius_m` of (it lies in the inflated
        // obstacle margin): stop within that radius of the navigable point nearest to it, once
        // the path is followed to its last segment.
        if self.progress + 1 >= last
            && let Some(nav) = self.navigator.as_ref()
        {
            let g = nav.grid();
            if !g.is_navigable_point(self.goal)
                && g.within_reach(p, self.goal, r, r + dist(p, self.goal))
            {
                return Action::Stop;
            }
        }
        if let Some(nav) = self.navigator.as_mut() {
            let k = ((self.progress + stride) / stride + 1) * stride;
            match nav.step(pose, self.path[k.min(last)], collided) {
                NavDecision::Act(a) => return a,
                // Arrived (targets are a stride apart, so only when the path doubles back) or
                // unreachable: pure pursuit for this step.
                NavDecision::Arrived | NavDecision::Unreachable => {}
            }
        }
        // Aim point: the first later point at least a lookahead away.
        let mut k = (self.progress + 1).min(last);
        while k < last && dist(p, self.path[k]) < self.config.lookahead_m {
            k += 1;
        }
        let target = self.path[k];
        let err = wrap_angle((target[1] - p[1]).atan2(target[0] - p[0]) - pose.theta_rad);
        let half_turn = (self.config.turn_deg / 2.0).to_radians();
        if err > half_turn {
            Action::TurnLeft
        } else if err < -half_turn {
            Action::TurnRight
        } else {
            Action::Forward
        }
    }
}

impl Agent for OracleAgent {
    fn observe_truth(&mut self, truth: &nlslam_sim::Truth) {
        self.truth = Some(truth.pose);
    }

    fn act(&mut self, observation: &Observation) -> Action {
        // The oracle method declares privileges, so the loop hands the truth over every step;
        // without it there is nothing to follow the reference path from.
        match self.truth {
            Some(pose) => self.decide(pose, observation.collided),
            None => Action::Stop,
        }
    }

    /// The oracle's pose is the truth it was handed.
    fn estimated_pose(&self) -> Option<Pose2> {
        self.truth
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Kinematic roll-out with exact VLN-CE actions (0.25 m, 15°).
    fn rollout(agent: &mut OracleAgent, mut pose: Pose2, max_steps: usize) -> (Vec<Pose2>, bool) {
        let mut poses = vec![pose];
        for _ in 0..max_steps {
            match agent.decide(pose, false) {
                Action::Stop => return (poses, true),
                Action::Forward => {
                    pose.x_m += 0.25 * pose.theta_rad.cos();
                    pose.y_m += 0.25 * pose.theta_rad.sin();
                }
                Action::TurnLeft => pose.theta_rad += 15f64.to_radians(),
                Action::TurnRight => pose.theta_rad -= 15f64.to_radians(),
            }
            poses.push(pose);
        }
        (poses, false)
    }

    #[test]
    fn follows_an_l_shaped_path_and_stops_at_the_goal() {
        let mut path: Vec<[f64; 2]> = (0..=20).map(|i| [i as f64 * 0.25, 0.0]).collect();
        path.extend((1..=16).map(|i| [5.0, i as f64 * 0.25]));
        let goal = [5.0, 4.0];
        // Start facing away from the path: it must turn around first.
        let mut a = OracleAgent::new(&path, goal, OracleConfig::default());
        let (poses, stopped) = rollout(&mut a, Pose2::new(0.0, 0.0, PI), 300);
        assert!(stopped);
        let end = poses.last().unwrap();
        assert!(dist(end.position(), goal) <= 0.3, "{end:?}");
        // It stayed close to the path: every pose within 0.5 m of some reference point.
        for q in &poses {
            let d = path
                .iter()
                .map(|r| dist(*r, q.position()))
                .fold(f64::INFINITY, f64::min);
            assert!(d < 0.5, "strayed {d} m at {q:?}");
        }
        // Roughly the path length in forward steps (9 m / 0.25 = 36) plus turns.
        assert!(poses.len() < 36 + 30, "{} steps", poses.len());
    }

    #[test]
    fn does_not_stop_early_on_a_loop_passing_the_goal() {
        // Path passes through the goal position early, loops around and comes back.
        let goal = [2.0, 0.0];
        let mut path: Vec<[f64; 2]> = (0..=16).map(|i| [i as f64 * 0.25, 0.0]).collect(); // to (4,0)
        path.extend((1..=8).map(|i| [4.0, i as f64 * 0.25])); // up to (4,2)
        path.extend((1..=8).map(|i| [4.0 - i as f64 * 0.25, 2.0])); // left to (2,2)
        path.extend((1..=8).map(|i| [2.0, 2.0 - i as f64 * 0.25])); // down to the goal
        let mut a = OracleAgent::new(&path, goal, OracleConfig::default());
        let (poses, stopped) = rollout(&mut a, Pose2::IDENTITY, 400);
        assert!(stopped);
        let max_x = poses.iter().map(|p| p.x_m).fold(f64::MIN, f64::max);
        assert!(
            max_x > 3.5,
            "it must follow the loop, not stop at the first pass"
        );
        assert_eq!(a.progress(), path.len() - 1);
    }

    #[test]
    fn empty_path_goes_straight_to_the_goal() {
        let mut a = OracleAgent::new(&[], [1.0, 1.0], OracleConfig::default());
        let (poses, stopped) = rollout(&mut a, Pose2::IDENTITY, 100);
        assert!(stopped && poses.len() < 20);
    }
}
