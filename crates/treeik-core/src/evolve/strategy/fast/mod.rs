//! The `fast` strategy: exact construction where an exact pose exists, then a
//! memetic evolution (the report's operators with small log-uniform steps)
//! whose best individuals are polished by Levenberg-Marquardt on the leaf
//! residuals, with restarts when the population stagnates.
//!
//! It steps like the report's algorithm: generation 1 runs the construction
//! (and polishes what it finds); every later generation breeds, selects and
//! refines. docs/algorithm.md explains each part. The stages, each in its own
//! file or folder, in the order a run meets them:
//!
//! * [`construct`]: the exact construction from circle intersections
//!   (candidates, pruning, root matching, pose extraction);
//! * [`relax`]: where no exact pose exists, relaxed problems, split subtrees,
//!   the grid programme, and the constructions run from them ([`relax::starts`]);
//! * [`polish`]: the Levenberg-Marquardt polish (tree linear algebra, guards,
//!   the driver), reached through [`local`], which other solvers use too;
//! * [`population`]: polishing and inserting individuals, redrawing at a restart;
//! * [`schedule`]: what each restart constructs;
//! * [`limits`]: every fixed number, with its reason ([`LIMITS`]).
//!
//! Every evaluation goes through the [`Problem`], which counts it.

pub mod construct;
pub mod limits;
pub mod local;
pub mod polish;
pub mod population;
pub mod relax;
pub mod schedule;

pub use limits::{FastLimits, LIMITS};

use super::{Flow, Strategy};
use crate::error::{Error, Result};
use crate::evolve::breed::{draw_initial_sliced, Breeding};
use crate::evolve::config::Config;
use crate::evolve::problem::{Cancel, Problem};
use crate::evolve::state::State;
use population::{insert, polish, polish_all, polish_population, polish_starts, redraw};
use relax::starts::{
    blended_construction, grid_construction, relaxed_constructions, split_constructions,
};
use schedule::{Construction, Schedule};
use serde::{Deserialize, Serialize};

/// Leaf distance below which a pose counts as exact (`LIMITS.exact`; the tracker uses it too).
pub const EXACT: f64 = LIMITS.exact;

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
    /// Whether the restarts run the grid programme: the tree is small enough
    /// and a target breaks a necessary condition (`relax.rs`), so no exact
    /// pose exists (where one may, the grid's approximate poses do not help).
    /// Decided at the first restart (`None` until then): a run solved in its
    /// first generation never pays for the relaxed problem.
    grid: Option<bool>,
}

impl Fast {
    /// The restart schedule for this run's tree: the grid programme where the
    /// tree is small enough and a target breaks a necessary condition (decided
    /// at the first restart), split constructions where it is small enough.
    fn schedule(&mut self, problem: &Problem) -> Schedule {
        let grid = *self.grid.get_or_insert_with(|| {
            problem.tree().len() <= LIMITS.grid_max_edges
                && relax::relaxed(problem.scenario(), LIMITS.relax_margins[0], false).is_some()
        });
        Schedule {
            grid,
            split: problem.tree().len() <= LIMITS.split_max_edges,
        }
    }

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
        let outcome = construct::construct(problem.scene(), &state.best().angles, &|| {
            cancel.is_cancelled()
        });
        if outcome.cancelled {
            return (false, Flow::Interrupted);
        }
        fast.constructed = true;
        fast.candidates = outcome.candidates;
        fast.constructed_subtrees = outcome.solved_roots.clone();
        if outcome.solved_roots.is_empty() && outcome.approximate_roots.is_empty() {
            let flow = relaxed_constructions(problem, state, &outcome.angles, cancel);
            return (false, flow);
        }
        let mut flow = Flow::Done;
        let mut buf = problem.buffer();
        let built = problem.individual(outcome.angles.clone(), &mut buf);
        let mut polished = polish(
            problem,
            &built,
            LIMITS.construct_iterations,
            &mut buf,
            cancel,
        );
        // An approximate construction that the refinement did not close: polish the
        // other approximate matches too and keep them all (in order, deterministic).
        if polished.max_distance > EXACT && !outcome.alternatives.is_empty() {
            let (tried, f) = polish_all(problem, &outcome.alternatives, cancel);
            flow = f;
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
        if !complete && flow == Flow::Done {
            flow = relaxed_constructions(problem, state, &outcome.angles, cancel);
        }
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
        self.grid = None;
        Ok(())
    }

    fn init(&mut self, problem: &Problem, state: &mut State, cancel: &Cancel) -> Flow {
        // Only a few individuals before the construction (which needs none); the
        // rest are drawn if the construction falls short.
        let first = self.breeding().size().min(LIMITS.initial);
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
        if best < fast.best_score - LIMITS.progress * fast.best_score.abs().max(1e-300) {
            fast.best_score = best;
            fast.stagnant = 0;
        } else {
            fast.stagnant = fast.stagnant.saturating_add(1);
        }
        // A cancelled restart leaves the population as it is, and the next step restarts.
        if fast.stagnant >= LIMITS.stagnation_limit
            && !state.solved(EXACT)
            && redraw(problem, self.seed, state, fast.restarts, cancel)
        {
            if flow == Flow::Done {
                let schedule = self.schedule(problem);
                flow = match schedule.construction(fast.restarts) {
                    Construction::Grid { phase } => {
                        grid_construction(problem, state, phase, cancel)
                    }
                    Construction::Split { phase } => {
                        let best = state.best().angles.clone();
                        match split_constructions(problem, &best, phase, cancel) {
                            Some(starts) => polish_starts(problem, state, starts, cancel),
                            None => Flow::Interrupted,
                        }
                    }
                    Construction::Blend { share } => {
                        blended_construction(problem, state, share, cancel)
                    }
                };
            }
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

/// Problems the fast strategy's unit tests share.
#[cfg(test)]
pub(crate) mod testing {
    use crate::evaluate::{Evaluator, Objective};
    use crate::evolve::problem::Problem;
    use crate::scenario::Scenario;
    use std::sync::Arc;

    /// A chain of `edges` unit edges from (1, 1) on a square board of side
    /// `board`, its one target at `target`, on one thread, without walls.
    pub(crate) fn chain(edges: usize, board: usize, target: (usize, usize)) -> Problem {
        let mut text = format!("{board}\n{board}\n1 1\n{} {}\n", target.0, target.1);
        for k in 1..=edges {
            text += &format!("{} 1 0 360\n", "L".repeat(k));
        }
        let sc = Scenario::parse(&text, "chain").unwrap();
        Problem::new(
            Evaluator::new(Arc::new(sc), Objective::Linear, false),
            Some(1),
        )
        .unwrap()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chain of `edges` unit edges whose one target lies beyond its reach.
    fn chain_out_of_reach(edges: usize) -> Problem {
        testing::chain(edges, 2 * edges + 10, (edges + 5, 1))
    }

    /// Restarts run the grid programme and split constructions up to
    /// `grid_max_edges` and `split_max_edges` edges (both 512), not one edge more.
    #[test]
    fn the_schedule_allows_grid_and_split_up_to_their_edge_limits() {
        assert_eq!(LIMITS.grid_max_edges, LIMITS.split_max_edges);
        let at = chain_out_of_reach(LIMITS.split_max_edges);
        let past = chain_out_of_reach(LIMITS.split_max_edges + 1);
        let both = Schedule {
            grid: true,
            split: true,
        };
        let neither = Schedule {
            grid: false,
            split: false,
        };
        assert_eq!(Fast::default().schedule(&at), both);
        assert_eq!(Fast::default().schedule(&past), neither);
    }
}
