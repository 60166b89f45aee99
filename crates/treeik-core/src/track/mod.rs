//! Tracking moving targets frame by frame: the dynamic problem the report's
//! algorithm comes from. A [`Tracker`] holds a scenario, an optional
//! [`Motion`] and a planner (`restart`, `warm` or `predict`, see
//! [`registry::REGISTRY`]); each [`Tracker::step`] moves the scenario to the
//! next frame's time (or to targets set by the caller) and searches it under a
//! fixed per-frame [`Budget`]. The tracker steps; callers loop (in Python,
//! through the one driver).
//!
//! Every frame after the first follows the previous answer under the
//! continuity contract ([`follow`]): feasible, reachable by a move that passes
//! the swept test ([`continuity`]), within the speed limit, then as close to
//! the targets and as near the previous pose as possible; a change of
//! configuration is planned as a transition over frames ([`transition`]).
//! With an evaluations budget a run is reproducible from its seed on any
//! machine and thread count; with a milliseconds budget what a frame reaches
//! depends on the machine's speed.

pub mod config;
pub mod continuity;
pub mod follow;
pub mod planner;
pub mod predict;
pub mod registry;
pub mod restart;
pub mod search;
pub mod strategy;
pub mod transition;
pub mod warm;

pub use config::{
    Budget, TrackConfig, DEFAULT_EVALUATIONS, DEFAULT_FPS, DEFAULT_MAX_STEP, DEFAULT_PLANNER,
    DEFAULT_POPULATION,
};
pub use planner::{Memory, Plan, Planner};
pub use strategy::Track;

use crate::error::Result;
use crate::evaluate::Evaluator;
use crate::evolve::config::config_error;
use crate::evolve::problem::{Cancel, Problem};
use crate::evolve::state::State;
use crate::evolve::strategy::{Flow, Strategy};
use crate::geometry::{Point, Segment};
use crate::motion::Motion;
use crate::scenario::Scenario;
use std::sync::Arc;
use std::time::Instant;

/// One tracked frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Frame number, from 0.
    pub frame: u64,
    /// Seconds: `frame / fps`.
    pub time: f64,
    /// The answer's joint angles.
    pub angles: Vec<f64>,
    /// Its score (the run's objective) with this frame's targets.
    pub score: f64,
    /// Its violations with this frame's obstacles.
    pub violations: u32,
    /// Its largest leaf distance: the tracking error.
    pub max_distance: f64,
    /// Evaluations the frame cost.
    pub evaluations: u64,
    /// Milliseconds the frame took.
    pub milliseconds: f64,
    /// This frame's targets.
    pub targets: Vec<Point>,
    /// This frame's start point.
    pub start: Point,
    /// This frame's obstacles, if the motion moves any.
    pub obstacles: Option<Vec<Segment>>,
    /// Whether the cancel token cut the frame short.
    pub interrupted: bool,
    /// Largest joint change from the previous frame's answer, degrees (0 in
    /// the first frame; free joints the short way round).
    pub step: f64,
    /// Whether the straight move from the previous frame's answer passed the
    /// swept test (true in the first frame).
    pub swept: bool,
    /// Whether the frame moved along a planned transition.
    pub transition: bool,
}

impl Frame {
    /// No violations.
    pub fn feasible(&self) -> bool {
        self.violations == 0
    }
}

/// A tracking run.
pub struct Tracker {
    scenario: Arc<Scenario>,
    motion: Option<Arc<Motion>>,
    config: TrackConfig,
    seed: u64,
    pool: Option<rayon::ThreadPool>,
    strategy: Track,
    /// The evaluator of the scenario as given (its obstacle index is reused
    /// while the obstacles stay where they are).
    evaluator: Evaluator,
    state: State,
    frame: u64,
    targets: Option<Vec<Point>>,
    start: Option<Point>,
    cancel: Cancel,
    /// The last frame's violations, tracking error and whether it was cut short.
    last: Option<(u32, f64, bool)>,
}

impl std::fmt::Debug for Tracker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Tracker")
            .field("scenario", &self.scenario.name)
            .field("planner", &self.strategy.name())
            .field("seed", &self.seed)
            .field("frame", &self.frame)
            .finish()
    }
}

