//! `dispick.robot`: forward and inverse kinematics of the UR arms.

use crate::arrays::{joints, matrix4, matrix4_array};
use crate::errors::value_error;
use dispick::robot_kinematics::UrKinematics;
use nalgebra::Isometry3;
use pyo3::prelude::*;
use pyo3::types::PyList;

const MODELS: [&str; 7] = ["ur3", "ur5", "ur10", "ur3e", "ur5e", "ur10e", "ur16e"];

fn kinematics(model: &str, tcp_offset_m: f64) -> PyResult<UrKinematics> {
    let m = dispick::robot::ur_model(model).ok_or_else(|| {
        value_error(format!(
            "unknown arm {model:?} (one of {})",
            MODELS.join(", ")
        ))
    })?;
    if !tcp_offset_m.is_finite() || tcp_offset_m < 0.0 {
        return Err(value_error(format!(
            "tcp_offset_m = {tcp_offset_m} must be finite and non-negative"
        )));
    }
    UrKinematics::new(m)
        .and_then(|k| k.with_tcp(Isometry3::translation(0.0, 0.0, tcp_offset_m)))
        .map_err(|e| value_error(e.to_string()))
}

/// The arm names: ``ur3``, ``ur5``, ``ur10``, ``ur3e``, ``ur5e``, ``ur10e``, ``ur16e``.
#[pyfunction]
fn models<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
    PyList::new(py, MODELS)
}

/// ``forward(model, joints, tcp_offset_m=0.0) -> 4x4``: the TCP pose in the base frame
/// (row-major homogeneous transform, metres) for six joint angles in radians; the TCP sits
/// ``tcp_offset_m`` along the flange z axis (0: the flange itself).
#[pyfunction]
#[pyo3(signature = (model, joints, tcp_offset_m = 0.0))]
fn forward<'py>(
    py: Python<'py>,
    model: &str,
    joints: &Bound<'py, PyAny>,
    tcp_offset_m: f64,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let k = kinematics(model, tcp_offset_m)?;
    let q = crate::arrays::joints(joints, "joints")?;
    let pose = k.fk_tcp(&q).map_err(|e| value_error(e.to_string()))?;
    Ok(matrix4_array(py, &dispick::robot::isometry_rows(&pose)))
}

/// ``inverse(model, pose, tcp_offset_m=0.0, current=None) -> list of joint tuples``: every
/// analytic solution (up to 8, within the joint limits, away from singularities) that puts the
/// TCP at ``pose`` (4x4, base frame, metres); with ``current`` (six radians) the solutions are
/// sorted by their distance to it, the closest first, each angle in the 2π-representative
/// nearest the current one. Raises ``ValueError`` when the pose is unreachable.
#[pyfunction]
#[pyo3(signature = (model, pose, tcp_offset_m = 0.0, current = None))]
fn inverse(
    model: &str,
    pose: &Bound<'_, PyAny>,
    tcp_offset_m: f64,
    current: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<[f64; 6]>> {
    let k = kinematics(model, tcp_offset_m)?;
    let rows = matrix4(pose, "pose")?;
    let iso =
        dispick::robot::isometry_from_rows(&rows).map_err(|e| value_error(format!("pose: {e}")))?;
    let sols = k.ik_tcp(&iso).map_err(|e| value_error(e.to_string()))?;
    match current {
        None => Ok(sols.iter().copied().collect()),
        Some(c) => {
            let q0 = joints(c, "current")?;
            let near = sols.near_all(&q0).map_err(|e| value_error(e.to_string()))?;
            let mut v: Vec<[f64; 6]> = near.iter().copied().collect();
            let dist =
                |q: &[f64; 6]| -> f64 { q.iter().zip(&q0).map(|(a, b)| (a - b) * (a - b)).sum() };
            v.sort_by(|a, b| dist(a).total_cmp(&dist(b)));
            Ok(v)
        }
    }
}

/// The `robot` submodule.
pub fn module<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyModule>> {
    let m = PyModule::new(py, "robot")?;
    m.add(
        "__doc__",
        "Forward and inverse kinematics of the Universal Robots arms (DH parameters of the \
         manufacturer).",
    )?;
    m.add_function(wrap_pyfunction!(models, &m)?)?;
    m.add_function(wrap_pyfunction!(forward, &m)?)?;
    m.add_function(wrap_pyfunction!(inverse, &m)?)?;
    Ok(m)
}
