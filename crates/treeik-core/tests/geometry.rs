//! Closed-segment intersection edge cases, the tolerance, and the grid index
//! against a brute-force scan.

use proptest::prelude::*;
use treeik_core::geometry::{segment_segment, segments_meet, Intersection, ObstacleIndex};
use treeik_core::{Point, Segment};

const EPS: f64 = 1e-9;

fn seg(x1: f64, y1: f64, x2: f64, y2: f64) -> Segment {
    Segment::from_coords(x1, y1, x2, y2)
}

fn reversed(s: Segment) -> Segment {
    Segment::new(s.b, s.a)
}

/// `segments_meet` must not depend on the order of the segments or of their ends.
fn meet_all_ways(s: Segment, t: Segment, eps: f64) -> bool {
    let r = segments_meet(&s, &t, eps);
    for (a, b) in [
        (t, s),
        (reversed(s), t),
        (s, reversed(t)),
        (reversed(t), reversed(s)),
    ] {
        assert_eq!(
            segments_meet(&a, &b, eps),
            r,
            "asymmetric answer for {a:?} / {b:?}"
        );
    }
    r
}

fn close(p: Point, x: f64, y: f64) -> bool {
    (p.x - x).abs() < 1e-12 && (p.y - y).abs() < 1e-12
}

fn assert_point(i: Intersection, x: f64, y: f64) {
    match i {
        Intersection::Point(p) if close(p, x, y) => {}
        other => panic!("expected a meeting point ({x}, {y}), got {other:?}"),
    }
}

fn assert_overlap(i: Intersection, (x1, y1): (f64, f64), (x2, y2): (f64, f64)) {
    match i {
        Intersection::Overlap(p, q)
            if (close(p, x1, y1) && close(q, x2, y2)) || (close(p, x2, y2) && close(q, x1, y1)) => {
        }
        other => panic!("expected an overlap ({x1}, {y1})-({x2}, {y2}), got {other:?}"),
    }
}

#[test]
fn proper_crossing() {
    let (s, t) = (seg(0.0, 0.0, 2.0, 2.0), seg(0.0, 2.0, 2.0, 0.0));
    assert!(meet_all_ways(s, t, EPS));
    assert_point(segment_segment(&s, &t, EPS), 1.0, 1.0);
}

#[test]
fn lines_cross_outside_both_segments() {
    // The lines meet at (1.5, 1.5), which lies on neither segment.
    let (s, t) = (seg(0.0, 0.0, 1.0, 1.0), seg(3.0, 0.0, 2.0, 1.0));
    assert!(!meet_all_ways(s, t, EPS));
    assert_eq!(segment_segment(&s, &t, EPS), Intersection::None);
    // One crosses the other's line, but the other stops short of it.
    let (s, t) = (seg(0.0, 0.0, 4.0, 0.0), seg(2.0, 1.0, 2.0, 0.5));
    assert!(!meet_all_ways(s, t, EPS));
}

#[test]
fn touching_at_endpoints() {
    let (s, t) = (seg(0.0, 0.0, 1.0, 0.0), seg(1.0, 0.0, 2.0, 1.0));
    assert!(meet_all_ways(s, t, EPS));
    assert_point(segment_segment(&s, &t, EPS), 1.0, 0.0);
    // Touching ends count with no tolerance at all, too.
    assert!(meet_all_ways(s, t, 0.0));
}

#[test]
fn endpoint_on_segment_interior() {
    // An oblique segment whose end lies inside the other.
    let (s, t) = (seg(0.0, 0.0, 4.0, 0.0), seg(1.0, 0.0, 3.0, 2.0));
    assert!(meet_all_ways(s, t, EPS));
    assert!(meet_all_ways(s, t, 0.0));
    assert_point(segment_segment(&s, &t, EPS), 1.0, 0.0);
    // The same on a diagonal, where the coordinates are not axis-aligned.
    let (s, t) = (seg(0.0, 0.0, 4.0, 4.0), seg(2.0, 2.0, 5.0, 0.0));
    assert!(meet_all_ways(s, t, EPS));
    assert_point(segment_segment(&s, &t, EPS), 2.0, 2.0);
}

#[test]
fn t_junction() {
    let (s, t) = (seg(0.0, 0.0, 2.0, 0.0), seg(1.0, 0.0, 1.0, 1.0));
    assert!(meet_all_ways(s, t, EPS));
    assert_point(segment_segment(&s, &t, EPS), 1.0, 0.0);
    // The stem stopping just short of the bar does not meet it.
    let t = seg(1.0, 0.001, 1.0, 1.0);
    assert!(!meet_all_ways(s, t, EPS));
}

