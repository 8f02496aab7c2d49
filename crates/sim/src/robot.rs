//! The robot body: a disc driven by VLN-CE discrete actions, with actuation noise and
//! collision handling against a [`Geometry`].
//!
//! An action is executed in closed form (see [`unicycle_delta`]): `forward` drives an arc of
//! the commanded length plus Gaussian noise while the heading drifts by a small Gaussian
//! angle; `turn_left` / `turn_right` rotate in place by the commanded angle plus Gaussian noise
//! (a disc never collides by turning). The translation is checked against the geometry along
//! its chord at sub-steps of at most `collision_substep_m`; when a sub-step collides, the
//! contact point is found by bisection, and the rest of the motion is projected onto the
//! contact tangent (the robot slides along the obstacle), up to `max_slides` times. Every
//! position the robot takes is collision-free: it never enters an obstacle.

use crate::config::RobotConfig;
use crate::geometry::Geometry;
use crate::interface::Action;
use crate::kinematics::{Pose2, unicycle_delta};
use nlslam_seed::Rng;
use rand_distr::{Distribution, StandardNormal};

/// The outcome of one action.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// True pose after the action.
    pub pose: Pose2,
    /// Whether an obstacle blocked part of the motion.
    pub collided: bool,
}

/// The robot body model (configuration with derived constants).
#[derive(Debug, Clone)]
pub struct Robot {
    config: RobotConfig,
    turn_rad: f64,
    turn_sigma_rad: f64,
    forward_heading_sigma_rad: f64,
}

impl Robot {
    /// A robot with the given body and actuation parameters.
    pub fn new(config: &RobotConfig) -> Self {
        Robot {
            config: config.clone(),
            turn_rad: config.turn_deg.to_radians(),
            turn_sigma_rad: config.turn_sigma_deg.to_radians(),
            forward_heading_sigma_rad: config.forward_heading_sigma_deg.to_radians(),
        }
    }

    /// Radius of the body disc, metres.
    pub fn radius_m(&self) -> f64 {
        self.config.radius_m
    }

    /// The executed (noisy) motion `(arc_m, dtheta_rad)` of `action`, drawn from the actuation
    /// stream `rng`. Draws exactly two normals for every action (also for `stop`, which then
    /// ignores them), so the stream stays aligned whatever the action sequence.
    pub fn sample_actuation(&self, action: Action, rng: &mut Rng) -> (f64, f64) {
        let n1: f64 = StandardNormal.sample(rng);
        let n2: f64 = StandardNormal.sample(rng);
        match action {
            Action::Forward => (
                (self.config.forward_m + self.config.forward_sigma_m * n1).max(0.0),
                self.forward_heading_sigma_rad * n2,
            ),
            Action::TurnLeft => (0.0, self.turn_rad + self.turn_sigma_rad * n1),
            Action::TurnRight => (0.0, -self.turn_rad - self.turn_sigma_rad * n1),
            Action::Stop => (0.0, 0.0),
        }
    }

    /// Execute `action` from `pose`: sample actuation noise, then move with collision handling.
    pub fn execute<G: Geometry + ?Sized>(
        &self,
        geometry: &G,
        pose: Pose2,
        action: Action,
        rng: &mut Rng,
    ) -> Motion {
        let (arc_m, dtheta_rad) = self.sample_actuation(action, rng);
        self.move_exact(geometry, pose, arc_m, dtheta_rad)
    }

    /// Move from `pose` along the unicycle arc `(arc_m, dtheta_rad)` without noise, sliding
    /// along obstacles.
    pub fn move_exact<G: Geometry + ?Sized>(
        &self,
        geometry: &G,
        pose: Pose2,
        arc_m: f64,
        dtheta_rad: f64,
    ) -> Motion {
        let target = pose.compose(&unicycle_delta(arc_m, dtheta_rad));
        if arc_m == 0.0 {
            return Motion {
                pose: target,
                collided: false,
            };
        }
        let delta = [target.x_m - pose.x_m, target.y_m - pose.y_m];
        let (end, collided) = self.slide(geometry, pose.position(), delta);
        Motion {
            pose: Pose2::new(end[0], end[1], target.theta_rad),
            collided,
        }
    }

