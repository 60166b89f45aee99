//! Issue 25: the tracker's long units look at the cancel token, so a frame
//! under a huge budget stops at once: the swept test before every pose it
//! evaluates, and a tracker whose population would not fit in memory is
//! refused up front by the same estimate as a run. No clock is looked at.

use std::sync::Arc;
use treeik_core::evolve::problem::{Cancel, Problem};
use treeik_core::track::continuity::Sweep;
use treeik_core::track::{Budget, TrackConfig, Tracker};
use treeik_core::{Error, Evaluator, Objective, Scenario};

const REPORT: &str = include_str!("../../../python/treeik/scenarios/report-example.txt");

fn report() -> Arc<Scenario> {
    Arc::new(Scenario::parse(REPORT, "report-example.txt").unwrap())
}

/// A full binary tree of depth `depth` (limited joints, unit lengths).
fn full_tree(depth: usize) -> String {
    let mut paths = vec![String::from("L"), String::from("R")];
    let mut all = paths.clone();
    for _ in 1..depth {
        paths = paths
            .iter()
            .flat_map(|p| [format!("{p}L"), format!("{p}R")])
            .collect();
        all.extend(paths.iter().cloned());
    }
    let mut s = String::from("1000\n1000\n500 500\n");
    for _ in &paths {
        s.push_str("500 501\n");
    }
    for p in &all {
        s.push_str(&format!("{p} 1 -90 90\n"));
    }
    s
}

#[test]
fn a_fired_token_ends_a_swept_test_before_its_first_pose() {
    let sc = report();
    let problem = Problem::new(Evaluator::new(sc.clone(), Objective::Squared, true), None).unwrap();
    let n = sc.tree.len();
    let from = vec![10.0; n];
    let to = vec![170.0; n];
    // Without a token the move costs evaluations (it is not trivially clear).
    let sweep = Sweep::new(&problem, None, u64::MAX);
    sweep.first_blocked(&from, &to, false);
    let spent = problem.evaluations();
    assert!(spent >= 1, "the move is tested pose by pose");
    let fired = Cancel::new();
    fired.cancel();
    let sweep = Sweep::new(&problem, None, u64::MAX).with_cancel(&fired);
    assert!(sweep.cancelled());
    assert_eq!(
        sweep.first_blocked(&from, &to, false),
        Some(0.0),
        "not covered"
    );
    assert_eq!(
        problem.evaluations(),
        spent,
        "no pose evaluated once the token fired"
    );
    // A token that never fires changes nothing.
    let quiet = Cancel::new();
    let a = Sweep::new(&problem, None, u64::MAX).first_blocked(&from, &to, false);
    let b = Sweep::new(&problem, None, u64::MAX)
        .with_cancel(&quiet)
        .first_blocked(&from, &to, false);
    assert_eq!(a, b);
}

#[test]
fn a_tracker_too_large_for_memory_is_refused_up_front_as_a_run_is() {
    let sc = Arc::new(Scenario::parse(&full_tree(13), "big.txt").unwrap()); // 16,382 edges
    let config = |population: usize| TrackConfig {
        population,
        budget: Budget::evaluations(10),
        threads: Some(1),
        ..TrackConfig::default()
    };
    match Tracker::new(sc.clone(), None, config(10_000), 1) {
        Err(Error::Config { field, message }) => {
            assert_eq!(field, "population");
            assert!(message.contains("would need about"), "{message}");
        }
        other => panic!("not refused: {:?}", other.map(|_| ())),
    }
    assert!(Tracker::new(sc, None, config(16), 1).is_ok());
}
