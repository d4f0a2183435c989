//! `dispick.Simulation`: the rapier3d tabletop of dispick-sim for Python loops.

use crate::arrays::{config_table, f32_array, to_py};
use crate::errors::{sim_error, value_error};
use crate::picker::{Decision, Grasp, Push, frame_arrays};
use dispick::core::{Background, Decision as CoreDecision, GraspCandidate, PushPlan, Workspace};
use dispick_sim::{SimConfig, SimError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyInt, PyList, PyTuple};

/// A deterministic cluttered tabletop: a table, a heap of YCB-like objects dropped from a seed,
/// a top-down RGB-D camera (RealSense D435 at 640x480 by default) and a force-limited
/// parallel-jaw gripper that executes grasps and pushes given in the camera frame.
///
/// ``Simulation(config=None, objects=None)``: ``config`` is a dict or the path of a TOML file
/// with the tables of ``dispick_sim::SimConfig`` (``scene``, ``pile``, ``gripper``,
/// ``camera``); ``objects`` the number of objects per heap (an int) or the object kinds to draw
/// from (a list of names). The same ``new_heap(seed, index)`` and the same actions give the
/// same frames and outcomes.
#[pyclass(module = "dispick")]
pub struct Simulation {
    inner: dispick_sim::Simulation,
    /// The empty table's depth and the workspace of the last observation.
    last_background: Option<dispick::core::DepthImage>,
    last_workspace: Option<(u32, u32, u32, u32)>,
}

#[pymethods]
impl Simulation {
    #[new]
    #[pyo3(signature = (config = None, objects = None))]
    fn new(
        config: Option<&Bound<'_, PyAny>>,
        objects: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let mut cfg: SimConfig = match config_table(config)? {
            None => SimConfig::default(),
            Some((table, path)) => {
                let label = path
                    .map(|p| p.display().to_string())
                    .unwrap_or_else(|| "config".into());
                // Merge over the defaults so that a partial table keeps the other values.
                let mut base = toml::Value::try_from(SimConfig::default())
                    .map_err(|e| value_error(format!("{label}: {e}")))?;
                let user = toml::Value::Table(table);
                merge(&mut base, &user, "").map_err(|m| value_error(format!("{label}: {m}")))?;
                let cfg: SimConfig = base.try_into().map_err(|e: toml::de::Error| {
                    value_error(format!("{label}: {}", e.message()))
                })?;
                // A key serde skipped (a typo) is not in the configuration read back.
                let back = toml::Value::try_from(&cfg)
                    .map_err(|e| value_error(format!("{label}: {e}")))?;
                all_known(&user, &back, "").map_err(|m| value_error(format!("{label}: {m}")))?;
                cfg
            }
        };
        match objects {
            None => {}
            Some(o) if o.is_none() => {}
            Some(o) if o.is_instance_of::<PyInt>() => {
                let n: usize = o
                    .extract()
                    .map_err(|_| value_error("objects must be a non-negative count"))?;
                if n == 0 {
                    return Err(value_error("objects: a heap needs at least one object"));
                }
                cfg.pile.count_min = n;
                cfg.pile.count_max = n;
            }
            Some(o) => {
                let kinds: Vec<String> = o.extract().map_err(|_| {
                    value_error("objects must be a count (int) or a list of object kind names")
                })?;
                cfg.pile.kinds = Some(kinds);
            }
        }
        let inner = dispick_sim::Simulation::new(cfg).map_err(sim_error)?;
        Ok(Simulation {
            inner,
            last_background: None,
            last_workspace: None,
        })
    }