impl Tracker {
    /// A tracker for `scenario`, moved by `motion` if given (it must fit the
    /// scenario: the error names the motion file's line).
    pub fn new(
        scenario: Arc<Scenario>,
        motion: Option<Arc<Motion>>,
        config: TrackConfig,
        seed: u64,
    ) -> Result<Tracker> {
        if let Some(m) = &motion {
            m.check_fits(&scenario)?;
        }
        config.validate()?;
        let breeding = config.breeding_config()?;
        // Refused up front as a run is: the same estimate (the frame's
        // population and the construction it uses), never an abort mid-frame.
        let construction = crate::evolve::strategy::fast::construct::memory_bound(&scenario.tree);
        crate::evolve::memory::check(&breeding, &scenario, construction)?;
        let pool = crate::evolve::problem::thread_pool(config.threads)?;
        let mut strategy = Track::new(&config)?;
        let evaluator = Evaluator::new(scenario.clone(), config.objective, config.walls);
        let problem = Problem::new(evaluator.clone(), None)?;
        strategy.start(&problem, &breeding, seed)?;
        Ok(Tracker {
            scenario,
            motion,
            config,
            seed,
            pool,
            strategy,
            evaluator,
            state: State::default(),
            frame: 0,
            targets: None,
            start: None,
            cancel: Cancel::new(),
            last: None,
        })
    }

    /// The scenario frame `frame` is searched on: the motion's positions at its
    /// time, then the targets and start point set by the caller.
    pub fn scenario_at_frame(&self, frame: u64) -> Scenario {
        let mut sc = match &self.motion {
            Some(m) => m.scenario_at(&self.scenario, self.time_of(frame)),
            None => (*self.scenario).clone(),
        };
        if let Some(t) = &self.targets {
            sc.targets.clone_from(t);
        }
        if let Some(s) = self.start {
            sc.start = s;
        }
        sc
    }

    /// The time of frame `frame`, seconds.
    pub fn time_of(&self, frame: u64) -> f64 {
        frame as f64 / self.config.fps
    }

    /// Search the next frame; returns its answer.
    pub fn step(&mut self) -> Frame {
        let t0 = Instant::now();
        let frame = self.frame;
        let sc = self.scenario_at_frame(frame);
        let evaluator = if sc.obstacles == self.scenario.obstacles {
            self.evaluator.with_scenario(sc)
        } else {
            Evaluator::new(Arc::new(sc), self.config.objective, self.config.walls)
        };
        let sc = evaluator.scenario().clone();
        let problem = Problem::new(evaluator, None).expect("no thread pool to start");
        let (strategy, state, cancel, p) =
            (&mut self.strategy, &mut self.state, &self.cancel, &problem);
        // A frame that follows the previous answer does no parallel work (its
        // batches are a pose or two), so on one thread it runs here: handing it
        // to the pool's worker and back would cost more than the frame itself.
        let follows = !strategy.memory().answers.is_empty();
        let mut run = move || strategy.next(p, state, cancel);
        let flow = match &self.pool {
            Some(pool) if !(follows && pool.current_num_threads() == 1) => pool.install(run),
            _ => run(),
        };
        let evaluations = problem.evaluations();
        self.state.evaluations += evaluations;
        self.frame += 1;
        let milliseconds = t0.elapsed().as_secs_f64() * 1000.0;
        self.state.seconds += milliseconds / 1000.0;
        let best = strategy::answer(&self.state).expect("every frame evaluates a pose");
        let report = self.strategy.report();
        let moved_obstacles = self.motion.as_ref().is_some_and(|m| {
            m.moving
                .iter()
                .any(|p| matches!(p.part, crate::motion::Part::ObstacleEnd(..)))
        });
        let interrupted = flow == Flow::Interrupted;
        let answer = Frame {
            frame,
            time: self.time_of(frame),
            angles: best.angles.clone(),
            score: best.score,
            violations: best.violations,
            max_distance: best.max_distance,
            evaluations,
            milliseconds,
            targets: sc.targets.clone(),
            start: sc.start,
            obstacles: moved_obstacles.then(|| sc.obstacles.clone()),
            interrupted,
            step: report.step,
            swept: report.swept,
            transition: report.transition,
        };
        self.last = Some((answer.violations, answer.max_distance, interrupted));
        answer
    }

    /// Set every target (leaf order) for the frames from now on, in place of the
    /// motion's.
    pub fn set_targets(&mut self, targets: Vec<Point>) -> Result<()> {
        let k = self.scenario.targets.len();
        if targets.len() != k {
            return Err(config_error(
                "targets",
                format!("needs {k} points (one per leaf), got {}", targets.len()),
            ));
        }
        if let Some(i) = targets.iter().position(|p| !finite(*p)) {
            return Err(config_error(
                "targets",
                format!("target {} is not a finite point", i + 1),
            ));
        }
        self.targets = Some(targets);
        self.strategy.targets_changed();
        Ok(())
    }

