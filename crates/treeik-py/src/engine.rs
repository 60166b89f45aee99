//! `Engine`, `Population` and `Individual` as Python sees them.

use crate::errors::{guard, to_py, IntoPy};
use crate::scenario::Scenario;
use crate::stats::{Statistics, STAT_FIELDS};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use treeik_core as core;

/// One individual: angles, score, violations.
#[pyclass(module = "treeik._core", frozen)]
pub struct Individual {
    angles: Vec<f64>,
    #[pyo3(get)]
    score: f64,
    #[pyo3(get)]
    violations: u32,
    #[pyo3(get)]
    max_distance: f64,
}

#[pymethods]
impl Individual {
    /// Joint angles, degrees, depth-first edge order.
    #[getter]
    fn angles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.angles)
    }
    /// No violations.
    #[getter]
    fn feasible(&self) -> bool {
        self.violations == 0
    }
    fn __repr__(&self) -> String {
        format!(
            "Individual(score={}, violations={}, max_distance={})",
            self.score, self.violations, self.max_distance
        )
    }
}

impl From<&core::Individual> for Individual {
    fn from(i: &core::Individual) -> Self {
        Individual {
            angles: i.angles.clone(),
            score: i.score,
            violations: i.violations,
            max_distance: i.max_distance,
        }
    }
}

/// The population, best first.
#[pyclass(module = "treeik._core", frozen)]
pub struct Population {
    angles: Vec<f64>,
    rows: usize,
    cols: usize,
    scores: Vec<f64>,
    violations: Vec<u32>,
}

#[pymethods]
impl Population {
    /// `(N, edges)` array of angles.
    #[getter]
    fn angles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        PyArray1::from_slice(py, &self.angles)
            .reshape([self.rows, self.cols])
            .expect("shape fits")
    }
    /// Scores.
    #[getter]
    fn scores<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.scores)
    }
    /// Violations.
    #[getter]
    fn violations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        PyArray1::from_slice(py, &self.violations)
    }
    fn __len__(&self) -> usize {
        self.rows
    }
}

/// The evolutionary engine: `step()` advances one generation at a time.
#[pyclass(module = "treeik._core")]
pub struct Engine {
    inner: core::Engine,
    scenario: Py<Scenario>,
}

/// [`guard`] for a closure returning a core `Result` (kept for the caller to map).
fn guard_core<T>(f: impl FnOnce() -> core::Result<T>) -> PyResult<core::Result<T>> {
    guard(|| Ok(f()))
}

/// A run loaded from checkpoint JSON text, on `scenario` (None: the one stored
/// inside it), looking at `cancel`; None when the token fired first. Errors name `source`.
fn load(
    py: Python<'_>,
    text: &Bound<'_, PyAny>,
    source: &str,
    skip: &[String],
    scenario: Option<std::sync::Arc<core::Scenario>>,
    cancel: core::Cancel,
) -> PyResult<Option<core::Engine>> {
    let skip: Vec<&str> = skip.iter().map(String::as_str).collect();
    // bytes are read in place (a file's contents need no decoding into a str first)
    let bytes = text.cast::<PyBytes>().ok();
    let owned;
    let text: &[u8] = match &bytes {
        Some(b) => b.as_bytes(),
        None => {
            owned = text.extract::<&str>()?;
            owned.as_bytes()
        }
    };
    let loaded = guard_core(|| {
        py.detach(|| {
            let text = std::str::from_utf8(text).map_err(|_| core::Error::Document {
                source: source.into(),
                message: "not a checkpoint (not UTF-8 text)".into(),
            })?;
            let cp = match core::Checkpoint::from_json_cancellable(text, source, &skip, &cancel)? {
                core::Loaded::Ready(cp) => cp,
                core::Loaded::Interrupted { .. } => return Ok(None),
            };
            let engine = match scenario {
                Some(sc) => core::Engine::from_checkpoint_cancellable(sc, cp, cancel, None)?,
                None => core::Engine::resume_cancellable(cp, cancel, None)?,
            };
            Ok(match engine {
                core::Loaded::Ready(e) => Some(e),
                core::Loaded::Interrupted { .. } => None,
            })
        })
    })?;
    loaded.map_err(|e| match e {
        core::Error::Document { message, .. } => to_py(core::Error::Document {
            source: source.into(),
            message,
        }),
        other => to_py(other),
    })
}

pub(crate) fn random_seed() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u128(
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0),
    );
    h.finish() >> 1 // keep it within i64 for JSON readers that use doubles or signed ints
}

/// A request to stop a running step, shareable between threads: `cancel()`
/// from any thread, and `Engine.step()` returns at its next slice boundary.
#[pyclass(module = "treeik._core", frozen)]
#[derive(Clone)]
pub struct CancelToken {
    pub inner: core::Cancel,
}

