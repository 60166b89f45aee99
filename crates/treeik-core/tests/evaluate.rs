//! Forward kinematics and pose evaluation against hand-computed poses; walls on
//! and off; per-subtree scores and violations; pose checks.

use std::sync::Arc;
use treeik_core::{Error, Evaluator, Objective, Point, Scenario};

const REPORT: &str = include_str!("../../../python/treeik/scenarios/report-example.txt");

fn scenario(text: &str) -> Arc<Scenario> {
    Arc::new(Scenario::parse(text, "test.txt").unwrap_or_else(|e| panic!("{e}")))
}

fn angles_by_path(sc: &Scenario, pairs: &[(&str, f64)]) -> Vec<f64> {
    assert_eq!(pairs.len(), sc.dof());
    let mut out = vec![f64::NAN; sc.dof()];
    for (p, a) in pairs {
        out[sc.tree.find(p).unwrap_or_else(|| panic!("no edge {p}"))] = *a;
    }
    out
}

fn index(sc: &Scenario, path: &str) -> usize {
    sc.tree.find(path).unwrap()
}

fn assert_close(a: f64, b: f64, what: &str) {
    assert!((a - b).abs() < 1e-12, "{what}: {a} != {b}");
}

#[test]
fn report_exact_solution_scores_exactly_zero() {
    let sc = scenario(REPORT);
    let angles = angles_by_path(
        &sc,
        &[
            ("L", 180.0),
            ("LL", 90.0),
            ("LR", 270.0),
            ("R", 90.0),
            ("RL", 90.0),
            ("RR", 0.0),
        ],
    );
    for objective in [Objective::Linear, Objective::Squared] {
        let ev = Evaluator::new(sc.clone(), objective, true);
        let e = ev.try_evaluate(&angles).unwrap();
        assert_eq!(e.score, 0.0, "{objective:?}");
        assert_eq!(e.violations, 0);
        assert!(e.feasible());
        assert_eq!(e.max_distance(), 0.0);
        let expected = [
            ("L", (3.0, 5.0), (3.0, 1.0)),
            ("LL", (3.0, 1.0), (1.0, 1.0)),
            ("LR", (3.0, 1.0), (5.0, 1.0)),
            ("R", (3.0, 5.0), (6.0, 5.0)),
            ("RL", (6.0, 5.0), (6.0, 1.0)),
            ("RR", (6.0, 5.0), (7.0, 5.0)),
        ];
        for (path, a, b) in expected {
            let s = ev.edge_segment(&e, index(&sc, path));
            // Exact: the quadrant angles are computed without rounding.
            assert_eq!((s.a.x, s.a.y, s.b.x, s.b.y), (a.0, a.1, b.0, b.1), "{path}");
        }
        // Absolute directions: parent's plus own angle.
        let dirs: Vec<f64> = ["L", "LL", "LR", "R", "RL", "RR"]
            .iter()
            .map(|p| e.dirs[index(&sc, p)])
            .collect();
        assert_eq!(dirs, [180.0, 270.0, 450.0, 90.0, 180.0, 90.0]);
        assert!(e.subtree_score.iter().all(|&s| s == 0.0));
        assert!(e.subtree_violations.iter().all(|&v| v == 0));
    }
}

