//! `warm`: carry the previous frame over. Its best pose is polished first; the
//! construction runs only if that does not land exactly; the evolution continues
//! from the previous frame's population.

use super::planner::{Memory, Plan, Planner};
use crate::evolve::problem::Problem;
use crate::evolve::state::State;

/// Start each frame where the last one ended.
pub struct Warm;

/// The previous population's poses (best first), for the evolution stage.
pub fn carried(state: &State) -> Vec<Vec<f64>> {
    state.population.iter().map(|i| i.angles.clone()).collect()
}

impl Planner for Warm {
    fn name(&self) -> &'static str {
        "warm"
    }

    fn plan(&self, memory: &Memory, state: &State, _problem: &Problem, fresh: Vec<f64>) -> Plan {
        match memory.answers.last() {
            None => Plan {
                seeds: vec![fresh],
                construct_first: true,
                carried: Vec::new(),
            },
            Some(last) => Plan {
                seeds: vec![last.clone()],
                construct_first: false,
                carried: carried(state),
            },
        }
    }
}
