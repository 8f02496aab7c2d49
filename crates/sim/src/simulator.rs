//! The simulator: one robot in one world, stepping through VLN-CE actions.
//!
//! Five independent random streams, keyed by (run seed, episode id, purpose):
//! [`Purpose::Actuation`] for the body, [`Purpose::Odometry`] for the reported motion,
//! [`Purpose::Detector`] for the landmark detector, [`Purpose::RangeSensor`] for the range
//! sensor and [`Purpose::PoseSensor`] for the pose sensor. Each consumes a number of draws per
//! step that does not depend on the others, so changing a sensor's configuration never changes
//! the trajectory or the odometry.

use crate::config::{PoseSensorConfig, PoseSensorMode, SimConfig};
use crate::detector::Detector;
use crate::error::SimError;
use crate::geometry::Geometry;
use crate::interface::{Action, Observation, Odometry, Sighting, Truth};
use crate::kinematics::Pose2;
use crate::odometry::OdometryModel;
use crate::range::{RangeScan, RangeSensor};
use crate::robot::Robot;
use nalgebra::Isometry2;
use nlslam_seed::{Purpose, Rng, Stream};
use nlslam_world::{Vocabulary, WorldObject};
use rand_distr::{Distribution, StandardNormal};

/// A running simulation over a borrowed geometry `G`.
pub struct Simulator<'g, G: Geometry + ?Sized> {
    geometry: &'g G,
    robot: Robot,
    odometry: OdometryModel,
    detector: Detector,
    range: RangeSensor,
    pose: Pose2,
    trajectory: Vec<Pose2>,
    steps: usize,
    last_odometry: Odometry,
    last_collided: bool,
    actuation_rng: Rng,
    odometry_rng: Rng,
    detector_rng: Rng,
    range_rng: Rng,
    pose_sensor: PoseSensorConfig,
    pose_rng: Rng,
    /// The ground truth behind the latest observation.
    truth: Truth,
}

impl<'g, G: Geometry + ?Sized> Simulator<'g, G> {
    /// A simulation of the objects `landmarks` (what the detector reports) in `geometry`, starting at `start` (`T_world_robot`).
    ///
    /// Errors: an invalid configuration ([`SimError::Config`]), a non-finite start pose or one
    /// that puts the robot disc inside an obstacle ([`SimError::StartPose`]).
    pub fn from_parts(
        geometry: &'g G,
        landmarks: Vec<WorldObject>,
        vocabulary: &Vocabulary,
        start: Isometry2<f64>,
        config: &SimConfig,
        run_seed: u64,
        episode_id: &str,
    ) -> Result<Self, SimError> {
        config.validate()?;
        let t = start.translation.vector;
        let (re, im) = (start.rotation.re, start.rotation.im);
        for (field, ok) in [
            ("start.x", t.x.is_finite()),
            ("start.y", t.y.is_finite()),
            ("start.theta", re.is_finite() && im.is_finite()),
        ] {
            if !ok {
                return Err(SimError::StartPose {
                    field: field.into(),
                    problem: "not a finite number".into(),
                });
            }
        }
        let pose = Pose2::from_isometry(&start);
        if geometry.disc_collides(pose.position(), config.robot.radius_m) {
            return Err(SimError::StartPose {
                field: "start".into(),
                problem: format!(
                    "({:.3}, {:.3}) puts the robot disc (radius {} m) inside an obstacle",
                    pose.x_m, pose.y_m, config.robot.radius_m
                ),
            });
        }
        Ok(Simulator {
            geometry,
            robot: Robot::new(&config.robot),
            odometry: OdometryModel::new(&config.odometry),
            detector: Detector::new(&config.detector, vocabulary, landmarks),
            range: RangeSensor::new(&config.range),
            pose,
            trajectory: vec![pose],
            steps: 0,
            last_odometry: Odometry::default(),
            last_collided: false,
            actuation_rng: Stream::new(run_seed, episode_id, Purpose::Actuation),
            odometry_rng: Stream::new(run_seed, episode_id, Purpose::Odometry),
            detector_rng: Stream::new(run_seed, episode_id, Purpose::Detector),
            range_rng: Stream::new(run_seed, episode_id, Purpose::RangeSensor),
            pose_sensor: config.pose_sensor.clone(),
            pose_rng: Stream::new(run_seed, episode_id, Purpose::PoseSensor),
            truth: Truth::default(),
        })
    }

