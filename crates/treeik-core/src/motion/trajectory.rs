//! Trajectories: where one moving part is at a given time. Circles and
//! figure eights are closed-form; keyframed paths are interpolated linearly
//! or by a cubic Hermite spline with Catmull-Rom tangents.

use crate::angle::sin_cos_deg;
use crate::geometry::Point;

/// How a keyframed path moves between its keyframes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// Straight lines at constant speed between keyframes.
    Linear,
    /// A cubic Hermite spline through the keyframes, with Catmull-Rom tangents
    /// (finite differences of the neighbouring keyframes, scaled by time).
    Smooth,
}

impl Interpolation {
    /// Every interpolation's name, as the file spells it.
    pub const NAMES: [&'static str; 2] = ["linear", "smooth"];

    /// The file's word for it.
    pub fn name(self) -> &'static str {
        match self {
            Interpolation::Linear => "linear",
            Interpolation::Smooth => "smooth",
        }
    }
}

/// One keyframe: a position at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Key {
    /// Seconds from the start of the motion.
    pub time: f64,
    /// Where the part is then.
    pub point: Point,
}

/// The path of one moving part.
#[derive(Debug, Clone, PartialEq)]
pub enum Trajectory {
    /// `centre + radius * (sin a, cos a)` with `a = phase + 360 t / period`
    /// (degrees; the board's direction convention, so it turns counter-clockwise
    /// as drawn; a negative period turns the other way).
    Circle {
        /// Centre.
        centre: Point,
        /// Radius.
        radius: f64,
        /// Seconds per turn (negative: the other way round).
        period: f64,
        /// Angle at time 0, degrees.
        phase: f64,
    },
    /// A figure eight (a 1:2 Lissajous curve) through its centre:
    /// `x = cx + width/2 * sin a`, `y = cy + height/2 * sin 2a`, `a` as for a circle.
    FigureEight {
        /// Centre (the crossing point).
        centre: Point,
        /// Total width.
        width: f64,
        /// Total height.
        height: f64,
        /// Seconds per figure.
        period: f64,
        /// Angle at time 0, degrees.
        phase: f64,
    },
    /// Keyframes, interpolated; the first is held before it, the last after it.
    Keys {
        /// Linear or smooth.
        interpolation: Interpolation,
        /// Keyframes, times strictly increasing.
        keys: Vec<Key>,
        /// Tangent (units per second) at each keyframe (smooth paths only).
        tangents: Vec<Point>,
    },
}

/// `(a - b) / d` for points.
fn slope(a: Point, b: Point, d: f64) -> Point {
    Point::new((a.x - b.x) / d, (a.y - b.y) / d)
}

/// The segment's cubic `p(s) = ((c3 s + c2) s + c1) s + c0`, `s` in `[0, 1]`,
/// for one coordinate.
fn hermite(p0: f64, p1: f64, m0: f64, m1: f64) -> [f64; 4] {
    [
        p0,
        m0,
        3.0 * (p1 - p0) - 2.0 * m0 - m1,
        2.0 * (p0 - p1) + m0 + m1,
    ]
}

fn cubic(c: [f64; 4], s: f64) -> f64 {
    ((c[3] * s + c[2]) * s + c[1]) * s + c[0]
}

