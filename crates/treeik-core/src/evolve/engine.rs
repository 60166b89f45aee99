//! The engine: owns the [`Problem`], the shared [`State`] and a [`Strategy`],
//! and advances the run one generation per [`Engine::step`]. It never asks
//! which preset or strategy it runs. Every random choice comes from a stream
//! derived from the run's seed, so results are identical whatever the number
//! of threads.

use super::checkpoint::{fingerprint, Checkpoint, CHECKPOINT_FORMAT};
use super::config::Config;
use super::individual::Individual;
use super::preset;
use super::problem::{Cancel, LoadPhase, Loaded, Problem};
use super::state::State;
use super::stats::Statistics;
use super::strategy::{self, Flow, Strategy};
use crate::error::{cut, Error, Result};
use crate::evaluate::Evaluator;
use crate::scenario::Scenario;
use std::sync::Arc;
use std::time::Instant;

/// A running evolution.
pub struct Engine {
    problem: Problem,
    /// The problem's evaluator, shared: for work outside the run (drawing,
    /// re-evaluating a checkpoint's poses), which is not counted.
    evaluator: Arc<Evaluator>,
    config: Config,
    seed: u64,
    state: State,
    strategy: Box<dyn Strategy>,
    cancel: Cancel,
    interrupted: bool,
    /// The initial population is complete (a cancel during the construction leaves it short).
    initialised: bool,
}

impl std::fmt::Debug for Engine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Engine")
            .field("scenario", &self.scenario().name)
            .field("strategy", &self.strategy.name())
            .field("seed", &self.seed)
            .field("generation", &self.state.generation)
            .field("evaluations", &self.state.evaluations)
            .finish()
    }
}

impl Engine {
    /// A new run on `scenario` with `config` and `seed`, with the strategy of
    /// `config.preset`; draws and evaluates the initial population (generation 0).
    pub fn new(scenario: Arc<Scenario>, config: Config, seed: u64) -> Result<Engine> {
        Self::with_cancel(scenario, config, seed, Cancel::new())
    }

    /// As [`Engine::new`], looking at `cancel` from the start (see [`Engine::create`]).
    pub fn with_cancel(
        scenario: Arc<Scenario>,
        config: Config,
        seed: u64,
        cancel: Cancel,
    ) -> Result<Engine> {
        let strategy = preset::strategy(&config.preset)?;
        Self::create(scenario, config, strategy, seed, cancel, None)
    }

    /// A new run with an explicit strategy.
    pub fn with_strategy(
        scenario: Arc<Scenario>,
        config: Config,
        strategy: Box<dyn Strategy>,
        seed: u64,
    ) -> Result<Engine> {
        Self::create(scenario, config, strategy, seed, Cancel::new(), None)
    }

    /// A new run that looks at `cancel` from the start: the initial population is
    /// drawn and evaluated in slices, and if `cancel` fires meanwhile the engine is
    /// returned at the next slice boundary (after the first slice at the latest)
    /// with what was drawn so far, best first, and [`Engine::interrupted`] true.
    /// The next [`Engine::step`] completes the initial population (the same
    /// individuals, from the same streams) before it makes generation 1, so the
    /// run goes on exactly as if it had not been interrupted. `slice` sets
    /// [`Engine::set_slice`] before the drawing (None: the default for the tree).
    pub fn create(
        scenario: Arc<Scenario>,
        config: Config,
        strategy: Box<dyn Strategy>,
        seed: u64,
        cancel: Cancel,
        slice: Option<usize>,
    ) -> Result<Engine> {
        let mut engine = Self::prepare(scenario, config, strategy, seed)?;
        engine.cancel = cancel;
        if let Some(s) = slice {
            engine.set_slice(s);
        }
        engine.initialise();
        let st = engine.stepped_statistics();
        engine.state.history.push(st);
        Ok(engine)
    }

    /// Draw (the rest of) the initial population; sets `initialised`, and
    /// `interrupted` if the cancel token cut it short.
    fn initialise(&mut self) {
        let flow = self
            .strategy
            .init(&self.problem, &mut self.state, &self.cancel);
        self.state.evaluations = self.problem.evaluations();
        self.initialised = flow == Flow::Done;
        self.interrupted = !self.initialised;
    }

    /// Whether the initial population is complete (false after a cancel during
    /// the construction, until the next step completes it).
    pub fn initialised(&self) -> bool {
        self.initialised
    }