    /// The observation at the current pose: the odometry and bump flag of the last step (zero
    /// and false before the first), a fresh draw of the detector and a range scan. Call it once
    /// at step 0; [`Simulator::step`] returns the later ones.
    pub fn observe(&mut self) -> Observation {
        let sightings = self.detect();
        let scan = self.scan();
        let pose_sensor = self.read_pose();
        self.truth = Truth {
            pose: self.pose,
            detections: sightings.iter().map(|s| s.truth).collect(),
        };
        Observation {
            step: self.steps,
            odometry: self.last_odometry,
            detections: sightings.into_iter().map(|s| s.detection).collect(),
            collided: self.last_collided,
            scan,
            pose_sensor,
        }
    }

    /// The ground truth behind the latest observation: the true pose and the object id of
    /// each detection (for oracles, diagnostics and tests; never part of the observation).
    pub fn truth(&self) -> &Truth {
        &self.truth
    }

    /// One pose-sensor reading at the current pose (`None` when the robot carries none).
    fn read_pose(&mut self) -> Option<Pose2> {
        if self.pose_sensor.mode == PoseSensorMode::None {
            return None;
        }
        let c = &self.pose_sensor;
        let n: [f64; 3] = std::array::from_fn(|_| StandardNormal.sample(&mut self.pose_rng));
        Some(Pose2::new(
            self.pose.x_m + c.sigma_xy_m * n[0],
            self.pose.y_m + c.sigma_xy_m * n[1],
            self.pose.theta_rad + c.sigma_theta_deg.to_radians() * n[2],
        ))
    }

    /// Apply `action` (with actuation noise and collision handling), then observe. `stop`
    /// counts as a step that leaves the robot where it is.
    pub fn step(&mut self, action: Action) -> Observation {
        let motion = self
            .robot
            .execute(self.geometry, self.pose, action, &mut self.actuation_rng);
        let truth = self.pose.between(&motion.pose);
        self.last_odometry = self.odometry.measure(&truth, &mut self.odometry_rng);
        self.last_collided = motion.collided;
        self.pose = motion.pose;
        self.trajectory.push(motion.pose);
        self.steps += 1;
        self.observe()
    }

    /// One detector draw at the current pose (what [`Simulator::observe`] reports, with the
    /// object each detection came from).
    pub fn detect(&mut self) -> Vec<Sighting> {
        self.detector
            .detect(self.geometry, &self.pose, &mut self.detector_rng)
    }

    /// One range scan at the current pose (what [`Simulator::observe`] reports).
    pub fn scan(&mut self) -> RangeScan {
        self.range
            .scan(self.geometry, &self.pose, &mut self.range_rng)
    }

    /// The range sensor model.
    pub fn range_sensor(&self) -> &RangeSensor {
        &self.range
    }

    /// The true pose `T_world_robot` (for oracles, diagnostics and tests, as [`Simulator::truth`]).
    pub fn true_pose(&self) -> Pose2 {
        self.pose
    }

    /// Number of actions applied so far.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// True poses: the start, then the pose after each step (`steps() + 1` entries).
    pub fn trajectory(&self) -> &[Pose2] {
        &self.trajectory
    }

    /// The objects the detector knows (its landmarks).
    pub fn objects(&self) -> &[WorldObject] {
        self.detector.objects()
    }

    /// The geometry the robot moves in.
    pub fn geometry(&self) -> &G {
        self.geometry
    }
}
