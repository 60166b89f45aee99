//! Property tests over random valid scenarios and poses: translation
//! invariance, batch = one by one, linear vs squared, per-subtree sums and the
//! text round trip.

use proptest::prelude::*;
use std::fmt::Write;
use std::sync::Arc;
use treeik_core::{Evaluator, Objective, Rng, Scenario};

/// A random scenario in local coordinates (start near the origin), before it is
/// placed on a board.
#[derive(Debug, Clone)]
struct Layout {
    start: (f64, f64),
    targets: Vec<(f64, f64)>,
    edges: Vec<(String, f64, f64, f64)>,
    obstacles: Vec<[f64; 4]>,
}

fn random_layout(seed: u64) -> Layout {
    let mut r = Rng::new(seed);
    // Grow a random binary tree: each new edge is a free child slot of an
    // existing edge (or a root slot).
    let n = 1 + r.below(24);
    let mut paths: Vec<String> = vec![if r.chance(0.5) { "L" } else { "R" }.to_string()];
    while paths.len() < n {
        let candidate = if r.chance(0.1) {
            String::new()
        } else {
            paths[r.below(paths.len())].clone()
        };
        let child = format!("{candidate}{}", if r.chance(0.5) { 'L' } else { 'R' });
        if !paths.contains(&child) {
            paths.push(child);
        }
    }
    let edges: Vec<(String, f64, f64, f64)> = paths
        .into_iter()
        .map(|p| {
            let len = r.uniform(0.2, 3.0);
            if r.chance(0.4) {
                (p, len, 0.0, 360.0)
            } else {
                let lo = r.uniform(-180.0, 180.0);
                let hi = lo + r.uniform(0.0, 200.0);
                (p, len, lo, hi)
            }
        })
        .collect();
    let leaves = edges
        .iter()
        .filter(|(p, ..)| {
            !edges
                .iter()
                .any(|(q, ..)| q.len() == p.len() + 1 && q.starts_with(p.as_str()))
        })
        .count();
    let targets = (0..leaves)
        .map(|_| (r.uniform(-15.0, 15.0), r.uniform(-15.0, 15.0)))
        .collect();
    let obstacles = (0..r.below(60))
        .map(|_| {
            let (x, y) = (r.uniform(-15.0, 15.0), r.uniform(-15.0, 15.0));
            [x, y, x + r.uniform(-6.0, 6.0), y + r.uniform(-6.0, 6.0)]
        })
        .collect();
    Layout {
        start: (r.uniform(-1.0, 1.0), r.uniform(-1.0, 1.0)),
        targets,
        edges,
        obstacles,
    }
}

/// The layout as scenario text, moved by `(dx, dy)` onto a `w x h` board. Edge
/// lines are written in the generation order (not depth-first).
fn text(l: &Layout, w: f64, h: f64, dx: f64, dy: f64) -> String {
    let mut t = format!("{w}\n{h}\n{} {}\n", l.start.0 + dx, l.start.1 + dy);
    for (x, y) in &l.targets {
        let _ = writeln!(t, "{} {}", x + dx, y + dy);
    }
    for (p, len, lo, hi) in &l.edges {
        let _ = writeln!(t, "{p} {len} {lo} {hi}");
    }
    for [a, b, c, d] in &l.obstacles {
        let _ = writeln!(t, "{} {} {} {}", a + dx, b + dy, c + dx, d + dy);
    }
    t
}

fn random_pose(sc: &Scenario, r: &mut Rng) -> Vec<f64> {
    sc.tree
        .edges()
        .iter()
        .map(|e| {
            if e.is_free() {
                r.uniform(-720.0, 720.0)
            } else {
                r.uniform(e.min, e.max)
            }
        })
        .collect()
}

