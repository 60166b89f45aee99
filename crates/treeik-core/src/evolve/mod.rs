//! The evolutionary engine of the 2012 report (an IDEA variant with tree-aware
//! operators), and the `fast` preset built on the same stepping interface.
//!
//! The engine steps; callers loop: the CLI, the GUI, benchmarks and sweeps all
//! drive [`Engine::step`].

pub mod config;
pub mod crossover;
pub mod engine;
pub mod fast;
pub mod individual;
pub mod memory;
pub mod mutation;
pub mod selection;
pub mod stats;

pub use config::{Config, Preset};
pub use engine::{Checkpoint, Engine};
pub use individual::Individual;
pub use stats::Statistics;

use crate::evaluate::{Evaluation, Evaluator};
use crate::tree::Tree;

/// What an operator may read and use while making a child.
pub struct OperatorContext<'a> {
    /// Evaluates poses (operators such as best-child evaluate candidates).
    pub evaluator: &'a Evaluator,
    /// The limb's topology.
    pub tree: &'a Tree,
    /// Run parameters.
    pub config: &'a Config,
    /// The generation being bred from.
    pub generation: u64,
    /// Scratch evaluation buffer.
    pub buf: &'a mut Evaluation,
    /// Evaluations made (operators add theirs).
    pub evaluations: &'a mut u64,
}