#[pymethods]
impl CancelToken {
    #[new]
    fn new() -> CancelToken {
        CancelToken {
            inner: core::Cancel::new(),
        }
    }
    /// Ask the running step (and every later one, until `reset()`) to stop.
    fn cancel(&self) {
        self.inner.cancel();
    }
    /// Whether the token has fired.
    #[getter]
    fn cancelled(&self) -> bool {
        self.inner.is_cancelled()
    }
    /// Clear the token.
    fn reset(&self) {
        self.inner.reset();
    }
    fn __repr__(&self) -> String {
        format!("CancelToken(cancelled={})", self.inner.is_cancelled())
    }
}

#[pymethods]
impl Engine {
    /// A seeded run on `scenario`. Parameters not given take the preset's
    /// values; `treeik._core.parameters()` lists them. The default preset is
    /// written out for the signature (and the stub); a test checks it is `DEFAULT_PRESET`.
    #[new]
    #[pyo3(signature = (scenario, *, preset = "fast", seed = None, cancel = None, **params))]
    fn new(
        py: Python<'_>,
        scenario: Py<Scenario>,
        preset: &str,
        seed: Option<u64>,
        cancel: Option<PyRef<'_, CancelToken>>,
        params: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Engine> {
        let overrides = crate::params::overrides(params)?;
        let c = crate::params::config_from(preset, &overrides)?;
        let seed = seed.unwrap_or_else(random_seed);
        let sc = scenario.get().inner.clone();
        // The token is looked at from the start: a cancel while the initial
        // population is drawn returns the engine with what was drawn so far.
        let token = cancel.map_or_else(core::Cancel::new, |t| t.inner.clone());
        let inner = guard(|| {
            py.detach(|| core::Engine::with_cancel(sc, c, seed, token))
                .py_err()
        })?;
        Ok(Engine { inner, scenario })
    }

    /// Look at `cancel` from now on (None: a fresh token that never fires).
    #[pyo3(signature = (cancel))]
    fn set_cancel(&mut self, cancel: Option<PyRef<'_, CancelToken>>) {
        self.inner
            .set_cancel(cancel.map_or_else(core::Cancel::new, |t| t.inner.clone()));
    }

    /// Whether the last step was cut short because the cancel token fired.
    #[getter]
    fn interrupted(&self) -> bool {
        self.inner.interrupted()
    }

    /// The strategy's registry name.
    #[getter]
    fn strategy(&self) -> &'static str {
        self.inner.strategy_name()
    }

    /// Advance `n` generations (the GIL is released); returns their statistics.
    #[pyo3(signature = (n = 1))]
    fn step(&mut self, py: Python<'_>, n: u64) -> PyResult<Vec<Statistics>> {
        let mut out = Vec::with_capacity(n.min(1 << 16) as usize);
        for _ in 0..n {
            let inner = &mut self.inner;
            let st = guard(|| Ok(py.detach(|| inner.step())))?;
            out.push(Statistics::from(&st));
            if self.inner.interrupted() {
                break;
            }
            py.check_signals()?;
        }
        Ok(out)
    }

