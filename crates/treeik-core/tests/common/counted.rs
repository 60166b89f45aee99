//! The polish on a one-thread problem, with a check that the problem counted
//! every evaluation it made (`refine.rs`, `scale.rs`).

use treeik_core::evolve::strategy::fast::polish::refine;
use treeik_core::evolve::Problem;
use treeik_core::{Evaluation, Evaluator, Individual};

/// `refine` on a one-thread problem of `ev`, with the evaluations it made,
/// which the problem must have counted, every one.
pub fn refine_counted(
    ev: &Evaluator,
    start: &Individual,
    iterations: usize,
    buf: &mut Evaluation,
    cancel: &(dyn Fn() -> bool + Sync),
) -> (Individual, u64) {
    let problem = Problem::new(ev.clone(), Some(1)).unwrap();
    let out = problem.counting(|c| refine(c, start, iterations, buf, cancel));
    assert_eq!(
        out.1,
        problem.evaluations(),
        "the problem counts the polish"
    );
    out
}
