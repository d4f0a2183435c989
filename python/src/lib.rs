//! # dispick-python
//!
//! The native module `dispick._dispick` behind the Python package `dispick` (`pip install
//! ./python`, built by maturin as an abi3 wheel for CPython ≥ 3.9). It binds the facade and the
//! simulator to numpy arrays:
//!
//! - `Picker` ([`picker::Picker`]): `decide(color, depth, K, ...)` → `Decision` (`kind`,
//!   `grasp`, `push`, `clutter`, `timing_ms`, `to_dict()` = the document of
//!   `dispick plan --json`, built by [`dispick::document`]), `report(success)`; `config` takes
//!   the tables of `dispick plan --config` ([`dispick::config`]);
//! - `clutter_map(color)` and `load_frame(folder)`;
//! - `Simulation` ([`sim::Simulation`]): heaps, RGB-D observations, grasps and pushes;
//! - `robot`: UR forward and inverse kinematics ([`robot`]).
//!
//! Arrays are read in place through the numpy C API (a C-contiguous array is copied once,
//! with one `memcpy`, into the frame that owns its pixels; other layouts are gathered in
//! row-major order). Bad input raises `ValueError` with the Rust message
//! ([`errors`]); decisions, clutter maps and simulator steps release the GIL.
//!
//! Not for: use from Rust (use the `dispick` and `dispick-sim` crates); the crate has no Rust
//! tests, its tests are `python/tests` (pytest).

pub mod arrays;
pub mod errors;
pub mod picker;
pub mod robot;
pub mod sim;

use pyo3::prelude::*;

/// The native module (`dispick._dispick`; the package `dispick` re-exports it).
#[pymodule]
fn _dispick(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<picker::Picker>()?;
    m.add_class::<picker::Decision>()?;
    m.add_class::<picker::Grasp>()?;
    m.add_class::<picker::Push>()?;
    m.add_class::<sim::Simulation>()?;
    m.add_function(wrap_pyfunction!(picker::clutter_map, m)?)?;
    m.add_function(wrap_pyfunction!(picker::load_frame, m)?)?;
    m.add_function(wrap_pyfunction!(picker::variants, m)?)?;
    m.add(
        "ImplausibleFrameError",
        py.get_type::<errors::ImplausibleFrameError>(),
    )?;
    m.add_submodule(&robot::module(py)?)?;
    Ok(())
}
