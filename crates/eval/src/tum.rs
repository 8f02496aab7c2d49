//! Trajectories in the TUM RGB-D format, the plain text that evo (`evo_ape tum`), the TUM
//! benchmark scripts and most SLAM tools read: one line per pose,
//! `timestamp tx ty tz qx qy qz qw`, space separated.
//!
//! nlslam's robot moves in the plane: `tz = 0`, and the heading θ is the rotation about z,
//! `q = (0, 0, sin θ/2, cos θ/2)`. The simulator has no clock (one VLN-CE action per step), so
//! the timestamp is the step index times [`STEP_PERIOD_S`]: line `k` of both files is the pose
//! after `k` motions. Both files are in the world frame from the same start, so they compare
//! without alignment (`evo_ape tum true.tum est.tum`, no `--align`).
//!
//! Per episode, two files: `<id>.true.tum` (the simulator's true poses, which the method never
//! saw) and `<id>.est.tum` (the method's own estimate at each step: the SLAM estimate for
//! nlslam, dead reckoning for the baselines, [`nlslam_sim::Agent::estimated_pose`]). Only the
//! steps the method estimated are written, to both files (an episode cut by the step limit has
//! no estimate of its last pose; an agent without an estimate writes none).

use nlslam_rollout::Rollout;
use nlslam_sim::Pose2;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Seconds per step in the timestamps (one VLN-CE action per step).
pub const STEP_PERIOD_S: f64 = 1.0;

/// The TUM text of `poses`: one `(step index, T_world_robot)` per line. Numbers are
/// written in Rust's shortest round-trip form, so a reader gets the same `f64` back.
pub fn tum_text(poses: &[(usize, Pose2)]) -> String {
    let mut s = String::with_capacity(poses.len() * 96);
    for (k, p) in poses {
        let Pose2 {
            x_m: x,
            y_m: y,
            theta_rad: theta,
        } = p;
        let (qz, qw) = (theta / 2.0).sin_cos();
        let t = *k as f64 * STEP_PERIOD_S;
        // `writeln!` into a String cannot fail.
        let _ = writeln!(s, "{t:?} {x:?} {y:?} 0.0 0.0 0.0 {qz:?} {qw:?}");
    }
    s
}

/// The two trajectories of `rollout` as TUM text: `(true, estimated)`, over the steps the
/// method estimated.
pub fn tum_pair(rollout: &Rollout) -> (String, String) {
    let pairs = rollout.estimate_pairs();
    let truth: Vec<(usize, Pose2)> = pairs.iter().map(|&(k, _, t)| (k, t)).collect();
    let est: Vec<(usize, Pose2)> = pairs.iter().map(|&(k, e, _)| (k, e)).collect();
    (tum_text(&truth), tum_text(&est))
}

/// The file names of episode `id`'s trajectories in `dir`: `(true, estimated)`.
pub fn tum_paths(dir: &Path, id: &str) -> (PathBuf, PathBuf) {
    (
        dir.join(format!("{id}.true.tum")),
        dir.join(format!("{id}.est.tum")),
    )
}

/// Writes `<id>.true.tum` and `<id>.est.tum` of `rollout` into `dir` (created if needed),
/// atomically each; returns their paths.
pub fn write_tum(
    dir: &Path,
    id: &str,
    rollout: &Rollout,
) -> Result<(PathBuf, PathBuf), crate::EvalError> {
    std::fs::create_dir_all(dir).map_err(|e| crate::EvalError::io(dir, e))?;
    let (t_path, e_path) = tum_paths(dir, id);
    let (truth, est) = tum_pair(rollout);
    for (path, text) in [(&t_path, truth), (&e_path, est)] {
        crate::rundir::write_atomic(path, text.as_bytes())?;
    }
    Ok((t_path, e_path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_is_a_rotation_about_z() {
        let s = tum_text(&[
            (0, Pose2::new(1.0, 2.0, 0.0)),
            (3, Pose2::new(0.5, -1.0, std::f64::consts::PI)),
        ]);
        let lines: Vec<&str> = s.lines().collect();
        assert_eq!(lines[0], "0.0 1.0 2.0 0.0 0.0 0.0 0.0 1.0");
        let f: Vec<f64> = lines[1].split(' ').map(|v| v.parse().unwrap()).collect();
        assert_eq!(f[0], 3.0 * STEP_PERIOD_S);
        assert_eq!(&f[1..6], &[0.5, -1.0, 0.0, 0.0, 0.0]);
        assert!((f[6] - 1.0).abs() < 1e-15 && f[7].abs() < 1e-15);
    }
}