/// The cubic's least and greatest value on `[0, 1]`.
fn cubic_range(c: [f64; 4]) -> (f64, f64) {
    let mut lo = c[0].min(cubic(c, 1.0));
    let mut hi = c[0].max(cubic(c, 1.0));
    // Roots of the derivative 3 c3 s^2 + 2 c2 s + c1.
    let (a, b, k) = (3.0 * c[3], 2.0 * c[2], c[1]);
    let mut roots = [f64::NAN; 2];
    if a.abs() > 1e-300 {
        let disc = b * b - 4.0 * a * k;
        if disc >= 0.0 {
            let r = disc.sqrt();
            roots = [(-b - r) / (2.0 * a), (-b + r) / (2.0 * a)];
        }
    } else if b.abs() > 1e-300 {
        roots[0] = -k / b;
    }
    for s in roots {
        if s > 0.0 && s < 1.0 {
            let v = cubic(c, s);
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo, hi)
}

impl Trajectory {
    /// A keyframed path; `closed` makes the tangents at both ends wrap around
    /// (a looping path that ends where it starts stays smooth through the seam).
    pub fn keyed(interpolation: Interpolation, keys: Vec<Key>, closed: bool) -> Trajectory {
        let n = keys.len();
        let mut tangents = Vec::new();
        if interpolation == Interpolation::Smooth && n >= 2 {
            tangents = vec![Point::default(); n];
            for i in 1..n - 1 {
                tangents[i] = slope(
                    keys[i + 1].point,
                    keys[i - 1].point,
                    keys[i + 1].time - keys[i - 1].time,
                );
            }
            if closed && n >= 3 {
                let span = (keys[1].time - keys[0].time) + (keys[n - 1].time - keys[n - 2].time);
                let m = slope(keys[1].point, keys[n - 2].point, span);
                tangents[0] = m;
                tangents[n - 1] = m;
            } else {
                tangents[0] = slope(keys[1].point, keys[0].point, keys[1].time - keys[0].time);
                tangents[n - 1] = slope(
                    keys[n - 1].point,
                    keys[n - 2].point,
                    keys[n - 1].time - keys[n - 2].time,
                );
            }
        }
        Trajectory::Keys {
            interpolation,
            keys,
            tangents,
        }
    }

    /// The position at the motion's own time `t` (see `Motion::local_time`).
    pub fn at(&self, t: f64) -> Point {
        match self {
            Trajectory::Circle {
                centre,
                radius,
                period,
                phase,
            } => {
                let (s, c) = sin_cos_deg(turn(t, *period, *phase));
                Point::new(centre.x + radius * s, centre.y + radius * c)
            }
            Trajectory::FigureEight {
                centre,
                width,
                height,
                period,
                phase,
            } => {
                let (s, c) = sin_cos_deg(turn(t, *period, *phase));
                Point::new(centre.x + 0.5 * width * s, centre.y + height * s * c)
            }
            Trajectory::Keys {
                interpolation,
                keys,
                tangents,
            } => {
                let first = keys[0];
                let last = keys[keys.len() - 1];
                if keys.len() == 1 || t <= first.time {
                    return first.point;
                }
                if t >= last.time {
                    return last.point;
                }
                let i = keys.partition_point(|k| k.time <= t) - 1;
                let (k0, k1) = (keys[i], keys[i + 1]);
                let h = k1.time - k0.time;
                let s = ((t - k0.time) / h).clamp(0.0, 1.0);
                match interpolation {
                    Interpolation::Linear => Point::new(
                        k0.point.x + s * (k1.point.x - k0.point.x),
                        k0.point.y + s * (k1.point.y - k0.point.y),
                    ),
                    Interpolation::Smooth => {
                        let (cx, cy) = segment_cubics(k0, k1, tangents[i], tangents[i + 1]);
                        Point::new(cubic(cx, s), cubic(cy, s))
                    }
                }
            }
        }
    }

    /// A box `(min x, min y, max x, max y)` holding every position of the path.
    pub fn bounds(&self) -> (f64, f64, f64, f64) {
        match self {
            Trajectory::Circle { centre, radius, .. } => (
                centre.x - radius,
                centre.y - radius,
                centre.x + radius,
                centre.y + radius,
            ),
            Trajectory::FigureEight {
                centre,
                width,
                height,
                ..
            } => (
                centre.x - 0.5 * width,
                centre.y - 0.5 * height,
                centre.x + 0.5 * width,
                centre.y + 0.5 * height,
            ),
            Trajectory::Keys {
                interpolation,
                keys,
                tangents,
            } => {
                let mut b = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
                for k in keys {
                    b = (
                        b.0.min(k.point.x),
                        b.1.min(k.point.y),
                        b.2.max(k.point.x),
                        b.3.max(k.point.y),
                    );
                }
                if *interpolation == Interpolation::Smooth {
                    // The spline may overshoot its keyframes between them.
                    for i in 0..keys.len().saturating_sub(1) {
                        let (cx, cy) =
                            segment_cubics(keys[i], keys[i + 1], tangents[i], tangents[i + 1]);
                        let (x0, x1) = cubic_range(cx);
                        let (y0, y1) = cubic_range(cy);
                        b = (b.0.min(x0), b.1.min(y0), b.2.max(x1), b.3.max(y1));
                    }
                }
                b
            }
        }
    }
}

/// The x and y cubics of the smooth segment from `k0` to `k1`.
fn segment_cubics(k0: Key, k1: Key, m0: Point, m1: Point) -> ([f64; 4], [f64; 4]) {
    let h = k1.time - k0.time;
    (
        hermite(k0.point.x, k1.point.x, h * m0.x, h * m1.x),
        hermite(k0.point.y, k1.point.y, h * m0.y, h * m1.y),
    )
}

/// The angle, degrees, of a periodic path at time `t`: the fraction of the
/// current turn first, so large times keep their precision.
fn turn(t: f64, period: f64, phase: f64) -> f64 {
    let turns = t / period;
    phase + 360.0 * (turns - turns.floor())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(time: f64, x: f64, y: f64) -> Key {
        Key {
            time,
            point: Point::new(x, y),
        }
    }

    #[test]
    fn circle_starts_below_its_centre_and_turns() {
        let c = Trajectory::Circle {
            centre: Point::new(4.0, 3.0),
            radius: 2.0,
            period: 4.0,
            phase: 0.0,
        };
        assert_eq!(c.at(0.0), Point::new(4.0, 5.0));
        assert_eq!(c.at(1.0), Point::new(6.0, 3.0));
        assert_eq!(c.at(2.0), Point::new(4.0, 1.0));
        assert_eq!(c.at(4.0), c.at(0.0));
    }

    #[test]
    fn figure_eight_crosses_its_centre_twice() {
        let e = Trajectory::FigureEight {
            centre: Point::new(0.0, 0.0),
            width: 4.0,
            height: 2.0,
            period: 8.0,
            phase: 0.0,
        };
        assert_eq!(e.at(0.0), Point::new(0.0, 0.0));
        assert_eq!(e.at(4.0).x.abs(), 0.0);
        assert_eq!(e.at(2.0), Point::new(2.0, 0.0));
        let p = e.at(1.0);
        assert!((p.y - 1.0).abs() < 1e-12, "{p:?}"); // sin 2a = 1 at a = 45
    }

    #[test]
    fn linear_keys_hold_their_ends() {
        let k = Trajectory::keyed(
            Interpolation::Linear,
            vec![key(1.0, 0.0, 0.0), key(3.0, 4.0, 2.0)],
            false,
        );
        assert_eq!(k.at(0.0), Point::new(0.0, 0.0));
        assert_eq!(k.at(2.0), Point::new(2.0, 1.0));
        assert_eq!(k.at(9.0), Point::new(4.0, 2.0));
    }

    #[test]
    fn smooth_keys_pass_through_every_keyframe_and_stay_in_bounds() {
        let keys = vec![
            key(0.0, 0.0, 0.0),
            key(1.0, 3.0, 1.0),
            key(1.5, 3.5, 4.0),
            key(4.0, 0.0, 0.0),
        ];
        let k = Trajectory::keyed(Interpolation::Smooth, keys.clone(), true);
        for kf in &keys {
            let p = k.at(kf.time);
            assert!(p.distance(kf.point) < 1e-12, "{p:?} {kf:?}");
        }
        let (x0, y0, x1, y1) = k.bounds();
        for i in 0..=4000 {
            let p = k.at(i as f64 * 0.001);
            assert!(p.x >= x0 - 1e-9 && p.x <= x1 + 1e-9 && p.y >= y0 - 1e-9 && p.y <= y1 + 1e-9);
        }
        // Closed: the tangent through the seam is shared, so the path is continuous there.
        assert!(k.at(4.0 - 1e-9).distance(k.at(0.0)) < 1e-6);
    }
}
