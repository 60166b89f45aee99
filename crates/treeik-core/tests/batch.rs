//! The batch kernel (`evaluate_many`, blocks of poses side by side) against
//! `evaluate` pose by pose, bit for bit, where the two are most likely to part:
//! poses at their joints' limits and at multiples of 90 degrees (exact sines
//! and zero-length differences), obstacles that touch, overlap or end on an
//! edge of an evaluated pose, edges along the walls, huge free angles, the
//! grid (24 obstacles or more) and the plain scan, and populations that fill
//! several blocks and part of the last.

use proptest::prelude::*;
use std::fmt::Write;
use std::sync::Arc;
use treeik_core::evaluate::MAX_ANGLE;
use treeik_core::{Evaluator, Objective, Point, Rng, Scenario};

/// A random tree (up to 30 edges) with a mix of free and limited joints, as
/// edge lines `path length min max`.
fn random_edges(r: &mut Rng) -> Vec<(String, f64, f64, f64)> {
    let n = 1 + r.below(30);
    let mut paths = vec![String::from(if r.chance(0.5) { "L" } else { "R" })];
    while paths.len() < n {
        let base = if r.chance(0.1) {
            String::new()
        } else {
            paths[r.below(paths.len())].clone()
        };
        let child = format!("{base}{}", if r.chance(0.5) { 'L' } else { 'R' });
        if !paths.contains(&child) {
            paths.push(child);
        }
    }
    paths
        .into_iter()
        .map(|p| {
            // Whole lengths often, so that poses at multiples of 90 degrees land
            // exactly on whole coordinates (and on the walls).
            let len = if r.chance(0.5) {
                1.0 + r.below(3) as f64
            } else {
                r.uniform(0.2, 3.0)
            };
            match r.below(3) {
                0 => (p, len, 0.0, 360.0),
                1 => (p, len, -90.0, 90.0),
                _ => {
                    let lo = r.uniform(-180.0, 180.0);
                    (p, len, lo, lo + r.uniform(0.0, 200.0))
                }
            }
        })
        .collect()
}

fn scenario_text(
    board: f64,
    start: Point,
    edges: &[(String, f64, f64, f64)],
    targets: &[Point],
    obstacles: &[[f64; 4]],
) -> String {
    let mut t = format!("{board}\n{board}\n{} {}\n", start.x, start.y);
    for p in targets {
        let _ = writeln!(t, "{} {}", p.x, p.y);
    }
    for (p, len, lo, hi) in edges {
        let _ = writeln!(t, "{p} {len} {lo} {hi}");
    }
    for [a, b, c, d] in obstacles {
        let _ = writeln!(t, "{a} {b} {c} {d}");
    }
    t
}

fn parse(text: &str) -> Arc<Scenario> {
    Arc::new(Scenario::parse(text, "batch.txt").unwrap_or_else(|e| panic!("{e}\n{text}")))
}

/// One angle for an edge: a limit, a multiple of 90 within the range, a value
/// a hair inside a limit, a random one, or (free joints) a far one (up to
/// `MAX_ANGLE`, 1e6 degrees).
fn edge_angle(r: &mut Rng, min: f64, max: f64, free: bool) -> f64 {
    match r.below(7) {
        0 => min,
        1 => max,
        2 => {
            let lo = (min / 90.0).ceil() as i64;
            let hi = (max / 90.0).floor() as i64;
            if hi >= lo {
                90.0 * (lo + r.below((hi - lo + 1) as usize) as i64) as f64
            } else {
                min
            }
        }
        3 => (min + 1e-12 * (max - min)).min(max),
        // Far turns of a free joint, up to the largest angle a pose may hold
        // (`MAX_ANGLE`; beyond it evaluate_many refuses the pose).
        4 if free => r.uniform(-MAX_ANGLE, MAX_ANGLE) * [1e-4, 1e-2, 1.0][r.below(3)],
        _ => r.uniform(min, max),
    }
}

