//! `Motion` as Python sees it: a parsed motion file, checked against a
//! scenario, giving the scenario at any time.

use crate::errors::{guard, IntoPy};
use crate::scenario::Scenario;
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;
use treeik_core as core;

/// How a scenario's targets (and start, obstacle ends) move over time.
#[pyclass(module = "treeik._core", frozen)]
pub struct Motion {
    /// The core motion.
    pub inner: Arc<core::Motion>,
}

/// Register the class.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Motion>()
}

impl Motion {
    /// Refuse a scenario the motion does not fit (ScenarioError naming the motion's line).
    pub fn check_fits(&self, sc: &core::Scenario) -> PyResult<()> {
        self.inner
            .check_fits(sc)
            .map_err(|e| crate::errors::to_py(e.into()))
    }
}

#[pymethods]
impl Motion {
    /// Read a motion file, or a bundled motion by name (`circle`, ...). Raises
    /// `ScenarioError` (with `file`, `line`) for a malformed file.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Motion> {
        let text = path.to_string_lossy();
        let bare = !path.exists()
            && path.extension().is_none()
            && !text.contains('/')
            && !text.contains(std::path::MAIN_SEPARATOR);
        let path: PathBuf = if bare {
            // A bundled motion's name: the package knows where they live.
            py.import("treeik.bundled")?
                .call_method1("bundled_motion_path", (text.as_ref(),))?
                .extract()?
        } else {
            path
        };
        let motion = guard(|| py.detach(|| core::Motion::load(&path)).py_err())?;
        Ok(Motion {
            inner: Arc::new(motion),
        })
    }

    /// Parse motion text (str or bytes); `name` is used in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>"))]
    fn parse(text: &Bound<'_, PyAny>, name: &str) -> PyResult<Motion> {
        let bytes: Vec<u8> = if let Ok(s) = text.extract::<String>() {
            s.into_bytes()
        } else if let Ok(b) = text.extract::<Vec<u8>>() {
            b
        } else {
            return Err(crate::errors::ScenarioError::new_err(format!(
                "{name}: motion text must be str or bytes, not {}",
                text.get_type().name()?
            )));
        };
        let motion = guard(|| {
            core::motion::parse_bytes(&bytes, name, &core::motion::MotionLimits::DEFAULT)
                .map_err(|e| crate::errors::to_py(e.into()))
        })?;
        Ok(Motion {
            inner: Arc::new(motion),
        })
    }

    /// Where the motion came from (a path or `<string>`).
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }
    /// Length of the motion, seconds.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }
    /// Whether it repeats after its duration (otherwise it holds its last position).
    #[getter]
    fn looping(&self) -> bool {
        self.inner.looping
    }
    /// The scenario the file says it was written for, if it names one.
    #[getter]
    fn scenario(&self) -> Option<String> {
        self.inner.scenario.clone()
    }
    /// The moving parts as the file names them (`target 1`, `start`, `obstacle 2 1`).
    #[getter]
    fn parts(&self) -> Vec<String> {
        self.inner
            .moving
            .iter()
            .map(|m| m.part.to_string())
            .collect()
    }

    /// Refuse `scenario` if the motion does not fit it (a target or obstacle it
    /// moves is missing, or the start point would leave the board): `ScenarioError`
    /// located at the motion file's line.
    fn check(&self, scenario: &Scenario) -> PyResult<()> {
        self.check_fits(&scenario.inner)
    }

    /// `scenario` with its parts where they are at time `t` (seconds).
    fn scenario_at(&self, scenario: &Scenario, t: f64) -> PyResult<Scenario> {
        if !t.is_finite() {
            return Err(crate::errors::TreeikError::new_err(format!(
                "time must be a finite number of seconds, got {t}"
            )));
        }
        self.check_fits(&scenario.inner)?;
        Ok(Scenario {
            inner: Arc::new(self.inner.scenario_at(&scenario.inner, t)),
        })
    }

    /// The motion's own time for `t`: modulo the duration if it loops, else clamped to it.
    fn local_time(&self, t: f64) -> f64 {
        self.inner.local_time(t)
    }

    fn __repr__(&self) -> String {
        format!(
            "Motion(name={:?}, duration={}, looping={}, parts={})",
            self.inner.name,
            self.inner.duration,
            if self.inner.looping { "True" } else { "False" },
            self.inner.moving.len()
        )
    }
}
