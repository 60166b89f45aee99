//! Mutation operators, registered by name.

mod one_depth;
mod random_subtree;
mod uniform;

pub use one_depth::{base_depth as one_depth_base_depth, OneDepth};
pub use random_subtree::RandomSubtree;
pub use uniform::{uniform_draw, Uniform};

use super::config::config_error;
use super::individual::Individual;
use super::OperatorContext;
use crate::error::Result;
use crate::rng::Rng;

/// Every mutation's name, as the CLI, config JSON and GUI spell it.
pub const NAMES: [&str; 3] = ["uniform", "one-depth", "random-subtree"];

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

/// The mutation called `name`, or an error listing the valid names.
pub fn by_name(name: &str) -> Result<Box<dyn Mutation>> {
    match name {
        "uniform" => Ok(Box::new(Uniform)),
        "one-depth" => Ok(Box::new(OneDepth)),
        "random-subtree" => Ok(Box::new(RandomSubtree)),
        _ => Err(config_error(
            "mutation",
            format!(
                "unknown mutation \"{name}\"; choose one of: {}",
                NAMES.join(", ")
            ),
        )),
    }
}
