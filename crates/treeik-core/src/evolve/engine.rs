//! The engine: owns a population and advances it one generation per
//! [`Engine::step`]. Every random choice comes from a stream derived from the
//! run's seed, the generation and the child's index, so results are identical
//! whatever the number of threads.

use super::config::{config_error, Config, Preset};
use super::crossover::{self, Crossover};
use super::fast::FastState;
use super::individual::Individual;
use super::mutation::{self, Mutation};
use super::selection::{self, Selection};
use super::stats::Statistics;
use super::OperatorContext;
use crate::error::{Error, Result};
use crate::evaluate::Evaluator;
use crate::rng::Rng;
use crate::scenario::Scenario;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Instant;

/// A running evolution.
pub struct Engine {
    pub(crate) evaluator: Evaluator,
    pub(crate) config: Config,
    pub(crate) seed: u64,
    pub(crate) generation: u64,
    pub(crate) evaluations: u64,
    pub(crate) seconds: f64,
    pub(crate) population: Vec<Individual>,
    pub(crate) history: Vec<Statistics>,
    pub(crate) subtrees: Vec<usize>,
    crossover: Box<dyn Crossover>,
    mutation: Box<dyn Mutation>,
    selection: Box<dyn Selection>,
    pool: Option<rayon::ThreadPool>,
    pub(crate) fast: Option<FastState>,
}

impl std::fmt::Debug for Engine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Engine")
            .field("scenario", &self.evaluator.scenario().name)
            .field("seed", &self.seed)
            .field("generation", &self.generation)
            .field("evaluations", &self.evaluations)
            .finish()
    }
}

/// Everything needed to continue a run bit-identically (JSON-serialisable).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checkpoint {
    /// Format marker and version.
    pub format: String,
    /// A fingerprint of the scenario (its canonical text), so a checkpoint is not
    /// resumed on another scenario.
    pub scenario_fingerprint: String,
    /// The scenario's name when saved (for messages).
    pub scenario_name: String,
    /// The scenario itself, as scenario-file text, so a checkpoint resumes on its own.
    pub scenario_text: String,
    /// Parameters.
    pub config: Config,
    /// Seed.
    pub seed: u64,
    /// Generation reached.
    pub generation: u64,
    /// Evaluations so far.
    pub evaluations: u64,
    /// Seconds stepped so far.
    pub seconds: f64,
    /// The population's angles, best first.
    pub population: Vec<Vec<f64>>,
    /// Statistics per generation.
    pub history: Vec<Statistics>,
    /// State of the `fast` strategy, if used.
    pub fast: Option<FastState>,
}

/// Version tag of the checkpoint format.
pub const CHECKPOINT_FORMAT: &str = "treeik-checkpoint-1";

/// A stable fingerprint of a scenario and the walls setting (FNV-1a of its text).
pub fn fingerprint(scenario: &Scenario, walls: bool) -> String {
    let mut text = scenario.to_text();
    // The first line names the source file; the fingerprint is about content.
    if let Some(pos) = text.find('\n') {
        text.drain(..=pos);
    }
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes().chain([walls as u8]) {
        h ^= b as u64;
        h = h.wrapping_mul(0x100_0000_01b3);
    }
    format!("{h:016x}")
}

impl Engine {
    /// A new run on `scenario` with `config` and `seed`; draws and evaluates the
    /// initial population (generation 0).
    pub fn new(scenario: Arc<Scenario>, config: Config, seed: u64) -> Result<Engine> {
        let mut engine = Self::prepare(scenario, config, seed)?;
        let n = engine.config.population;
        // The fast preset draws only a few individuals before its construction
        // (which needs none); the rest are drawn if the construction falls short.
        let first = if engine.config.preset == Preset::Fast {
            n.min(super::fast::INITIAL)
        } else {
            n
        };
        let mut population = engine.draw_initial(0..first);
        population.sort_by(|a, b| a.cmp_score(b));
        engine.evaluations = population.len() as u64;
        engine.population = population;
        if engine.config.preset == Preset::Fast {
            engine.fast = Some(FastState::new(&engine));
        }
        let st = engine.statistics();
        engine.history.push(st);
        Ok(engine)
    }

    /// Individuals `range` of the initial population, drawn uniformly within the
    /// joint limits (individual `i` from the stream `(seed, 0, i)`) and evaluated.
    pub(crate) fn draw_initial(&self, range: std::ops::Range<usize>) -> Vec<Individual> {
        let seed = self.seed;
        let edges = self.evaluator.scenario().tree.edges();
        let ev = &self.evaluator;
        let make = |buf: &mut crate::evaluate::Evaluation, i: usize| {
            let mut rng = Rng::derive(seed, 0, i as u64);
            let angles: Vec<f64> = edges
                .iter()
                .map(|e| mutation::uniform_draw(e, &mut rng))
                .collect();
            Individual::evaluated(angles, ev, buf)
        };
        self.install(|| {
            range
                .into_par_iter()
                .map_init(|| ev.buffer(), make)
                .collect()
        })
    }

