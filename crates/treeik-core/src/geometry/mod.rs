//! Planar geometry: points, closed segments, their intersection with an
//! explicit tolerance, circle-circle intersection, and a uniform grid that
//! indexes obstacle segments.

mod circle_circle;
pub(crate) mod grid;
mod hypot;
mod segment;
mod segment_segment;

pub use circle_circle::circle_intersections;
pub use grid::{Boxes, IndexScratch, ObstacleIndex};
pub use hypot::{hypot, hypot_lanes};
pub use segment::{Point, Segment};
pub use segment_segment::{
    closest_point, closest_points, meet_within_boxes, segment_distance, segment_segment,
    segments_meet, Intersection,
};

/// Default tolerance (board units) under which two segments count as touching.
pub const DEFAULT_EPSILON: f64 = 1e-9;
