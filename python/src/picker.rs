//! `dispick.Picker`, its `Decision`, `Grasp` and `Push`, `clutter_map` and `load_frame`.

use crate::arrays::{
    as_ndarray, color_array, color_image, config_table, depth_image, f32_array, intrinsics, is_str,
    joints, k_matrix, matrix4, to_py,
};
use crate::errors::{core_error, value_error};
use dispick::core::{
    Background, ClutterModel, Decision as CoreDecision, GraspCandidate, Outcome, PixelRect,
    PushPlan, RgbdFrame, Workspace,
};
use dispick::{CameraMount, RobotCell, Variant};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyInt, PyList, PyTuple};

fn variant_of(name: &str) -> PyResult<Variant> {
    Variant::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Variant::ALL.iter().map(|v| v.name()).collect();
        value_error(format!(
            "unknown variant {name:?} (one of {})",
            names.join(", ")
        ))
    })
}

/// What the last decision asked for, until its outcome is reported.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Pending {
    None,
    Grasp,
    Push,
}

/// The Disperse+Grasp decision maker (or one of the paper's other variants) on RGB-D frames.
///
/// ``Picker(variant="disperse-grasp", seed=0, config=None)``: ``variant`` is one of
/// ``baseline``, ``grasp-optim``, ``grasp-optim-adaptive``, ``disperse-grasp``,
/// ``disperse-grasp-plus``; ``config`` overrides its parameters with the ``[gdi]``,
/// ``[policy]``, ``[push]``, ``[singulate]`` and ``[kmodel]`` tables of ``dispick plan
/// --config`` (a dict of dicts, or the path of a TOML file). The same seed gives the same decisions.
#[pyclass(module = "dispick")]
pub struct Picker {
    inner: dispick::Picker,
    variant: Variant,
    seed: u64,
    pending: Pending,
}

#[pymethods]
impl Picker {
    #[new]
    #[pyo3(signature = (variant = "disperse-grasp", seed = 0, config = None))]
    fn new(variant: &str, seed: u64, config: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let v = variant_of(variant)?;
        let inner = match config_table(config)? {
            None => dispick::Picker::variant(v, seed).map_err(core_error)?,
            Some((table, path)) => {
                dispick::config::picker_from_table(v, seed, &table).map_err(|m| match path {
                    Some(p) => value_error(format!("{}: {m}", p.display())),
                    None => value_error(format!("config: {m}")),
                })?
            }
        };
        Ok(Picker {
            inner,
            variant: v,
            seed,
            pending: Pending::None,
        })
    }