    /// Translate the disc from `start` by `delta`, sliding along contacts.
    fn slide<G: Geometry + ?Sized>(
        &self,
        geometry: &G,
        start: [f64; 2],
        delta: [f64; 2],
    ) -> ([f64; 2], bool) {
        let tol = self.config.contact_tolerance_m;
        let mut pos = start;
        let mut rest = delta;
        let mut collided = false;
        for attempt in 0..=self.config.max_slides {
            match self.advance(geometry, pos, rest) {
                Advance::Free(end) => {
                    pos = end;
                    break;
                }
                Advance::Blocked { at, fraction } => {
                    collided = true;
                    if attempt > 0 && fraction == 0.0 {
                        // The slide direction itself is blocked at once: a corner.
                        break;
                    }
                    pos = at;
                    let left = 1.0 - fraction;
                    rest = [rest[0] * left, rest[1] * left];
                    let Some(n) =
                        geometry.contact_normal_towards(pos, self.config.radius_m, 2.0 * tol, rest)
                    else {
                        break;
                    };
                    let into = rest[0] * n[0] + rest[1] * n[1];
                    if into >= 0.0 {
                        // The remaining motion points away from the contact: nothing sensible
                        // to slide along (the normal estimate disagrees with the blockage).
                        break;
                    }
                    rest = [rest[0] - into * n[0], rest[1] - into * n[1]];
                    if (rest[0] * rest[0] + rest[1] * rest[1]).sqrt() < tol {
                        break;
                    }
                }
            }
        }
        (pos, collided)
    }

