//! The navigation policy of the paper: waypoint selection and navigation-target sampling.
//!
//! **Selection** (paper, eq. "waypoint selection"): among the remaining waypoints `j`,
//! `w* = argmin_j ‖w_j ⊖ x_i‖² + α·u(w_j)`, where `‖w_j ⊖ x_i‖²` is the squared distance (m²)
//! between the waypoint's and the robot's estimated positions (the heading of a waypoint does
//! not matter for reaching it), and `u` is computed on the 2×2 position block of the waypoint's
//! marginal covariance (mixing m² and rad² in one trace would make α unit-dependent):
//! `tr(Σ⁻¹)` (1/m², [`Uncertainty::Information`], the paper's `tr Λ`) or `tr(Σ)` (m²,
//! [`Uncertainty::Covariance`]). Ties go to the lowest waypoint index.
//!
//! **Target**: a point drawn from `N(μ_xy, s²·Σ_xy)` restricted to navigable cells by rejection
//! sampling, falling back to the navigable cell nearest the mean.

use crate::config::{TargetConfig, Uncertainty};
use nalgebra::{Matrix2, Vector2};
use nlslam_nav::PlanningGrid;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// The posterior of one inferred waypoint, as the policy sees it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WaypointBelief {
    /// Index `j` of the waypoint in the inferred graph.
    pub index: usize,
    /// Mean `[x_m, y_m, theta_rad]`, world frame.
    pub mean: [f64; 3],
    /// Marginal covariance of the position `[x, y]` (m²), world frame, row-major.
    pub cov_xy: [[f64; 2]; 2],
}

impl WaypointBelief {
    fn cov(&self) -> Matrix2<f64> {
        Matrix2::new(
            self.cov_xy[0][0],
            self.cov_xy[0][1],
            self.cov_xy[1][0],
            self.cov_xy[1][1],
        )
    }
}

/// `u(w)`: the trace of the position information (1/m²) or covariance (m²). A singular
/// covariance has infinite information.
pub fn uncertainty(cov_xy: &[[f64; 2]; 2], kind: Uncertainty) -> f64 {
    let (a, b, c, d) = (cov_xy[0][0], cov_xy[0][1], cov_xy[1][0], cov_xy[1][1]);
    match kind {
        Uncertainty::Covariance => a + d,
        Uncertainty::Information => {
            // tr(Σ⁻¹) = (a + d) / det Σ for a 2×2 matrix.
            let det = a * d - b * c;
            if det > 0.0 {
                (a + d) / det
            } else {
                f64::INFINITY
            }
        }
    }
}

/// The selection score `‖w_j ⊖ x_i‖² + α·u(w_j)` of one waypoint from the position `robot_xy`.
pub fn selection_score(
    robot_xy: [f64; 2],
    w: &WaypointBelief,
    alpha: f64,
    kind: Uncertainty,
) -> f64 {
    let d2 = (w.mean[0] - robot_xy[0]).powi(2) + (w.mean[1] - robot_xy[1]).powi(2);
    if alpha == 0.0 {
        return d2;
    }
    d2 + alpha * uncertainty(&w.cov_xy, kind)
}

/// The remaining waypoint of least score (ties: lowest index); `None` when `remaining` is empty.
pub fn select_waypoint(
    robot_xy: [f64; 2],
    remaining: &[WaypointBelief],
    alpha: f64,
    kind: Uncertainty,
) -> Option<(usize, f64)> {
    let mut best: Option<(usize, f64)> = None;
    for w in remaining {
        let s = selection_score(robot_xy, w, alpha, kind);
        let better = match best {
            None => true,
            Some((bi, bs)) => s < bs || (s == bs && w.index < bi),
        };
        if better {
            best = Some((w.index, s));
        }
    }
    best
}

/// How a navigation target was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetSource {
    /// A draw from the posterior that fell on a navigable cell.
    Sampled,
    /// No draw was navigable: the navigable cell nearest the mean.
    NearestToMean,
    /// Nothing navigable nearby: the mean itself.
    Mean,
    /// No draw could be reached: the reachable place nearest the mean
    /// ([`crate::config::TargetConfig::reachable_radius_m`]).
    Reachable,
}

