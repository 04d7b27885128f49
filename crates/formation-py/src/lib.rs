//! Python bindings of formation-core: the native module `formation._formation`, wrapped by
//! the pure-Python package `formation` (`python/formation/`).
//!
//! The module holds two classes, `Simulation` (see [`simulation`]) and `VecSimulation` (see
//! [`vec_env`]), and the exception tree
//! (see [`errors`]). Built by maturin from the repository's root `pyproject.toml`.

mod convert;
mod errors;
mod simulation;
mod vec_env;

use pyo3::prelude::*;

/// The native module; `import formation` re-exports everything in it.
#[pymodule]
fn _formation(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<simulation::PySimulation>()?;
    m.add_class::<vec_env::PyVecSimulation>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("METRIC_NAMES", pyo3::types::PyTuple::new(m.py(), formation_core::Metrics::NAMES)?)?;
    m.add("METRIC_OPTIONAL", pyo3::types::PyTuple::new(m.py(), formation_core::Metrics::OPTIONAL)?)?;
    let kernels = formation_core::scenario::PairKernel::available();
    let names = kernels.into_iter().map(formation_core::scenario::PairKernel::name);
    m.add("PAIR_KERNELS", pyo3::types::PyTuple::new(m.py(), names)?)?;
    m.add("AUTO_KERNEL", formation_core::scenario::PairKernel::Auto.resolved().name())?;
    // The figures' colours, for formation.plot: one definition, in the core.
    use formation_core::render::palette;
    let named = pyo3::types::PyDict::new(m.py());
    for (name, colour) in palette::NAMED {
        named.set_item(name, palette::hex(colour))?;
    }
    m.add("PALETTE", named)?;
    let groups = palette::GROUPS.iter().map(|&(fill, edge)| (palette::hex(fill), palette::hex(edge)));
    m.add("GROUP_COLOURS", pyo3::types::PyTuple::new(m.py(), groups)?)?;
    Ok(())
}
