//! Breeding, as the report describes it and both strategies use it: the
//! initial population drawn uniformly within the joint limits, and a generation
//! of children by crossover and mutation merged with the parents, of which the
//! survivor selection keeps N. Children are made in slices between which the
//! cancel token is looked at; every child has its own random stream
//! `(seed, generation, index)`, so the slices and threads do not change results.

use super::config::{config_error, Config};
use super::crossover::{self, Crossover};
use super::individual::Individual;
use super::mutation::{self, Mutation};
use super::problem::{Cancel, Flow, Problem};
use super::selection::{self, Selection};
use super::state::State;
use super::OperatorContext;
use crate::error::Result;
use crate::evaluate::Evaluation;
use crate::rng::Rng;
use std::ops::Range;

/// Individuals `range` of the initial population, drawn uniformly within the
/// joint limits (individual `i` from the stream `(seed, 0, i)`) and evaluated.
pub fn draw_initial(problem: &Problem, seed: u64, range: Range<usize>) -> Vec<Individual> {
    let edges = problem.tree().edges();
    let make = |buf: &mut Evaluation, i: usize| {
        let mut rng = Rng::derive(seed, 0, i as u64);
        let angles: Vec<f64> = edges
            .iter()
            .map(|e| mutation::uniform_draw(e, &mut rng))
            .collect();
        problem.individual(angles, buf)
    };
    if range.len() <= 1 {
        // One pose: no thread to hand it to (a tracker's fallback draws one).
        let mut buf = problem.buffer();
        return range.map(|i| make(&mut buf, i)).collect();
    }
    problem.map_range(range, || problem.buffer(), make)
}

/// Complete the initial population of `size` individuals: draw individuals
/// `state.population.len()..size` (as [`draw_initial`]) in slices of
/// [`Problem::slice`], looking at `cancel` after each, then sort best first.
/// Interrupted (after the first slice at the latest), it keeps what it drew and
/// a later call carries on; since every individual has its own stream and the
/// sort is stable, the completed population is the one a single draw gives.
pub fn draw_initial_sliced(
    problem: &Problem,
    seed: u64,
    state: &mut State,
    size: usize,
    cancel: &Cancel,
) -> Flow {
    let mut flow = Flow::Done;
    let mut drew = false;
    while state.population.len() < size {
        if drew && cancel.is_cancelled() {
            flow = Flow::Interrupted;
            break;
        }
        let have = state.population.len();
        let end = (have + problem.slice()).min(size);
        let more = draw_initial(problem, seed, have..end);
        state.population.extend(more);
        drew = true;
    }
    state.sort();
    flow
}

/// The subtrees crossover rebuilds: the edges named by `crossover_paths`, or by
/// default the root edges (the first branching level, `L` and `R`).
pub fn crossover_subtrees(problem: &Problem, config: &Config) -> Result<Vec<usize>> {
    let tree = problem.tree();
    match &config.crossover_paths {
        None => Ok(tree.roots().iter().map(|&r| r as usize).collect()),
        Some(paths) => {
            if paths.is_empty() {
                return Err(config_error(
                    "crossover_paths",
                    "must list at least one subtree path",
                ));
            }
            let mut out = Vec::new();
            for p in paths {
                let i = tree.find(p).ok_or_else(|| {
                    config_error(
                        "crossover_paths",
                        format!("\"{p}\" is not an edge of the scenario"),
                    )
                })?;
                if out.contains(&i) {
                    return Err(config_error(
                        "crossover_paths",
                        format!("\"{p}\" is listed twice"),
                    ));
                }
                out.push(i);
            }
            Ok(out)
        }
    }
}

/// The report's operators, built from the run's parameters.
pub struct Breeding {
    crossover: Box<dyn Crossover>,
    mutation: Box<dyn Mutation>,
    selection: Box<dyn Selection>,
    subtrees: Vec<usize>,
    tournament: usize,
    size: usize,
}

impl Breeding {
    /// The operators `config` names, on `problem`'s scenario.
    pub fn new(problem: &Problem, config: &Config) -> Result<Breeding> {
        Ok(Breeding {
            crossover: crossover::by_name(&config.crossover, config)?,
            mutation: mutation::by_name(&config.mutation, config)?,
            selection: selection::by_name(&config.selection, config)?,
            subtrees: crossover_subtrees(problem, config)?,
            tournament: config.tournament,
            size: config.population,
        })
    }

    /// The subtrees crossover rebuilds (edge indices).
    pub fn subtrees(&self) -> &[usize] {
        &self.subtrees
    }

    /// The population size N.
    pub fn size(&self) -> usize {
        self.size
    }

    /// One generation of the report's algorithm: N children by crossover and
    /// mutation, evaluated, merged with the parents, N survivors selected. If
    /// `cancel` fires, the children made so far compete with the parents.
    pub fn next_generation(
        &self,
        problem: &Problem,
        seed: u64,
        state: &mut State,
        cancel: &Cancel,
    ) -> Flow {
        let n = self.size;
        let mut merged = Vec::with_capacity(2 * n);
        let mut flow = Flow::Done;
        let mut made = 0;
        while made < n {
            if made > 0 && cancel.is_cancelled() {
                flow = Flow::Interrupted;
                break;
            }
            let end = (made + problem.slice()).min(n);
            merged.extend(self.children(problem, seed, state, made..end));
            made = end;
        }
        let parents = std::mem::take(&mut state.population);
        // Parents first, then the children in index order (the order selection ties follow).
        let mut all = parents;
        all.append(&mut merged);
        state.population = selection::survivors(self.selection.as_ref(), all, n);
        flow
    }

    /// Children `range` of the next generation (crossover, mutation, evaluation).
    pub fn children(
        &self,
        problem: &Problem,
        seed: u64,
        state: &State,
        range: Range<usize>,
    ) -> Vec<Individual> {
        let next = state.generation + 1;
        let population = &state.population;
        let make = |buf: &mut (Evaluation, Vec<usize>), i: usize| {
            let mut rng = Rng::derive(seed, next, i as u64);
            let (ebuf, sample) = buf;
            let mut ctx = OperatorContext {
                problem,
                generation: state.generation,
                buf: ebuf,
            };
            let angles = crossover::make_child(
                self.crossover.as_ref(),
                population,
                &self.subtrees,
                self.tournament,
                &mut rng,
                sample,
                &mut ctx,
            );
            let mut child = Individual {
                angles,
                score: f64::NAN,
                violations: 0,
                max_distance: f64::NAN,
                subtree_score: Vec::new(),
                subtree_violations: Vec::new(),
            };
            let mut evaluated = false;
            if self.mutation.needs_evaluation() {
                problem.reevaluate(&mut child, ctx.buf);
                evaluated = true;
            }
            let changed = self.mutation.mutate(&mut child, &mut rng, &mut ctx);
            if changed || !evaluated {
                problem.reevaluate(&mut child, ctx.buf);
            }
            child
        };
        let init = || (problem.buffer(), Vec::new());
        problem.map_range(range, init, make)
    }
}
