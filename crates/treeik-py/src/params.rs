//! The parameter table, the presets and config checking, as Python sees them
//! (`parameters()`, `presets()`, `check_config()`); and the conversion of
//! Python values to and from the JSON values the core checks.

use crate::errors::IntoPy;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::{Map, Value};
use treeik_core as core;
use treeik_core::evolve::{params, preset, registry};

fn config_error(field: &str, message: String) -> PyErr {
    crate::errors::to_py(core::Error::Config {
        field: field.into(),
        message,
    })
}

/// A Python value (None, bool, int, float, str, list/tuple of those) as JSON;
/// anything else is a `ConfigError` naming `field`.
pub fn to_json(field: &str, v: &Bound<'_, PyAny>) -> PyResult<Value> {
    if v.is_none() {
        return Ok(Value::Null);
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        if let Ok(u) = v.extract::<u64>() {
            return Ok(Value::from(u));
        }
        if let Ok(i) = v.extract::<i64>() {
            return Ok(Value::from(i));
        }
        return Err(config_error(field, format!("{v} is out of range")));
    }
    if v.is_instance_of::<PyFloat>() {
        let f: f64 = v.extract()?;
        return serde_json::Number::from_f64(f)
            .map(Value::Number)
            .ok_or_else(|| config_error(field, format!("must be a finite number, got {f}")));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(Value::String(v.extract()?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = v.try_iter()?.collect::<PyResult<_>>()?;
        return items
            .iter()
            .map(|x| to_json(field, x))
            .collect::<PyResult<Vec<_>>>()
            .map(Value::Array);
    }
    Err(config_error(
        field,
        format!("unsupported value {} ({})", v.repr()?, v.get_type().name()?),
    ))
}

/// A JSON value as a Python object.
pub fn from_json<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => {
            if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| from_json(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, from_json(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// Keyword parameters as a JSON object (keys checked by the core).
pub fn overrides(params: Option<&Bound<'_, PyDict>>) -> PyResult<Map<String, Value>> {
    let mut map = Map::new();
    if let Some(d) = params {
        for (k, v) in d.iter() {
            let k: String = k.extract()?;
            let value = to_json(&k, &v)?;
            map.insert(k, value);
        }
    }
    Ok(map)
}

/// The checked config of `preset` with `overrides` applied.
pub fn config_from(preset: &str, overrides: &Map<String, Value>) -> PyResult<core::Config> {
    params::config_from(preset, overrides).py_err()
}

/// One row of the exported table; `defaults` maps a preset (or `"track"`) to
/// its default.
fn row<'py>(
    py: Python<'py>,
    p: &params::Parameter,
    defaults: Vec<(&'static str, Value)>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", p.name)?;
    d.set_item("type", p.kind.name())?;
    d.set_item("optional", p.optional)?;
    let bound = |b: Option<f64>| -> PyResult<Bound<'_, PyAny>> {
        Ok(match b {
            None => py.None().into_bound(py),
            Some(x) if p.kind == params::Kind::Int => (x as u64).into_pyobject(py)?.into_any(),
            Some(x) => x.into_pyobject(py)?.into_any(),
        })
    };
    d.set_item("minimum", bound(p.minimum)?)?;
    d.set_item("maximum", bound(p.maximum)?)?;
    d.set_item("exclusive_minimum", p.exclusive_minimum)?;
    d.set_item("choices", p.choices())?;
    let by = PyDict::new(py);
    for (name, v) in defaults {
        by.set_item(name, from_json(py, &v)?)?;
    }
    d.set_item("defaults", by)?;
    d.set_item("help", p.help)?;
    Ok(d)
}

/// Every run parameter, in the documented order: name, type, optional, bounds,
/// choices, the default of every preset, and a help line.
#[pyfunction]
pub fn parameters(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    params::PARAMETERS
        .iter()
        .map(|p| row(py, p, p.defaults()))
        .collect()
}

/// Every tracking parameter, in the documented order, as `parameters()` gives
/// them; the defaults are under the key `"track"`.
#[pyfunction]
pub fn track_parameters(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    let defaults = core::track::config::defaults();
    params::TRACK_PARAMETERS
        .iter()
        .map(|p| row(py, p, vec![("track", defaults[p.name].clone())]))
        .collect()
}

/// The checked tracking parameters with `params` applied (the defaults for
/// everything not given; `strategy` is accepted for `planner`). Raises
/// `ConfigError` naming the field.
#[pyfunction]
#[pyo3(signature = (params = None))]
pub fn check_track_config<'py>(
    py: Python<'py>,
    params: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let map = overrides(params)?;
    let config = core::track::TrackConfig::from_map(&map).py_err()?;
    from_json(py, &Value::Object(config.to_map()))
}

/// Every preset: name, older names still accepted, the strategy it runs, a help line.
#[pyfunction]
pub fn presets(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    preset::REGISTRY
        .iter()
        .map(|e| {
            let d = PyDict::new(py);
            d.set_item("name", e.name)?;
            d.set_item("aliases", e.aliases.to_vec())?;
            d.set_item("strategy", e.build.strategy)?;
            d.set_item("help", e.help)?;
            Ok(d)
        })
        .collect()
}

/// Every strategy: name and a help line.
#[pyfunction]
pub fn strategies(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    core::evolve::strategy::REGISTRY
        .iter()
        .map(|e| {
            let d = PyDict::new(py);
            d.set_item("name", e.name)?;
            d.set_item("help", e.help)?;
            Ok(d)
        })
        .collect()
}

/// The operators of one kind ("crossover", "mutation", "selection"): name, aliases, help.
#[pyfunction]
pub fn operators<'py>(py: Python<'py>, kind: &str) -> PyResult<Vec<Bound<'py, PyDict>>> {
    fn rows<'py, B>(
        py: Python<'py>,
        r: &[registry::Entry<B>],
    ) -> PyResult<Vec<Bound<'py, PyDict>>> {
        r.iter()
            .map(|e| {
                let d = PyDict::new(py);
                d.set_item("name", e.name)?;
                d.set_item("aliases", e.aliases.to_vec())?;
                d.set_item("help", e.help)?;
                Ok(d)
            })
            .collect()
    }
    match kind {
        "crossover" => rows(py, core::evolve::crossover::REGISTRY),
        "mutation" => rows(py, core::evolve::mutation::REGISTRY),
        "selection" => rows(py, core::evolve::selection::REGISTRY),
        _ => Err(config_error(
            "kind",
            format!(
                "unknown operator kind \"{kind}\"; choose one of: crossover, mutation, selection"
            ),
        )),
    }
}

/// The full checked configuration of `preset` with `params` applied (the
/// preset's defaults for everything not given). Raises `ConfigError` whose
/// `field` names the parameter; an unknown name is refused with the valid list.
#[pyfunction]
#[pyo3(signature = (preset, params = None))]
pub fn check_config<'py>(
    py: Python<'py>,
    preset: &str,
    params: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let map = overrides(params)?;
    let config = config_from(preset, &map)?;
    from_json(py, &Value::Object(config.to_json_map()))
}

/// The memory estimate of a run of `population` individuals on `scenario`
/// (the estimate `Engine` refuses a run by, docs/performance.md): None when it
/// fits in the memory a run may use, else the refusal's message (`population:
/// a population of N ... would need about G GiB ...`). Python strategies'
/// populations are held to it.
#[pyfunction]
pub fn memory_refusal(
    scenario: &crate::scenario::Scenario,
    population: u64,
) -> PyResult<Option<String>> {
    let mut config = core::Config::of_preset(preset::DEFAULT).map_err(crate::errors::to_py)?;
    config.population = usize::try_from(population).unwrap_or(usize::MAX);
    Ok(core::evolve::memory::check(&config, &scenario.inner, 0)
        .err()
        .map(|e| e.to_string()))
}
