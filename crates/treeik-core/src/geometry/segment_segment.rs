//! Intersection of two closed segments with an explicit tolerance.
//!
//! Two segments *meet* when some point of one lies within `epsilon` of the
//! other (touching and collinear overlap count; the original program counted
//! such contacts as crossings too).

use super::segment::{Point, Segment};

/// How two closed segments meet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Intersection {
    /// They do not meet.
    None,
    /// They meet in one point (a crossing or a touch).
    Point(Point),
    /// They are collinear and share a stretch from the first point to the second.
    Overlap(Point, Point),
}

#[inline(always)]
fn cross(o: Point, a: Point, b: Point) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

/// The point of the closed segment `s` closest to `p`.
pub fn closest_point(p: Point, s: &Segment) -> Point {
    let dx = s.b.x - s.a.x;
    let dy = s.b.y - s.a.y;
    let len2 = dx * dx + dy * dy;
    if len2 == 0.0 {
        return s.a;
    }
    let t = (((p.x - s.a.x) * dx + (p.y - s.a.y) * dy) / len2).clamp(0.0, 1.0);
    Point::new(s.a.x + t * dx, s.a.y + t * dy)
}

/// Distance from `p` to the closed segment `s`.
pub(crate) fn point_segment_distance(p: Point, s: &Segment) -> f64 {
    p.distance(closest_point(p, s))
}

/// Whether the closed segments `s` and `t` meet within `epsilon`.
///
/// This is the hot path of evaluation: a bounding-box rejection, then four
/// orientation tests. Whenever an orientation is within tolerance of zero the
/// answer is settled by point-to-segment distances, which makes touching,
/// endpoints on segments and collinear overlaps exact.
#[inline]
pub fn segments_meet(s: &Segment, t: &Segment, epsilon: f64) -> bool {
    let (sx0, sy0, sx1, sy1) = s.bbox();
    let (tx0, ty0, tx1, ty1) = t.bbox();
    if sx1 + epsilon < tx0 || tx1 + epsilon < sx0 || sy1 + epsilon < ty0 || ty1 + epsilon < sy0 {
        return false;
    }
    meet_within_boxes(s, t, epsilon, s.length(), t.length())
}

/// [`segments_meet`] after its bounding-box rejection, given both lengths
/// (`s.length()` and `t.length()`, so a caller testing one edge against many
/// obstacles computes each once): the same answer, to the last bit.
#[inline]
pub fn meet_within_boxes(s: &Segment, t: &Segment, epsilon: f64, ls: f64, lt: f64) -> bool {
    let d1 = cross(s.a, s.b, t.a);
    let d2 = cross(s.a, s.b, t.b);
    let d3 = cross(t.a, t.b, s.a);
    let d4 = cross(t.a, t.b, s.b);
    let tol_s = epsilon * ls;
    let tol_t = epsilon * lt;
    let strict = |d: f64, tol: f64| d.abs() > tol;
    if strict(d1, tol_s) && strict(d2, tol_s) && strict(d3, tol_t) && strict(d4, tol_t) {
        return (d1 > 0.0) != (d2 > 0.0) && (d3 > 0.0) != (d4 > 0.0);
    }
    // Some end lies (nearly) on the other segment's line: decide by distances.
    if (d1 > 0.0) != (d2 > 0.0)
        && strict(d1, tol_s)
        && strict(d2, tol_s)
        && (d3 > 0.0) != (d4 > 0.0)
    {
        // t's ends are strictly on both sides of s's line and s's ends are on opposite
        // (or touching) sides of t's line: they cross.
        return true;
    }
    if (d3 > 0.0) != (d4 > 0.0)
        && strict(d3, tol_t)
        && strict(d4, tol_t)
        && (d1 > 0.0) != (d2 > 0.0)
    {
        return true;
    }
    point_segment_distance(t.a, s) <= epsilon
        || point_segment_distance(t.b, s) <= epsilon
        || point_segment_distance(s.a, t) <= epsilon
        || point_segment_distance(s.b, t) <= epsilon
}

/// How the closed segments `s` and `t` meet, within `epsilon`.
pub fn segment_segment(s: &Segment, t: &Segment, epsilon: f64) -> Intersection {
    if !segments_meet(s, t, epsilon) {
        return Intersection::None;
    }
    let r = Point::new(s.b.x - s.a.x, s.b.y - s.a.y);
    let q = Point::new(t.b.x - t.a.x, t.b.y - t.a.y);
    let denom = r.x * q.y - r.y * q.x;
    let ls = s.length();
    let lt = t.length();
    if denom.abs() > epsilon * ls.max(1e-300) * lt.max(1e-300) && ls > 0.0 && lt > 0.0 {
        let w = Point::new(t.a.x - s.a.x, t.a.y - s.a.y);
        let u = ((w.x * q.y - w.y * q.x) / denom).clamp(0.0, 1.0);
        return Intersection::Point(Point::new(s.a.x + u * r.x, s.a.y + u * r.y));
    }
    // Parallel (collinear, since they meet): project everything on the longer one.
    let (base, other) = if ls >= lt { (s, t) } else { (t, s) };
    let len2 = {
        let d = Point::new(base.b.x - base.a.x, base.b.y - base.a.y);
        d.x * d.x + d.y * d.y
    };
    if len2 == 0.0 {
        return Intersection::Point(base.a);
    }
    let param = |p: Point| {
        ((p.x - base.a.x) * (base.b.x - base.a.x) + (p.y - base.a.y) * (base.b.y - base.a.y)) / len2
    };
    let (mut t0, mut t1) = (param(other.a), param(other.b));
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    let lo = t0.max(0.0);
    let hi = t1.min(1.0);
    let at = |u: f64| {
        Point::new(
            base.a.x + u * (base.b.x - base.a.x),
            base.a.y + u * (base.b.y - base.a.y),
        )
    };
    if (hi - lo) * len2.sqrt() <= epsilon {
        Intersection::Point(at(lo.min(hi).clamp(0.0, 1.0)))
    } else {
        Intersection::Overlap(at(lo), at(hi))
    }
}

/// The closest points of two closed segments that do not meet: (on `s`, on
/// `t`), the first of the four end-to-segment candidates (the ends of `t` on
/// `s`, then the ends of `s` on `t`) at the smallest distance.
pub fn closest_points(s: &Segment, t: &Segment) -> (Point, Point) {
    let candidates = [
        (closest_point(t.a, s), t.a),
        (closest_point(t.b, s), t.b),
        (s.a, closest_point(s.a, t)),
        (s.b, closest_point(s.b, t)),
    ];
    let mut best = candidates[0];
    for c in &candidates[1..] {
        if c.0.distance(c.1) < best.0.distance(best.1) {
            best = *c;
        }
    }
    best
}

/// Distance between the closed segments `s` and `t`: 0 where they meet,
/// else the distance of their closest points ([`closest_points`]: the smallest
/// distance from an end of one to the other).
pub fn segment_distance(s: &Segment, t: &Segment) -> f64 {
    if segments_meet(s, t, 0.0) {
        return 0.0;
    }
    let (on_s, on_t) = closest_points(s, t);
    on_s.distance(on_t)
}
