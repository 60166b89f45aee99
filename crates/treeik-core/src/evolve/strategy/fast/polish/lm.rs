//! The Levenberg-Marquardt driver of the polish: projected steps on the leaf
//! residuals. Joint limits are respected by projection (clamping; free joints
//! wrap, a bounded joint stays in its box); a step is accepted only if it
//! lowers the run's objective without adding violations; where a step runs
//! into obstacles, guards (`guards.rs`) let it slide along them. For the
//! linear objective the residuals are reweighted each iteration (IRLS, weight
//! 1/distance), so the sum of distances rather than of squares is minimised.
//! Every pose is evaluated through a [`Counted`] handle, so the problem counts it.

use super::guards::Guards;
use super::jacobian::TreeSolver;
use crate::evaluate::{Evaluation, Objective};
use crate::evolve::individual::Individual;
use crate::evolve::problem::Counted;
use crate::evolve::strategy::fast::limits::LIMITS;
use crate::geometry::Point;

/// Polish `start` with up to `iterations` accepted-or-rejected LM steps.
/// Returns the refined individual (never worse than `start`) and the number of
/// evaluations spent. `cancel` is asked before every iteration: when it says
/// yes, the best pose so far is returned.
pub fn refine(
    counted: &Counted<'_>,
    start: &Individual,
    iterations: usize,
    buf: &mut Evaluation,
    cancel: &(dyn Fn() -> bool + Sync),
) -> (Individual, u64) {
    refine_within(counted, start, iterations, u64::MAX, buf, cancel)
}

/// As [`refine`], making at most `most` evaluations (at least 2: the start and
/// the result are evaluated; each step tried costs one more). A tracker's
/// per-frame budget uses it; with `u64::MAX` it is [`refine`].
pub fn refine_within(
    counted: &Counted<'_>,
    start: &Individual,
    iterations: usize,
    most: u64,
    buf: &mut Evaluation,
    cancel: &(dyn Fn() -> bool + Sync),
) -> (Individual, u64) {
    refine_bounded(
        counted,
        start,
        iterations,
        most,
        None,
        0.0,
        LIMITS.damping,
        buf,
        cancel,
    )
}

