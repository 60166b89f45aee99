//! The tracking strategies as strategies of the engine's architecture: one
//! [`Track`] implements [`Strategy`] (one [`Strategy::next`] is one frame's
//! budgeted search on the problem as it stands, so the [`super::Tracker`]
//! swaps the problem between frames), and what differs between `restart`,
//! `warm` and `predict` is a [`Planner`]: where a frame's search starts.

use super::search::{exact, Search};
use super::Budget;
use crate::error::{Error, Result};
use crate::evolve::breed::Breeding;
use crate::evolve::config::Config;
use crate::evolve::individual::Individual;
use crate::evolve::mutation::uniform_draw;
use crate::evolve::problem::{Cancel, Problem};
use crate::evolve::registry::{self, Entry};
use crate::evolve::state::State;
use crate::evolve::strategy::{Flow, Strategy};
use crate::rng::Rng;
use serde::{Deserialize, Serialize};
use std::cell::Cell;
use std::time::{Duration, Instant};

/// Answers remembered for the predictors (the last three frames').
pub const MEMORY: usize = 3;

/// What a tracking strategy remembers from frame to frame (its checkpoint state).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Memory {
    /// Frames searched so far.
    pub frames: u64,
    /// The last frames' answers (joint angles), oldest first, at most [`MEMORY`].
    pub answers: Vec<Vec<f64>>,
}

/// Where a frame's search starts.
#[derive(Debug, Clone, Default)]
pub struct Plan {
    /// Poses evaluated first, in order (the best of them is polished).
    pub seeds: Vec<Vec<f64>>,
    /// Whether the construction runs before the seeds are polished (a search
    /// from scratch) or only if polishing them does not give an exact pose.
    pub construct_first: bool,
    /// Poses the evolution continues from, if the budget reaches it.
    pub carried: Vec<Vec<f64>>,
}

/// The part of a tracking strategy that differs: the plan of a frame.
pub trait Planner: Send + Sync {
    /// The registry name.
    fn name(&self) -> &'static str;

    /// The frame's plan from the memory and the previous frame's population
    /// (`state`, evaluated on the previous frame); `fresh` is a uniform random
    /// pose of this frame's stream, for starting from scratch.
    fn plan(&self, memory: &Memory, state: &State, problem: &Problem, fresh: Vec<f64>) -> Plan;
}

/// How a planner is built.
pub type Build = fn() -> Box<dyn Planner>;

/// Every tracking strategy.
pub const REGISTRY: &[Entry<Build>] = &[
    Entry {
        name: "restart",
        aliases: &[],
        help: "solve every frame from scratch with the fast strategy's construction and polish (the baseline)",
        build: || Box::new(super::restart::Restart),
    },
    Entry {
        name: "warm",
        aliases: &[],
        help: "start every frame from the previous frame's best pose and population",
        build: || Box::new(super::warm::Warm),
    },
    Entry {
        name: "predict",
        aliases: &[],
        help: "start from the poses predicted by linear and second-order fits of the last frames' answers (angle space), then as warm",
        build: || Box::new(super::predict::Predict),
    },
];

/// Every tracking strategy's name.
pub fn names() -> Vec<&'static str> {
    registry::names(REGISTRY)
}

/// The planner called `name`, or an error naming the field `strategy` and listing the valid names.
pub fn planner(name: &str) -> Result<Box<dyn Planner>> {
    Ok((registry::find(
        REGISTRY,
        "strategy",
        "tracking strategy",
        name,
    )?
    .build)())
}

/// A tracking strategy: a planner, the fast strategy's breeding for the
/// evolution stage, the per-frame budget and the memory.
pub struct Track {
    planner: Box<dyn Planner>,
    budget: Budget,
    breeding: Option<Breeding>,
    seed: u64,
    memory: Memory,
    /// The shortest construction so far, for time budgets.
    construct_time: Option<Duration>,
}

impl Track {
    /// The tracking strategy `name` with `budget` per frame.
    pub fn new(name: &str, budget: Budget) -> Result<Track> {
        budget.validate()?;
        Ok(Track {
            planner: planner(name)?,
            budget,
            breeding: None,
            seed: 0,
            memory: Memory::default(),
            construct_time: None,
        })
    }

    /// What it remembers.
    pub fn memory(&self) -> &Memory {
        &self.memory
    }

    /// The per-frame budget.
    pub fn budget(&self) -> Budget {
        self.budget
    }

    fn breeding(&self) -> &Breeding {
        self.breeding
            .as_ref()
            .expect("Strategy::start runs before the strategy steps")
    }
}

/// The random stream of frame `frame` of a run with `seed`.
pub fn frame_seed(seed: u64, frame: u64) -> u64 {
    Rng::derive(seed, 0x7AC4_F4A3_E000_0000, frame).next_u64()
}

