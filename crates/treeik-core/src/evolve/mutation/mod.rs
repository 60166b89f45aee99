//! Mutation operators, registered by name. Each is built from the run's
//! parameters and keeps the ones it uses.

mod one_depth;
mod random_subtree;
mod uniform;

pub use one_depth::{base_depth as one_depth_base_depth, OneDepth};
pub use random_subtree::RandomSubtree;
pub use uniform::{uniform_draw, Uniform};

use super::config::Config;
use super::individual::Individual;
use super::registry::{self, Entry};
use super::OperatorContext;
use crate::error::Result;
use crate::rng::Rng;

/// A subtree whose score is at most this (and has no violations) counts as optimal.
pub const OPTIMAL_SCORE: f64 = 1e-12;

/// A mutation operator.
pub trait Mutation: Send + Sync {
    /// The registry name.
    fn name(&self) -> &'static str;

    /// Whether the child must be evaluated before mutating (its subtree scores are read).
    fn needs_evaluation(&self) -> bool {
        false
    }

    /// Mutate `child` in place; returns whether any angle changed.
    fn mutate(&self, child: &mut Individual, rng: &mut Rng, ctx: &mut OperatorContext<'_>) -> bool;
}

/// How a mutation is built from the run's parameters.
pub type Build = fn(&Config) -> Box<dyn Mutation>;

/// Every mutation, in the order the CLI and GUI list them.
pub const REGISTRY: &[Entry<Build>] = &[
    Entry {
        name: "uniform",
        aliases: &[],
        help: "each angle, with probability mutation_chance, redrawn uniformly within its limits",
        build: |c| Box::new(Uniform::new(c)),
    },
    Entry {
        name: "one-depth",
        aliases: &[],
        help: "subtrees at a depth that deepens every generations_per_level generations turn by U[-mutation_angle, mutation_angle]",
        build: |c| Box::new(OneDepth::new(c)),
    },
    Entry {
        name: "random-subtree",
        aliases: &[],
        help: "the edges leaving one random node turn by a log-uniform step of at most mutation_angle",
        build: |c| Box::new(RandomSubtree::new(c)),
    },
];

/// Every mutation's name, as the CLI, config JSON and GUI spell it.
pub fn names() -> Vec<&'static str> {
    registry::names(REGISTRY)
}

/// The registered name of the mutation called `name` (or an alias of it).
pub fn canonical(name: &str) -> Result<&'static str> {
    Ok(registry::find(REGISTRY, "mutation", "mutation", name)?.name)
}

/// The mutation called `name`, built with `config`'s parameters, or an error
/// listing the valid names.
pub fn by_name(name: &str, config: &Config) -> Result<Box<dyn Mutation>> {
    Ok((registry::find(REGISTRY, "mutation", "mutation", name)?.build)(config))
}