fn parse(text: &str) -> Arc<Scenario> {
    Arc::new(Scenario::parse(text, "random.txt").unwrap_or_else(|e| panic!("{e}\n{text}")))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    #[test]
    fn translation_with_walls_off(seed: u64, dx in -1e3f64..1e3, dy in -1e3f64..1e3) {
        let l = random_layout(seed);
        let a = parse(&text(&l, 50.0, 50.0, 25.0, 25.0));
        let b = Arc::new(a.translated(dx, dy));
        let ea = Evaluator::new(a.clone(), Objective::Linear, false);
        let eb = Evaluator::new(b, Objective::Linear, false);
        let mut r = Rng::new(seed ^ 1);
        for _ in 0..8 {
            let pose = random_pose(&a, &mut r);
            let (va, vb) = (ea.try_evaluate(&pose).unwrap(), eb.try_evaluate(&pose).unwrap());
            prop_assert!(close(va.score, vb.score), "{} vs {}", va.score, vb.score);
            prop_assert_eq!(va.violations, vb.violations);
            prop_assert_eq!(&va.edge_violations, &vb.edge_violations);
            for (p, q) in va.ends.iter().zip(&vb.ends) {
                prop_assert!(close(p.x + dx, q.x) && close(p.y + dy, q.y));
            }
        }
    }

    #[test]
    fn translation_within_a_large_board_with_walls_on(
        seed: u64, dx in -100.0f64..100.0, dy in -100.0f64..100.0,
    ) {
        // The limb reaches at most 24 * 3 = 72 from the start, never a wall of the
        // 1000 x 1000 board: walls on changes nothing, wherever the scenario sits.
        let l = random_layout(seed);
        let a = parse(&text(&l, 1000.0, 1000.0, 400.0, 400.0));
        let b = parse(&text(&l, 1000.0, 1000.0, 400.0 + dx, 400.0 + dy));
        let ea = Evaluator::new(a.clone(), Objective::Squared, true);
        let eb = Evaluator::new(b, Objective::Squared, true);
        let mut r = Rng::new(seed ^ 2);
        for _ in 0..8 {
            let pose = random_pose(&a, &mut r);
            let (va, vb) = (ea.try_evaluate(&pose).unwrap(), eb.try_evaluate(&pose).unwrap());
            prop_assert!(close(va.score, vb.score), "{} vs {}", va.score, vb.score);
            prop_assert_eq!(va.violations, vb.violations);
        }
    }

    #[test]
    fn batch_equals_one_by_one(seed: u64, rows in 0usize..150, walls: bool) {
        let l = random_layout(seed);
        let sc = parse(&text(&l, 40.0, 40.0, 20.0, 20.0));
        let n = sc.dof();
        let mut r = Rng::new(seed ^ 3);
        let poses: Vec<f64> = (0..rows).flat_map(|_| random_pose(&sc, &mut r)).collect();
        for objective in [Objective::Linear, Objective::Squared] {
            let ev = Evaluator::new(sc.clone(), objective, walls);
            let mut scores = vec![f64::NAN; rows];
            let mut violations = vec![u32::MAX; rows];
            ev.evaluate_many(&poses, &mut scores, &mut violations).unwrap();
            // One buffer reused for every pose, as the engine does.
            let mut buf = ev.buffer();
            for (i, pose) in poses.chunks_exact(n).enumerate() {
                ev.evaluate(pose, &mut buf);
                prop_assert_eq!(scores[i].to_bits(), buf.score.to_bits());
                prop_assert_eq!(violations[i], buf.violations);
                let fresh = ev.try_evaluate(pose).unwrap();
                prop_assert_eq!(fresh.score.to_bits(), buf.score.to_bits());
            }
        }
    }

    #[test]
    fn linear_and_squared_agree(seed: u64, walls: bool) {
        let l = random_layout(seed);
        let sc = parse(&text(&l, 40.0, 40.0, 20.0, 20.0));
        let lin = Evaluator::new(sc.clone(), Objective::Linear, walls);
        let sq = Evaluator::new(sc.clone(), Objective::Squared, walls);
        let mut r = Rng::new(seed ^ 4);
        for _ in 0..8 {
            let pose = random_pose(&sc, &mut r);
            let (a, b) = (lin.try_evaluate(&pose).unwrap(), sq.try_evaluate(&pose).unwrap());
            prop_assert_eq!(&a.leaf_distances, &b.leaf_distances);
            prop_assert_eq!(a.violations, b.violations);
            prop_assert_eq!(&a.edge_violations, &b.edge_violations);
            prop_assert!(close(a.score, a.leaf_distances.iter().sum()));
            prop_assert!(close(b.score, b.leaf_distances.iter().map(|d| d * d).sum()));
            // Per-subtree values: each node's is the sum over its range.
            for e in [&a, &b] {
                for i in 0..sc.dof() {
                    let range = sc.tree.subtree(i);
                    let v: u32 = e.edge_violations[range.clone()].iter().sum();
                    prop_assert_eq!(e.subtree_violations[i], v);
                    let s: f64 = range
                        .filter_map(|j| sc.tree.leaf_index(j))
                        .map(|k| if std::ptr::eq(e, &a) { a.leaf_distances[k] } else { b.leaf_distances[k].powi(2) })
                        .sum();
                    prop_assert!(close(e.subtree_score[i], s));
                }
                let roots: f64 = sc.tree.roots().iter().map(|&i| e.subtree_score[i as usize]).sum();
                prop_assert!(close(roots, e.score));
                let rv: u32 = sc.tree.roots().iter().map(|&i| e.subtree_violations[i as usize]).sum();
                prop_assert_eq!(rv, e.violations);
            }
        }
    }

    #[test]
    fn text_round_trip(seed: u64) {
        let l = random_layout(seed);
        let sc = parse(&text(&l, 40.0, 40.0, 20.0, 20.0));
        let back = parse(&sc.to_text());
        prop_assert_eq!(&*back, &*sc);
        prop_assert_eq!(back.to_text(), sc.to_text());
    }
}
