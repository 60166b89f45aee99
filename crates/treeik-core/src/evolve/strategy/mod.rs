//! Strategies: how a run makes its initial population and its next generation.
//! Each lives in its own folder and registers here by name; the engine drives
//! any [`Strategy`] through the same calls and never asks which one it runs.

pub mod fast;
pub mod report;

use super::config::Config;
pub use super::problem::Flow;
use super::problem::{Cancel, Problem};
use super::registry::{self, Entry};
use super::state::State;
use crate::error::Result;

/// A way of evolving a population, one generation per [`Strategy::next`].
pub trait Strategy: Send + Sync {
    /// The registry name (stored in checkpoints).
    fn name(&self) -> &'static str;

    /// Take the run's parameters and seed: build the operators, check what
    /// depends on the scenario (e.g. `crossover_paths`).
    fn start(&mut self, problem: &Problem, config: &Config, seed: u64) -> Result<()>;

    /// Draw and evaluate the initial population (generation 0) into `state`,
    /// looking at `cancel` between slices. Cut short, it returns
    /// [`Flow::Interrupted`] with at least one individual drawn (best first);
    /// the engine then calls it again, and it carries on from the individuals
    /// already in `state`, ending with the population an uninterrupted call makes
    /// (see [`crate::evolve::breed::draw_initial_sliced`]).
    fn init(&mut self, problem: &Problem, state: &mut State, cancel: &Cancel) -> Flow;

    /// Make the next generation from `state` (the engine then advances the
    /// generation counter and records the statistics). Long work is cut into
    /// slices and `cancel` is looked at between them.
    fn next(&mut self, problem: &Problem, state: &mut State, cancel: &Cancel) -> Flow;

    /// The strategy's own state, for a checkpoint.
    fn save(&self) -> serde_json::Value;

    /// Take back the state [`Strategy::save`] returned (after [`Strategy::start`]).
    fn restore(&mut self, state: serde_json::Value) -> Result<()>;

    /// Whether a checkpointed population of `len` individuals fits a population
    /// size of `size` (a strategy may hold fewer at first).
    fn accepts_population(&self, len: usize, size: usize) -> bool {
        len == size
    }

    /// An upper bound of the bytes the strategy holds beyond the population and
    /// the per-thread buffers on `tree` (counted in the engine's up-front memory
    /// check, [`crate::evolve::memory`]).
    fn memory_bound(&self, _tree: &crate::tree::Tree) -> u64 {
        0
    }
}

/// How a strategy is built (configured afterwards by [`Strategy::start`]).
pub type Build = fn() -> Box<dyn Strategy>;

/// Every strategy.
pub const REGISTRY: &[Entry<Build>] = &[
    Entry {
        name: "report",
        aliases: &[],
        help: "the 2012 report's IDEA-style evolution: crossover, mutation, survivor selection",
        build: || Box::new(report::Report::default()),
    },
    Entry {
        name: "fast",
        aliases: &[],
        help: "exact construction from circle intersections, then a memetic evolution polished by Levenberg-Marquardt",
        build: || Box::new(fast::Fast::default()),
    },
];

/// Every strategy's name.
pub fn names() -> Vec<&'static str> {
    registry::names(REGISTRY)
}

/// A fresh strategy called `name`, or an error listing the valid names.
pub fn by_name(name: &str) -> Result<Box<dyn Strategy>> {
    Ok((registry::find(REGISTRY, "strategy", "strategy", name)?.build)())
}