    /// The variant's name.
    #[getter]
    fn variant(&self) -> &'static str {
        self.variant.name()
    }

    /// The base seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    /// Decide grasp, push or done on one RGB-D frame.
    ///
    /// ``color``: uint8 array H x W x 3 (RGB). ``depth``: float32 (or float64) array H x W in
    /// metres, NaN or 0 = missing. ``K``: 3x3 intrinsic matrix or a dict of fx, fy, cx, cy.
    /// ``background``: ``"plane"`` (RANSAC fit of the support), a distance in metres, or an
    /// H x W depth array of the empty workspace. ``workspace``: ``"auto"`` (detect the table or
    /// bin and plan inside), ``"none"`` (whole image) or ``(u0, v0, u1, v1)`` pixels, half-open.
    /// ``hand_eye``: ``None``, the path of a hand-eye JSON file, or a dict with
    /// ``camera_to_base`` or ``camera_to_flange`` (4x4, row-major, metres) and optionally
    /// ``robot`` (default ``"ur10"``), ``joints`` (six radians) and ``tcp_offset_m`` (0.2).
    ///
    /// Raises ``ValueError`` on bad input (``ImplausibleFrameError`` for frames no camera would
    /// give), ``RuntimeError`` when the algorithms fail on valid input. Releases the GIL while
    /// deciding.
    #[pyo3(
        signature = (color, depth, K, background = None, workspace = None, hand_eye = None),
        text_signature = "(self, color, depth, K, background='plane', workspace='auto', hand_eye=None)"
    )]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn decide(
        &mut self,
        py: Python<'_>,
        color: &Bound<'_, PyAny>,
        depth: &Bound<'_, PyAny>,
        K: &Bound<'_, PyAny>,
        background: Option<&Bound<'_, PyAny>>,
        workspace: Option<&Bound<'_, PyAny>>,
        hand_eye: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Decision> {
        let (frame, auto) = build_frame(color, depth, K, background, workspace)?;
        let cell = robot_cell(hand_eye)?;
        self.inner.set_robot(cell);
        self.inner
            .set_auto_workspace(if auto { Some(Default::default()) } else { None });
        let inner = &mut self.inner;
        let (decision, trace) = py
            .detach(|| inner.decide_traced(&frame))
            .map_err(core_error)?;
        self.pending = match decision {
            CoreDecision::Grasp(_) => Pending::Grasp,
            CoreDecision::Push(_) => Pending::Push,
            CoreDecision::Done => Pending::None,
        };
        // The document is serialised only when asked for (`to_dict()`, the getters).
        let doc = dispick::document::plan_struct(&decision, &trace, self.variant, &frame, 0.0);
        Ok(Decision { decision, doc })
    }

    /// Feed back what happened when the last decision was executed: ``True``/``False`` (the
    /// grasp held an object / the push moved one), or the outcome dict of
    /// ``Simulation.grasp``/``Simulation.push``. The rule uses it (failed grasps are not
    /// retried at the same place; pushes that move nothing end the heap).
    fn report(&mut self, outcome: &Bound<'_, PyAny>) -> PyResult<()> {
        let (success, lifted, blocked) = if let Ok(d) = outcome.cast::<PyDict>() {
            let success: bool = match d.get_item("success")? {
                Some(v) => v.extract()?,
                None => return Err(value_error("report: the outcome dict has no `success`")),
            };
            let lifted = match d.get_item("lifted")? {
                Some(v) => v.len()?,
                None => 1,
            };
            let blocked = match d.get_item("blocked")? {
                Some(v) => v.extract()?,
                None => false,
            };
            (success, lifted, blocked)
        } else {
            let success: bool = outcome
                .extract()
                .map_err(|_| value_error("report: give a bool or an outcome dict"))?;
            (success, 1, false)
        };
        let o = match self.pending {
            Pending::None => {
                return Err(value_error(
                    "report: no grasp or push was decided since the last report",
                ));
            }
            Pending::Grasp if success => Outcome::Grasped {
                objects: lifted.max(1),
            },
            Pending::Grasp => Outcome::GraspFailed,
            Pending::Push if blocked => Outcome::PushFailed,
            Pending::Push => Outcome::Pushed { moved: success },
        };
        dispick::core::Policy::report(&mut self.inner, &o);
        self.pending = Pending::None;
        Ok(())
    }

    /// Forget the outcomes reported so far (a new heap); the base seed stays.
    fn reset(&mut self) {
        self.inner.reset();
        self.pending = Pending::None;
    }

    fn __repr__(&self) -> String {
        format!(
            "Picker(variant={:?}, seed={})",
            self.variant.name(),
            self.seed
        )
    }
}

/// True when some pixel has depth (`DepthImage::stats` would also sort for the median).
fn has_valid(d: &dispick::core::DepthImage) -> bool {
    d.data().iter().any(|x| !x.is_nan())
}

