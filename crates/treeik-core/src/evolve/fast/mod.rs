//! The `fast` preset: exact construction where an exact pose exists, then a
//! memetic evolution (the report's operators with small log-uniform steps)
//! whose best individuals are polished by Levenberg-Marquardt on the leaf
//! residuals, with restarts when the population stagnates.
//!
//! It steps like the report's algorithm: generation 1 runs the construction
//! (and polishes what it finds); every later generation breeds, selects and
//! refines. docs/algorithm.md explains each part.

pub mod construct;
pub mod refine;

use super::engine::Engine;
use super::individual::Individual;
use crate::rng::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Individuals drawn before the construction (the rest of the population is
/// drawn only if the construction does not already give the pose).
pub const INITIAL: usize = 4;
/// Individuals polished per generation: the best distinct ones...
pub const REFINE_BEST: usize = 4;
/// ...plus this many drawn at random from the rest.
pub const REFINE_RANDOM: usize = 2;
/// Levenberg-Marquardt iterations for a constructed pose (it starts close).
pub const CONSTRUCT_ITERATIONS: usize = 25;
/// Levenberg-Marquardt iterations per polish.
pub const REFINE_ITERATIONS: usize = 25;
/// Leaf distance below which a pose counts as exact (no polishing needed).
pub const EXACT: f64 = 1e-9;
/// Generations without improvement before a restart.
pub const STAGNATION_LIMIT: u32 = 12;

/// What the `fast` strategy remembers between steps (part of a checkpoint).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FastState {
    /// Whether the construction has run.
    pub constructed: bool,
    /// Root subtrees the construction solved (their paths).
    pub constructed_subtrees: Vec<String>,
    /// Candidates the construction generated (all levels).
    pub candidates: u64,
    /// Best score seen, for stagnation.
    pub best_score: f64,
    /// Generations since the best score last improved.
    pub stagnant: u32,
    /// Restarts so far.
    pub restarts: u32,
}

impl FastState {
    /// A fresh state for `engine`.
    pub fn new(engine: &Engine) -> FastState {
        FastState {
            constructed: false,
            constructed_subtrees: Vec::new(),
            candidates: 0,
            best_score: engine.best().score,
            stagnant: 0,
            restarts: 0,
        }
    }
}

/// What the construction and the refinements ask to know whether to stop.
pub type Cancel<'a> = &'a (dyn Fn() -> bool + Sync);

/// One generation of the `fast` strategy.
pub fn step(engine: &mut Engine) {
    step_with(engine, &|| false);
}

/// One generation of the `fast` strategy that stops early when `cancel` says
/// so: the construction and every refinement ask it often (every few thousand
/// candidate pairs, every LM iteration) and return what they have. A cancelled
/// construction leaves the state as it was, so the next step constructs again
/// (the construction is deterministic: the run goes on as if never cut).
pub fn step_with(engine: &mut Engine, cancel: Cancel<'_>) {
    let mut state = engine.fast.take().expect("fast state present");
    let mut fully_constructed = false;
    if !state.constructed {
        let outcome = construct::construct(engine.evaluator(), &engine.best().angles, cancel);
        if outcome.cancelled {
            engine.fast = Some(state);
            return;
        }
        state.constructed = true;
        state.candidates = outcome.candidates;
        state.constructed_subtrees = outcome.solved_roots.clone();
        if !outcome.solved_roots.is_empty() || !outcome.approximate_roots.is_empty() {
            let mut buf = engine.evaluator.buffer();
            let built = Individual::evaluated(outcome.angles, &engine.evaluator, &mut buf);
            engine.evaluations += 1;
            let (mut polished, evals) = refine::refine(
                &engine.evaluator,
                &built,
                CONSTRUCT_ITERATIONS,
                &mut buf,
                cancel,
            );
            engine.evaluations += evals;
            // An approximate construction that the refinement did not close: polish the
            // other approximate matches too and keep them all (in order, deterministic).
            if polished.max_distance > EXACT && !outcome.alternatives.is_empty() {
                let ev = &engine.evaluator;
                let tried: Vec<(Individual, u64)> = engine.install(|| {
                    outcome
                        .alternatives
                        .par_iter()
                        .map_init(
                            || ev.buffer(),
                            |buf, a| {
                                let start = Individual::evaluated(a.clone(), ev, buf);
                                let (r, e) =
                                    refine::refine(ev, &start, CONSTRUCT_ITERATIONS, buf, cancel);
                                (r, e + 1)
                            },
                        )
                        .collect()
                });
                for (ind, e) in tried {
                    engine.evaluations += e;
                    let better =
                        (ind.violations, ind.score) < (polished.violations, polished.score);
                    if better {
                        let old = std::mem::replace(&mut polished, ind);
                        insert(engine, old);
                    } else {
                        insert(engine, ind);
                    }
                }
            }
            fully_constructed = polished.feasible()
                && polished.max_distance <= 1e-6
                && outcome.solved_roots.len() + outcome.approximate_roots.len()
                    == engine.scenario().tree.roots().len();
            insert(engine, polished);
        }
    } else {
        engine.evolve_generation();
    }
    if !fully_constructed && engine.population.len() < engine.config.population {
        // The construction fell short: complete the initial population.
        let more = engine.draw_initial(engine.population.len()..engine.config.population);
        engine.evaluations += more.len() as u64;
        engine.population.extend(more);
        engine.population.sort_by(|a, b| a.cmp_score(b));
    }
    // A constructed (and polished) or exact pose needs no further polishing this generation.
    if !fully_constructed && !engine.solved(EXACT) {
        polish_population(engine, cancel);
    }
    let best = engine.best_feasible().map_or(f64::MAX, |i| i.score);
    if best < state.best_score - 1e-12 * state.best_score.abs().max(1e-300) {
        state.best_score = best;
        state.stagnant = 0;
    } else {
        state.stagnant = state.stagnant.saturating_add(1);
    }
    if state.stagnant >= STAGNATION_LIMIT && !engine.solved(EXACT) {
        restart(engine, state.restarts);
        state.restarts = state.restarts.wrapping_add(1);
        state.stagnant = 0;
    }
    engine.fast = Some(state);
}

