//! `treeik._core`: the Python binding of treeik-core. One module, one list of
//! everything Python can see; `python/treeik/_core.pyi` mirrors it.

use pyo3::prelude::*;

mod engine;
mod errors;
mod motion;
mod params;
mod scenario;
mod stats;
mod text;
mod track;

/// The extension module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_ANGLE", treeik_core::evaluate::MAX_ANGLE)?;
    errors::register(m)?;
    m.add_function(wrap_pyfunction!(errors::_panic_for_tests, m)?)?;
    m.add_class::<scenario::Scenario>()?;
    m.add_class::<scenario::Edge>()?;
    m.add_class::<scenario::Evaluation>()?;
    m.add_class::<engine::Engine>()?;
    m.add_class::<stats::Statistics>()?;
    m.add_class::<engine::Population>()?;
    m.add_class::<engine::Individual>()?;
    m.add_class::<engine::CancelToken>()?;
    m.add_function(wrap_pyfunction!(params::parameters, m)?)?;
    m.add_function(wrap_pyfunction!(params::presets, m)?)?;
    m.add_function(wrap_pyfunction!(params::strategies, m)?)?;
    m.add_function(wrap_pyfunction!(params::operators, m)?)?;
    m.add_function(wrap_pyfunction!(params::check_config, m)?)?;
    m.add_function(wrap_pyfunction!(params::track_parameters, m)?)?;
    m.add_function(wrap_pyfunction!(params::check_track_config, m)?)?;
    m.add_function(wrap_pyfunction!(params::memory_refusal, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::forward_kinematics, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::segment_distances, m)?)?;
    m.add_function(wrap_pyfunction!(text::json_rows, m)?)?;
    engine::register_names(m)?;
    motion::register(m)?;
    track::register(m)?;
    Ok(())
}
