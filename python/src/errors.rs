//! Rust errors as Python exceptions: bad input is a `ValueError` carrying the Rust message (an
//! implausible frame its subclass `ImplausibleFrameError`), a failure of the algorithms on valid
//! input a `RuntimeError`, a file that cannot be read an `OSError`.

use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

create_exception!(
    dispick,
    ImplausibleFrameError,
    PyValueError,
    "A frame no camera would give (random depth, almost no valid depth, a wrong depth scale or \
     focal length, no visible support): `dispick plan` exits 2 on it."
);

/// A `ValueError` with `message`.
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// The exception of a `dispick_core::Error`.
pub fn core_error(e: dispick::core::Error) -> PyErr {
    use dispick::core::Error;
    match e {
        Error::Implausible(_) => ImplausibleFrameError::new_err(e.to_string()),
        Error::Io { .. } => PyOSError::new_err(e.to_string()),
        Error::Component(_) | Error::EmptyScene(_) => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// The exception of a simulator error: invalid parameters and actions are `ValueError`, a
/// failure of the physics (non-finite state, explosion) a `RuntimeError`.
pub fn sim_error(e: dispick_sim::SimError) -> PyErr {
    use dispick_sim::SimError;
    match e {
        SimError::InvalidParameter(_) | SimError::InvalidObject { .. } => {
            PyValueError::new_err(e.to_string())
        }
        SimError::InvalidAction(_) => PyValueError::new_err(e.to_string()),
        _ => PyRuntimeError::new_err(e.to_string()),
    }
}
