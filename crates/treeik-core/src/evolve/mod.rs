//! Evolving poses. The engine ([`Engine`]) steps any [`Strategy`] over a
//! [`Problem`] (evaluator, threads, evaluation count) and a shared [`State`];
//! callers loop. Two strategies ship, each in its own folder: the 2012
//! report's algorithm ([`strategy::report`]) and the fast memetic solver
//! ([`strategy::fast`]). A preset ([`preset`]) names a configuration and a
//! strategy together; operators ([`crossover`], [`mutation`], [`selection`]) are
//! named plugins built from the run's parameters ([`params`]).

pub mod breed;
pub mod checkpoint;
pub mod config;
pub mod crossover;
pub mod engine;
pub mod individual;
pub mod memory;
pub mod mutation;
pub mod params;
pub mod preset;
pub mod problem;
pub mod registry;
pub mod selection;
pub mod state;
pub mod stats;
pub mod strategy;

pub use checkpoint::{Checkpoint, CHECKPOINT_FORMAT};
pub use config::Config;
pub use engine::Engine;
pub use individual::Individual;
pub use problem::{Cancel, Counted, LoadPhase, Loaded, Problem};
pub use state::State;
pub use stats::Statistics;
pub use strategy::{Flow, Strategy};

use crate::evaluate::Evaluation;

/// What an operator may read and use while making a child.
pub struct OperatorContext<'a> {
    /// The problem: evaluates (and counts) poses, gives the tree.
    pub problem: &'a Problem,
    /// The generation being bred from.
    pub generation: u64,
    /// Scratch evaluation buffer.
    pub buf: &'a mut Evaluation,
}
