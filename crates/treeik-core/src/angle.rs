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

/// Above this many degrees an angle is first reduced modulo 360 (the quadrant
/// trick of [`sin_cos_deg`] needs `|deg / 90|` well below 2^51).
pub const REDUCE_ABOVE: f64 = 1e14;

/// `1.5 * 2^52`: adding it rounds a double of magnitude below 2^51 to an integer
/// (ties to even) and leaves that integer in the low bits of the mantissa.
const SHIFTER: f64 = 6_755_399_441_055_744.0;

/// Taylor coefficients of `sin x / x - 1` in `x^2` (terms `x^3 .. x^17`): on the
/// reduced range `|x| <= pi/4` the first term left out, `x^19 / 19!`, is below
/// 1e-19, so the result is within about one unit in the last place.
const SIN: [f64; 8] = [
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5_040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 1_307_674_368_000.0,
    1.0 / 355_687_428_096_000.0,
];

/// Taylor coefficients of `(cos x - 1) / x^2` in `x^2` (terms `x^2 .. x^16`;
/// `x^18 / 18!` is below 3e-18 on the reduced range).
const COS: [f64; 8] = [
    -1.0 / 2.0,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
];

/// `(sin, cos)` of an angle in degrees, exact at multiples of 90 degrees.
///
/// The angle is reduced to a quadrant in degrees first (exactly: `deg - 90 q`),
/// so `sin(180)` is `0`, not `1.2e-16`, and the report's exact solution
/// evaluates to a score of exactly 0. On the reduced range the sine and cosine
/// are polynomials, with no branch and no call into the C library, so a loop
/// over many angles vectorises: this is the one sine and cosine of the
/// kinematics, for single poses and batches alike. Accurate to about one unit
/// in the last place (the tests compare with the C library's within 1e-15).
#[inline(always)]
pub fn sin_cos_deg(deg: f64) -> (f64, f64) {
    if deg.abs() > REDUCE_ABOVE {
        return sin_cos_reduced(deg % 360.0);
    }
    sin_cos_reduced(deg)
}

/// [`sin_cos_deg`] for `|deg| <= 1e14` (or NaN): no branch, so loops over it vectorise.
#[inline(always)]
pub fn sin_cos_reduced(deg: f64) -> (f64, f64) {
    let shifted = deg * (1.0 / 90.0) + SHIFTER;
    let q = shifted - SHIFTER;
    // The quadrant q mod 4 is in the mantissa's low bits (two's complement, as
    // 2^52 is a multiple of 4).
    let k = shifted.to_bits();
    let x = (deg - q * 90.0) * (std::f64::consts::PI / 180.0);
    let x2 = x * x;
    let mut ps = SIN[7];
    let mut pc = COS[7];
    for i in (0..7).rev() {
        ps = ps * x2 + SIN[i];
        pc = pc * x2 + COS[i];
    }
    let s = x + x * x2 * ps;
    let c = 1.0 + x2 * pc;
    // Quadrant 1: (c, -s); 2: (-s, -c); 3: (-c, s).
    let swap = k & 1 == 1;
    let (s, c) = if swap { (c, s) } else { (s, c) };
    let sin_sign = (k & 2) << 62;
    let cos_sign = (k.wrapping_add(1) & 2) << 62;
    (
        f64::from_bits(s.to_bits() ^ sin_sign),
        f64::from_bits(c.to_bits() ^ cos_sign),
    )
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
    fn polynomials_match_the_c_library() {
        // Reduced exactly in degrees, the polynomials are within about one unit in
        // the last place of the C library's sine and cosine of the reduced angle.
        let mut r = crate::rng::Rng::new(3);
        let mut worst: f64 = 0.0;
        for i in 0..200_000 {
            let d = match i % 4 {
                0 => r.uniform(-45.0, 45.0),
                1 => r.uniform(-720.0, 720.0),
                2 => r.uniform(-1e6, 1e6),
                _ => 45.0 * (r.uniform(-40.0, 40.0)).round() + r.uniform(-1e-9, 1e-9),
            };
            let (s, c) = sin_cos_deg(d);
            let q = (d / 90.0).round();
            let x = (d - q * 90.0).to_radians();
            let (s0, c0) = x.sin_cos();
            let (s0, c0) = match (q as i64).rem_euclid(4) {
                0 => (s0, c0),
                1 => (c0, -s0),
                2 => (-s0, -c0),
                _ => (-c0, s0),
            };
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
            assert!(s * s + c * c - 1.0 < 4e-16, "{d}");
        }
        assert!(worst <= 2.3e-16, "worst difference {worst:e}");
    }

    #[test]
    fn huge_and_odd_angles() {
        let (s, c) = sin_cos_deg(3.6e20 + 90.0);
        assert!((s * s + c * c - 1.0).abs() < 1e-15);
        let (s, c) = sin_cos_deg(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        assert_eq!(sin_cos_deg(-0.0).1, 1.0);
        assert_eq!(sin_cos_deg(-180.0).1, -1.0);
        assert_eq!(sin_cos_deg(-270.0).0, 1.0);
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
