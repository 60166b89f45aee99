//! Degrees: exact-at-quadrant sine and cosine, wrapping, circular arithmetic,
//! directions of segments and fitting an angle into a joint's range.

use crate::geometry::Point;
use crate::tree::Edge;

/// Tolerance (degrees) of the joint-limit checks of exact constructions.
pub const EXACT_TOL: f64 = 1e-7;

/// Direction (degrees) of the edge from `a` to `b` in the kinematics'
/// convention: `(sin d, cos d)` points along it.
#[inline]
pub fn direction(a: Point, b: Point) -> f64 {
    (b.x - a.x).atan2(b.y - a.y).to_degrees()
}

/// `angle` moved by whole turns into the joint's range, if it fits (within
/// [`EXACT_TOL`]; the result is clamped into the range).
pub fn fit_angle(e: &Edge, angle: f64) -> Option<f64> {
    fit_angle_within(e, angle, EXACT_TOL)
}

/// As [`fit_angle`], accepting angles up to `tol` degrees outside the range
/// (clamped onto it): sampled joints are only accurate to their sampling step,
/// and the refinement closes the gap.
pub fn fit_angle_within(e: &Edge, angle: f64, tol: f64) -> Option<f64> {
    if e.is_free() {
        return Some(e.clamp_angle(angle));
    }
    let k = ((e.min - tol - angle) / 360.0).ceil();
    let a = angle + 360.0 * k;
    (a <= e.max + tol).then(|| a.clamp(e.min, e.max))
}

/// Wrap `deg` into `[0, 360)`.
#[inline]
pub fn wrap360(deg: f64) -> f64 {
    let r = deg.rem_euclid(360.0);
    if r >= 360.0 {
        0.0
    } else {
        r
    }
}

/// Signed shortest difference `b - a` on the circle, in `[-180, 180)`.
#[inline]
pub fn shortest_difference(a: f64, b: f64) -> f64 {
    let d = (b - a).rem_euclid(360.0);
    if d >= 180.0 {
        d - 360.0
    } else {
        d
    }
}

/// `(sin, cos)` of an angle in degrees, exact at multiples of 90 degrees.
///
/// The angle is reduced to a quadrant first, so `sin(180)` is `0`, not
/// `1.2e-16`: the report's exact solution evaluates to a score of exactly 0.
#[inline]
pub fn sin_cos_deg(deg: f64) -> (f64, f64) {
    let q = (deg / 90.0).round();
    let r = (deg - q * 90.0).to_radians();
    let (s, c) = if r == 0.0 { (0.0, 1.0) } else { r.sin_cos() };
    match (q as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadrants_are_exact() {
        assert_eq!(sin_cos_deg(0.0), (0.0, 1.0));
        assert_eq!(sin_cos_deg(90.0), (1.0, -0.0));
        assert_eq!(sin_cos_deg(180.0).1, -1.0);
        assert_eq!(sin_cos_deg(180.0).0.abs(), 0.0);
        assert_eq!(sin_cos_deg(-90.0).0, -1.0);
        assert_eq!(sin_cos_deg(450.0).0, 1.0);
        for d in [-721.3, -45.0, 12.5, 89.9, 200.0, 359.0, 1e4 + 0.3] {
            let (s, c) = sin_cos_deg(d);
            assert!((s - d.to_radians().sin()).abs() < 1e-12, "{d}");
            assert!((c - d.to_radians().cos()).abs() < 1e-12, "{d}");
        }
    }

    #[test]
    fn angles_fit_by_whole_turns() {
        let e = Edge {
            path: "L".into(),
            length: 1.0,
            min: -30.0,
            max: 30.0,
        };
        assert_eq!(fit_angle(&e, 350.0), Some(-10.0));
        assert_eq!(fit_angle(&e, 31.0), None);
        assert_eq!(fit_angle_within(&e, 31.0, 2.0), Some(30.0));
        assert!((direction(Point::new(0.0, 0.0), Point::new(1.0, 0.0)) - 90.0).abs() < 1e-12);
    }

    #[test]
    fn wrapping() {
        assert_eq!(wrap360(370.0), 10.0);
        assert_eq!(wrap360(-10.0), 350.0);
        assert_eq!(wrap360(-1e-20), 0.0);
        assert_eq!(shortest_difference(350.0, 10.0), 20.0);
        assert_eq!(shortest_difference(10.0, 350.0), -20.0);
    }
}