fn poses(sc: &Scenario, r: &mut Rng, rows: usize) -> Vec<f64> {
    (0..rows)
        .flat_map(|_| {
            sc.tree
                .edges()
                .iter()
                .map(|e| edge_angle(r, e.min, e.max, e.is_free()))
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Obstacles laid against the edges of `pose` (evaluated in `sc`): ending on
/// an edge's end, on its midpoint, collinear with it, crossing it, or just
/// clear of it; plus random ones.
fn obstacles_against(sc: &Arc<Scenario>, pose: &[f64], r: &mut Rng, count: usize) -> Vec<[f64; 4]> {
    let ev = Evaluator::new(sc.clone(), Objective::Linear, false);
    let e = ev.try_evaluate(pose).expect("a pose within the limits");
    let mut out = Vec::new();
    while out.len() < count {
        let i = r.below(sc.dof());
        let s = ev.edge_segment(&e, i);
        let (dx, dy) = (s.b.x - s.a.x, s.b.y - s.a.y);
        let mid = Point::new(s.a.x + 0.5 * dx, s.a.y + 0.5 * dy);
        let o = match r.below(6) {
            0 => [s.b.x, s.b.y, s.b.x - dy, s.b.y + dx],
            1 => [mid.x, mid.y, mid.x + dy, mid.y - dx],
            2 => [s.a.x, s.a.y, mid.x, mid.y],
            3 => [mid.x - dy, mid.y + dx, mid.x + dy, mid.y - dx],
            4 => {
                let off = [1e-9, 2e-9, 1e-6][r.below(3)];
                [s.b.x + off, s.b.y, s.b.x + off + 1.0, s.b.y]
            }
            _ => {
                let (x, y) = (r.uniform(0.0, 40.0), r.uniform(0.0, 40.0));
                [x, y, x + r.uniform(-6.0, 6.0), y + r.uniform(-6.0, 6.0)]
            }
        };
        out.push(o);
    }
    out
}

/// `evaluate_many` equals `evaluate` on every pose, to the last bit, for both
/// objectives and both walls settings.
fn assert_batch_equals_one_by_one(sc: &Arc<Scenario>, poses: &[f64]) -> Result<(), TestCaseError> {
    let n = sc.dof();
    let rows = poses.len() / n;
    for objective in [Objective::Linear, Objective::Squared] {
        for walls in [false, true] {
            let ev = Evaluator::new(sc.clone(), objective, walls);
            let mut scores = vec![f64::NAN; rows];
            let mut violations = vec![u32::MAX; rows];
            ev.evaluate_many(poses, &mut scores, &mut violations)
                .unwrap();
            let mut buf = ev.buffer();
            for (i, pose) in poses.chunks_exact(n).enumerate() {
                ev.evaluate(pose, &mut buf);
                prop_assert_eq!(
                    scores[i].to_bits(),
                    buf.score.to_bits(),
                    "pose {} {:?} ({:?}, walls {}): {} vs {}",
                    i,
                    pose,
                    objective,
                    walls,
                    scores[i],
                    buf.score
                );
                prop_assert_eq!(violations[i], buf.violations, "pose {} {:?}", i, pose);
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(60))]

    #[test]
    fn batch_equals_one_by_one_at_the_edges(seed: u64, rows in 1usize..300, many in proptest::bool::ANY) {
        let mut r = Rng::new(seed);
        let edges = random_edges(&mut r);
        let leaves = edges
            .iter()
            .filter(|(p, ..)| !edges.iter().any(|(q, ..)| q.len() == p.len() + 1 && q.starts_with(p.as_str())))
            .count();
        // The start on whole coordinates near a corner, so edges at multiples of 90
        // degrees run along and onto the walls.
        let start = Point::new(r.below(3) as f64, r.below(3) as f64);
        let targets: Vec<Point> = (0..leaves)
            .map(|_| Point::new(r.uniform(0.0, 40.0), r.uniform(0.0, 40.0)))
            .collect();
        let bare = parse(&scenario_text(40.0, start, &edges, &targets, &[]));
        let reference = poses(&bare, &mut r, 1);
        // Few obstacles: the batch scans them lane by lane; many: the grid.
        let count = if many { 24 + r.below(40) } else { r.below(20) };
        let obstacles = obstacles_against(&bare, &reference, &mut r, count);
        let sc = parse(&scenario_text(40.0, start, &edges, &targets, &obstacles));
        let mut all = reference.clone();
        all.extend(poses(&sc, &mut r, rows));
        assert_batch_equals_one_by_one(&sc, &all)?;
    }
}