    fn prepare(scenario: Arc<Scenario>, config: Config, seed: u64) -> Result<Engine> {
        config.validate()?;
        super::memory::check(&config, &scenario)?;
        let tree = &scenario.tree;
        let subtrees: Vec<usize> = match &config.crossover_paths {
            None => tree.roots().iter().map(|&r| r as usize).collect(),
            Some(paths) => {
                if paths.is_empty() {
                    return Err(config_error(
                        "crossover_paths",
                        "must list at least one subtree path",
                    ));
                }
                let mut out = Vec::new();
                for p in paths {
                    let i = tree.find(p).ok_or_else(|| {
                        config_error(
                            "crossover_paths",
                            format!("\"{p}\" is not an edge of the scenario"),
                        )
                    })?;
                    if out.contains(&i) {
                        return Err(config_error(
                            "crossover_paths",
                            format!("\"{p}\" is listed twice"),
                        ));
                    }
                    out.push(i);
                }
                out
            }
        };
        let pool = match config.threads {
            Some(t) => Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build()
                    .map_err(|e| {
                        config_error("threads", format!("cannot start {t} threads: {e}"))
                    })?,
            ),
            None => None,
        };
        Ok(Engine {
            evaluator: Evaluator::new(scenario, config.objective, config.walls),
            crossover: crossover::by_name(&config.crossover)?,
            mutation: mutation::by_name(&config.mutation)?,
            selection: selection::by_name(&config.selection)?,
            config,
            seed,
            generation: 0,
            evaluations: 0,
            seconds: 0.0,
            population: Vec::new(),
            history: Vec::new(),
            subtrees,
            pool,
            fast: None,
        })
    }

    /// Advance one generation; returns its statistics.
    pub fn step(&mut self) -> Statistics {
        let t0 = Instant::now();
        if self.fast.is_some() {
            super::fast::step(self);
        } else {
            self.evolve_generation();
        }
        self.generation += 1;
        self.seconds += t0.elapsed().as_secs_f64();
        let st = self.statistics();
        self.history.push(st.clone());
        st
    }

    /// Advance `n` generations; returns their statistics.
    pub fn run(&mut self, n: u64) -> Vec<Statistics> {
        (0..n).map(|_| self.step()).collect()
    }

    /// One generation of the report's algorithm: N children by crossover and
    /// mutation, evaluated, merged with the parents, N survivors selected.
    pub(crate) fn evolve_generation(&mut self) {
        let n = self.config.population;
        let children = self.make_children(n);
        let mut merged = std::mem::take(&mut self.population);
        for (child, evals) in children {
            self.evaluations += evals;
            merged.push(child);
        }
        self.population = selection::select(
            self.selection.as_ref(),
            merged,
            n,
            self.config.infeasible_share,
        );
    }

    /// `count` children of the current population (crossover, mutation,
    /// evaluation), each with the number of evaluations it cost.
    pub(crate) fn make_children(&self, count: usize) -> Vec<(Individual, u64)> {
        let next = self.generation + 1;
        let seed = self.seed;
        let make = |buf: &mut (crate::evaluate::Evaluation, Vec<usize>), i: usize| {
            let mut rng = Rng::derive(seed, next, i as u64);
            let mut evaluations = 0;
            let (ebuf, sample) = buf;
            let mut ctx = OperatorContext {
                evaluator: &self.evaluator,
                tree: &self.evaluator.scenario().tree,
                config: &self.config,
                generation: self.generation,
                buf: ebuf,
                evaluations: &mut evaluations,
            };
            let angles = crossover::make_child(
                self.crossover.as_ref(),
                &self.population,
                &self.subtrees,
                &mut rng,
                sample,
                &mut ctx,
            );
            let mut child = Individual {
                angles,
                score: f64::NAN,
                violations: 0,
                max_distance: f64::NAN,
                subtree_score: Vec::new(),
                subtree_violations: Vec::new(),
            };
            let mut evaluated = false;
            if self.mutation.needs_evaluation() {
                child.reevaluate(ctx.evaluator, ctx.buf);
                *ctx.evaluations += 1;
                evaluated = true;
            }
            let changed = self.mutation.mutate(&mut child, &mut rng, &mut ctx);
            if changed || !evaluated {
                child.reevaluate(ctx.evaluator, ctx.buf);
                *ctx.evaluations += 1;
            }
            (child, evaluations)
        };
        let init = || (self.evaluator.buffer(), Vec::new());
        match &self.pool {
            Some(pool) => {
                pool.install(|| (0..count).into_par_iter().map_init(init, make).collect())
            }
            None => (0..count).into_par_iter().map_init(init, make).collect(),
        }
    }

    /// Run `f` on the engine's thread pool (or rayon's global one).
    pub(crate) fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        match &self.pool {
            Some(pool) => pool.install(f),
            None => f(),
        }
    }

    /// Statistics of the current population.
    pub fn statistics(&self) -> Statistics {
        Statistics::of(
            &self.population,
            &self.evaluator.scenario().tree,
            self.generation,
            self.evaluations,
            self.seconds,
        )
    }

    /// The population, best first (lower score, then fewer violations).
    pub fn population(&self) -> &[Individual] {
        &self.population
    }

    /// The individual with the lowest score (feasible or not).
    pub fn best(&self) -> &Individual {
        &self.population[0]
    }

    /// The feasible individual with the lowest score, if any.
    pub fn best_feasible(&self) -> Option<&Individual> {
        self.population.iter().find(|i| i.feasible())
    }

    /// The individual a solution reports: the best feasible, else the best.
    pub fn solution_individual(&self) -> &Individual {
        self.best_feasible().unwrap_or_else(|| self.best())
    }

    /// Whether the best feasible individual has every leaf within `target_distance`.
    pub fn solved(&self, target_distance: f64) -> bool {
        self.best_feasible()
            .is_some_and(|i| i.max_distance <= target_distance)
    }

    /// Statistics of every generation so far (generation 0 first).
    pub fn history(&self) -> &[Statistics] {
        &self.history
    }

    /// Generations stepped.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Evaluations so far.
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// Seconds spent stepping.
    pub fn seconds(&self) -> f64 {
        self.seconds
    }

    /// The run's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The run's parameters.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The evaluator (scenario, objective, walls).
    pub fn evaluator(&self) -> &Evaluator {
        &self.evaluator
    }

    /// The scenario.
    pub fn scenario(&self) -> &Arc<Scenario> {
        self.evaluator.scenario()
    }

    /// The subtrees crossover works on (edge indices).
    pub fn crossover_subtrees(&self) -> &[usize] {
        &self.subtrees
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
            generation: self.generation,
            evaluations: self.evaluations,
            seconds: self.seconds,
            population: self.population.iter().map(|i| i.angles.clone()).collect(),
            history: self.history.clone(),
            fast: self.fast.clone(),
        }
    }

    /// Continue a run from a checkpoint on the scenario stored inside it.
    pub fn resume(cp: Checkpoint) -> Result<Engine> {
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
        Self::from_checkpoint(Arc::new(sc), cp)
    }

    /// Continue a run from a checkpoint; refuses one made for another scenario or
    /// one whose contents do not fit.
    pub fn from_checkpoint(scenario: Arc<Scenario>, cp: Checkpoint) -> Result<Engine> {
        let bad = |m: String| Error::Document {
            source: "checkpoint".into(),
            message: m,
        };
        if cp.format != CHECKPOINT_FORMAT {
            return Err(bad(format!(
                "unknown format \"{}\" (expected \"{CHECKPOINT_FORMAT}\")",
                cp.format
            )));
        }
        let fp = fingerprint(&scenario, cp.config.walls);
        if fp != cp.scenario_fingerprint {
            return Err(bad(format!(
                "made for another scenario ({}), not {}",
                cp.scenario_name, scenario.name
            )));
        }
        let mut engine = Self::prepare(scenario, cp.config, cp.seed)?;
        let n = engine.config.population;
        // The fast preset may hold fewer individuals until its construction ran.
        let short_ok = engine.config.preset == Preset::Fast
            && !cp.population.is_empty()
            && cp.population.len() < n;
        if cp.population.len() != n && !short_ok {
            return Err(bad(format!(
                "holds {} individuals, the population size is {n}",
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
        for (k, angles) in cp.population.iter().enumerate() {
            engine
                .evaluator
                .check_pose(angles)
                .map_err(|e| bad(format!("individual {k}: {e}")))?;
        }
        let ev = &engine.evaluator;
        let population: Vec<Individual> = cp
            .population
            .into_par_iter()
            .map_init(|| ev.buffer(), |buf, a| Individual::evaluated(a, ev, buf))
            .collect();
        engine.population = population;
        engine.generation = cp.generation;
        engine.evaluations = cp.evaluations;
        engine.seconds = cp.seconds;
        engine.history = cp.history;
        engine.fast = cp.fast;
        if (engine.config.preset == Preset::Fast) != engine.fast.is_some() {
            return Err(bad("fast-preset state does not match the preset".into()));
        }
        Ok(engine)
    }
}

impl Checkpoint {
    /// The checkpoint as JSON text (floats round-trip exactly).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a checkpoint always serialises")
    }

    /// Read a checkpoint from JSON text; `source` names it in errors.
    pub fn from_json(text: &str, source: &str) -> Result<Checkpoint> {
        serde_json::from_str(text).map_err(|e| Error::Document {
            source: source.into(),
            message: format!("not a valid checkpoint: {e}"),
        })
    }
}
