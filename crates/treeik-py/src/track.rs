//! `Tracker` and `TrackFrame` as Python sees them: frame-by-frame tracking of
//! moving targets; `step()` searches one frame (without the GIL).

use crate::engine::CancelToken;
use crate::errors::{guard, IntoPy};
use crate::motion::Motion;
use crate::scenario::Scenario;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;
use treeik_core as core;
use treeik_core::track::TrackConfig;

/// Register the classes and the strategy names.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Tracker>()?;
    m.add_class::<TrackFrame>()?;
    m.add("TRACK_PLANNERS", core::track::registry::names())?;
    // The older name of the planners' list.
    m.add("TRACK_STRATEGIES", core::track::registry::names())?;
    Ok(())
}

/// One tracked frame: its answer (the best feasible pose found within the
/// budget), the frame's targets and what it cost.
#[pyclass(module = "treeik._core", frozen)]
pub struct TrackFrame {
    inner: core::track::Frame,
}

fn point(p: core::Point) -> (f64, f64) {
    (p.x, p.y)
}

#[pymethods]
impl TrackFrame {
    /// Frame number, from 0.
    #[getter]
    fn frame(&self) -> u64 {
        self.inner.frame
    }
    /// Seconds: `frame / fps`.
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time
    }
    /// The answer's joint angles (depth-first edge order).
    #[getter]
    fn angles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.angles)
    }
    /// Its score with this frame's targets.
    #[getter]
    fn score(&self) -> f64 {
        self.inner.score
    }
    /// Its violations with this frame's obstacles.
    #[getter]
    fn violations(&self) -> u32 {
        self.inner.violations
    }
    /// No violations.
    #[getter]
    fn feasible(&self) -> bool {
        self.inner.feasible()
    }
    /// Its largest leaf distance: the tracking error.
    #[getter]
    fn max_distance(&self) -> f64 {
        self.inner.max_distance
    }
    /// Evaluations the frame cost.
    #[getter]
    fn evaluations(&self) -> u64 {
        self.inner.evaluations
    }
    /// Milliseconds the frame took.
    #[getter]
    fn milliseconds(&self) -> f64 {
        self.inner.milliseconds
    }
    /// This frame's targets, leaf order.
    #[getter]
    fn targets(&self) -> Vec<(f64, f64)> {
        self.inner.targets.iter().map(|&p| point(p)).collect()
    }
    /// This frame's start point.
    #[getter]
    fn start(&self) -> (f64, f64) {
        point(self.inner.start)
    }
    /// This frame's obstacles `(x1, y1, x2, y2)`, if the motion moves any.
    #[getter]
    fn obstacles(&self) -> Option<Vec<(f64, f64, f64, f64)>> {
        self.inner
            .obstacles
            .as_ref()
            .map(|o| o.iter().map(|s| (s.a.x, s.a.y, s.b.x, s.b.y)).collect())
    }
    /// Whether the cancel token cut the frame short.
    #[getter]
    fn interrupted(&self) -> bool {
        self.inner.interrupted
    }
    /// Largest joint change from the previous frame's answer, degrees.
    #[getter]
    fn step(&self) -> f64 {
        self.inner.step
    }
    /// Whether the move from the previous frame's answer passed the swept test.
    #[getter]
    fn swept(&self) -> bool {
        self.inner.swept
    }
    /// Whether the frame moved along a planned transition.
    #[getter]
    fn transition(&self) -> bool {
        self.inner.transition
    }

    /// The frame as a row of the frames JSONL (docs/format.md).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let f = &self.inner;
        let d = PyDict::new(py);
        d.set_item("frame", f.frame)?;
        d.set_item("time", f.time)?;
        d.set_item("max_distance", f.max_distance)?;
        d.set_item("score", f.score)?;
        d.set_item("violations", f.violations)?;
        d.set_item("feasible", f.feasible())?;
        d.set_item("evaluations", f.evaluations)?;
        d.set_item("milliseconds", f.milliseconds)?;
        d.set_item("step", f.step)?;
        d.set_item("swept", f.swept)?;
        d.set_item("transition", f.transition)?;
        d.set_item("angles", f.angles.clone())?;
        let pts = |ps: &[core::Point]| -> Vec<[f64; 2]> { ps.iter().map(|p| [p.x, p.y]).collect() };
        d.set_item("targets", pts(&f.targets))?;
        d.set_item("start", [f.start.x, f.start.y])?;
        if let Some(o) = &f.obstacles {
            let segs: Vec<[[f64; 2]; 2]> =
                o.iter().map(|s| [[s.a.x, s.a.y], [s.b.x, s.b.y]]).collect();
            d.set_item("obstacles", segs)?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "TrackFrame(frame={}, time={}, max_distance={}, violations={}, evaluations={})",
            self.inner.frame,
            self.inner.time,
            self.inner.max_distance,
            self.inner.violations,
            self.inner.evaluations
        )
    }
}