    /// Set target `index` (0-based, leaf order), keeping the others where the
    /// current frame has them.
    pub fn set_target(&mut self, index: usize, point: Point) -> Result<()> {
        let mut targets = self.scenario_at_frame(self.frame).targets;
        if index >= targets.len() {
            return Err(config_error(
                "targets",
                format!(
                    "no target {index}: the scenario has {} (0 to {})",
                    targets.len(),
                    targets.len() - 1
                ),
            ));
        }
        targets[index] = point;
        self.set_targets(targets)
    }

    /// Set the start point for the frames from now on (it must lie on the board).
    pub fn set_start(&mut self, point: Point) -> Result<()> {
        let sc = &self.scenario;
        if !finite(point)
            || point.x < 0.0
            || point.y < 0.0
            || point.x > sc.width
            || point.y > sc.height
        {
            return Err(config_error(
                "start",
                format!(
                    "({}, {}) is not on the board [0, {}] x [0, {}]",
                    point.x, point.y, sc.width, sc.height
                ),
            ));
        }
        self.start = Some(point);
        self.strategy.targets_changed();
        Ok(())
    }

    /// Start the limb from `angles` (one per edge, depth-first order, within
    /// the joints' limits, feasible in the first frame's scenario): the first
    /// frame then moves from there under the continuity contract instead of
    /// searching from scratch. Only before the first frame; `ConfigError`
    /// (field `initial_pose`) otherwise.
    pub fn set_initial_pose(&mut self, angles: Vec<f64>) -> Result<()> {
        let bad = |m: String| Err(config_error("initial_pose", m));
        if self.frame > 0 {
            return bad("only before the first frame".into());
        }
        let edges = self.scenario.tree.edges();
        if angles.len() != edges.len() {
            return bad(format!(
                "needs {} angles (one per edge), got {}",
                edges.len(),
                angles.len()
            ));
        }
        for (e, &a) in edges.iter().zip(&angles) {
            if !a.is_finite() {
                return bad(format!("edge {}: {a} is not a finite number", e.path));
            }
            if !e.is_free() && !(e.min..=e.max).contains(&a) {
                return bad(format!(
                    "edge {}: {a} is outside the joint's limits [{}, {}]",
                    e.path, e.min, e.max
                ));
            }
        }
        let angles: Vec<f64> = edges
            .iter()
            .zip(&angles)
            .map(|(e, &a)| e.clamp_angle(a))
            .collect();
        let sc = Arc::new(self.scenario_at_frame(0));
        let ev = Evaluator::new(sc, self.config.objective, self.config.walls);
        let mut buf = ev.buffer();
        ev.evaluate(&angles, &mut buf);
        if buf.violations > 0 {
            return bad(format!(
                "the pose is infeasible in the first frame ({} violations): a limb starts clear of the obstacles",
                buf.violations
            ));
        }
        self.strategy.set_initial(angles);
        Ok(())
    }

    /// Let the motion (or the scenario) place the targets and the start again.
    pub fn clear_overrides(&mut self) {
        self.targets = None;
        self.start = None;
        self.strategy.targets_changed();
    }

    /// Whether the cancel token cut the last frame short.
    pub fn last_interrupted(&self) -> bool {
        self.last.is_some_and(|l| l.2)
    }

    /// Whether the last frame's answer is feasible with every leaf within
    /// `distance` of its target (false before the first frame).
    pub fn solved(&self, distance: f64) -> bool {
        self.last.is_some_and(|(v, d, _)| v == 0 && d <= distance)
    }

    /// The next frame's number.
    pub fn frame(&self) -> u64 {
        self.frame
    }

    /// The run's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The run's parameters.
    pub fn config(&self) -> &TrackConfig {
        &self.config
    }

    /// The scenario as given (frame positions come from [`Tracker::scenario_at_frame`]).
    pub fn scenario(&self) -> &Arc<Scenario> {
        &self.scenario
    }

    /// The motion, if any.
    pub fn motion(&self) -> Option<&Arc<Motion>> {
        self.motion.as_ref()
    }

    /// The planner's name.
    pub fn planner_name(&self) -> &'static str {
        self.strategy.name()
    }

    /// Planned transitions begun so far (forced changes of configuration).
    pub fn transitions(&self) -> u64 {
        self.strategy.memory().transitions
    }

    /// The last frame's individuals (best first), its evaluations and time so far.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The cancel token the tracker looks at between units of a frame.
    pub fn cancel_token(&self) -> Cancel {
        self.cancel.clone()
    }

    /// Look at `cancel` from now on.
    pub fn set_cancel(&mut self, cancel: Cancel) {
        self.cancel = cancel;
    }
}

fn finite(p: Point) -> bool {
    p.x.is_finite() && p.y.is_finite()
}
