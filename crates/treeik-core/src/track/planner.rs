//! What differs between the tracking planners: where a frame's search starts.
//! A [`Planner`] reads what the tracker remembers ([`Memory`]) and gives the
//! frame's [`Plan`]; the registry of planners is in [`super::registry`].

use crate::evolve::problem::Problem;
use crate::evolve::state::State;
use serde::{Deserialize, Serialize};

/// Answers remembered for the predictors (the last three frames').
pub const MEMORY: usize = 3;

/// What the tracker remembers from frame to frame (its checkpoint state).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Memory {
    /// Frames searched so far.
    pub frames: u64,
    /// The last frames' answers (joint angles), oldest first, at most [`MEMORY`].
    pub answers: Vec<Vec<f64>>,
    /// The transition being carried out, if any.
    #[serde(default)]
    pub transition: Option<super::transition::Transition>,
    /// Planned transitions begun so far (forced changes of configuration).
    #[serde(default)]
    pub transitions: u64,
    /// The first frame at which the construction may be asked for another
    /// configuration again (after a plan was given up).
    #[serde(default)]
    pub retry_after: u64,
}

/// Where a frame's search starts.
#[derive(Debug, Clone, Default)]
pub struct Plan {
    /// Poses evaluated first, in order (the best of them is polished).
    pub seeds: Vec<Vec<f64>>,
    /// Whether the construction runs before the seeds are polished (a search
    /// from scratch) or only if polishing them does not give an exact pose.
    pub construct_first: bool,
    /// Poses the evolution continues from, if the budget reaches it (the first
    /// frame only: later frames stay near the previous answer).
    pub carried: Vec<Vec<f64>>,
}

/// The part of a tracker that differs: the plan of a frame.
pub trait Planner: Send + Sync {
    /// The registry name.
    fn name(&self) -> &'static str;

    /// The frame's plan from the memory and the previous frame's population
    /// (`state`, evaluated on the previous frame); `fresh` is a uniform random
    /// pose of this frame's stream, for starting from scratch.
    fn plan(&self, memory: &Memory, state: &State, problem: &Problem, fresh: Vec<f64>) -> Plan;
}