    /// Statistics of the current population at the end of a step, cut short
    /// (originality and diversity NaN) if the cancel token fires on a huge population.
    fn stepped_statistics(&self) -> Statistics {
        let compute = || {
            Statistics::of_cancellable(
                &self.state.population,
                self.problem.tree(),
                self.state.generation,
                self.state.evaluations,
                self.state.seconds,
                &self.cancel,
            )
        };
        // Large statistics share their work among the problem's threads; small
        // ones run on the caller's (no hand-off to a worker).
        let work = self.state.population.len() * self.problem.tree().len();
        if work >= super::stats::PARALLEL_WORK {
            self.problem.install(compute)
        } else {
            compute()
        }
    }

    fn prepare(
        scenario: Arc<Scenario>,
        config: Config,
        mut strategy: Box<dyn Strategy>,
        seed: u64,
    ) -> Result<Engine> {
        let config = config.validated()?;
        // Refuse up front what would not fit in memory (never an abort mid-step).
        super::memory::check(&config, &scenario, strategy.memory_bound(&scenario.tree))?;
        let evaluator = Arc::new(Evaluator::new(scenario, config.objective, config.walls));
        let problem = Problem::new(evaluator.clone(), config.threads)?;
        strategy.start(&problem, &config, seed)?;
        Ok(Engine {
            problem,
            evaluator,
            config,
            seed,
            state: State::default(),
            strategy,
            cancel: Cancel::new(),
            interrupted: false,
            initialised: true,
        })
    }

    /// Advance one generation; returns its statistics. If the cancel token has
    /// fired (before or during the step), the step ends at its next slice
    /// boundary (after its first slice at the latest) with the best of what it
    /// made, and [`Engine::interrupted`] says so.
    ///
    /// If a cancel cut the construction short, the step first completes the
    /// initial population (and replaces `history[0]` by its statistics); if the
    /// token cuts that short again, the step ends there: the generation does not
    /// advance and the statistics returned (and in `history[0]`) are those of the
    /// initial population drawn so far.
    pub fn step(&mut self) -> Statistics {
        if !self.initialised {
            // not counted in `seconds`, as the construction's draw is not
            self.initialise();
            let st = self.stepped_statistics();
            self.state.history[0] = st.clone();
            if !self.initialised {
                return st;
            }
        }
        let t0 = Instant::now();
        let flow = self
            .strategy
            .next(&self.problem, &mut self.state, &self.cancel);
        // a token that fired during a step too short to reach a slice boundary still counts
        self.interrupted = flow == Flow::Interrupted || self.cancel.is_cancelled();
        self.state.generation += 1;
        self.state.seconds += t0.elapsed().as_secs_f64();
        self.state.evaluations = self.problem.evaluations();
        let st = self.stepped_statistics();
        self.state.history.push(st.clone());
        st
    }

    /// Advance up to `n` generations (fewer if a step was interrupted); returns their statistics.
    pub fn run(&mut self, n: u64) -> Vec<Statistics> {
        let mut out = Vec::new();
        for _ in 0..n {
            out.push(self.step());
            if self.interrupted {
                break;
            }
        }
        out
    }

    /// Whether the last step was cut short because the cancel token fired.
    pub fn interrupted(&self) -> bool {
        self.interrupted
    }

    /// The cancel token the engine looks at (a clone shares the flag).
    pub fn cancel_token(&self) -> Cancel {
        self.cancel.clone()
    }

    /// Look at `cancel` from now on.
    pub fn set_cancel(&mut self, cancel: Cancel) {
        self.cancel = cancel;
    }

    /// Units of work between two looks at the cancel token (results do not depend on it).
    pub fn set_slice(&mut self, slice: usize) {
        self.problem.set_slice(slice);
    }

    /// Statistics of the current population.
    pub fn statistics(&self) -> Statistics {
        self.state.statistics(self.problem.tree())
    }