/// Replace the worst individual with `ind`, keeping the population sorted.
fn insert(engine: &mut Engine, ind: Individual) {
    let pop = &mut engine.population;
    pop.pop();
    let at = pop.partition_point(|p| p.cmp_score(&ind) != std::cmp::Ordering::Greater);
    pop.insert(at, ind);
}

/// Polish the best distinct individuals and a few random ones.
fn polish_population(engine: &mut Engine, cancel: Cancel<'_>) {
    let n = engine.population.len();
    let mut chosen: Vec<usize> = Vec::new();
    for i in 0..n {
        if chosen.len() >= REFINE_BEST {
            break;
        }
        if chosen
            .iter()
            .all(|&c| engine.population[c].angles != engine.population[i].angles)
        {
            chosen.push(i);
        }
    }
    let mut rng = Rng::derive(engine.seed, engine.generation + 1, u64::MAX);
    for _ in 0..REFINE_RANDOM {
        let i = rng.below(n);
        if !chosen.contains(&i) {
            chosen.push(i);
        }
    }
    let ev = &engine.evaluator;
    let pop = &engine.population;
    let refined: Vec<(usize, Individual, u64)> = engine.install(|| {
        chosen
            .par_iter()
            .map_init(
                || ev.buffer(),
                |buf, &i| {
                    let (r, e) = refine::refine(ev, &pop[i], REFINE_ITERATIONS, buf, cancel);
                    (i, r, e)
                },
            )
            .collect()
    });
    for (i, r, e) in refined {
        engine.evaluations += e;
        engine.population[i] = r;
    }
    engine.population.sort_by(|a, b| a.cmp_score(b));
}

/// Keep the best individual and the best feasible one; redraw everyone else.
fn restart(engine: &mut Engine, restarts: u32) {
    let seed = engine.seed;
    let tag = engine.generation;
    let edges = engine.evaluator.scenario().tree.edges().to_vec();
    let ev = &engine.evaluator;
    let n = engine.population.len();
    let fresh: Vec<Individual> = engine.install(|| {
        (1..n)
            .into_par_iter()
            .map_init(
                || ev.buffer(),
                |buf, i| {
                    let mut rng =
                        Rng::derive(seed ^ 0x5EED_0000_0000 ^ restarts as u64, tag, i as u64);
                    let angles = edges
                        .iter()
                        .map(|e| super::mutation::uniform_draw(e, &mut rng))
                        .collect();
                    Individual::evaluated(angles, ev, buf)
                },
            )
            .collect()
    });
    engine.evaluations += fresh.len() as u64;
    let best_feasible = engine.best_feasible().cloned();
    engine.population.truncate(1);
    let mut fresh = fresh;
    if let Some(bf) = best_feasible {
        if !engine.population[0].feasible() {
            // The lowest score may be infeasible: the best feasible must survive too.
            fresh.pop();
            engine.population.push(bf);
        }
    }
    engine.population.extend(fresh);
    engine.population.sort_by(|a, b| a.cmp_score(b));
}