/// Draws a navigation target from `N(mean_xy, s²·cov_xy)` restricted to navigable cells of
/// `grid` (see the module docs).
pub fn sample_target<R: rand::Rng + ?Sized>(
    rng: &mut R,
    w: &WaypointBelief,
    grid: &PlanningGrid,
    config: &TargetConfig,
    snap_radius_m: f64,
) -> ([f64; 2], TargetSource) {
    let mean = Vector2::new(w.mean[0], w.mean[1]);
    let cov = w.cov() * config.sigma_scale.powi(2);
    let sym = (cov + cov.transpose()) * 0.5;
    if let Some(ch) = nalgebra::linalg::Cholesky::new(sym) {
        let l = ch.l();
        for _ in 0..config.max_draws {
            let z = Vector2::new(
                StandardNormal.sample(&mut *rng),
                StandardNormal.sample(&mut *rng),
            );
            let p = mean + l * z;
            if grid.is_navigable_point([p.x, p.y]) {
                return ([p.x, p.y], TargetSource::Sampled);
            }
        }
    }
    match grid.nearest_navigable([mean.x, mean.y], snap_radius_m) {
        Some(c) => (grid.center(c), TargetSource::NearestToMean),
        None => ([mean.x, mean.y], TargetSource::Mean),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nlslam_seed::{Purpose, Stream};

    fn belief(index: usize, x: f64, y: f64, var: f64) -> WaypointBelief {
        WaypointBelief {
            index,
            mean: [x, y, 0.0],
            cov_xy: [[var, 0.0], [0.0, var]],
        }
    }

    #[test]
    fn uncertainty_traces() {
        let c = [[2.0, 0.0], [0.0, 0.5]];
        assert_eq!(uncertainty(&c, Uncertainty::Covariance), 2.5);
        assert!((uncertainty(&c, Uncertainty::Information) - 2.5).abs() < 1e-12);
        assert!(uncertainty(&[[0.0; 2]; 2], Uncertainty::Information).is_infinite());
    }

    #[test]
    fn alpha_zero_picks_the_nearest() {
        let ws = [belief(1, 5.0, 0.0, 0.01), belief(2, 2.0, 0.0, 100.0)];
        for kind in [Uncertainty::Covariance, Uncertainty::Information] {
            assert_eq!(select_waypoint([0.0, 0.0], &ws, 0.0, kind).unwrap().0, 2);
        }
    }

    #[test]
    fn large_alpha_follows_the_uncertainty_measure() {
        // w1 far and precise, w2 near and vague.
        let ws = [belief(1, 5.0, 0.0, 0.01), belief(2, 2.0, 0.0, 100.0)];
        // Covariance: penalises the vague one -> picks the precise far one.
        assert_eq!(
            select_waypoint([0.0, 0.0], &ws, 1e3, Uncertainty::Covariance)
                .unwrap()
                .0,
            1
        );
        // Information (the paper, literally): penalises the precise one -> picks the vague.
        assert_eq!(
            select_waypoint([0.0, 0.0], &ws, 1e3, Uncertainty::Information)
                .unwrap()
                .0,
            2
        );
        assert_eq!(
            select_waypoint([0.0, 0.0], &[], 1.0, Uncertainty::Covariance),
            None
        );
    }

    #[test]
    fn ties_go_to_the_lowest_index() {
        let ws = [belief(3, 1.0, 0.0, 1.0), belief(2, -1.0, 0.0, 1.0)];
        assert_eq!(
            select_waypoint([0.0, 0.0], &ws, 1.0, Uncertainty::Covariance)
                .unwrap()
                .0,
            2
        );
    }

    fn open_grid_with_block() -> PlanningGrid {
        // 10 m × 10 m at 0.1 m; a blocked square [4, 6)² in the middle.
        let (w, h) = (100, 100);
        let mut nav = vec![true; w * h];
        for j in 40..60 {
            for i in 40..60 {
                nav[j * w + i] = false;
            }
        }
        PlanningGrid::new([0.0, 0.0], 0.1, w, h, nav).unwrap()
    }

    #[test]
    fn targets_are_navigable_and_follow_the_posterior() {
        let g = open_grid_with_block();
        let cfg = TargetConfig::default();
        let w = belief(1, 2.0, 2.0, 0.25);
        let mut rng = Stream::new(7, "t", Purpose::Policy);
        let n = 2000;
        let (mut sx, mut sy, mut sxx) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let (p, src) = sample_target(&mut rng, &w, &g, &cfg, 3.0);
            assert_eq!(src, TargetSource::Sampled);
            assert!(g.is_navigable_point(p));
            sx += p[0];
            sy += p[1];
            sxx += (p[0] - 2.0).powi(2);
        }
        let (mx, my, vx) = (sx / n as f64, sy / n as f64, sxx / n as f64);
        // Mean within ~4 standard errors (σ/√n ≈ 0.011), variance within 10 %.
        assert!(
            (mx - 2.0).abs() < 0.05 && (my - 2.0).abs() < 0.05,
            "{mx} {my}"
        );
        assert!((vx - 0.25).abs() < 0.025, "{vx}");
        // A tight posterior inside the block falls back to the nearest navigable cell.
        let inside = belief(1, 5.0, 5.05, 1e-4);
        let (p, src) = sample_target(&mut rng, &inside, &g, &cfg, 3.0);
        assert_eq!(src, TargetSource::NearestToMean);
        assert!(g.is_navigable_point(p));
        assert!((p[0] - 5.05).abs() < 1e-9 || (p[1] - 5.05).abs() < 1.01);
    }

    #[test]
    fn same_seed_same_targets() {
        let g = open_grid_with_block();
        let w = belief(1, 3.0, 3.0, 1.0);
        let draw = |seed| {
            let mut rng = Stream::new(seed, "ep", Purpose::Policy);
            (0..5)
                .map(|_| sample_target(&mut rng, &w, &g, &TargetConfig::default(), 3.0).0)
                .collect::<Vec<_>>()
        };
        assert_eq!(draw(1), draw(1));
        assert_ne!(draw(1), draw(2));
    }
}
