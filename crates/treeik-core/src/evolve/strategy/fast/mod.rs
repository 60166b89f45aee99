//! The `fast` strategy: exact construction where an exact pose exists, then a
//! memetic evolution (the report's operators with small log-uniform steps)
//! whose best individuals are polished by Levenberg-Marquardt on the leaf
//! residuals, with restarts when the population stagnates.
//!
//! It steps like the report's algorithm: generation 1 runs the construction
//! (and polishes what it finds); every later generation breeds, selects and
//! refines. docs/algorithm.md explains each part.

pub mod construct;
pub mod refine;

use super::{Flow, Strategy};
use crate::error::{Error, Result};
use crate::evaluate::Evaluation;
use crate::evolve::breed::{draw_initial_sliced, Breeding};
use crate::evolve::config::Config;
use crate::evolve::individual::Individual;
use crate::evolve::mutation::uniform_draw;
use crate::evolve::problem::{Cancel, Problem};
use crate::evolve::state::State;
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

/// What the `fast` strategy remembers between steps (its part of a checkpoint).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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

/// The fast memetic solver.
#[derive(Default)]
pub struct Fast {
    breeding: Option<Breeding>,
    seed: u64,
    state: Option<FastState>,
}

/// Polish `ind` with `iterations` Levenberg-Marquardt steps, asking `cancel`
/// before each (the best pose so far is kept); the solver's evaluations are
/// counted by the problem.
fn polish(
    problem: &Problem,
    ind: &Individual,
    iterations: usize,
    buf: &mut Evaluation,
    cancel: &Cancel,
) -> Individual {
    let stop = || cancel.is_cancelled();
    let (out, evaluations) = refine::refine(problem.evaluator(), ind, iterations, buf, &stop);
    problem.record(evaluations);
    out
}

impl Fast {
    fn breeding(&self) -> &Breeding {
        self.breeding
            .as_ref()
            .expect("Strategy::start runs before the strategy steps")
    }

    /// Generation 1: the construction and the polish of what it built. Returns
    /// whether it gave a complete exact pose, and whether `cancel` cut it short.
    fn construct(
        &self,
        problem: &Problem,
        state: &mut State,
        fast: &mut FastState,
        cancel: &Cancel,
    ) -> (bool, Flow) {
        // The construction asks `cancel` every few thousand candidate pairs; cut
        // short, it leaves the state as it was, so the next generation constructs
        // again (the same pose: the construction is deterministic).
        let outcome = construct::construct(problem.evaluator(), &state.best().angles, &|| {
            cancel.is_cancelled()
        });
        if outcome.cancelled {
            return (false, Flow::Interrupted);
        }
        fast.constructed = true;
        fast.candidates = outcome.candidates;
        fast.constructed_subtrees = outcome.solved_roots.clone();
        if outcome.solved_roots.is_empty() && outcome.approximate_roots.is_empty() {
            return (false, Flow::Done);
        }
        let mut flow = Flow::Done;
        let mut buf = problem.buffer();
        let built = problem.individual(outcome.angles, &mut buf);
        let mut polished = polish(problem, &built, CONSTRUCT_ITERATIONS, &mut buf, cancel);
        // An approximate construction that the refinement did not close: polish the
        // other approximate matches too and keep them all (in order, deterministic).
        if polished.max_distance > EXACT && !outcome.alternatives.is_empty() {
            let chunk = problem.threads().max(1);
            let mut tried: Vec<Individual> = Vec::new();
            for part in outcome.alternatives.chunks(chunk) {
                if cancel.is_cancelled() {
                    flow = Flow::Interrupted;
                    break;
                }
                tried.extend(problem.install(|| {
                    part.par_iter()
                        .map_init(
                            || problem.buffer(),
                            |buf, a| {
                                let start = problem.individual(a.clone(), buf);
                                polish(problem, &start, CONSTRUCT_ITERATIONS, buf, cancel)
                            },
                        )
                        .collect::<Vec<_>>()
                }));
            }
            for ind in tried {
                let better = (ind.violations, ind.score) < (polished.violations, polished.score);
                if better {
                    let old = std::mem::replace(&mut polished, ind);
                    insert(state, old);
                } else {
                    insert(state, ind);
                }
            }
        }
        let complete = polished.feasible()
            && polished.max_distance <= 1e-6
            && outcome.solved_roots.len() + outcome.approximate_roots.len()
                == problem.tree().roots().len();
        insert(state, polished);
        (complete, flow)
    }
}