    /// Generations stepped.
    #[getter]
    fn generation(&self) -> u64 {
        self.inner.generation()
    }
    /// Evaluations so far.
    #[getter]
    fn evaluations(&self) -> u64 {
        self.inner.evaluations()
    }
    /// Seconds spent stepping.
    #[getter]
    fn seconds(&self) -> f64 {
        self.inner.seconds()
    }
    /// The run's seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed()
    }
    /// The preset name.
    #[getter]
    fn preset(&self) -> String {
        self.inner.config().preset.clone()
    }
    /// The scenario.
    #[getter]
    fn scenario(&self, py: Python<'_>) -> Py<Scenario> {
        self.scenario.clone_ref(py)
    }
    /// Every parameter, as JSON text (`Engine.config` gives the dict).
    fn config_json(&self) -> String {
        let mut v = serde_json::to_value(self.inner.config()).expect("config serialises");
        v["seed"] = serde_json::json!(self.inner.seed());
        v.to_string()
    }
    /// Statistics of every generation (0 first).
    #[getter]
    fn history(&self) -> Vec<Statistics> {
        self.inner.history().iter().map(Statistics::from).collect()
    }
    /// Statistics of the current population.
    fn statistics(&self) -> Statistics {
        Statistics::from(&self.inner.statistics())
    }
    /// The population, best first.
    #[getter]
    fn population(&self) -> Population {
        self.top(self.inner.population().len())
    }
    /// The `k` best individuals (fewer if the population is smaller), as `population`
    /// gives them, without copying the others (a huge population's angles take a while).
    fn top(&self, k: usize) -> Population {
        let all = self.inner.population();
        let pop = &all[..k.min(all.len())];
        let cols = self.inner.scenario().dof();
        Population {
            angles: pop.iter().flat_map(|i| i.angles.iter().copied()).collect(),
            rows: pop.len(),
            cols,
            scores: pop.iter().map(|i| i.score).collect(),
            violations: pop.iter().map(|i| i.violations).collect(),
        }
    }
    /// The lowest-score individual.
    #[getter]
    fn best(&self) -> Individual {
        Individual::from(self.inner.best())
    }
    /// The lowest-score feasible individual, or None.
    #[getter]
    fn best_feasible(&self) -> Option<Individual> {
        self.inner.best_feasible().map(Individual::from)
    }
    /// Whether the best feasible individual has every leaf within `target_distance`.
    #[pyo3(signature = (target_distance = 1e-6))]
    fn solved(&self, target_distance: f64) -> bool {
        self.inner.solved(target_distance)
    }
    /// Edge segments `(k, edges, 4)` of the `k` best individuals (population order).
    fn segments<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyArray3<f64>>> {
        guard(|| Ok(self.segments_of(py, k)))
    }
    /// The checkpoint JSON text of the run.
    fn checkpoint_json(&self, py: Python<'_>) -> PyResult<String> {
        let inner = &self.inner;
        guard(|| Ok(py.detach(|| inner.checkpoint().to_json())))
    }
    /// Continue a run from checkpoint JSON text (the GIL is released). With
    /// `cancel`, the reading of the population and its re-evaluation look at the
    /// token: once it fires the load stops within a slice and returns None (nothing
    /// is kept; the checkpoint resumes as before); the engine looks at it afterwards.
    #[staticmethod]
    /// Top-level members named in `skip` (a front end's own additions) are passed over unread.
    #[pyo3(signature = (scenario, text, source = "checkpoint", cancel = None, skip = None))]
    fn from_checkpoint_json(
        py: Python<'_>,
        scenario: Py<Scenario>,
        text: &Bound<'_, PyAny>,
        source: &str,
        cancel: Option<PyRef<'_, CancelToken>>,
        skip: Option<Vec<String>>,
    ) -> PyResult<Option<Engine>> {
        let sc = scenario.get().inner.clone();
        let token = cancel.map_or_else(core::Cancel::new, |t| t.inner.clone());
        Ok(
            load(py, text, source, &skip.unwrap_or_default(), Some(sc), token)?
                .map(|inner| Engine { inner, scenario }),
        )
    }
    /// Continue a run from checkpoint JSON text on the scenario stored inside it
    /// (`cancel` and `skip` as for `from_checkpoint_json`).
    #[staticmethod]
    #[pyo3(signature = (text, source = "checkpoint", cancel = None, skip = None))]
    fn resume_json(
        py: Python<'_>,
        text: &Bound<'_, PyAny>,
        source: &str,
        cancel: Option<PyRef<'_, CancelToken>>,
        skip: Option<Vec<String>>,
    ) -> PyResult<Option<Engine>> {
        let token = cancel.map_or_else(core::Cancel::new, |t| t.inner.clone());
        let Some(inner) = load(py, text, source, &skip.unwrap_or_default(), None, token)? else {
            return Ok(None);
        };
        let scenario = Py::new(
            py,
            Scenario {
                inner: inner.scenario().clone(),
            },
        )?;
        Ok(Some(Engine { inner, scenario }))
    }
    fn __repr__(&self) -> String {
        format!(
            "Engine(scenario={:?}, preset={:?}, seed={}, generation={})",
            self.inner.scenario().name,
            self.preset(),
            self.inner.seed(),
            self.inner.generation()
        )
    }
}

impl Engine {
    /// Edge segments `(k, edges, 4)` of the `k` best individuals.
    fn segments_of<'py>(&self, py: Python<'py>, k: usize) -> Bound<'py, PyArray3<f64>> {
        let inner = &self.inner;
        let k = k.min(inner.population().len());
        let n = inner.scenario().dof();
        // Without the GIL: on a huge tree this takes milliseconds per individual, and the
        // workbench's event loop must go on reading (a stop, a closed tab) meanwhile.
        let flat = py.detach(|| {
            let ev = inner.evaluator();
            let mut buf = ev.buffer();
            let mut flat = Vec::with_capacity(k * n * 4);
            for ind in &inner.population()[..k] {
                ev.evaluate(&ind.angles, &mut buf);
                for i in 0..n {
                    let s = ev.edge_segment(&buf, i);
                    flat.extend_from_slice(&[s.a.x, s.a.y, s.b.x, s.b.y]);
                }
            }
            flat
        });
        PyArray1::from_vec(py, flat)
            .reshape([k, n, 4])
            .expect("shape fits")
    }
}

/// Name lists (the same strings as the CLI, GUI and config JSON use).
pub fn register_names(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("PRESETS", core::evolve::preset::names())?;
    m.add("DEFAULT_PRESET", core::evolve::preset::DEFAULT)?;
    m.add("STRATEGIES", core::evolve::strategy::names())?;
    m.add("CROSSOVERS", core::evolve::crossover::names())?;
    m.add("MUTATIONS", core::evolve::mutation::names())?;
    m.add("SELECTIONS", core::evolve::selection::names())?;
    m.add("OBJECTIVES", core::Objective::NAMES.to_vec())?;
    m.add("STATISTICS_FIELDS", STAT_FIELDS.to_vec())?;
    Ok(())
}
