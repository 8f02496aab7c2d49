//! What the generator and the validator need from a world: its objects, navigability,
//! line of sight and geodesic distance fields.
//!
//! [`NavWorld`] is implemented for the world crate's worlds by [`crate::WorldMap`]; tests may
//! implement it for small synthetic worlds.

use crate::route::Point;
use nlslam_world::WorldObject;

/// A geodesic distance field from one source point over the navigable space.
pub trait DistanceToSource {
    /// Geodesic distance from `p` to the source, metres (`None` when unreachable or outside).
    fn distance_m(&self, p: Point) -> Option<f64>;
    /// A shortest path from `p` to the source (first point near `p`, last near the source).
    fn path_to_source(&self, p: Point) -> Option<Vec<Point>>;
}

/// A world the generator can make routes in.
pub trait NavWorld {
    /// The world's name (its file name, for episodes).
    fn name(&self) -> &str;
    /// Axis-aligned bounds of the navigable area, `(min, max)`, metres.
    fn bounds(&self) -> (Point, Point);
    /// Resolution at which navigability is checked along segments, metres.
    fn resolution_m(&self) -> f64;
    /// The world's objects, in a stable order.
    fn objects(&self) -> &[WorldObject];
    /// Whether a robot centred at `p` is collision free (robot radius included) on the planning
    /// grid (inflated, conservative).
    fn is_navigable(&self, p: Point) -> bool;
    /// Whether the robot disc centred at `p` is free by the **simulator's own collision test**
    /// (exact geometry, not the planning grid): an episode whose start or path fails it would be
    /// refused or blocked by the simulator. Worlds whose planning grid is their exact geometry
    /// (as the `testing` feature's `synthetic::SyntheticWorld`) keep the default,
    /// [`NavWorld::is_navigable`].
    fn disc_free(&self, p: Point) -> bool {
        self.is_navigable(p)
    }
    /// Whether object `object_id` is in line of sight from `from` (not blocked by walls or other
    /// blocking objects).
    fn visible(&self, from: Point, object_id: u32) -> bool;
    /// The geodesic distance field from `source` (`None` if `source` is not navigable).
    fn distance_field(&self, source: Point) -> Option<Box<dyn DistanceToSource + '_>>;
}
