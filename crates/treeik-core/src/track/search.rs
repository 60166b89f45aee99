//! One frame's search under a fixed budget, built from the fast strategy's
//! parts: evaluate starting poses, polish with Levenberg-Marquardt, construct
//! from circle intersections, and breed a small population, each unit started
//! only if the budget still allows it. Every evaluation goes through the
//! frame's [`Problem`], which counts them; so does the budget.

use crate::evolve::breed::{draw_initial, Breeding};
use crate::evolve::individual::Individual;
use crate::evolve::problem::{Cancel, Problem};
use crate::evolve::state::State;
use crate::evolve::strategy::fast::local::{self, Polish};
use crate::evolve::strategy::Flow;
use std::cell::Cell;
use std::time::{Duration, Instant};

/// Leaf distance under which a feasible pose counts as exact and the frame's
/// search stops (the fast strategy's threshold).
pub const EXACT: f64 = crate::evolve::strategy::fast::EXACT;
/// Levenberg-Marquardt iterations per polish (fewer when the budget is short).
pub const POLISH_ITERATIONS: usize = 25;
/// The first damping of a polish from the previous pose (or a prediction): a
/// frame starts close to its answer, where nearly undamped (Gauss-Newton)
/// steps converge fastest; a step that fails raises the damping as usual.
pub const POLISH_DAMPING: f64 = 1e-7;

/// Whether `ind` is feasible with every leaf on its target.
pub fn exact(ind: &Individual) -> bool {
    ind.feasible() && ind.max_distance <= EXACT
}

/// What one frame may spend, and the frame's problem.
pub struct Search<'a> {
    /// The frame's problem (its evaluation count starts at 0).
    pub problem: &'a Problem,
    /// Evaluations allowed (`u64::MAX` for a time budget alone).
    pub evaluations: u64,
    /// When the frame must end, for a time budget.
    pub deadline: Option<Instant>,
    /// Stops the frame between units.
    pub cancel: &'a Cancel,
    /// The shortest time the construction has taken so far (time budgets only:
    /// it is not started when less time than that is left). Updated by [`Search::construct`].
    pub construct_time: Cell<Option<Duration>>,
}