#[test]
fn collinear_overlap() {
    let (s, t) = (seg(0.0, 0.0, 2.0, 0.0), seg(1.0, 0.0, 3.0, 0.0));
    assert!(meet_all_ways(s, t, EPS));
    assert_overlap(segment_segment(&s, &t, EPS), (1.0, 0.0), (2.0, 0.0));
    // One inside the other, on a diagonal.
    let (s, t) = (seg(0.0, 0.0, 4.0, 4.0), seg(3.0, 3.0, 1.0, 1.0));
    assert!(meet_all_ways(s, t, EPS));
    assert_overlap(segment_segment(&s, &t, EPS), (1.0, 1.0), (3.0, 3.0));
    // Identical segments.
    assert!(meet_all_ways(s, s, EPS));
    assert_overlap(segment_segment(&s, &s, EPS), (0.0, 0.0), (4.0, 4.0));
}

#[test]
fn collinear_end_to_end_touch_is_a_point() {
    let (s, t) = (seg(0.0, 0.0, 1.0, 0.0), seg(1.0, 0.0, 2.0, 0.0));
    assert!(meet_all_ways(s, t, EPS));
    assert_point(segment_segment(&s, &t, EPS), 1.0, 0.0);
}

#[test]
fn collinear_disjoint() {
    let (s, t) = (seg(0.0, 0.0, 1.0, 0.0), seg(2.0, 0.0, 3.0, 0.0));
    assert!(!meet_all_ways(s, t, EPS));
    assert_eq!(segment_segment(&s, &t, EPS), Intersection::None);
    let (s, t) = (seg(0.0, 0.0, 1.0, 1.0), seg(1.5, 1.5, 3.0, 3.0));
    assert!(!meet_all_ways(s, t, EPS));
}

#[test]
fn parallel() {
    let (s, t) = (seg(0.0, 0.0, 1.0, 0.0), seg(0.0, 1.0, 1.0, 1.0));
    assert!(!meet_all_ways(s, t, EPS));
    assert_eq!(segment_segment(&s, &t, EPS), Intersection::None);
    let (s, t) = (seg(0.0, 0.0, 2.0, 1.0), seg(0.0, 0.5, 2.0, 1.5));
    assert!(!meet_all_ways(s, t, EPS));
}

#[test]
fn zero_length_segments() {
    let point = |x: f64, y: f64| seg(x, y, x, y);
    let s = seg(0.0, 0.0, 2.0, 2.0);
    // A point on the segment's interior, at its end, and beside it.
    assert!(meet_all_ways(point(1.0, 1.0), s, EPS));
    assert!(meet_all_ways(point(2.0, 2.0), s, EPS));
    assert!(!meet_all_ways(point(1.0, 1.1), s, EPS));
    // On the segment's line but beyond its end.
    assert!(!meet_all_ways(point(3.0, 3.0), s, EPS));
    // Two points: equal, or apart.
    assert!(meet_all_ways(point(1.0, 1.0), point(1.0, 1.0), EPS));
    assert_point(
        segment_segment(&point(1.0, 1.0), &point(1.0, 1.0), EPS),
        1.0,
        1.0,
    );
    assert!(!meet_all_ways(point(1.0, 1.0), point(1.0, 1.5), EPS));
    assert_eq!(
        segment_segment(&point(1.0, 1.0), &point(1.0, 1.5), EPS),
        Intersection::None
    );
}

#[test]
fn tolerance_decides_near_misses() {
    let s = seg(0.0, 0.0, 1.0, 0.0);
    // A stem ending 1e-12 above the bar meets it at eps 1e-9; 1e-6 above does not.
    assert!(meet_all_ways(s, seg(0.5, 1e-12, 0.5, 1.0), 1e-9));
    assert!(!meet_all_ways(s, seg(0.5, 1e-6, 0.5, 1.0), 1e-9));
    // Collinear, end to end, with the same gaps.
    assert!(meet_all_ways(s, seg(1.0 + 1e-12, 0.0, 2.0, 0.0), 1e-9));
    assert!(!meet_all_ways(s, seg(1.0 + 1e-6, 0.0, 2.0, 0.0), 1e-9));
    // Parallel, 1e-12 apart, overlapping in x: they meet; 1e-6 apart: they do not.
    assert!(meet_all_ways(s, seg(0.5, 1e-12, 1.5, 1e-12), 1e-9));
    assert!(!meet_all_ways(s, seg(0.5, 1e-6, 1.5, 1e-6), 1e-9));
    // A larger tolerance makes the 1e-6 gap a contact.
    assert!(meet_all_ways(s, seg(0.5, 1e-6, 0.5, 1.0), 1e-5));
    // The tolerance is a distance in board units, independent of segment length.
    let long = seg(0.0, 0.0, 1e4, 0.0);
    assert!(meet_all_ways(long, seg(5e3, 1e-12, 5e3, 1.0), 1e-9));
    assert!(!meet_all_ways(long, seg(5e3, 1e-6, 5e3, 1.0), 1e-9));
}