/// Tracks a scenario's moving targets frame by frame; `step()` searches the
/// next frame under the per-frame budget; the caller loops.
#[pyclass(module = "treeik._core")]
pub struct Tracker {
    inner: core::Tracker,
    scenario: Py<Scenario>,
    motion: Option<Py<Motion>>,
}

fn to_point(p: (f64, f64)) -> core::Point {
    core::Point::new(p.0, p.1)
}

#[pymethods]
impl Tracker {
    /// A tracker for `scenario`, moved by `motion` (a `Motion`) if given.
    ///
    /// Every keyword is a tracking parameter (`treeik.track_parameters()`
    /// lists them with their bounds; None keeps the default): `planner`
    /// (`restart`, `warm`, `predict`; `strategy` is its older name),
    /// `budget_evals` (reproducible) or `budget_ms` (depends on the machine's
    /// speed) per frame (100 evaluations if neither is given), `fps`,
    /// `max_joint_speed` (degrees per second; none: 10 degrees a frame),
    /// `population` and `preset` of the first frame's evolution stage,
    /// `objective`, `walls`, `threads`. `seed` (random if None) makes the run
    /// reproducible; `cancel` (a `CancelToken`) stops a frame between units;
    /// `initial_pose` (joint angles) starts the limb from a known
    /// configuration, so the first frame follows it instead of searching
    /// from scratch.
    #[new]
    #[pyo3(signature = (
        scenario, motion = None, *, planner = None, strategy = None, budget_evals = None,
        budget_ms = None, seed = None, fps = None, max_joint_speed = None, population = None,
        preset = None, objective = None, walls = None, threads = None, cancel = None,
        initial_pose = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        scenario: Py<Scenario>,
        motion: Option<Py<Motion>>,
        planner: Option<&Bound<'_, PyAny>>,
        strategy: Option<&Bound<'_, PyAny>>,
        budget_evals: Option<&Bound<'_, PyAny>>,
        budget_ms: Option<&Bound<'_, PyAny>>,
        seed: Option<u64>,
        fps: Option<&Bound<'_, PyAny>>,
        max_joint_speed: Option<&Bound<'_, PyAny>>,
        population: Option<&Bound<'_, PyAny>>,
        preset: Option<&Bound<'_, PyAny>>,
        objective: Option<&Bound<'_, PyAny>>,
        walls: Option<&Bound<'_, PyAny>>,
        threads: Option<&Bound<'_, PyAny>>,
        cancel: Option<PyRef<'_, CancelToken>>,
        initial_pose: Option<Vec<f64>>,
    ) -> PyResult<Tracker> {
        if planner.is_some() && strategy.is_some() {
            return Err(crate::errors::to_py(core::Error::Config {
                field: "planner".into(),
                message: "give planner or its older name strategy, not both".into(),
            }));
        }
        let mut map = serde_json::Map::new();
        let given = [
            ("planner", planner.or(strategy)),
            ("budget_evals", budget_evals),
            ("budget_ms", budget_ms),
            ("fps", fps),
            ("max_joint_speed", max_joint_speed),
            ("population", population),
            ("preset", preset),
            ("objective", objective),
            ("walls", walls),
            ("threads", threads),
        ];
        for (name, v) in given {
            if let Some(v) = v {
                map.insert(name.into(), crate::params::to_json(name, v)?);
            }
        }
        let config = TrackConfig::from_map(&map).py_err()?;
        let seed = seed.unwrap_or_else(crate::engine::random_seed);
        let sc = scenario.get().inner.clone();
        let m = motion.as_ref().map(|m| m.get().inner.clone());
        let mut inner = guard(|| {
            py.detach(|| core::Tracker::new(sc, m, config, seed))
                .py_err()
        })?;
        if let Some(t) = cancel {
            inner.set_cancel(t.inner.clone());
        }
        if let Some(a) = initial_pose {
            inner.set_initial_pose(a).py_err()?;
        }
        Ok(Tracker {
            inner,
            scenario,
            motion,
        })
    }

    /// Search the next frame and return its `TrackFrame`; with `frames`, search
    /// that many and return them as a list (the driver's step: a frame is one
    /// step, and a frame cut short by the cancel token ends the list).
    #[pyo3(signature = (frames = None))]
    fn step(&mut self, py: Python<'_>, frames: Option<u64>) -> PyResult<Py<PyAny>> {
        let inner = &mut self.inner;
        let Some(n) = frames else {
            let frame = guard(|| Ok(py.detach(|| inner.step())))?;
            return Ok(Py::new(py, TrackFrame { inner: frame })?.into_any());
        };
        let done = guard(|| {
            Ok(py.detach(|| {
                let mut done = Vec::new();
                for _ in 0..n {
                    let f = inner.step();
                    let cut = f.interrupted;
                    done.push(f);
                    if cut {
                        break;
                    }
                }
                done
            }))
        })?;
        let list = pyo3::types::PyList::empty(py);
        for f in done {
            list.append(Py::new(py, TrackFrame { inner: f })?)?;
        }
        Ok(list.into_any().unbind())
    }

    /// Frames searched so far: the driver's generation count (a frame is one
    /// step of the run).
    #[getter]
    fn generation(&self) -> u64 {
        self.inner.frame()
    }

    /// Whether the cancel token cut the last frame short.
    #[getter]
    fn interrupted(&self) -> bool {
        self.inner.last_interrupted()
    }

    /// Whether the last frame's answer is feasible with every leaf within
    /// `distance` of its target (False before the first frame).
    fn solved(&self, distance: f64) -> bool {
        self.inner.solved(distance)
    }

    /// Set every target (one `(x, y)` per leaf) for the frames from now on, in
    /// place of the motion's; raises `ConfigError` (field `targets`).
    fn set_targets(&mut self, targets: Vec<(f64, f64)>) -> PyResult<()> {
        self.inner
            .set_targets(targets.into_iter().map(to_point).collect())
            .py_err()
    }

    /// Set target `index` (0-based, leaf order) to `point`, keeping the others.
    fn set_target(&mut self, index: usize, point: (f64, f64)) -> PyResult<()> {
        self.inner.set_target(index, to_point(point)).py_err()
    }

    /// Set the start point for the frames from now on (on the board).
    fn set_start(&mut self, point: (f64, f64)) -> PyResult<()> {
        self.inner.set_start(to_point(point)).py_err()
    }

    /// Start the limb from `angles` before the first frame (see `initial_pose`);
    /// raises `ConfigError` (field `initial_pose`).
    fn set_initial_pose(&mut self, angles: Vec<f64>) -> PyResult<()> {
        self.inner.set_initial_pose(angles).py_err()
    }

    /// Let the motion (or the scenario) place the targets and start again.
    fn clear_overrides(&mut self) {
        self.inner.clear_overrides();
    }

    /// Look at `cancel` from now on (None: a fresh token that never fires).
    #[pyo3(signature = (cancel))]
    fn set_cancel(&mut self, cancel: Option<PyRef<'_, CancelToken>>) {
        self.inner
            .set_cancel(cancel.map_or_else(core::Cancel::new, |t| t.inner.clone()));
    }

    /// The scenario the next frame will be searched on.
    fn frame_scenario(&self) -> Scenario {
        Scenario {
            inner: Arc::new(self.inner.scenario_at_frame(self.inner.frame())),
        }
    }

    /// The scenario as given.
    #[getter]
    fn scenario(&self, py: Python<'_>) -> Py<Scenario> {
        self.scenario.clone_ref(py)
    }
    /// The motion, if any.
    #[getter]
    fn motion(&self, py: Python<'_>) -> Option<Py<Motion>> {
        self.motion.as_ref().map(|m| m.clone_ref(py))
    }
    /// The planner's name.
    #[getter]
    fn planner(&self) -> &'static str {
        self.inner.planner_name()
    }
    /// The planner's name (the older name of `planner`).
    #[getter]
    fn strategy(&self) -> &'static str {
        self.inner.planner_name()
    }
    /// Planned transitions begun so far (forced changes of configuration).
    #[getter]
    fn transitions(&self) -> u64 {
        self.inner.transitions()
    }
    /// Largest joint turn per frame, degrees (the speed limit over the fps, or 10).
    #[getter]
    fn max_step(&self) -> f64 {
        self.inner.config().max_step()
    }
    /// The joint-speed limit, degrees per second, if one is set.
    #[getter]
    fn max_joint_speed(&self) -> Option<f64> {
        self.inner.config().max_joint_speed
    }
    /// The checked tracking parameters, as `check_track_config` gives them.
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::params::from_json(py, &serde_json::Value::Object(self.inner.config().to_map()))
    }
    /// The run's seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed()
    }
    /// The next frame's number (frames stepped so far).
    #[getter]
    fn frame(&self) -> u64 {
        self.inner.frame()
    }
    /// The next frame's time, seconds.
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time_of(self.inner.frame())
    }
    /// Frames per second.
    #[getter]
    fn fps(&self) -> f64 {
        self.inner.config().fps
    }
    /// Evaluations per frame, if that is the budget.
    #[getter]
    fn budget_evals(&self) -> Option<u64> {
        self.inner.config().budget.evaluations
    }
    /// Milliseconds per frame, if that is the budget.
    #[getter]
    fn budget_ms(&self) -> Option<f64> {
        self.inner.config().budget.milliseconds
    }
    /// Evaluations over all frames.
    #[getter]
    fn evaluations(&self) -> u64 {
        self.inner.state().evaluations
    }
    /// Seconds spent stepping.
    #[getter]
    fn seconds(&self) -> f64 {
        self.inner.state().seconds
    }

    fn __repr__(&self) -> String {
        format!(
            "Tracker(scenario={:?}, planner={:?}, budget={}, seed={}, frame={})",
            self.inner.scenario().name,
            self.inner.planner_name(),
            self.inner.config().budget,
            self.inner.seed(),
            self.inner.frame()
        )
    }
}