impl Strategy for Fast {
    fn name(&self) -> &'static str {
        "fast"
    }

    fn start(&mut self, problem: &Problem, config: &Config, seed: u64) -> Result<()> {
        self.breeding = Some(Breeding::new(problem, config)?);
        self.seed = seed;
        Ok(())
    }

    fn init(&mut self, problem: &Problem, state: &mut State, cancel: &Cancel) -> Flow {
        // Only a few individuals before the construction (which needs none); the
        // rest are drawn if the construction falls short.
        let first = self.breeding().size().min(INITIAL);
        let flow = draw_initial_sliced(problem, self.seed, state, first, cancel);
        self.state = Some(FastState {
            constructed: false,
            constructed_subtrees: Vec::new(),
            candidates: 0,
            best_score: state.best().score,
            stagnant: 0,
            restarts: 0,
        });
        flow
    }

    fn next(&mut self, problem: &Problem, state: &mut State, cancel: &Cancel) -> Flow {
        let mut fast = self.state.take().expect("fast state present after init");
        let size = self.breeding().size();
        let (fully_constructed, mut flow) = if !fast.constructed {
            self.construct(problem, state, &mut fast, cancel)
        } else {
            let flow = self
                .breeding()
                .next_generation(problem, self.seed, state, cancel);
            (false, flow)
        };
        if !fast.constructed {
            // The construction was cut short: nothing changed, the next call builds again.
            self.state = Some(fast);
            return flow;
        }
        if !fully_constructed && state.population.len() < size && flow == Flow::Done {
            // The construction fell short: complete the initial population (in slices; cut
            // short, the next generation breeds from what is there, as after an exact construction).
            flow = draw_initial_sliced(problem, self.seed, state, size, cancel);
        }
        // A constructed (and polished) or exact pose needs no further polishing this generation.
        if !fully_constructed && !state.solved(EXACT) && flow == Flow::Done {
            flow = polish_population(problem, self.seed, state, cancel);
        }
        let best = state.best_feasible().map_or(f64::MAX, |i| i.score);
        if best < fast.best_score - 1e-12 * fast.best_score.abs().max(1e-300) {
            fast.best_score = best;
            fast.stagnant = 0;
        } else {
            fast.stagnant = fast.stagnant.saturating_add(1);
        }
        // A cancelled restart leaves the population as it is, and the next step restarts.
        if fast.stagnant >= STAGNATION_LIMIT
            && !state.solved(EXACT)
            && restart(problem, self.seed, state, fast.restarts, cancel)
        {
            fast.restarts = fast.restarts.wrapping_add(1);
            fast.stagnant = 0;
        }
        self.state = Some(fast);
        flow
    }

    fn save(&self) -> serde_json::Value {
        serde_json::to_value(&self.state).expect("fast state serialises")
    }

    fn restore(&mut self, state: serde_json::Value) -> Result<()> {
        let st: FastState = serde_json::from_value(state).map_err(|e| Error::Document {
            source: "checkpoint".into(),
            message: format!("not a fast-strategy state: {e}"),
        })?;
        self.state = Some(st);
        Ok(())
    }

    fn accepts_population(&self, len: usize, size: usize) -> bool {
        // Until the construction ran, the population may hold only the first few.
        len == size || (len > 0 && len < size)
    }

    fn memory_bound(&self, tree: &crate::tree::Tree) -> u64 {
        construct::memory_bound(tree)
    }
}

/// Replace the worst individual with `ind`, keeping the population sorted.
fn insert(state: &mut State, ind: Individual) {
    let pop = &mut state.population;
    pop.pop();
    let at = pop.partition_point(|p| p.cmp_score(&ind) != std::cmp::Ordering::Greater);
    pop.insert(at, ind);
}

/// Polish the best distinct individuals and a few random ones, a few at a time
/// (as many as there are threads) with a look at `cancel` in between.
fn polish_population(problem: &Problem, seed: u64, state: &mut State, cancel: &Cancel) -> Flow {
    let n = state.population.len();
    let mut chosen: Vec<usize> = Vec::new();
    for i in 0..n {
        if chosen.len() >= REFINE_BEST {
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
    for _ in 0..REFINE_RANDOM {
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
        refined.extend(problem.install(|| {
            part.par_iter()
                .map_init(
                    || problem.buffer(),
                    |buf, &i| (i, polish(problem, &pop[i], REFINE_ITERATIONS, buf, cancel)),
                )
                .collect::<Vec<_>>()
        }));
    }
    for (i, r) in refined {
        state.population[i] = r;
    }
    state.sort();
    flow
}

/// Keep the best individual and the best feasible one; redraw everyone else
/// (in slices; false, with the population unchanged, if `cancel` fired).
fn restart(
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
        fresh.extend(problem.install(|| {
            part.par_iter()
                .map_init(
                    || problem.buffer(),
                    |buf, &i| {
                        let mut rng =
                            Rng::derive(seed ^ 0x5EED_0000_0000 ^ restarts as u64, tag, i as u64);
                        let angles = edges.iter().map(|e| uniform_draw(e, &mut rng)).collect();
                        problem.individual(angles, buf)
                    },
                )
                .collect::<Vec<_>>()
        }));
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
