//! `Statistics` as Python sees them: the core's fields (`treeik_core::Statistics::FIELDS`), read-only.
//! Its own file, so that the engine and the scenario (`Scenario.statistics`) both use it and
//! neither imports the other.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use treeik_core as core;

/// Statistics of one generation (read-only).
#[pyclass(module = "treeik._core", frozen, get_all)]
#[derive(Clone)]
pub struct Statistics {
    /// Generation number (0 = initial population).
    pub generation: u64,
    /// Evaluations so far.
    pub evaluations: u64,
    /// Seconds spent stepping so far.
    pub seconds: f64,
    /// Score of the best individual.
    pub best_score: f64,
    /// Its violations.
    pub best_violations: u32,
    /// Score of the best feasible individual, or None.
    pub best_feasible_score: Option<f64>,
    /// Largest leaf distance of the best feasible individual (else the best).
    pub best_max_distance: f64,
    /// Mean score.
    pub mean_score: f64,
    /// Mean violations.
    pub mean_violations: f64,
    /// Variance of the scores.
    pub var_score: f64,
    /// Variance of the violations.
    pub var_violations: f64,
    /// Share of distinct individuals.
    pub originality: f64,
    /// Mean circular spread of the angles.
    pub diversity: f64,
}

/// Names of the statistics fields, in order (the CSV header): the core's list.
pub const STAT_FIELDS: [&str; 13] = core::Statistics::FIELDS;

impl From<&core::Statistics> for Statistics {
    fn from(s: &core::Statistics) -> Self {
        // No `..`: a field added to the core's Statistics fails to compile here until the binding
        // has it too (tests/test_stubs.py then checks the stub and FIELDS against this class).
        let core::Statistics {
            generation,
            evaluations,
            seconds,
            best_score,
            best_violations,
            best_feasible_score,
            best_max_distance,
            mean_score,
            mean_violations,
            var_score,
            var_violations,
            originality,
            diversity,
        } = *s;
        Statistics {
            generation,
            evaluations,
            seconds,
            best_score,
            best_violations,
            best_feasible_score,
            best_max_distance,
            mean_score,
            mean_violations,
            var_score,
            var_violations,
            originality,
            diversity,
        }
    }
}

#[pymethods]
impl Statistics {
    /// The statistics as a dict (keys in `Statistics.FIELDS` order).
    fn to_dict<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(slf.py());
        for field in STAT_FIELDS {
            d.set_item(field, slf.getattr(field)?)?;
        }
        Ok(d)
    }

    /// Field names, in order.
    #[classattr]
    #[allow(non_snake_case)]
    fn FIELDS() -> Vec<&'static str> {
        STAT_FIELDS.to_vec()
    }

    fn __repr__(slf: &Bound<'_, Self>) -> PyResult<String> {
        // Python's own repr of each value (`None`, `3.36e-13`), not Rust's (`Some(3.36e-13)`).
        let field = |name: &str| -> PyResult<String> { Ok(slf.getattr(name)?.repr()?.to_string()) };
        Ok(format!(
            "Statistics(generation={}, best_score={}, best_violations={}, best_feasible_score={}, originality={})",
            field("generation")?,
            field("best_score")?,
            field("best_violations")?,
            field("best_feasible_score")?,
            field("originality")?
        ))
    }

    fn __eq__(&self, other: &Statistics) -> bool {
        // Timing is not part of a run's result.
        let strip = |s: &Statistics| Statistics {
            seconds: 0.0,
            ..s.clone()
        };
        let (a, b) = (strip(self), strip(other));
        a.generation == b.generation
            && a.evaluations == b.evaluations
            && a.best_score.to_bits() == b.best_score.to_bits()
            && a.best_violations == b.best_violations
            && a.best_feasible_score.map(f64::to_bits) == b.best_feasible_score.map(f64::to_bits)
            && a.best_max_distance.to_bits() == b.best_max_distance.to_bits()
            && a.mean_score.to_bits() == b.mean_score.to_bits()
            && a.mean_violations.to_bits() == b.mean_violations.to_bits()
            && a.var_score.to_bits() == b.var_score.to_bits()
            && a.var_violations.to_bits() == b.var_violations.to_bits()
            && a.originality.to_bits() == b.originality.to_bits()
            && a.diversity.to_bits() == b.diversity.to_bits()
    }
}