#[test]
fn report_example_other_poses() {
    let sc = scenario(REPORT);
    let ev = Evaluator::new(sc.clone(), Objective::Linear, true);
    // Everything pointing straight down (+y) from (3, 5): L ends at (3, 9), off the
    // board, crossing the bottom wall; so do R (to (3, 8)) and all four leaves.
    let e = ev.try_evaluate(&[0.0; 6]).unwrap();
    // Leaves: LL, LR end at (3, 11); RL at (3, 12); RR at (3, 9).
    let d = |x: f64, y: f64, tx: f64, ty: f64| (x - tx).hypot(y - ty);
    let expected = [
        d(3.0, 11.0, 1.0, 1.0),
        d(3.0, 11.0, 5.0, 1.0),
        d(3.0, 12.0, 6.0, 1.0),
        d(3.0, 9.0, 7.0, 5.0),
    ];
    for (got, want) in e.leaf_distances.iter().zip(expected) {
        assert_close(*got, want, "leaf distance");
    }
    assert_close(e.score, expected.iter().sum(), "score");
    // L and R start inside and end outside: one wall each; the children lie
    // wholly below the board (y > 6) and meet nothing.
    assert_eq!(e.violations, 2);
    assert_eq!(e.edge_violations[index(&sc, "L")], 1);
    assert_eq!(e.edge_violations[index(&sc, "R")], 1);
    let ev_off = Evaluator::new(sc.clone(), Objective::Linear, false);
    assert_eq!(ev_off.try_evaluate(&[0.0; 6]).unwrap().violations, 0);
}

/// A limited-joint chain: L (2, -90..90), LL (1, 0..90), LLL (1, -45..45).
const CHAIN: &str = "10\n10\n5 5\n7,8 3,2\nL 2 -90 90\nLL 1 0 90\nLLL 1 -45 45\n";

#[test]
fn limited_joint_chain() {
    let sc = scenario(CHAIN);
    let ev = Evaluator::new(sc.clone(), Objective::Squared, true);
    let e = ev.try_evaluate(&[90.0, 90.0, -45.0]).unwrap();
    // L: dir 90 -> (7, 5); LL: dir 180 -> (7, 4); LLL: dir 135 -> (7 + r, 4 - r).
    let r = std::f64::consts::FRAC_1_SQRT_2;
    assert_eq!(e.dirs, [90.0, 180.0, 135.0]);
    assert_eq!((e.ends[0].x, e.ends[0].y), (7.0, 5.0));
    assert_eq!((e.ends[1].x, e.ends[1].y), (7.0, 4.0));
    assert_close(e.ends[2].x, 7.0 + r, "LLL x");
    assert_close(e.ends[2].y, 4.0 - r, "LLL y");
    let dist = (7.0 + r - 7.8).hypot(4.0 - r - 3.2);
    assert_close(e.leaf_distances[0], dist, "distance");
    assert_close(e.score, dist * dist, "squared score");
    assert_eq!(e.violations, 0);
    // Out-of-limit angles are refused by the checked evaluation.
    for bad in [[91.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 45.5]] {
        match ev.try_evaluate(&bad) {
            Err(Error::AngleOutsideLimits { .. }) => {}
            other => panic!("{bad:?}: expected a limit refusal, got {other:?}"),
        }
    }
    // The limits themselves are admitted.
    assert!(ev.try_evaluate(&[-90.0, 90.0, 45.0]).is_ok());
}

/// An unbalanced tree: L has only a right child LR, which has two leaves; R is a leaf.
/// Leaves left to right: LRL, LRR, R. One obstacle crosses LR.
const UNBALANCED: &str = "10\n10\n5 2\n7 4\n7 9\n0 6\n\
R 2 0 360\nLRR 1 -180 180\nLRL 1 -180 180\nLR 2 -180 180\nL 3 0 360\n\
6 4 6 6\n";

