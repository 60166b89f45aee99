//! The tracker as a strategy of the engine's architecture: [`Track`]
//! implements [`Strategy`] (one [`Strategy::next`] is one frame's budgeted
//! search on the problem as it stands, so the [`super::Tracker`] swaps the
//! problem between frames). The first frame is searched from scratch
//! ([`run_frame`]); every later one follows the previous answer under the
//! continuity contract ([`super::follow`]). What differs between `restart`,
//! `warm` and `predict` is a [`Planner`]: where a frame's search starts.

use super::follow::{follow, Report};
use super::planner::{Memory, Plan, Planner, MEMORY};
use super::search::{exact, Search};
use super::transition::Planning;
use super::{Budget, TrackConfig};
use crate::error::{Error, Result};
use crate::evolve::breed::Breeding;
use crate::evolve::config::Config;
use crate::evolve::individual::Individual;
use crate::evolve::mutation::uniform_draw;
use crate::evolve::problem::{Cancel, Problem};
use crate::evolve::state::State;
use crate::evolve::strategy::{Flow, Strategy};
use crate::rng::Rng;
use crate::scenario::Scenario;
use std::cell::Cell;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A tracker's strategy: a planner, the breeding of the first frame's
/// evolution stage, the per-frame budget and speed limit, and the memory.
pub struct Track {
    planner: Box<dyn Planner>,
    budget: Budget,
    /// Largest joint turn per frame, degrees.
    max_step: f64,
    breeding: Option<Breeding>,
    seed: u64,
    memory: Memory,
    /// The shortest construction so far, for time budgets.
    construct_time: Option<Duration>,
    /// The previous frame's scenario (for the swept test of moving obstacles).
    before: Option<Arc<Scenario>>,
    /// A transition being planned.
    planning: Option<Planning>,
    /// What the last frame did.
    report: Report,
}

impl Track {
    /// The tracker's strategy for `config` (planner, budget, speed limit).
    pub fn new(config: &TrackConfig) -> Result<Track> {
        config.budget.validate()?;
        Ok(Track {
            planner: super::registry::planner(&config.planner)?,
            budget: config.budget,
            max_step: config.max_step(),
            breeding: None,
            seed: 0,
            memory: Memory::default(),
            construct_time: None,
            before: None,
            planning: None,
            report: Report::default(),
        })
    }

    /// What it remembers.
    pub fn memory(&self) -> &Memory {
        &self.memory
    }

    /// Start from `angles` (the limb's known configuration): the first frame
    /// then follows it under the continuity contract instead of searching
    /// from scratch. Only before the first frame.
    pub fn set_initial(&mut self, angles: Vec<f64>) {
        self.memory.answers = vec![angles];
    }

    /// The caller moved the targets or the start point: a configuration given
    /// up on may reach the new ones, so the construction and the transition
    /// planner may be asked again at once (a plan under way is dropped: it was
    /// made for the old targets).
    pub fn targets_changed(&mut self) {
        self.memory.retry_after = 0;
        self.planning = None;
    }

    /// The per-frame budget.
    pub fn budget(&self) -> Budget {
        self.budget
    }

    /// What the last frame did: its step, whether its move passed the swept
    /// test, whether it belongs to a planned transition.
    pub fn report(&self) -> Report {
        self.report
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
        let flow = match self.memory.answers.last().cloned() {
            None => {
                self.report = Report::default();
                let size = self.breeding().size();
                run_frame(&search, self.breeding(), fs, state, plan, size)
            }
            Some(prev) => {
                let before = self.before.take();
                let (flow, report) = follow(
                    &search,
                    &mut self.memory,
                    &mut self.planning,
                    state,
                    plan,
                    &prev,
                    before,
                    self.max_step,
                    fs,
                );
                self.report = report;
                flow
            }
        };
        self.before = Some(problem.scenario().clone());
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
            message: format!("not a tracker state: {e}"),
        })?;
        self.planning = None;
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
pub(crate) fn run_frame(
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