/// As [`refine_within`], keeping every joint `j` within `bounds[j]` =
/// `[low, high]` degrees when given (a tracker's speed limit: a box around the
/// previous frame's pose). A bounded joint is treated as limited to its box
/// (a free joint's box may run past 360 degrees: it does not wrap inside the
/// solve); the result is brought back into the joints' own ranges. The start
/// must lie in the box. With `settle > 0` the polish stops as soon as the pose
/// is feasible with every leaf within `settle` of its target (a tracker's
/// frame needs no more); with 0 it goes on while the score still improves,
/// until the pose is feasible with every leaf within the rounding floor
/// (`LIMITS.roundoff` times the scenario's scale, at most `LIMITS.exact / 1000`).
/// `damping` is the first step's Levenberg-Marquardt damping (relative to
/// the diagonal): small for a start close to an answer, where Gauss-Newton
/// steps converge fastest.
#[allow(clippy::too_many_arguments)]
pub fn refine_bounded(
    counted: &Counted<'_>,
    start: &Individual,
    iterations: usize,
    most: u64,
    bounds: Option<&[[f64; 2]]>,
    settle: f64,
    damping: f64,
    buf: &mut Evaluation,
    cancel: &(dyn Fn() -> bool + Sync),
) -> (Individual, u64) {
    let scene = counted.scene();
    let sc = scene.scenario();
    let tree = &sc.tree;
    let n = tree.len();
    let k = tree.leaves().len();
    let edges = tree.edges();
    let mut x = start.angles.clone();
    counted.evaluate(&x, buf);
    let mut evaluations = 1;
    let mut score = buf.score;
    let mut violations = buf.violations;
    let mut ends = buf.ends.clone();
    // Feasible with every leaf within `settle` (asked for) or at the rounding
    // floor of the leaf positions (nothing left to gain): done.
    let done_at = settle.max((LIMITS.roundoff * sc.scale()).min(LIMITS.exact / 1000.0));
    let mut settled = violations == 0 && buf.max_distance() <= done_at;
    let mut solver = TreeSolver::new(tree);
    let mut res = vec![Point::default(); k];
    let mut w = vec![1.0; k];
    let mut lambda = damping;
    let mut trial = vec![0.0; n];
    let mut step = vec![0.0; n];
    let mut fixed = vec![false; n];
    // Obstacles each edge met at `x` (a guard is made only with a new one).
    let mut edge_violations = buf.edge_violations.clone();
    // With `settle`, the accepted pose's figures are kept, so that the result
    // needs no evaluation of its own (a tracker's frame spends one less).
    let mut kept: Option<Individual> = None;
    let mut guards = Guards::new(scene);
    for _ in 0..iterations {
        if score <= 1e-28 || settled || cancel() {
            break;
        }
        // Weighted residuals: r = leaf - target; weight per leaf.
        for (li, &leaf) in tree.leaves().iter().enumerate() {
            let p = ends[leaf as usize];
            let t = sc.targets[li];
            res[li] = Point::new(p.x - t.x, p.y - t.y);
            if scene.objective() == Objective::Linear {
                w[li] = 1.0 / res[li].x.hypot(res[li].y).max(1e-9);
            }
        }
        solver.set_up(tree, sc.start, &ends, &res, &w);
        guards.begin(
            scene,
            &ends,
            w.iter().copied().fold(0.0, f64::max),
            &mut solver,
        );
        let mut accepted = false;
        let mut exhausted = false;
        let mut damped = 0;
        let mut guard_rounds = 0;
        while damped < 8 {
            // Active set: a limited joint resting on a bound that the step would push
            // past is held fixed, and the step re-solved without it.
            fixed.iter_mut().for_each(|f| *f = false);
            let mut solved = false;
            for pass in 0..5 {
                if !solver.solve(tree, lambda, &fixed, &mut step) {
                    break;
                }
                solved = true;
                let mut more = false;
                for j in 0..n {
                    let e = &edges[j];
                    let (lo, hi) = match bounds {
                        Some(b) => (b[j][0], b[j][1]),
                        None if e.is_free() => continue,
                        None => (e.min, e.max),
                    };
                    if fixed[j] {
                        continue;
                    }
                    let at_min = x[j] <= lo + 1e-12 && step[j] < 0.0;
                    let at_max = x[j] >= hi - 1e-12 && step[j] > 0.0;
                    if at_min || at_max {
                        fixed[j] = true;
                        more = true;
                    }
                }
                if !more {
                    // Guards the step moves away from are let go, and the step solved again.
                    if pass < 4 && guards.release(&mut solver) {
                        solved = false;
                        continue;
                    }
                    break;
                }
                solved = false;
            }
            if !solved {
                lambda *= 10.0;
                damped += 1;
                continue;
            }
            if evaluations + 2 > most {
                // No room for this trial and the final evaluation.
                exhausted = true;
                break;
            }
            for j in 0..n {
                trial[j] = match bounds {
                    Some(b) => (x[j] + step[j]).clamp(b[j][0], b[j][1]),
                    None => edges[j].clamp_angle(x[j] + step[j]),
                };
            }
            counted.evaluate(&trial, buf);
            evaluations += 1;
            if buf.violations <= violations && buf.score < score {
                let gain = score - buf.score;
                x.copy_from_slice(&trial);
                score = buf.score;
                violations = buf.violations;
                ends.copy_from_slice(&buf.ends);
                edge_violations.copy_from_slice(&buf.edge_violations);
                lambda = (lambda / 3.0).max(1e-12);
                settled = violations == 0 && buf.max_distance() <= done_at;
                if settle > 0.0 {
                    kept = Some(Individual {
                        angles: Vec::new(), // the pose is `x`, set at the end
                        score: buf.score,
                        violations: buf.violations,
                        max_distance: buf.max_distance(),
                        subtree_score: buf.subtree_score.clone(),
                        subtree_violations: buf.subtree_violations.clone(),
                    });
                }
                // Converged: the step no longer changes the score measurably.
                accepted = gain > 1e-13 * score.max(1e-300);
                break;
            }
            // The step ran into obstacles: where it met new ones, hold the edges'
            // closest points off them (guards) and solve again at the same
            // damping, so the pose slides along the obstacles instead of stopping.
            if buf.violations > violations
                && guard_rounds < LIMITS.guard_rounds
                && guards.add(scene, &ends, &edge_violations, buf, &mut solver)
            {
                guard_rounds += 1;
                continue;
            }
            lambda *= 4.0;
            damped += 1;
            guards.damp(&mut solver);
        }
        if !accepted || exhausted {
            break;
        }
    }
    if x == start.angles {
        return (start.clone(), evaluations);
    }
    let mut moved = false;
    if bounds.is_some() {
        for (a, e) in x.iter_mut().zip(edges) {
            let c = e.clamp_angle(*a);
            moved |= c != *a;
            *a = c;
        }
    }
    if let (Some(mut ind), false) = (kept, moved) {
        ind.angles = x;
        return (ind, evaluations);
    }
    counted.evaluate(&x, buf);
    evaluations += 1;
    (
        Individual {
            angles: x,
            score: buf.score,
            violations: buf.violations,
            max_distance: buf.max_distance(),
            subtree_score: buf.subtree_score.clone(),
            subtree_violations: buf.subtree_violations.clone(),
        },
        evaluations,
    )
}
