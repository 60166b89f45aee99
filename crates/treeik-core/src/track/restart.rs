//! `restart`: every frame from scratch (the baseline). The fast strategy's
//! construction from a fresh random pose, its polish, then a fresh population.

use super::planner::{Memory, Plan, Planner};
use crate::evolve::problem::Problem;
use crate::evolve::state::State;

/// Solve each frame as if it were the first.
pub struct Restart;

impl Planner for Restart {
    fn name(&self) -> &'static str {
        "restart"
    }

    fn plan(&self, _memory: &Memory, _state: &State, _problem: &Problem, fresh: Vec<f64>) -> Plan {
        Plan {
            seeds: vec![fresh],
            construct_first: true,
            carried: Vec::new(),
        }
    }
}
