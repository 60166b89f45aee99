//! The only place where Rust errors become Python exceptions.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use treeik_core::Error;

create_exception!(
    treeik,
    TreeikError,
    PyValueError,
    "Base class of every error treeik raises."
);
create_exception!(
    treeik,
    ScenarioError,
    TreeikError,
    "A scenario file or text is malformed; has `file` and `line`."
);
create_exception!(
    treeik,
    ConfigError,
    TreeikError,
    "A parameter is out of range or unknown; has `field`."
);
create_exception!(
    treeik,
    PoseError,
    TreeikError,
    "A pose does not fit the scenario (count, NaN, limits)."
);
create_exception!(
    treeik,
    DocumentError,
    TreeikError,
    "A solution, checkpoint or other JSON document is malformed."
);

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("TreeikError", py.get_type::<TreeikError>())?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("PoseError", py.get_type::<PoseError>())?;
    m.add("DocumentError", py.get_type::<DocumentError>())?;
    Ok(())
}

/// Convert a core error into the matching Python exception, with its data as attributes.
pub fn to_py(err: Error) -> PyErr {
    let message = err.to_string();
    Python::attach(|py| {
        let (exc, attrs): (PyErr, Vec<(&str, Py<PyAny>)>) = match &err {
            Error::Parse(p) => (
                ScenarioError::new_err(message.clone()),
                vec![
                    (
                        "file",
                        p.file
                            .clone()
                            .into_pyobject(py)
                            .unwrap()
                            .into_any()
                            .unbind(),
                    ),
                    (
                        "line",
                        p.line.into_pyobject(py).unwrap().into_any().unbind(),
                    ),
                ],
            ),
            Error::Io { path, .. } => (
                ScenarioError::new_err(message.clone()),
                vec![(
                    "file",
                    path.clone().into_pyobject(py).unwrap().into_any().unbind(),
                )],
            ),
            Error::Config { field, .. } => (
                ConfigError::new_err(message.clone()),
                vec![(
                    "field",
                    field.clone().into_pyobject(py).unwrap().into_any().unbind(),
                )],
            ),
            Error::AngleCount { .. }
            | Error::NonFiniteAngle { .. }
            | Error::AngleOutsideLimits { .. }
            | Error::AngleOutOfRange { .. }
            | Error::UnknownPath { .. } => (PoseError::new_err(message.clone()), vec![]),
            Error::Document { .. } => (DocumentError::new_err(message.clone()), vec![]),
            _ => (TreeikError::new_err(message.clone()), vec![]),
        };
        let value = exc.value(py);
        for (k, v) in attrs {
            let _ = value.setattr(k, v);
        }
        exc
    })
}

/// `Result` to `PyResult`.
pub trait IntoPy<T> {
    fn py_err(self) -> PyResult<T>;
}

impl<T> IntoPy<T> for Result<T, Error> {
    fn py_err(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}

/// Run `f`, turning a panic into a `TreeikError`. A panic is a bug, never the
/// expected answer to any input; PyO3 would raise `PanicException`, which is not
/// an `Exception` and so escapes every `except TreeikError` (the CLI's included)
/// as a crash with a traceback.
pub fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(TreeikError::new_err(format!(
                "internal error (a bug in treeik, please report it): {what}"
            )))
        }
    }
}

/// Panics with `message` inside [`guard`]: lets the test suite check that a
/// Rust panic reaches Python as a `TreeikError`, not as a crash.
#[pyfunction]
pub fn _panic_for_tests(message: &str) -> PyResult<()> {
    guard(|| panic!("{message}"))
}
