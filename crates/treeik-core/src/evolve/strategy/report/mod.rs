//! The `report` strategy: the 2012 report's IDEA-style evolution. Generation 0
//! is drawn uniformly within the joint limits; every generation breeds N
//! children by crossover and mutation and keeps N survivors (see
//! [`crate::evolve::breed`]). It keeps no state of its own between steps.

use super::{Flow, Strategy};
use crate::error::{Error, Result};
use crate::evolve::breed::{draw_initial_sliced, Breeding};
use crate::evolve::config::Config;
use crate::evolve::problem::{Cancel, Problem};
use crate::evolve::state::State;

/// The report's algorithm.
#[derive(Default)]
pub struct Report {
    breeding: Option<Breeding>,
    seed: u64,
}

impl Report {
    fn breeding(&self) -> &Breeding {
        self.breeding
            .as_ref()
            .expect("Strategy::start runs before the strategy steps")
    }
}

impl Strategy for Report {
    fn name(&self) -> &'static str {
        "report"
    }

    fn start(&mut self, problem: &Problem, config: &Config, seed: u64) -> Result<()> {
        self.breeding = Some(Breeding::new(problem, config)?);
        self.seed = seed;
        Ok(())
    }

    fn init(&mut self, problem: &Problem, state: &mut State, cancel: &Cancel) -> Flow {
        let size = self.breeding().size();
        draw_initial_sliced(problem, self.seed, state, size, cancel)
    }

    fn next(&mut self, problem: &Problem, state: &mut State, cancel: &Cancel) -> Flow {
        self.breeding()
            .next_generation(problem, self.seed, state, cancel)
    }

    fn save(&self) -> serde_json::Value {
        serde_json::json!({})
    }

    fn restore(&mut self, state: serde_json::Value) -> Result<()> {
        match state {
            serde_json::Value::Null => Ok(()),
            serde_json::Value::Object(m) if m.is_empty() => Ok(()),
            other => Err(Error::Document {
                source: "checkpoint".into(),
                message: format!("the report strategy keeps no state, got {other}"),
            }),
        }
    }
}