/// The frame of `decide`'s arguments, and whether the workspace is to be detected.
fn build_frame(
    color: &Bound<'_, PyAny>,
    depth: &Bound<'_, PyAny>,
    k: &Bound<'_, PyAny>,
    background: Option<&Bound<'_, PyAny>>,
    workspace: Option<&Bound<'_, PyAny>>,
) -> PyResult<(RgbdFrame, bool)> {
    let rgb = color_image(color, "color")?;
    let d = depth_image(depth, "depth")?;
    let (w, h) = rgb.dimensions();
    if (d.width(), d.height()) != (w, h) {
        return Err(value_error(format!(
            "depth is {}x{} (W x H) but color is {w}x{h}",
            d.width(),
            d.height()
        )));
    }
    if !has_valid(&d) {
        return Err(value_error("depth has no valid pixel"));
    }
    let k = intrinsics(k, w, h)?;
    let bg = match background {
        None => Background::default(),
        Some(b) if b.is_none() => Background::default(),
        Some(b) if is_str(b) => {
            let s: String = b.extract()?;
            if s != "plane" {
                return Err(value_error(format!(
                    "background {s:?}: give \"plane\", a distance in metres or a depth array"
                )));
            }
            Background::default()
        }
        Some(b) if b.is_instance_of::<PyFloat>() || b.is_instance_of::<PyInt>() => {
            let z: f64 = b.extract()?;
            if !z.is_finite() || z <= 0.0 {
                return Err(value_error(format!(
                    "background {z} m must be a finite positive distance"
                )));
            }
            Background::Constant(z as f32)
        }
        Some(b) => {
            let img = depth_image(&as_ndarray(b)?, "background")?;
            if (img.width(), img.height()) != (w, h) {
                return Err(value_error(format!(
                    "background depth is {}x{} but color is {w}x{h}",
                    img.width(),
                    img.height()
                )));
            }
            if !has_valid(&img) {
                return Err(value_error("background depth has no valid pixel"));
            }
            Background::Image(img)
        }
    };
    let mut frame = RgbdFrame::new(rgb, d, k)
        .map_err(core_error)?
        .with_background(bg)
        .map_err(core_error)?;
    let auto = match workspace {
        None => true,
        Some(ws) if ws.is_none() => true,
        Some(ws) if is_str(ws) => match ws.extract::<String>()?.trim() {
            "auto" => true,
            "none" => false,
            s => {
                return Err(value_error(format!(
                    "workspace {s:?}: give \"auto\", \"none\" or (u0, v0, u1, v1)"
                )));
            }
        },
        Some(ws) => {
            let r: Vec<u32> = ws.extract().map_err(|_| {
                value_error("workspace must be \"auto\", \"none\" or four non-negative integers")
            })?;
            let [u0, v0, u1, v1] = r[..] else {
                return Err(value_error(format!(
                    "workspace needs four integers (u0, v0, u1, v1), got {}",
                    r.len()
                )));
            };
            let rect = PixelRect::new(u0, v0, u1, v1)
                .map_err(|e| value_error(format!("workspace: {e}")))?;
            if rect.u1 > w || rect.v1 > h {
                return Err(value_error(format!(
                    "workspace ({u0}, {v0}, {u1}, {v1}) reaches beyond the {w}x{h} frame"
                )));
            }
            frame = frame
                .with_workspace(Workspace::Rect(rect))
                .map_err(core_error)?;
            false
        }
    };
    Ok((frame, auto))
}