impl Strategy for Track {
    fn name(&self) -> &'static str {
        self.planner.name()
    }

    fn start(&mut self, problem: &Problem, config: &Config, seed: u64) -> Result<()> {
        self.breeding = Some(Breeding::new(problem, config)?);
        self.seed = seed;
        Ok(())
    }

    fn init(&mut self, problem: &Problem, state: &mut State, _cancel: &Cancel) -> Flow {
        // One pose, so that an engine stepping this strategy has a population;
        // the tracker starts from an empty state instead.
        let mut rng = Rng::derive(self.seed, 0, 0);
        let pose = problem
            .tree()
            .edges()
            .iter()
            .map(|e| uniform_draw(e, &mut rng))
            .collect();
        let mut buf = problem.buffer();
        state.population = vec![problem.individual(pose, &mut buf)];
        Flow::Done
    }

    fn next(&mut self, problem: &Problem, state: &mut State, cancel: &Cancel) -> Flow {
        let t0 = Instant::now();
        let search = Search {
            problem,
            evaluations: self.budget.evaluations.unwrap_or(u64::MAX),
            deadline: self
                .budget
                .milliseconds
                .map(|ms| t0 + Duration::from_secs_f64(ms / 1000.0)),
            cancel,
            construct_time: Cell::new(self.construct_time),
        };
        let fs = frame_seed(self.seed, self.memory.frames);
        let mut rng = Rng::derive(fs, 1, 0);
        let fresh: Vec<f64> = problem
            .tree()
            .edges()
            .iter()
            .map(|e| uniform_draw(e, &mut rng))
            .collect();
        let plan = self.planner.plan(&self.memory, state, problem, fresh);
        let size = self.breeding().size();
        let flow = run_frame(&search, self.breeding(), fs, state, plan, size);
        self.construct_time = search.construct_time.get();
        self.memory.frames += 1;
        if let Some(best) = answer(state) {
            self.memory.answers.push(best.angles.clone());
            if self.memory.answers.len() > MEMORY {
                self.memory.answers.remove(0);
            }
        }
        flow
    }

    fn save(&self) -> serde_json::Value {
        serde_json::to_value(&self.memory).expect("the memory serialises")
    }

    fn restore(&mut self, state: serde_json::Value) -> Result<()> {
        self.memory = serde_json::from_value(state).map_err(|e| Error::Document {
            source: "checkpoint".into(),
            message: format!("not a tracking-strategy state: {e}"),
        })?;
        Ok(())
    }

    fn accepts_population(&self, len: usize, size: usize) -> bool {
        len > 0 && len <= size
    }
}

/// A frame's answer: the best feasible individual, else the best.
pub fn answer(state: &State) -> Option<&Individual> {
    state.best_feasible().or(state.population.first())
}

/// One frame: evaluate the plan's seeds, construct and polish (in the plan's
/// order) and, while the budget allows whole generations, evolve; the state
/// ends holding this frame's individuals, best first.
fn run_frame(
    search: &Search<'_>,
    breeding: &Breeding,
    seed: u64,
    state: &mut State,
    plan: Plan,
    size: usize,
) -> Flow {
    let Plan {
        seeds,
        construct_first,
        carried,
    } = plan;
    let fallback = seeds[0].clone();
    // The first seed is evaluated whatever the deadline or the cancel token say,
    // so that every frame has an answer.
    let mut buf = search.problem.buffer();
    let mut queue = vec![search.problem.individual(fallback.clone(), &mut buf)];
    queue.extend(search.evaluate(seeds[1..].to_vec()));
    queue.sort_by(|a, b| a.cmp_score(b));
    let by_score = |v: &mut Vec<Individual>| v.sort_by(|a, b| a.cmp_score(b));
    let mut found: Vec<Individual> = Vec::new();
    if construct_first {
        found.extend(search.construct(&fallback));
    }
    // The seeds in order, each polished while no pose is exact yet. From scratch
    // a polish may take everything; a carried-over pose gets half of what is
    // left, so the construction (and the other seeds) can still rescue the frame.
    for (k, seed_ind) in queue.into_iter().enumerate() {
        if found.first().is_some_and(exact) || exact(&seed_ind) {
            found.push(seed_ind);
        } else {
            let most = if construct_first {
                u64::MAX
            } else {
                search.left().div_ceil(2)
            };
            found.push(search.polish_within(&seed_ind, most).unwrap_or(seed_ind));
        }
        by_score(&mut found);
        if k == 0 && !construct_first && !exact(&found[0]) {
            let base = found[0].angles.clone();
            found.extend(search.construct(&base));
            by_score(&mut found);
        }
    }
    let mut flow = Flow::Done;
    if !exact(&found[0]) && search.allows(3 * size as u64) {
        search.fill(state, found, carried, size, seed);
        flow = search.evolve(breeding, seed, state);
    } else {
        found.truncate(size);
        state.population = found;
    }
    if search.cancel.is_cancelled() {
        flow = Flow::Interrupted;
    }
    flow
}