#[test]
fn unbalanced_tree() {
    let sc = scenario(UNBALANCED);
    let paths: Vec<&str> = sc.tree.edges().iter().map(|e| e.path.as_str()).collect();
    assert_eq!(paths, ["L", "LR", "LRL", "LRR", "R"]);
    let leaves: Vec<&str> = sc
        .tree
        .leaves()
        .iter()
        .map(|&i| sc.tree.edges()[i as usize].path.as_str())
        .collect();
    assert_eq!(leaves, ["LRL", "LRR", "R"]);
    let angles = angles_by_path(
        &sc,
        &[
            ("L", 0.0),
            ("LR", 90.0),
            ("LRL", 90.0),
            ("LRR", -90.0),
            ("R", 270.0),
        ],
    );
    for (objective, score, subtree) in [
        (Objective::Linear, 8.0, [3.0, 3.0, 0.0, 3.0, 5.0]),
        (Objective::Squared, 34.0, [9.0, 9.0, 0.0, 9.0, 25.0]),
    ] {
        let ev = Evaluator::new(sc.clone(), objective, true);
        let e = ev.try_evaluate(&angles).unwrap();
        // L (5,2)->(5,5); LR ->(7,5); LRL ->(7,4); LRR ->(7,6); R (5,2)->(3,2).
        let ends: Vec<(f64, f64)> = e.ends.iter().map(|p| (p.x, p.y)).collect();
        assert_eq!(
            ends,
            [(5.0, 5.0), (7.0, 5.0), (7.0, 4.0), (7.0, 6.0), (3.0, 2.0)]
        );
        assert_eq!(e.leaf_distances, [0.0, 3.0, 5.0]);
        assert_eq!(e.score, score);
        assert_eq!(e.subtree_score, subtree);
        // The obstacle x = 6 crosses LR only.
        assert_eq!(e.violations, 1);
        assert_eq!(e.edge_violations, [0, 1, 0, 0, 0]);
        assert_eq!(e.subtree_violations, [1, 1, 0, 0, 0]);
    }
}

#[test]
fn walls_count_one_violation_per_wall_only_when_on() {
    // One edge from the centre of a 4 x 4 board.
    let sc = scenario("4\n4\n2 2\n0 0\nL 2 0 360\n");
    let on = Evaluator::new(sc.clone(), Objective::Linear, true);
    let off = Evaluator::new(sc.clone(), Objective::Linear, false);
    // 90: ends at (4, 2) on the right wall; 180: (2, 0) on the top wall;
    // 0: (2, 4) on the bottom; 270: (0, 2) on the left. One wall each.
    for a in [0.0, 90.0, 180.0, 270.0] {
        assert_eq!(on.try_evaluate(&[a]).unwrap().violations, 1, "angle {a}");
        assert_eq!(off.try_evaluate(&[a]).unwrap().violations, 0, "angle {a}");
    }
    // A corner is on two walls.
    let sc = scenario(&format!("4\n4\n2 2\n0 0\nL {} 0 360\n", 2.0 * 2f64.sqrt()));
    let on = Evaluator::new(sc.clone(), Objective::Linear, true);
    let e = on.try_evaluate(&[45.0]).unwrap();
    assert_close(e.ends[0].x, 4.0, "x");
    assert_close(e.ends[0].y, 4.0, "y");
    assert_eq!(e.violations, 2);
    assert_eq!(
        Evaluator::new(sc, Objective::Linear, false)
            .try_evaluate(&[45.0])
            .unwrap()
            .violations,
        0
    );
    // Walls are the board's four borders, in the documented order.
    let walls = scenario("4\n3\n2 2\n0 0\nL 1 0 360\n").walls();
    let w: Vec<_> = walls.iter().map(|s| (s.a.x, s.a.y, s.b.x, s.b.y)).collect();
    assert_eq!(
        w,
        [
            (0.0, 0.0, 4.0, 0.0),
            (4.0, 0.0, 4.0, 3.0),
            (4.0, 3.0, 0.0, 3.0),
            (0.0, 3.0, 0.0, 0.0)
        ]
    );
}

#[test]
fn obstacle_contacts_count_per_pair() {
    // An edge along y = 2 from (1, 2) to (5, 2), among obstacles that cross it,
    // touch it at an end, overlap it collinearly, or miss it.
    let sc = scenario(
        "10\n10\n1 2\n0 0\nL 4 0 360\n\
         3 0 3 4\n5 2 6 3\n2 2 4 2\n0 1 9 1\n6 2 7 2\n",
    );
    let ev = Evaluator::new(sc, Objective::Linear, false);
    let e = ev.try_evaluate(&[90.0]).unwrap();
    assert_eq!(e.ends[0], Point::new(5.0, 2.0));
    assert_eq!(e.violations, 3);
}