impl Search<'_> {
    /// Evaluations still allowed.
    pub fn left(&self) -> u64 {
        self.evaluations.saturating_sub(self.problem.evaluations())
    }

    /// Whether a unit needing `cost` evaluations may start: the budget, the
    /// deadline and the cancel token allow it.
    pub fn allows(&self, cost: u64) -> bool {
        let in_time = match self.deadline {
            Some(d) => Instant::now() < d,
            None => true,
        };
        self.left() >= cost && in_time && !self.cancel.is_cancelled()
    }

    /// Evaluate `poses` in order while the budget lasts.
    pub fn evaluate(&self, poses: Vec<Vec<f64>>) -> Vec<Individual> {
        let mut buf = self.problem.buffer();
        let mut out = Vec::with_capacity(poses.len());
        for p in poses {
            if !self.allows(1) {
                break;
            }
            out.push(self.problem.individual(p, &mut buf));
        }
        out
    }

    /// Polish `ind` with as many Levenberg-Marquardt iterations as the budget
    /// allows (up to [`POLISH_ITERATIONS`] steps); `None` if not even three evaluations are left.
    pub fn polish(&self, ind: &Individual) -> Option<Individual> {
        self.polish_within(ind, u64::MAX)
    }

    /// As [`Search::polish`], spending at most `most` evaluations.
    pub fn polish_within(&self, ind: &Individual, most: u64) -> Option<Individual> {
        self.polish_bounded(ind, most, None)
    }

    /// As [`Search::polish_within`], keeping every joint within `bounds`
    /// (`ind` must lie in them): the speed limit's box around the previous pose.
    pub fn polish_bounded(
        &self,
        ind: &Individual,
        most: u64,
        bounds: Option<&[[f64; 2]]>,
    ) -> Option<Individual> {
        let most = most.min(self.left());
        if most < 3 || !self.allows(3) {
            return None;
        }
        let mut buf = self.problem.buffer();
        let limits = Polish {
            iterations: POLISH_ITERATIONS,
            most,
            bounds,
            settle: EXACT,
            // A bounded polish starts from the previous pose or a prediction,
            // close to its answer; the construction's and the evolution's
            // starts may be far, where the fast strategy's damping is safer.
            damping: if bounds.is_some() {
                POLISH_DAMPING
            } else {
                local::DAMPING
            },
        };
        Some(local::polish(
            self.problem,
            ind,
            limits,
            &mut buf,
            self.cancel,
        ))
    }

    /// The fast strategy's construction (no evaluations: geometry only) with
    /// `fallback` for the subtrees it cannot build; the built pose and, if it is
    /// not exact once polished, the other approximate matches, each evaluated and
    /// polished while the budget lasts. Best first.
    pub fn construct(&self, fallback: &[f64]) -> Vec<Individual> {
        if !self.allows(1) {
            return Vec::new();
        }
        if let (Some(deadline), Some(took)) = (self.deadline, self.construct_time.get()) {
            if Instant::now() + took > deadline {
                return Vec::new();
            }
        }
        let t0 = Instant::now();
        let outcome = local::construct(self.problem, fallback, self.cancel);
        if outcome.cancelled {
            // Cut short: neither its pose nor its time says anything.
            return Vec::new();
        }
        // The shortest so far: one slow run (a busy machine) does not rule it out for good.
        let took = t0.elapsed();
        self.construct_time.set(Some(
            self.construct_time.get().map_or(took, |t| t.min(took)),
        ));
        if outcome.solved_roots.is_empty() && outcome.approximate_roots.is_empty() {
            return Vec::new();
        }
        let mut out = Vec::new();
        let mut poses = vec![outcome.angles];
        poses.extend(outcome.alternatives);
        for (k, pose) in poses.into_iter().enumerate() {
            if k > 0 && out.first().is_some_and(exact) {
                break;
            }
            // The built pose is part of the construction's unit: it is evaluated
            // even if the construction ran past the deadline (not past the
            // evaluations budget).
            let built = if k == 0 && self.left() >= 1 {
                let mut buf = self.problem.buffer();
                self.problem.individual(pose, &mut buf)
            } else {
                match self.evaluate(vec![pose]).pop() {
                    Some(b) => b,
                    None => break,
                }
            };
            let polished = if exact(&built) {
                built
            } else {
                self.polish(&built).unwrap_or(built)
            };
            out.push(polished);
            out.sort_by(|a, b| a.cmp_score(b));
        }
        out
    }

    /// Generations of `breeding` on `state.population` while the budget allows a
    /// whole one (each child costs at most two evaluations), each followed by a
    /// polish of the best individual; stops when the best is exact.
    pub fn evolve(&self, breeding: &Breeding, seed: u64, state: &mut State) -> Flow {
        let cost = 2 * breeding.size() as u64;
        while !state.population.is_empty() && !exact(state.best()) {
            if self.cancel.is_cancelled() {
                return Flow::Interrupted;
            }
            if !self.allows(cost) {
                break;
            }
            let flow = breeding.next_generation(self.problem, seed, state, self.cancel);
            state.generation += 1;
            state.sort();
            if flow == Flow::Interrupted {
                return flow;
            }
            if let Some(p) = self.polish(state.best()) {
                state.population[0] = p;
                state.sort();
            }
        }
        Flow::Done
    }

    /// Fill `state.population` up to `size`: `first` (already evaluated on this
    /// frame), then `carried` poses (evaluated now), then uniform draws from the
    /// stream of `seed`, while the budget lasts.
    pub fn fill(
        &self,
        state: &mut State,
        first: Vec<Individual>,
        carried: Vec<Vec<f64>>,
        size: usize,
        seed: u64,
    ) {
        let mut pop = first;
        pop.truncate(size);
        let room = size - pop.len();
        let take: Vec<Vec<f64>> = carried.into_iter().take(room).collect();
        if self.left() >= take.len() as u64 {
            pop.extend(self.evaluate(take));
        }
        let more = size - pop.len();
        if more > 0 && self.allows(more as u64) {
            pop.extend(draw_initial(self.problem, seed, pop.len()..size));
        }
        state.population = pop;
        state.sort();
    }
}
