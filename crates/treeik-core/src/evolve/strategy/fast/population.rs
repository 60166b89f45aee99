//! The strategy's work on its population: polishing individuals (as many at
//! once as there are threads, in order), inserting what a construction built,
//! and redrawing the population at a restart.

use super::limits::LIMITS;
use super::local;
use crate::evaluate::Evaluation;
use crate::evolve::individual::Individual;
use crate::evolve::mutation::uniform_draw;
use crate::evolve::problem::{Cancel, Flow, Problem};
use crate::evolve::state::State;
use crate::rng::Rng;

/// Polish `ind` with `iterations` Levenberg-Marquardt steps, asking `cancel`
/// before each (the best pose so far is kept); the solver's evaluations are
/// counted by the problem.
pub(super) fn polish(
    problem: &Problem,
    ind: &Individual,
    iterations: usize,
    buf: &mut Evaluation,
    cancel: &Cancel,
) -> Individual {
    local::polish(
        problem,
        ind,
        local::Polish::iterations(iterations),
        buf,
        cancel,
    )
}

/// Evaluate and polish each of `starts` for `LIMITS.construct_iterations`, as many at
/// once as there are threads, in order, with a look at `cancel` in between.
pub(super) fn polish_all(
    problem: &Problem,
    starts: &[Vec<f64>],
    cancel: &Cancel,
) -> (Vec<Individual>, Flow) {
    let mut done: Vec<Individual> = Vec::with_capacity(starts.len());
    for part in starts.chunks(problem.threads().max(1)) {
        if cancel.is_cancelled() {
            return (done, Flow::Interrupted);
        }
        done.extend(problem.map(
            part,
            || problem.buffer(),
            |buf, a| {
                let start = problem.individual(a.clone(), buf);
                polish(problem, &start, LIMITS.construct_iterations, buf, cancel)
            },
        ));
    }
    (done, Flow::Done)
}

/// Evaluate and polish each of `starts` (as many at once as there are threads),
/// and insert the results in order.
pub(super) fn polish_starts(
    problem: &Problem,
    state: &mut State,
    starts: Vec<Vec<f64>>,
    cancel: &Cancel,
) -> Flow {
    let (mut done, flow) = polish_all(problem, &starts, cancel);
    if flow == Flow::Done && done.len() > 1 {
        // The root subtrees do not interact: the best of each, put together.
        if let Some(angles) = best_roots(problem.tree(), &done) {
            let mut buf = problem.buffer();
            let start = problem.individual(angles, &mut buf);
            done.push(polish(
                problem,
                &start,
                LIMITS.construct_iterations,
                &mut buf,
                cancel,
            ));
        }
    }
    for ind in done {
        insert(state, ind);
    }
    flow
}

/// The pose made of each root subtree's best version among `poses` (fewest
/// violations, then lowest score; the first on ties), or `None` if one pose
/// already holds every best.
fn best_roots(tree: &crate::tree::Tree, poses: &[Individual]) -> Option<Vec<f64>> {
    let mut angles = poses[0].angles.clone();
    let mut mixed = false;
    for &r in tree.roots() {
        let r = r as usize;
        let key = |p: &Individual| (p.subtree_violations[r], p.subtree_score[r]);
        let best = (1..poses.len()).fold(0, |b, i| {
            if key(&poses[i]) < key(&poses[b]) {
                i
            } else {
                b
            }
        });
        if best != 0 {
            let range = tree.subtree(r);
            angles[range.clone()].copy_from_slice(&poses[best].angles[range]);
            mixed = true;
        }
    }
    mixed.then_some(angles)
}

/// Replace the worst individual with `ind`, keeping the population sorted.
pub(super) fn insert(state: &mut State, ind: Individual) {
    let pop = &mut state.population;
    pop.pop();
    let at = pop.partition_point(|p| p.cmp_score(&ind) != std::cmp::Ordering::Greater);
    pop.insert(at, ind);
}

/// Polish the best distinct individuals and a few random ones, a few at a time
/// (as many as there are threads) with a look at `cancel` in between.
pub(super) fn polish_population(
    problem: &Problem,
    seed: u64,
    state: &mut State,
    cancel: &Cancel,
) -> Flow {
    let n = state.population.len();
    let mut chosen: Vec<usize> = Vec::new();
    for i in 0..n {
        if chosen.len() >= LIMITS.refine_best {
            break;
        }
        if chosen
            .iter()
            .all(|&c| state.population[c].angles != state.population[i].angles)
        {
            chosen.push(i);
        }
    }
    let mut rng = Rng::derive(seed, state.generation + 1, u64::MAX);
    for _ in 0..LIMITS.refine_random {
        let i = rng.below(n);
        if !chosen.contains(&i) {
            chosen.push(i);
        }
    }
    let chunk = problem.threads().max(1);
    let mut flow = Flow::Done;
    let mut refined: Vec<(usize, Individual)> = Vec::with_capacity(chosen.len());
    for (k, part) in chosen.chunks(chunk).enumerate() {
        if k > 0 && cancel.is_cancelled() {
            flow = Flow::Interrupted;
            break;
        }
        let pop = &state.population;
        refined.extend(problem.map(
            part,
            || problem.buffer(),
            |buf, &i| {
                (
                    i,
                    polish(problem, &pop[i], LIMITS.refine_iterations, buf, cancel),
                )
            },
        ));
    }
    for (i, r) in refined {
        state.population[i] = r;
    }
    state.sort();
    flow
}

/// A restart's first part: keep the best individual and the best feasible
/// one; redraw everyone else
/// (in slices; false, with the population unchanged, if `cancel` fired).
pub(super) fn redraw(
    problem: &Problem,
    seed: u64,
    state: &mut State,
    restarts: u32,
    cancel: &Cancel,
) -> bool {
    let tag = state.generation;
    let edges = problem.tree().edges();
    let n = state.population.len();
    let mut fresh: Vec<Individual> = Vec::with_capacity(n);
    for part in (1..n).collect::<Vec<_>>().chunks(problem.slice()) {
        if cancel.is_cancelled() {
            return false;
        }
        fresh.extend(problem.map(
            part,
            || problem.buffer(),
            |buf, &i| {
                let mut rng = Rng::derive(seed ^ 0x5EED_0000_0000 ^ restarts as u64, tag, i as u64);
                let angles = edges.iter().map(|e| uniform_draw(e, &mut rng)).collect();
                problem.individual(angles, buf)
            },
        ));
    }
    let best_feasible = state.best_feasible().cloned();
    state.population.truncate(1);
    if let Some(bf) = best_feasible {
        if !state.population[0].feasible() {
            // The lowest score may be infeasible: the best feasible must survive too.
            fresh.pop();
            state.population.push(bf);
        }
    }
    state.population.extend(fresh);
    state.sort();
    true
}