/// The robot cell of `decide(hand_eye=...)`.
fn robot_cell(hand_eye: Option<&Bound<'_, PyAny>>) -> PyResult<Option<RobotCell>> {
    let Some(he) = hand_eye else { return Ok(None) };
    if he.is_none() {
        return Ok(None);
    }
    let (mount, robot, q, tcp) = if let Ok(d) = he.cast::<PyDict>() {
        let known = [
            "camera_to_base",
            "camera_to_flange",
            "robot",
            "joints",
            "tcp_offset_m",
        ];
        for k in d.keys() {
            let k: String = k.extract()?;
            if !known.contains(&k.as_str()) {
                return Err(value_error(format!(
                    "hand_eye: unknown key {k:?} (one of {})",
                    known.join(", ")
                )));
            }
        }
        let mut json = serde_json::Map::new();
        for key in ["camera_to_base", "camera_to_flange"] {
            if let Some(m) = d.get_item(key)? {
                let rows = matrix4(&m, &format!("hand_eye[{key:?}]"))?;
                json.insert(
                    key.into(),
                    serde_json::to_value(rows).map_err(|e| value_error(e.to_string()))?,
                );
            }
        }
        let mount = CameraMount::from_json(&serde_json::Value::Object(json).to_string())
            .map_err(|e| value_error(format!("hand_eye: {e}")))?;
        let robot: String = match d.get_item("robot")? {
            Some(r) => r
                .extract()
                .map_err(|_| value_error("hand_eye[\"robot\"] must be a str"))?,
            None => "ur10".into(),
        };
        let q = match d.get_item("joints")? {
            Some(j) => Some(joints(&j, "hand_eye[\"joints\"]")?),
            None => None,
        };
        let tcp: f64 = match d.get_item("tcp_offset_m")? {
            Some(t) => t
                .extract()
                .map_err(|_| value_error("hand_eye[\"tcp_offset_m\"] must be a number"))?,
            None => 0.2,
        };
        (mount, robot, q, tcp)
    } else {
        let path: std::path::PathBuf = he.extract().map_err(|_| {
            value_error("hand_eye must be None, a dict or the path of a hand-eye JSON file")
        })?;
        let text = dispick::core::read_text_capped(&path, "hand-eye file").map_err(core_error)?;
        let mount = CameraMount::from_json(&text)
            .map_err(|e| value_error(format!("{}: {e}", path.display())))?;
        (mount, "ur10".to_string(), None, 0.2)
    };
    let model = dispick::robot::ur_model(&robot).ok_or_else(|| {
        value_error(format!(
            "hand_eye: unknown arm {robot:?} (one of ur3, ur5, ur10, ur3e, ur5e, ur10e, ur16e)"
        ))
    })?;
    let q = match (q, mount) {
        (Some(q), _) => q,
        (None, CameraMount::ToBase(_)) => dispick::robot::DEFAULT_JOINTS,
        (None, CameraMount::ToFlange(_)) => {
            return Err(value_error(
                "hand_eye: an eye-in-hand camera (`camera_to_flange`) needs the current `joints`",
            ));
        }
    };
    RobotCell::new(&robot.to_ascii_lowercase(), model, tcp, mount, q)
        .map(Some)
        .map_err(|e| value_error(format!("hand_eye: {e}")))
}

/// One decision: ``kind`` is ``"grasp"``, ``"push"`` or ``"done"``; ``to_dict()`` is the
/// document ``dispick plan --json`` prints for the same frame and seed (``load_ms`` is 0: no
/// file was read).
#[pyclass(module = "dispick", frozen)]
pub struct Decision {
    pub(crate) decision: CoreDecision,
    doc: dispick::document::PlanDocument,
}

#[pymethods]
impl Decision {
    /// ``"grasp"``, ``"push"`` or ``"done"``.
    #[getter]
    fn kind(&self) -> &'static str {
        self.decision.kind()
    }

    /// Why the rule chose it (for example ``"low_global_clutter"``).
    #[getter]
    fn reason<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.doc.reason)
    }

    /// The chosen grasp (``None`` unless ``kind == "grasp"``).
    #[getter]
    fn grasp(&self) -> Option<Grasp> {
        match &self.decision {
            CoreDecision::Grasp(c) => Some(Grasp { c: c.clone() }),
            _ => None,
        }
    }

    /// The push (``None`` unless ``kind == "push"``).
    #[getter]
    fn push(&self) -> Option<Push> {
        match &self.decision {
            CoreDecision::Push(p) => Some(Push { p: p.clone() }),
            _ => None,
        }
    }

    /// ``{"global": float | None, "local": [float, ...]}``: the workspace's clutter score and
    /// the local scores of the top candidates.
    #[getter]
    fn clutter<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.doc.clutter)
    }

    /// Stage timings in milliseconds: ``workspace``, ``clutter``, ``grasp``, ``push``, ``total``.
    #[getter]
    fn timing_ms<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.doc.timing_ms)
    }

    /// The ranked grasp candidates, as dicts.
    #[getter]
    fn candidates<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.doc.candidates)
    }

    /// The robot side (with ``hand_eye``): TCP pose, joints, ``reachable``, ``motion_s``; else
    /// ``None``.
    #[getter]
    fn robot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.doc.robot)
    }

    /// Non-fatal findings about the frame or the decision.
    #[getter]
    fn warnings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.doc.warnings)
    }

    /// The whole decision document: the keys, in the same order, and the values of
    /// ``dispick plan --json``.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&self.doc)
            .map_err(|e| value_error(format!("cannot encode the decision: {e}")))?;
        py.import("json")?.getattr("loads")?.call1((text,))
    }

    fn __repr__(&self) -> String {
        format!(
            "Decision(kind={:?}, reason={})",
            self.decision.kind(),
            serde_json::to_string(&self.doc.reason).unwrap_or_default()
        )
    }
}