    /// Move straight from `start` by `delta`, or up to the contact.
    fn advance<G: Geometry + ?Sized>(
        &self,
        geometry: &G,
        start: [f64; 2],
        delta: [f64; 2],
    ) -> Advance {
        let r = self.config.radius_m;
        let len = (delta[0] * delta[0] + delta[1] * delta[1]).sqrt();
        let n = (len / self.config.collision_substep_m).ceil().max(1.0) as usize;
        let at = |t: f64| [start[0] + t * delta[0], start[1] + t * delta[1]];
        let mut free_t = 0.0;
        for k in 1..=n {
            let t = k as f64 / n as f64;
            if geometry.disc_collides(at(t), r) {
                // Bisect between the last free fraction and this blocked one.
                let (mut lo, mut hi) = (free_t, t);
                while (hi - lo) * len > self.config.contact_tolerance_m {
                    let mid = 0.5 * (lo + hi);
                    if geometry.disc_collides(at(mid), r) {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                return Advance::Blocked {
                    at: if lo == 0.0 { start } else { at(lo) },
                    fraction: lo,
                };
            }
            free_t = t;
        }
        Advance::Free(at(1.0))
    }
}

enum Advance {
    Free([f64; 2]),
    Blocked { at: [f64; 2], fraction: f64 },
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Aabb, BoxScene};
    use nlslam_seed::{Purpose, Stream};

    fn exact() -> Robot {
        Robot::new(&RobotConfig {
            forward_sigma_m: 0.0,
            forward_heading_sigma_deg: 0.0,
            turn_sigma_deg: 0.0,
            ..RobotConfig::default()
        })
    }

    #[test]
    fn free_motion_is_exact() {
        let scene = BoxScene::room(10.0, 10.0, 0.1);
        let robot = exact();
        let mut rng = Stream::new(1, "t", Purpose::Actuation);
        let mut p = Pose2::new(5.0, 5.0, 0.0);
        for _ in 0..4 {
            p = robot.execute(&scene, p, Action::Forward, &mut rng).pose;
        }
        assert!((p.x_m - 6.0).abs() < 1e-12 && (p.y_m - 5.0).abs() < 1e-12);
        for _ in 0..6 {
            p = robot.execute(&scene, p, Action::TurnLeft, &mut rng).pose;
        }
        assert!((p.theta_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        let q = robot.execute(&scene, p, Action::Forward, &mut rng).pose;
        assert!((q.x_m - 6.0).abs() < 1e-12 && (q.y_m - 5.25).abs() < 1e-12);
        let s = robot.execute(&scene, q, Action::Stop, &mut rng);
        assert_eq!(s.pose, q);
        assert!(!s.collided);
    }

    #[test]
    fn head_on_wall_stops_at_contact() {
        let scene = BoxScene::room(2.0, 2.0, 0.1);
        let robot = exact();
        let mut rng = Stream::new(1, "t", Purpose::Actuation);
        let mut p = Pose2::new(1.0, 1.0, 0.0);
        let mut collided = 0;
        for _ in 0..10 {
            let m = robot.execute(&scene, p, Action::Forward, &mut rng);
            assert!(!scene.disc_collides(m.pose.position(), robot.radius_m()));
            collided += usize::from(m.collided);
            p = m.pose;
        }
        // x stops within the contact tolerance of 2 − r.
        assert!((p.x_m - (2.0 - 0.18)).abs() <= 0.0021, "{p:?}");
        assert!((p.y_m - 1.0).abs() < 1e-9, "{p:?}");
        assert!(collided >= 6, "{collided}");
    }

    /// Driving at 30° into the wall x = 2: the robot slides up along it (y keeps growing by
    /// the tangential component of each step) and never enters it.
    #[test]
    fn slides_along_a_wall() {
        let scene = BoxScene::room(2.0, 20.0, 0.1);
        let robot = exact();
        let mut rng = Stream::new(1, "t", Purpose::Actuation);
        let heading = 30f64.to_radians();
        let mut p = Pose2::new(1.5, 1.0, heading);
        let mut slid = 0;
        for _ in 0..20 {
            let m = robot.execute(&scene, p, Action::Forward, &mut rng);
            assert!(!scene.disc_collides(m.pose.position(), robot.radius_m()));
            if m.collided {
                slid += 1;
                let dy = m.pose.y_m - p.y_m;
                // Tangential share of the step, less at most a contact tolerance.
                assert!(dy >= 0.25 * heading.sin() - 0.003, "dy {dy}");
                assert!(m.pose.x_m <= 2.0 - 0.18 + 1e-12);
                assert!(m.pose.x_m >= 2.0 - 0.18 - 0.005, "{:?}", m.pose);
            }
            assert!((m.pose.theta_rad - heading).abs() < 1e-12);
            p = m.pose;
        }
        assert!(slid >= 15, "{slid}");
        assert!(p.y_m > 1.0 + 20.0 * 0.25 * heading.sin() - 0.05, "{p:?}");
    }

    /// Into a corner: stuck, never inside either wall.
    #[test]
    fn corner_blocks_without_penetration() {
        let scene = BoxScene::room(2.0, 2.0, 0.1);
        let robot = exact();
        let mut rng = Stream::new(1, "t", Purpose::Actuation);
        let mut p = Pose2::new(1.0, 1.0, std::f64::consts::FRAC_PI_4);
        for _ in 0..20 {
            let m = robot.execute(&scene, p, Action::Forward, &mut rng);
            assert!(!scene.disc_collides(m.pose.position(), robot.radius_m()));
            p = m.pose;
        }
        assert!(p.x_m > 1.8 && p.y_m > 1.8, "{p:?}");
    }

    /// Thin obstacle (1 cm) is never tunnelled through, even with big noisy steps.
    #[test]
    fn never_tunnels_through_thin_obstacles() {
        let mut scene = BoxScene::room(6.0, 6.0, 0.1);
        scene.walls.push(Aabb {
            min: [3.0, 0.0],
            max: [3.01, 6.0],
        });
        let robot = Robot::new(&RobotConfig {
            forward_m: 0.4,
            forward_sigma_m: 0.1,
            forward_heading_sigma_deg: 20.0,
            ..RobotConfig::default()
        });
        let mut rng = Stream::new(3, "thin", Purpose::Actuation);
        let mut p = Pose2::new(1.0, 3.0, 0.0);
        for i in 0..2000 {
            let a = if i % 7 == 6 {
                Action::TurnLeft
            } else {
                Action::Forward
            };
            let m = robot.execute(&scene, p, a, &mut rng);
            assert!(
                !scene.disc_collides(m.pose.position(), robot.radius_m()),
                "{m:?}"
            );
            assert!(m.pose.x_m < 3.0, "tunnelled: {m:?}");
            p = m.pose;
        }
    }

    #[test]
    fn actuation_noise_statistics() {
        let cfg = RobotConfig {
            forward_sigma_m: 0.02,
            turn_sigma_deg: 2.0,
            ..RobotConfig::default()
        };
        let robot = Robot::new(&cfg);
        let mut rng = Stream::new(9, "act", Purpose::Actuation);
        let n = 20_000;
        let (mut s, mut s2, mut t, mut t2) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let (arc, _) = robot.sample_actuation(Action::Forward, &mut rng);
            s += arc;
            s2 += arc * arc;
            let (_, th) = robot.sample_actuation(Action::TurnRight, &mut rng);
            t += th;
            t2 += th * th;
        }
        let nf = n as f64;
        let (mean_f, sd_f) = (s / nf, (s2 / nf - (s / nf).powi(2)).sqrt());
        let (mean_t, sd_t) = (t / nf, (t2 / nf - (t / nf).powi(2)).sqrt());
        assert!((mean_f - 0.25).abs() < 0.001, "{mean_f}");
        assert!((sd_f / 0.02 - 1.0).abs() < 0.03, "{sd_f}");
        assert!((mean_t + 15f64.to_radians()).abs() < 0.001, "{mean_t}");
        assert!((sd_t / 2f64.to_radians() - 1.0).abs() < 0.03, "{sd_t}");
    }
}