#[test]
fn pose_checks() {
    let sc = scenario(REPORT);
    let ev = Evaluator::new(sc, Objective::Linear, true);
    assert!(matches!(
        ev.try_evaluate(&[0.0; 5]),
        Err(Error::AngleCount {
            expected: 6,
            found: 5
        })
    ));
    let mut a = [0.0; 6];
    a[3] = f64::NAN;
    assert!(matches!(ev.try_evaluate(&a), Err(Error::NonFiniteAngle { ref path }) if path == "R"));
    // Free joints accept any finite angle, wrapping.
    let e1 = ev
        .try_evaluate(&[540.0, -270.0, 270.0, 450.0, 90.0, 360.0])
        .unwrap();
    let e2 = ev
        .try_evaluate(&[180.0, 90.0, 270.0, 90.0, 90.0, 0.0])
        .unwrap();
    assert!(e1.score < 1e-12);
    assert_eq!(e1.violations, e2.violations);
    // The batch refuses shapes that do not fit and non-finite angles.
    let mut s = [0.0; 2];
    let mut v = [0u32; 2];
    assert!(ev.evaluate_many(&[0.0; 11], &mut s, &mut v).is_err());
    let mut poses = [0.0; 12];
    poses[7] = f64::INFINITY;
    assert!(
        matches!(ev.evaluate_many(&poses, &mut s, &mut v), Err(Error::NonFiniteAngle { ref path }) if path == "LL")
    );
    // Free joints far from their range give the same bits in a batch as one by one:
    // through the checked API within ±MAX_ANGLE (beyond it the pose is refused), and
    // through the unchecked kernels far beyond (directions beyond 1e14 degrees are
    // reduced modulo 360 first).
    let rows: Vec<[f64; 6]> = vec![
        [1e6, -1e6, 999_999.5, 450.0, 90.0, -1e6],
        [540.0, -270.0, 270.0, 450.0, 90.0, 360.0],
        [-1e5, 1e5, 0.0, -0.0, 720.5, -360.25],
    ];
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let (mut s, mut v) = (vec![0.0; rows.len()], vec![0u32; rows.len()]);
    ev.evaluate_many(&flat, &mut s, &mut v).unwrap();
    let far: Vec<[f64; 6]> = vec![
        [1e300, -1e300, 3.6e16 + 90.0, 450.0, 90.0, 1e15],
        [-1e200, 1e200, 0.0, -0.0, 720.5, -360.25],
    ];
    assert!(ev.try_evaluate(&far[0]).is_err());
    let far_flat: Vec<f64> = far.iter().flatten().copied().collect();
    let (mut fs, mut fv) = (vec![0.0; far.len()], vec![0u32; far.len()]);
    ev.evaluate_block(&far_flat, &mut fs, &mut fv, &mut ev.block());
    for (k, pose) in far.iter().enumerate() {
        let mut one = ev.buffer();
        ev.evaluate(pose, &mut one);
        assert_eq!(
            (fs[k].to_bits(), fv[k]),
            (one.score.to_bits(), one.violations),
            "far row {k}"
        );
    }
    for (k, pose) in rows.iter().enumerate() {
        let one = ev.try_evaluate(pose).unwrap();
        assert_eq!(
            (s[k].to_bits(), v[k]),
            (one.score.to_bits(), one.violations),
            "row {k}"
        );
    }
}

#[test]
fn objective_names() {
    assert_eq!(Objective::from_name("linear").unwrap(), Objective::Linear);
    assert_eq!(Objective::from_name("squared").unwrap(), Objective::Squared);
    match Objective::from_name("cubic") {
        Err(Error::Config { field, message }) => {
            assert_eq!(field, "objective");
            assert!(message.contains("linear, squared"), "{message}");
        }
        other => panic!("{other:?}"),
    }
}
