//! A pose whose evaluation is not finite is infeasible by definition (docs/algorithm.md,
//! "Feasibility"): the one verdict gives it at least one violation and `NON_FINITE_SCORE`, and no
//! NaN or infinity is left in its score, distances or subtree scores. Finite evaluations are
//! left exactly as they were. The readers refuse such poses before they get here (`check_pose`).

use std::sync::Arc;
use treeik_core::evaluate::{verdict, MAX_ANGLE, NON_FINITE_SCORE};
use treeik_core::{Error, Evaluator, Objective, Scenario};

const CHAIN: &str = "10\n10\n5 5\n5 9\nL 2 0 360\nLL 2 0 360\n";

fn evaluator() -> Evaluator {
    let sc = Arc::new(Scenario::parse(CHAIN, "chain.txt").unwrap());
    Evaluator::new(sc, Objective::Linear, true)
}

#[test]
fn an_overflowing_pose_is_infeasible_with_finite_figures() {
    let ev = evaluator();
    let mut out = ev.buffer();
    // 9e307 + 9e307 overflows the second edge's direction: its end is NaN.
    ev.evaluate(&[9e307, 9e307], &mut out);
    assert!(!out.feasible());
    assert!(out.violations >= 1);
    assert_eq!(out.score, NON_FINITE_SCORE);
    assert_eq!(out.max_distance(), NON_FINITE_SCORE);
    assert!(out.subtree_score.iter().all(|s| s.is_finite()));
    assert!(out.subtree_violations[0] >= 1);
}

#[test]
fn a_finite_pose_keeps_its_figures() {
    let ev = evaluator();
    let mut out = ev.buffer();
    ev.evaluate(&[0.0, 0.0], &mut out); // straight down to (5, 9): the target
    assert!(out.feasible());
    assert_eq!(out.violations, 0);
    assert!(out.score.abs() < 1e-12);
    let (mut s, mut v) = (2.5, 0);
    verdict(&mut s, &mut v);
    assert_eq!((s, v), (2.5, 0));
    let (mut s, mut v) = (f64::NAN, 0);
    verdict(&mut s, &mut v);
    assert_eq!((s, v), (NON_FINITE_SCORE, 1));
}

#[test]
fn the_checks_refuse_an_angle_beyond_the_range() {
    let ev = evaluator();
    for a in [9e307, -2.0 * MAX_ANGLE, f64::INFINITY] {
        assert!(matches!(
            ev.try_evaluate(&[a, 0.0]),
            Err(Error::AngleOutOfRange { .. } | Error::NonFiniteAngle { .. })
        ));
        let (mut s, mut v) = (vec![0.0], vec![0]);
        assert!(ev.evaluate_many(&[0.0, a], &mut s, &mut v).is_err());
    }
    assert!(ev.try_evaluate(&[MAX_ANGLE, -MAX_ANGLE]).is_ok());
}