fn px(p: dispick::core::Pixel) -> (f64, f64) {
    (p.u, p.v)
}

fn pt(p: &dispick::core::Point3<f64>) -> (f64, f64, f64) {
    (p.x, p.y, p.z)
}

/// A top-down parallel-jaw grasp in the image and the camera frame.
#[pyclass(module = "dispick", frozen)]
pub struct Grasp {
    pub(crate) c: GraspCandidate,
}

#[pymethods]
impl Grasp {
    /// Rectangle centre ``(u, v)``, pixels.
    #[getter]
    fn center_px(&self) -> (f64, f64) {
        px(self.c.center)
    }
    /// Closing-axis direction from +u toward +v, radians.
    #[getter]
    fn angle_rad(&self) -> f64 {
        self.c.angle_rad
    }
    /// Gripper opening in the image, pixels.
    #[getter]
    fn opening_px(&self) -> f64 {
        self.c.opening_px
    }
    /// Gripper opening, metres.
    #[getter]
    fn opening_m(&self) -> f64 {
        self.c.opening_m
    }
    /// Finger plate width in the image, pixels.
    #[getter]
    fn width_px(&self) -> f64 {
        self.c.width_px
    }
    /// Camera-z of the grasped surface, metres.
    #[getter]
    fn depth_m(&self) -> f64 {
        self.c.depth_m
    }
    /// Grasp point in the camera frame ``(x, y, z)``, metres.
    #[getter]
    fn point_camera_m(&self) -> (f64, f64, f64) {
        pt(&self.c.point_camera_m)
    }
    /// Grasp Decide Index, percent.
    #[getter]
    fn gdi(&self) -> f64 {
        self.c.gdi
    }
    /// GDI+, percent.
    #[getter]
    fn gdi_plus(&self) -> f64 {
        self.c.gdi_plus
    }
    /// Ranking score.
    #[getter]
    fn score(&self) -> f64 {
        self.c.score
    }
    /// The k-means cluster the candidate came from.
    #[getter]
    fn cluster(&self) -> usize {
        self.c.cluster
    }
    /// How far below the surface the fingertips close, metres, when the planner chose it
    /// (``None``: the executor's default).
    #[getter]
    fn grasp_depth_m(&self) -> Option<f64> {
        self.c.grasp_depth_m
    }
    /// Share of the surface between the plates that lies on a second depth-connected segment
    /// (another object the plates would close on too), when the planner measured it.
    #[getter]
    fn second_object_share(&self) -> Option<f64> {
        self.c.second_object_share
    }
    /// Whether the plates meet steep sides around one surface (the fitted screen's side
    /// tests), when the planner tested it.
    #[getter]
    fn fits_sides(&self) -> Option<bool> {
        self.c.fits_sides
    }
    /// The grasp as ``dispick plan --json`` prints it.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &dispick::document::CandidateJson::from(&self.c))
    }
    fn __repr__(&self) -> String {
        format!(
            "Grasp(center_px=({:.1}, {:.1}), angle_rad={:.3}, opening_m={:.4}, score={:.2})",
            self.c.center.u, self.c.center.v, self.c.angle_rad, self.c.opening_m, self.c.score
        )
    }
}

/// A push from a cluttered point toward the freest point of the workspace.
#[pyclass(module = "dispick", frozen)]
pub struct Push {
    pub(crate) p: PushPlan,
}

