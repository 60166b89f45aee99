//! treeik-core: inverse kinematics for planar limbs shaped as binary trees.
//!
//! Pure Rust, no Python: scenario files, the flat tree topology, forward
//! kinematics, obstacle geometry and pose evaluation. The Python binding
//! (`treeik-py`) is a thin layer over this crate.
#![warn(missing_docs)]

pub mod angle;
pub mod error;
pub mod evaluate;
pub mod evolve;
pub mod geometry;
pub mod kinematics;
pub mod motion;
pub mod rng;
pub mod scenario;
pub mod track;
pub mod tree;

pub use error::{Error, ParseError, ParseErrorKind, Result};
pub use evaluate::{Evaluation, Evaluator, Objective};
pub use evolve::{
    Cancel, Checkpoint, Config, Engine, Individual, LoadPhase, Loaded, Problem, State, Statistics,
    Strategy,
};
pub use geometry::{Point, Segment};
pub use motion::Motion;
pub use rng::Rng;
pub use scenario::{Limits, Scenario};
pub use track::{Budget, TrackConfig, Tracker};
pub use tree::{Edge, Tree};