    /// The shared state (population, counters, history).
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The problem (evaluator, threads, evaluation count).
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The strategy's registry name.
    pub fn strategy_name(&self) -> &'static str {
        self.strategy.name()
    }

    /// The population, best first (lower score, then fewer violations).
    pub fn population(&self) -> &[Individual] {
        &self.state.population
    }

    /// The individual with the lowest score (feasible or not).
    pub fn best(&self) -> &Individual {
        self.state.best()
    }

    /// The feasible individual with the lowest score, if any.
    pub fn best_feasible(&self) -> Option<&Individual> {
        self.state.best_feasible()
    }

    /// The individual a solution reports: the best feasible, else the best.
    pub fn solution_individual(&self) -> &Individual {
        self.best_feasible().unwrap_or_else(|| self.best())
    }

    /// Whether the best feasible individual has every leaf within `target_distance`.
    pub fn solved(&self, target_distance: f64) -> bool {
        self.state.solved(target_distance)
    }

    /// Statistics of every generation so far (generation 0 first).
    pub fn history(&self) -> &[Statistics] {
        &self.state.history
    }

    /// Generations stepped.
    pub fn generation(&self) -> u64 {
        self.state.generation
    }

    /// Evaluations so far.
    pub fn evaluations(&self) -> u64 {
        self.state.evaluations
    }

    /// Seconds spent stepping.
    pub fn seconds(&self) -> f64 {
        self.state.seconds
    }

    /// The run's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The run's parameters.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The evaluator (scenario, objective, walls), for work outside the run:
    /// what it evaluates is not counted (the run evaluates through its problem).
    pub fn evaluator(&self) -> &Evaluator {
        &self.evaluator
    }

    /// The scenario.
    pub fn scenario(&self) -> &Arc<Scenario> {
        self.problem.scenario()
    }

    /// A checkpoint of the run.
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            format: CHECKPOINT_FORMAT.into(),
            scenario_fingerprint: fingerprint(self.scenario(), self.config.walls),
            scenario_name: self.scenario().name.clone(),
            scenario_text: self.scenario().to_text(),
            config: self.config.clone(),
            seed: self.seed,
            generation: self.state.generation,
            evaluations: self.state.evaluations,
            seconds: self.state.seconds,
            population: self
                .state
                .population
                .iter()
                .map(|i| i.angles.clone())
                .collect(),
            history: self.state.history.clone(),
            strategy: self.strategy.name().into(),
            state: self.strategy.save(),
            initial_incomplete: !self.initialised,
            short_population: self.initialised
                && self.state.population.len() < self.config.population,
        }
    }

    /// Continue a run from a checkpoint on the scenario stored inside it.
    pub fn resume(cp: Checkpoint) -> Result<Engine> {
        ready(Self::resume_cancellable(cp, Cancel::new(), None)?)
    }

    /// As [`Engine::resume`], looking at `cancel` while the population is
    /// re-evaluated (see [`Engine::from_checkpoint_cancellable`]).
    pub fn resume_cancellable(
        cp: Checkpoint,
        cancel: Cancel,
        slice: Option<usize>,
    ) -> Result<Loaded<Engine>> {
        let mut sc = crate::scenario::parse_bytes(
            cp.scenario_text.as_bytes(),
            "checkpoint scenario",
            &crate::scenario::Limits::DEFAULT,
        )
        .map_err(|e| Error::Document {
            source: "checkpoint".into(),
            message: format!("its scenario does not parse: {e}"),
        })?;
        sc.name = cp.scenario_name.clone();
        Self::from_checkpoint_cancellable(Arc::new(sc), cp, cancel, slice)
    }

    /// Continue a run from a checkpoint; refuses one made for another scenario or
    /// one whose contents do not fit.
    pub fn from_checkpoint(scenario: Arc<Scenario>, cp: Checkpoint) -> Result<Engine> {
        ready(Self::from_checkpoint_cancellable(
            scenario,
            cp,
            Cancel::new(),
            None,
        )?)
    }

    /// As [`Engine::from_checkpoint`], looking at `cancel` (from the start, and
    /// kept as the engine's token): the stored poses are re-evaluated in slices of
    /// `slice` individuals (None: the default for the tree, [`Engine::set_slice`]),
    /// the token looked at before each. Once it fires the load ends there with
    /// [`Loaded::Interrupted`] and nothing is kept: a load only recomputes what
    /// the checkpoint holds, so the checkpoint resumes as before. Every check of
    /// the checkpoint's contents comes first, so an error is never hidden by a cancel.
    pub fn from_checkpoint_cancellable(
        scenario: Arc<Scenario>,
        cp: Checkpoint,
        cancel: Cancel,
        slice: Option<usize>,
    ) -> Result<Loaded<Engine>> {
        let bad = |m: String| Error::Document {
            source: "checkpoint".into(),
            message: m,
        };
        if cp.format != CHECKPOINT_FORMAT {
            return Err(bad(format!(
                "unknown format \"{}\" (expected \"{CHECKPOINT_FORMAT}\")",
                cut(&cp.format)
            )));
        }
        let fp = fingerprint(&scenario, cp.config.walls);
        if fp != cp.scenario_fingerprint {
            return Err(bad(format!(
                "made for another scenario ({}), not {}",
                cut(&cp.scenario_name),
                cut(&scenario.name)
            )));
        }
        let strategy = strategy::by_name(&cp.strategy).map_err(|e| bad(e.to_string()))?;
        let own = preset::strategy(&cp.config.preset)
            .map_err(|e| bad(e.to_string()))?
            .name();
        if own != strategy.name() {
            return Err(bad(format!(
                "its strategy \"{}\" is not the strategy of its preset \"{}\" (\"{own}\")",
                strategy.name(),
                cut(&cp.config.preset)
            )));
        }
        let mut engine = Self::prepare(scenario, cp.config, strategy, cp.seed)?;
        let n = engine.config.population;
        if cp.initial_incomplete {
            if cp.generation != 0 || cp.population.is_empty() || cp.population.len() > n {
                return Err(bad(format!(
                    "an incomplete initial population must be generation 0 with 1 to {n} individuals, \
                     got generation {} with {}",
                    cp.generation,
                    cp.population.len()
                )));
            }
        } else if cp.population.len() != n
            && !(cp.short_population && engine.strategy.accepts_population(cp.population.len(), n))
        {
            // The same rule for every strategy: a short population only where the run
            // saved one as short (a damaged or edited population is never refilled).
            let why = if cp.population.len() < n && !cp.short_population {
                " and is not marked as short"
            } else {
                ""
            };
            return Err(bad(format!(
                "holds {} individuals, the population size is {n}{why}",
                cp.population.len()
            )));
        }
        if cp.generation.checked_add(1) != Some(cp.history.len() as u64) {
            return Err(bad(format!(
                "history has {} entries for generation {}",
                cp.history.len(),
                cp.generation
            )));
        }
        if !(cp.seconds.is_finite() && cp.seconds >= 0.0) {
            return Err(bad(format!(
                "seconds must be a non-negative number, got {}",
                cp.seconds
            )));
        }
        // Far beyond any real run, and still exact in a JSON reader's doubles;
        // refusing more keeps the counters from overflowing as the run continues.
        const MAX_COUNT: u64 = 1 << 53;
        if cp.generation > MAX_COUNT || cp.evaluations > MAX_COUNT {
            return Err(bad(format!(
                "generation {} or evaluations {} beyond {MAX_COUNT}",
                cp.generation, cp.evaluations
            )));
        }
        if cp.evaluations < cp.population.len() as u64 {
            return Err(bad(format!(
                "{} evaluations cannot have made {} individuals",
                cp.evaluations,
                cp.population.len()
            )));
        }
        if let Some(s) = slice {
            engine.set_slice(s);
        }
        let shared = engine.evaluator.clone();
        let ev: &Evaluator = &shared;
        for (k, angles) in cp.population.iter().enumerate() {
            ev.check_pose(angles)
                .map_err(|e| bad(format!("individual {k}: {e}")))?;
        }
        engine.strategy.restore(cp.state).map_err(|e| match e {
            Error::Document { message, .. } => bad(message),
            other => other,
        })?;
        // Re-evaluating the stored poses is not part of the run: not counted.
        let step = engine.problem.slice();
        let mut population: Vec<Individual> = Vec::with_capacity(cp.population.len());
        let mut stored = cp.population.into_iter();
        while stored.len() > 0 {
            if cancel.is_cancelled() {
                return Ok(Loaded::Interrupted {
                    phase: LoadPhase::Evaluating,
                    individuals: population.len(),
                });
            }
            let chunk: Vec<Vec<f64>> = stored.by_ref().take(step).collect();
            population.extend(engine.problem.map(
                &chunk,
                || ev.buffer(),
                |buf, a| Individual::evaluated(a.clone(), ev, buf),
            ));
        }
        engine.state = State {
            population,
            generation: cp.generation,
            evaluations: cp.evaluations,
            seconds: cp.seconds,
            history: cp.history,
        };
        engine.problem.set_evaluations(cp.evaluations);
        engine.initialised = !cp.initial_incomplete;
        engine.cancel = cancel;
        Ok(Loaded::Ready(engine))
    }
}

/// The engine of a load that looked at a token that never fires.
fn ready(loaded: Loaded<Engine>) -> Result<Engine> {
    match loaded {
        Loaded::Ready(e) => Ok(e),
        Loaded::Interrupted { .. } => unreachable!("a fresh token never fires"),
    }
}