#[pymethods]
impl Push {
    /// Push start (the fingers go down here), pixels.
    #[getter]
    fn start_px(&self) -> (f64, f64) {
        px(self.p.start)
    }
    /// Push end, pixels.
    #[getter]
    fn end_px(&self) -> (f64, f64) {
        px(self.p.end)
    }
    /// Freest point of the workspace, pixels.
    #[getter]
    fn freest_px(&self) -> (f64, f64) {
        px(self.p.freest)
    }
    /// The cluttered point pushed from, pixels.
    #[getter(from_px)]
    fn pushed_from_px(&self) -> (f64, f64) {
        px(self.p.from)
    }
    /// Push start in the camera frame at push height, metres.
    #[getter]
    fn start_camera_m(&self) -> (f64, f64, f64) {
        pt(&self.p.start_camera_m)
    }
    /// Push end in the camera frame at push height, metres.
    #[getter]
    fn end_camera_m(&self) -> (f64, f64, f64) {
        pt(&self.p.end_camera_m)
    }
    /// False when no gap behind the object was found (the start is a fallback).
    #[getter]
    fn safe(&self) -> bool {
        self.p.safe
    }
    /// Fingertip height above the support, metres.
    #[getter]
    fn push_height_m(&self) -> f64 {
        self.p.push_height_m
    }
    /// Push length, metres.
    #[getter]
    fn length_m(&self) -> f64 {
        self.p.length_m
    }
    /// The push as ``dispick plan --json`` prints it.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &dispick::document::PushJson::from(&self.p))
    }
    fn __repr__(&self) -> String {
        format!(
            "Push(start_px=({:.1}, {:.1}), end_px=({:.1}, {:.1}), length_m={:.3})",
            self.p.start.u, self.p.start.v, self.p.end.u, self.p.end.v, self.p.length_m
        )
    }
}

/// ``clutter_map(color) -> (scalar, map)``: the Feature Congestion clutter of a uint8 H x W x 3
/// RGB image (visual-clutter 1.0.7's ``getClutter_FC``): the mean score and the per-pixel map
/// as a float32 H x W array. Releases the GIL while computing.
#[pyfunction]
pub fn clutter_map<'py>(
    py: Python<'py>,
    color: &Bound<'py, PyAny>,
) -> PyResult<(f64, Bound<'py, numpy::PyArray2<f32>>)> {
    let rgb = color_image(color, "color")?;
    let map = py
        .detach(|| {
            let fc = dispick::clutter::FeatureCongestion::new(Default::default())
                .map_err(dispick::core::Error::component)?;
            ClutterModel::clutter_map(&fc, &rgb)
        })
        .map_err(core_error)?;
    let scalar = map.global();
    let arr = f32_array(py, map.width(), map.height(), map.data().to_vec())?;
    Ok((scalar, arr))
}

/// ``load_frame(folder, depth_scale=None) -> (color, depth, K)``: a saved frame as
/// ``dispick plan DIR`` reads it (``color.png``/``color.jpg``, ``depth.npy`` or a 16-bit
/// ``depth.png``, ``camera.json``; ``depth_scale`` in metres per stored unit overrides
/// camera.json's). ``depth`` is float32 metres with NaN for missing pixels, ``K`` the 3x3
/// intrinsic matrix.
#[pyfunction]
#[pyo3(signature = (folder, depth_scale = None))]
pub fn load_frame<'py>(
    py: Python<'py>,
    folder: std::path::PathBuf,
    depth_scale: Option<f64>,
) -> PyResult<Bound<'py, PyTuple>> {
    let frame = py
        .detach(|| RgbdFrame::load_dir_with_depth_scale(&folder, depth_scale))
        .map_err(core_error)?;
    frame_arrays(py, &frame)
}

/// `(color, depth, K)` arrays of a frame.
pub fn frame_arrays<'py>(py: Python<'py>, frame: &RgbdFrame) -> PyResult<Bound<'py, PyTuple>> {
    let color = color_array(py, frame.rgb().clone())?;
    let d = frame.depth();
    let depth = f32_array(py, d.width(), d.height(), d.data().to_vec())?;
    let k = k_matrix(py, frame.intrinsics());
    PyTuple::new(py, [color.into_any(), depth.into_any(), k.into_any()])
}

/// The variant names.
#[pyfunction]
pub fn variants<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
    PyList::new(py, Variant::ALL.iter().map(|v| v.name()))
}