    /// The configuration as a dict (the tables ``scene``, ``pile``, ``gripper``, ``camera``).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, self.inner.config())
    }

    /// The names of the object kinds the simulator knows.
    #[staticmethod]
    fn object_kinds<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, dispick_sim::ycb_library().into_iter().map(|s| s.name))
    }

    /// Clear the table and drop heap ``index`` of a run with base seed ``seed``. Returns
    /// ``{"requested": n, "placed": [ids], "rejected": [names], "sim_seconds": s}``.
    fn new_heap<'py>(
        &mut self,
        py: Python<'py>,
        seed: u64,
        index: u64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let inner = &mut self.inner;
        let r = py
            .detach(|| inner.new_heap(seed, index))
            .map_err(sim_error)?;
        self.last_background = None;
        self.last_workspace = None;
        to_py(py, &r)
    }

    /// Let the heap come to rest and take an RGB-D frame: ``(color, depth, K)`` with ``color``
    /// uint8 H x W x 3, ``depth`` float32 H x W metres (NaN = no return) and ``K`` the 3x3
    /// intrinsic matrix. ``background()`` and ``workspace()`` then give the empty table's depth
    /// and the table's pixel rectangle of this frame.
    fn observe<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let inner = &mut self.inner;
        let frame = py.detach(|| inner.observe()).map_err(sim_error)?;
        self.last_background = match frame.background() {
            Background::Image(d) => Some(d.clone()),
            _ => None,
        };
        self.last_workspace = match frame.workspace() {
            Some(Workspace::Rect(r)) => Some((r.u0, r.v0, r.u1, r.v1)),
            _ => None,
        };
        frame_arrays(py, &frame)
    }

    /// The depth of the empty table (float32 H x W, metres) of the last ``observe()``, for
    /// ``Picker.decide(..., background=...)``; ``None`` before the first observation.
    fn background<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Option<Bound<'py, numpy::PyArray2<f32>>>> {
        self.last_background
            .as_ref()
            .map(|d| f32_array(py, d.width(), d.height(), d.data().to_vec()))
            .transpose()
    }

    /// The table's pixel rectangle ``(u0, v0, u1, v1)`` of the last ``observe()``, for
    /// ``Picker.decide(..., workspace=...)``; ``None`` before the first observation.
    fn workspace(&self) -> Option<(u32, u32, u32, u32)> {
        self.last_workspace
    }

    /// Objects left on the table.
    fn objects_left(&self) -> usize {
        self.inner.objects_left()
    }

    /// Execute a grasp: a ``Decision`` whose kind is ``"grasp"``, or a ``Grasp``. Returns the
    /// outcome dict (``success``, ``cause``, ``lifted``, ``lifted_names``, ``multi_pick``,
    /// ``lost``, ``final_opening_m``, ``sim_seconds``, ``robot_seconds``, ...). A grasp the
    /// gripper cannot execute (an opening beyond its stroke) is a failed attempt with cause
    /// ``"invalid"`` and a ``message``.
    fn grasp<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let c = grasp_of(action)?;
        let inner = &mut self.inner;
        let out = py.detach(|| {
            let out = inner.grasp(&c);
            inner.scene_mut().remove_lost();
            out
        });
        match out {
            Ok(o) => {
                let d = to_py(py, &o)?;
                d.set_item("cause", o.cause.name())?;
                Ok(d)
            }
            Err(SimError::InvalidAction(m)) => {
                let d = PyDict::new(py);
                d.set_item("success", false)?;
                d.set_item("cause", dispick_sim::GraspCause::Invalid.name())?;
                d.set_item("message", m)?;
                d.set_item("lifted", PyList::empty(py))?;
                Ok(d.into_any())
            }
            Err(e) => Err(sim_error(e)),
        }
    }

    /// Execute a push: a ``Decision`` whose kind is ``"push"``, or a ``Push``. Returns the
    /// outcome dict (``moved`` ids, ``displacements``, ``lost``, ``blocked``, ``success`` =
    /// something moved, ``sim_seconds``, ``robot_seconds``).
    fn push<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let p = push_of(action)?;
        let inner = &mut self.inner;
        let out = py
            .detach(|| {
                let out = inner.push(&p);
                inner.scene_mut().remove_lost();
                out
            })
            .map_err(sim_error)?;
        let d = to_py(py, &out)?;
        d.set_item("success", out.any_moved())?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!("Simulation(objects_left={})", self.inner.objects_left())
    }
}

fn grasp_of(action: &Bound<'_, PyAny>) -> PyResult<GraspCandidate> {
    if let Ok(g) = action.cast::<Grasp>() {
        return Ok(g.get().c.clone());
    }
    if let Ok(d) = action.cast::<Decision>() {
        return match &d.get().decision {
            CoreDecision::Grasp(c) => Ok(c.clone()),
            other => Err(value_error(format!(
                "grasp: the decision is {:?}, not a grasp",
                other.kind()
            ))),
        };
    }
    Err(value_error(
        "grasp: give a Decision of kind \"grasp\" or a Grasp",
    ))
}

fn push_of(action: &Bound<'_, PyAny>) -> PyResult<PushPlan> {
    if let Ok(p) = action.cast::<Push>() {
        return Ok(p.get().p.clone());
    }
    if let Ok(d) = action.cast::<Decision>() {
        return match &d.get().decision {
            CoreDecision::Push(p) => Ok(p.clone()),
            other => Err(value_error(format!(
                "push: the decision is {:?}, not a push",
                other.kind()
            ))),
        };
    }
    Err(value_error(
        "push: give a Decision of kind \"push\" or a Push",
    ))
}

/// Errors when a key of `user` is missing from `back` (the configuration read back).
fn all_known(user: &toml::Value, back: &toml::Value, at: &str) -> Result<(), String> {
    if let (toml::Value::Table(u), toml::Value::Table(b)) = (user, back) {
        for (k, uv) in u {
            let path = if at.is_empty() {
                k.clone()
            } else {
                format!("{at}.{k}")
            };
            match b.get(k) {
                Some(bv) => all_known(uv, bv, &path)?,
                None => return Err(format!("unknown parameter `{path}`")),
            }
        }
    }
    Ok(())
}

/// Overlays `user` onto `base` table by table; keys the defaults lack are errors.
fn merge(base: &mut toml::Value, user: &toml::Value, at: &str) -> Result<(), String> {
    match (base, user) {
        (toml::Value::Table(b), toml::Value::Table(u)) => {
            for (k, uv) in u {
                let path = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                match b.get_mut(k) {
                    Some(bv) => merge(bv, uv, &path)?,
                    // Optional fields (`None` by default) are absent from the defaults.
                    None if !at.is_empty() => {
                        b.insert(k.clone(), uv.clone());
                    }
                    None => return Err(format!("unknown table [{path}]")),
                }
            }
            Ok(())
        }
        (b, u) => {
            *b = u.clone();
            Ok(())
        }
    }
}
