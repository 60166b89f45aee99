//! Points and closed segments.

use serde::{Deserialize, Serialize};

/// A point of the board, `x` to the right, `y` downward as the board is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// Horizontal coordinate.
    pub x: f64,
    /// Vertical coordinate.
    pub y: f64,
}

impl Point {
    /// A point from its coordinates.
    pub const fn new(x: f64, y: f64) -> Self {
        Point { x, y }
    }

    /// Euclidean distance to another point (the engine's own [`hypot`](super::hypot)).
    #[inline]
    pub fn distance(self, other: Point) -> f64 {
        super::hypot(self.x - other.x, self.y - other.y)
    }
}

/// A closed segment between two points.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Segment {
    /// First end.
    pub a: Point,
    /// Second end.
    pub b: Point,
}

impl Segment {
    /// A segment from its two ends.
    pub const fn new(a: Point, b: Point) -> Self {
        Segment { a, b }
    }

    /// A segment from `x1 y1 x2 y2`.
    pub const fn from_coords(x1: f64, y1: f64, x2: f64, y2: f64) -> Self {
        Segment {
            a: Point::new(x1, y1),
            b: Point::new(x2, y2),
        }
    }

    /// Its length.
    pub fn length(&self) -> f64 {
        self.a.distance(self.b)
    }

    /// Axis-aligned bounding box `(min_x, min_y, max_x, max_y)`.
    pub fn bbox(&self) -> (f64, f64, f64, f64) {
        (
            self.a.x.min(self.b.x),
            self.a.y.min(self.b.y),
            self.a.x.max(self.b.x),
            self.a.y.max(self.b.y),
        )
    }

    /// The same segment moved by `(dx, dy)`.
    pub fn translated(&self, dx: f64, dy: f64) -> Segment {
        Segment::from_coords(self.a.x + dx, self.a.y + dy, self.b.x + dx, self.b.y + dy)
    }
}