#[test]
fn grid_index_is_used_and_counts_each_obstacle_once() {
    // A long obstacle spanning many cells must be counted once per edge.
    let mut obstacles: Vec<Segment> = (0..40)
        .map(|i| seg(i as f64, 0.0, i as f64 + 0.5, 0.5))
        .collect();
    obstacles.push(seg(0.0, 10.0, 40.0, 10.0));
    let index = ObstacleIndex::new(obstacles, EPS);
    let mut scratch = index.scratch();
    assert_eq!(
        index.count_meeting(&seg(0.0, 10.0, 40.0, 10.0), &mut scratch),
        1
    );
    assert_eq!(
        index.count_meeting(&seg(20.0, 5.0, 20.0, 15.0), &mut scratch),
        1
    );
    // Along y = 0.25 the edge crosses every small obstacle.
    assert_eq!(
        index.count_meeting(&seg(-1.0, 0.25, 45.0, 0.25), &mut scratch),
        40
    );
    // Far outside every obstacle.
    assert_eq!(
        index.count_meeting(&seg(100.0, 100.0, 101.0, 101.0), &mut scratch),
        0
    );
}

/// Coordinates on a coarse lattice (so that touches, shared ends and collinear
/// overlaps happen often) or anywhere.
fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![(0i32..=20).prop_map(|v| v as f64 * 0.5), -1.0f64..11.0,]
}

fn segment() -> impl Strategy<Value = Segment> {
    prop_oneof![
        // Short pieces anywhere.
        (coord(), coord(), -2.0f64..2.0, -2.0f64..2.0).prop_map(|(x, y, dx, dy)| seg(
            x,
            y,
            x + dx,
            y + dy
        )),
        // Lattice segments, including axis-aligned and zero-length ones.
        (coord(), coord(), coord(), coord()).prop_map(|(a, b, c, d)| seg(a, b, c, d)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn grid_index_agrees_with_brute_force(
        obstacles in prop::collection::vec(segment(), 0..160),
        queries in prop::collection::vec(segment(), 1..40),
    ) {
        let index = ObstacleIndex::new(obstacles.clone(), EPS);
        let mut scratch = index.scratch();
        for q in &queries {
            let scan = obstacles.iter().filter(|o| segments_meet(q, o, EPS)).count() as u32;
            prop_assert_eq!(index.count_meeting(q, &mut scratch), scan, "query {:?}", q);
        }
    }

    #[test]
    fn meeting_is_symmetric_and_matches_the_classification(s in segment(), t in segment()) {
        let m = meet_all_ways(s, t, EPS);
        prop_assert_eq!(m, segment_segment(&s, &t, EPS) != Intersection::None);
    }
}

/// `segment_distance` as it was before it used `closest_points`: the smallest
/// distance from an end of one segment to the other.
fn distance_by_ends(s: &Segment, t: &Segment) -> f64 {
    use treeik_core::geometry::closest_point;
    if segments_meet(s, t, 0.0) {
        return 0.0;
    }
    let d = |p: Point, q: &Segment| p.distance(closest_point(p, q));
    d(s.a, t).min(d(s.b, t)).min(d(t.a, s)).min(d(t.b, s))
}

proptest! {
    /// One definition of the distance of two segments: `segment_distance` is the
    /// distance of `closest_points`, bit for bit the end-to-segment minimum.
    #[test]
    fn segment_distance_is_the_distance_of_the_closest_points(
        c in prop::array::uniform8(-10.0f64..10.0),
        grid in any::<bool>(),
    ) {
        use treeik_core::geometry::{closest_points, segment_distance};
        // On a coarse grid, ties between the four candidates and touching ends are common.
        let c = if grid { c.map(|v| v.round() / 2.0) } else { c };
        let (s, t) = (seg(c[0], c[1], c[2], c[3]), seg(c[4], c[5], c[6], c[7]));
        let old = distance_by_ends(&s, &t);
        prop_assert_eq!(segment_distance(&s, &t).to_bits(), old.to_bits());
        if !segments_meet(&s, &t, 0.0) {
            let (p, q) = closest_points(&s, &t);
            prop_assert_eq!(p.distance(q).to_bits(), old.to_bits());
        }
    }
}
