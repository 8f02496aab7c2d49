//! Qualitative pictures of one episode, as in the paper's figures: the world, the reference
//! (ground-truth) path, the agent's path, the start and the goal, and — from an agent trace
//! (`nlslam-trace/1`, written by `nlslam run --trace`) — the inferred waypoints and landmarks
//! with their 2σ covariance ellipses at chosen steps. Drawn with the world crate's SVG renderer.

use nalgebra::{Matrix2, Point2};
use nlslam_agent::TraceFile;
use nlslam_world::{RenderStyle, World, WorldSvg};

/// Colours of the overlays.
const REFERENCE: &str = "#2ca02c";
const AGENT: &str = "#1f77b4";
const GOAL: &str = "#d62728";
const WAYPOINT: &str = "#9467bd";
const LANDMARK: &str = "#ff7f0e";
/// Line widths and marker radii, metres.
const PATH_W_M: f64 = 0.06;
const MARK_M: f64 = 0.12;
/// Ellipses at this many standard deviations.
const N_SIGMA: f64 = 2.0;

/// What to draw over the world.
pub struct EpisodePicture<'a> {
    /// Reference path (world frame, m).
    pub reference_path: &'a [[f64; 2]],
    /// The agent's true positions.
    pub path: &'a [[f64; 2]],
    /// The goal.
    pub goal: [f64; 2],
    /// Optional agent trace.
    pub trace: Option<&'a TraceFile>,
    /// Trace steps whose estimates are drawn (empty: the last step).
    pub steps: &'a [usize],
}

fn pts(p: &[[f64; 2]]) -> Vec<Point2<f64>> {
    p.iter().map(|q| Point2::new(q[0], q[1])).collect()
}

/// The SVG document.
pub fn render_episode(world: &World, pic: &EpisodePicture<'_>) -> String {
    let mut svg = WorldSvg::new(world, &RenderStyle::default());
    svg.polyline(&pts(pic.reference_path), REFERENCE, PATH_W_M);
    svg.polyline(&pts(pic.path), AGENT, PATH_W_M);
    if let Some(s) = pic.path.first() {
        svg.point(Point2::new(s[0], s[1]), AGENT, MARK_M);
    }
    let goal = Point2::new(pic.goal[0], pic.goal[1]);
    svg.circle(goal, MARK_M * 2.0, GOAL, PATH_W_M);
    svg.point(goal, GOAL, MARK_M);
    if let Some(t) = pic.trace {
        let chosen: Vec<usize> = if pic.steps.is_empty() {
            t.trace.steps.last().map(|s| s.step).into_iter().collect()
        } else {
            pic.steps.to_vec()
        };
        for st in t.trace.steps.iter().filter(|s| chosen.contains(&s.step)) {
            for w in &st.waypoints {
                let m = Point2::new(w.mean[0], w.mean[1]);
                let c = Matrix2::new(
                    w.cov_xy[0][0],
                    w.cov_xy[0][1],
                    w.cov_xy[1][0],
                    w.cov_xy[1][1],
                );
                svg.covariance_ellipse(m, &c, N_SIGMA, WAYPOINT);
                svg.pose(m, w.mean[2], WAYPOINT, 0.4);
                svg.text(m, &format!("w{}@{}", w.index, st.step), WAYPOINT, 10.0);
            }
            for l in &st.landmarks {
                let m = Point2::new(l.mean[0], l.mean[1]);
                let c = Matrix2::new(l.cov[0][0], l.cov[0][1], l.cov[1][0], l.cov[1][1]);
                svg.covariance_ellipse(m, &c, N_SIGMA, LANDMARK);
                svg.point(m, LANDMARK, MARK_M * 0.6);
                svg.text(m, &l.label, LANDMARK, 9.0);
            }
            let p = st.estimated_pose;
            svg.pose(Point2::new(p[0], p[1]), p[2], AGENT, 0.4);
        }
    }
    svg.finish()
}
