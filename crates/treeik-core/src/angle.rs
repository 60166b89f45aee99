//! Degrees: exact-at-quadrant sine and cosine, wrapping, circular arithmetic.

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
    fn wrapping() {
        assert_eq!(wrap360(370.0), 10.0);
        assert_eq!(wrap360(-10.0), 350.0);
        assert_eq!(wrap360(-1e-20), 0.0);
        assert_eq!(shortest_difference(350.0, 10.0), 20.0);
        assert_eq!(shortest_difference(10.0, 350.0), -20.0);
    }
}
