//! Intersection of two circles, with an explicit tolerance.

use super::Point;

/// Intersections of the circle around `c1` of radius `r1` with the circle around
/// `c2` of radius `r2`: at most two points, and how many there are. Circles
/// whose gap or overlap is within `tol` count as touching and give their
/// tangent point; concentric circles give none.
pub fn circle_intersections(
    c1: Point,
    r1: f64,
    c2: Point,
    r2: f64,
    tol: f64,
) -> ([Point; 2], usize) {
    let (dx, dy) = (c2.x - c1.x, c2.y - c1.y);
    let d = (dx * dx + dy * dy).sqrt();
    let none = ([Point::default(); 2], 0);
    if d < 1e-15 || d > r1 + r2 + tol || d < (r1 - r2).abs() - tol {
        return none;
    }
    let a = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d);
    let h2 = r1 * r1 - a * a;
    let (ux, uy) = (dx / d, dy / d);
    let base = Point::new(c1.x + a * ux, c1.y + a * uy);
    if h2 <= 0.0 {
        return ([base, base], 1);
    }
    let h = h2.sqrt();
    if h < 1e-14 {
        return ([base, base], 1);
    }
    (
        [
            Point::new(base.x - h * uy, base.y + h * ux),
            Point::new(base.x + h * uy, base.y - h * ux),
        ],
        2,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_one_or_no_points() {
        let (p, m) =
            circle_intersections(Point::new(0.0, 0.0), 5.0, Point::new(8.0, 0.0), 5.0, 1e-9);
        assert_eq!(m, 2);
        for q in p {
            assert!((q.distance(Point::new(0.0, 0.0)) - 5.0).abs() < 1e-12);
            assert!((q.distance(Point::new(8.0, 0.0)) - 5.0).abs() < 1e-12);
        }
        let (p, m) = circle_intersections(
            Point::new(0.0, 0.0),
            1.0,
            Point::new(2.0 + 1e-10, 0.0),
            1.0,
            1e-9,
        );
        assert_eq!(m, 1);
        assert!((p[0].x - 1.0).abs() < 1e-9);
        assert_eq!(
            circle_intersections(Point::new(0.0, 0.0), 1.0, Point::new(3.0, 0.0), 1.0, 1e-9).1,
            0
        );
        assert_eq!(
            circle_intersections(Point::new(0.0, 0.0), 1.0, Point::new(0.0, 0.0), 1.0, 1e-9).1,
            0
        );
    }
}
