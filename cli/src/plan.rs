//! `dispick plan`: one grasp-or-push decision on an RGB-D frame, as a JSON document and an
//! optional overlay picture.

use crate::errors::{CliError, CliResult};
use crate::output;
use dispick::core::{
    Background, CameraIntrinsics, Decision, DepthImage, DepthUnits, GraspCandidate, PixelRect,
    PushPlan, RgbImage, RgbdFrame, Workspace,
};
use dispick::grasp::{GdiParams, GdiPlanner, KPolicy};
use dispick::push::{FreestPointPush, PushParams};
use dispick::{DecisionTrace, Picker, PolicyParams, Variant};
use serde::Serialize;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `dispick plan`.
#[derive(clap::Args, Debug, Clone)]
#[command(
    about = "Decide grasp, push or done on one RGB-D frame and print the decision as JSON",
    long_about = "Decide grasp, push or done on one RGB-D frame and print the decision as JSON.\n\n\
        Give either a folder laid out like ../shared/data/rgbd/<scene>/ (camera.json, color.png or \
        color.jpg, depth.npy or depth.png) or --color, --depth and --camera.\n\n\
        Exit codes: 0 success, 2 bad input (the message names the file), 1 the algorithms failed \
        on valid input."
)]
pub struct PlanArgs {
    /// Folder holding camera.json, color.png|color.jpg and depth.npy|depth.png.
    #[arg(value_name = "DIR", conflicts_with_all = ["color", "depth", "camera"])]
    pub dir: Option<PathBuf>,
    /// Colour image (PNG or JPEG).
    #[arg(long, value_name = "C.png", required_unless_present = "dir")]
    pub color: Option<PathBuf>,
    /// Depth: a float .npy in metres, or a 16-bit .png (needs --depth-scale).
    #[arg(long, value_name = "D.npy|D.png", required_unless_present = "dir")]
    pub depth: Option<PathBuf>,
    /// Metres per stored depth unit, for .npy and .png alike (0.001 for millimetres); overrides
    /// camera.json's `depth_scale`/`depth_units`; a float .npy defaults to metres, a PNG needs a
    /// scale from here or camera.json. Must be finite and positive.
    #[arg(long, value_name = "M_PER_UNIT")]
    pub depth_scale: Option<f64>,
    /// camera.json with fx, fy, cx, cy, width, height.
    #[arg(long, value_name = "camera.json", required_unless_present = "dir")]
    pub camera: Option<PathBuf>,
    /// Support surface: `plane` (RANSAC fit), an empty-workspace depth FILE.npy, or a distance in
    /// metres.
    #[arg(long, value_name = "plane|FILE.npy|METRES", default_value = "plane")]
    pub background: String,
    /// Workspace: `auto` detects the support's visible extent and the walls of a bin or tray
    /// around it and plans inside, a wall margin away from them; `none` is the whole image;
    /// `u0,v0,u1,v1` a pixel rectangle (half-open).
    #[arg(long, value_name = "auto|none|u0,v0,u1,v1", default_value = "auto")]
    pub workspace: String,
    /// Policy variant.
    #[arg(long, default_value = "disperse-grasp", value_parser = parse_variant)]
    pub variant: Variant,
    /// TOML file with optional [gdi], [policy] and [push] tables overriding the variant's
    /// parameters.
    #[arg(long, value_name = "params.toml")]
    pub config: Option<PathBuf>,
    /// Base seed of every random choice.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Also write the JSON document to this file.
    #[arg(long, value_name = "OUT.json")]
    pub json: Option<PathBuf>,
    /// Write an overlay picture (clutter heat map, candidates, push) to this PNG.
    #[arg(long, value_name = "OUT.png")]
    pub overlay: Option<PathBuf>,
    /// Rectangles drawn on the overlay (best first).
    #[arg(long, default_value_t = 10)]
    pub overlay_candidates: usize,
    /// Hand-eye calibration: JSON with `camera_to_base` (eye-to-hand) or `camera_to_flange`
    /// (eye-in-hand), a row-major 4x4 rigid transform in metres. Adds the `robot` object (TCP pose
    /// in the base frame, closest IK solution, reachability, motion time) to the document.
    #[arg(long, value_name = "HE.json")]
    pub hand_eye: Option<PathBuf>,
    /// The arm (with --hand-eye): ur3, ur5, ur10, ur3e, ur5e, ur10e or ur16e.
    #[arg(long, default_value = "ur10", requires = "hand_eye")]
    pub robot: String,
    /// Current joint angles q0,...,q5 in radians (with --hand-eye; required for eye-in-hand,
    /// default π,−π/2,π/2,−π/2,−π/2,0 for eye-to-hand).
    #[arg(
        long,
        value_name = "q0,...,q5",
        requires = "hand_eye",
        allow_hyphen_values = true
    )]
    pub joints: Option<String>,
    /// Fill depth holes on the colour side: the clutter map sees, where depth is missing, the
    /// colour of the nearest pixel with depth (for sensors that leave the colour black there).
    /// Grasps and pushes always treat missing depth as unknown.
    #[arg(long)]
    pub fill_holes: bool,
    /// Decide N times on the frame (a fresh copy each time, the same seed) and report in
    /// `timing_ms` the median of runs 2..N per stage (the steady state) and `first_call`, the
    /// first run's total.
    #[arg(long, default_value_t = 1, value_name = "N",
          value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub repeat: u32,
    /// TCP (fingertip centre) offset along the flange z axis, metres (with --hand-eye).
    #[arg(long, default_value_t = 0.2, requires = "hand_eye")]
    pub tcp_offset: f64,
}

/// Parses `q0,...,q5` (radians).
pub fn parse_joints(s: &str) -> CliResult<[f64; 6]> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 6 {
        return Err(CliError::option(
            "--joints",
            format!("{s:?} is not six comma-separated angles in radians"),
        ));
    }
    let mut q = [0.0; 6];
    for (i, p) in parts.iter().enumerate() {
        q[i] = p
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| CliError::option("--joints", format!("{p:?} is not a finite angle")))?;
    }
    Ok(q)
}

/// Builds the robot cell of `--hand-eye`, `--robot`, `--joints` and `--tcp-offset`.
pub fn robot_cell(args: &PlanArgs) -> CliResult<Option<dispick::RobotCell>> {
    let Some(path) = &args.hand_eye else {
        return Ok(None);
    };
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::file(path, crate::errors::io_message(&e)))?;
    let mount = dispick::CameraMount::from_json(&text).map_err(|e| CliError::file(path, e))?;
    let model = dispick::robot::ur_model(&args.robot).ok_or_else(|| {
        CliError::option(
            "--robot",
            format!(
                "unknown arm {:?} (one of ur3, ur5, ur10, ur3e, ur5e, ur10e, ur16e)",
                args.robot
            ),
        )
    })?;
    let joints = match (&args.joints, mount) {
        (Some(j), _) => parse_joints(j)?,
        (None, dispick::CameraMount::ToBase(_)) => dispick::robot::DEFAULT_JOINTS,
        (None, dispick::CameraMount::ToFlange(_)) => {
            return Err(CliError::option(
                "--joints",
                "an eye-in-hand camera (`camera_to_flange`) needs the current joints",
            ));
        }
    };
    dispick::RobotCell::new(
        &args.robot.to_ascii_lowercase(),
        model,
        args.tcp_offset,
        mount,
        joints,
    )
    .map(Some)
    .map_err(|e| CliError::option("--tcp-offset", e))
}

fn parse_variant(s: &str) -> Result<Variant, String> {
    Variant::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = Variant::ALL.iter().map(|v| v.name()).collect();
        format!("unknown variant {s:?} (one of {})", names.join(", "))
    })
}

/// A loaded frame and where it came from.
#[derive(Debug)]
pub struct LoadedFrame {
    /// The frame with its background and workspace.
    pub frame: RgbdFrame,
    /// The folder or the colour file, for messages.
    pub label: String,
    /// Time spent reading and checking the files, milliseconds.
    pub load_ms: f64,
    /// True when the workspace is to be detected (`--workspace auto`).
    pub auto_workspace: bool,
}

/// Loads a depth file (`.npy` or 16-bit `.png`) under the one depth-scale rule of
/// [`dispick::core::DepthUnits`]: stored value x scale = metres, the scale being `--depth-scale`,
/// else camera.json's `depth_scale` / `depth_units`, else metres for a float `.npy` (a PNG then
/// needs one). `units` are camera.json's fields.
pub fn load_depth(
    path: &Path,
    explicit_scale: Option<f64>,
    camera: &Path,
    units: &DepthUnits,
) -> CliResult<DepthImage> {
    if !path.exists() {
        return Err(CliError::file(path, "no such file"));
    }
    let scale = units
        .scale(explicit_scale)
        .map_err(|m| CliError::option("--depth-scale", m))?;
    DepthImage::load(path, scale).map_err(|e| match e {
        dispick::core::Error::Format { path: p, message } if message.contains("has no unit") => {
            CliError::file(
                p,
                format!(
                    "{message} (--depth-scale, or `depth_scale` in {})",
                    camera.display()
                ),
            )
        }
        other => CliError::from_core(path, other),
    })
}

fn check_size(
    path: &Path,
    what: &str,
    got: (u32, u32),
    camera: &Path,
    k: &CameraIntrinsics,
) -> CliResult<()> {
    if got != (k.width, k.height) {
        return Err(CliError::file(
            path,
            format!(
                "{what} is {}x{} but {} says {}x{}",
                got.0,
                got.1,
                camera.display(),
                k.width,
                k.height
            ),
        ));
    }
    Ok(())
}

/// Parses `u0,v0,u1,v1` and checks it against a `width` x `height` frame.
pub fn parse_workspace(s: &str, width: u32, height: u32) -> CliResult<PixelRect> {
    let opt = "--workspace";
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 4 {
        return Err(CliError::option(
            opt,
            format!("{s:?} is neither `auto`, `none` nor u0,v0,u1,v1 (four integers)"),
        ));
    }
    let mut n = [0u32; 4];
    for (i, p) in parts.iter().enumerate() {
        n[i] = p.parse().map_err(|_| {
            CliError::option(opt, format!("{p:?} is not a non-negative integer pixel"))
        })?;
    }
    let r = PixelRect::new(n[0], n[1], n[2], n[3]).map_err(|e| CliError::option(opt, e))?;
    if r.u1 > width || r.v1 > height {
        return Err(CliError::option(
            opt,
            format!("rectangle {s} reaches beyond the {width}x{height} frame"),
        ));
    }
    Ok(r)
}

fn parse_background(
    s: &str,
    k: &CameraIntrinsics,
    scale: Option<f64>,
    camera: &Path,
    units: &DepthUnits,
) -> CliResult<Background> {
    if s == "plane" {
        return Ok(Background::default());
    }
    if let Ok(z) = s.parse::<f32>() {
        if !z.is_finite() || z <= 0.0 {
            return Err(CliError::option(
                "--background",
                format!("{s} m must be a finite positive distance"),
            ));
        }
        return Ok(Background::Constant(z));
    }
    let path = Path::new(s);
    if !path.exists() {
        return Err(CliError::option(
            "--background",
            format!("{s:?} is neither `plane`, a distance in metres, nor an existing depth file"),
        ));
    }
    let d = load_depth(path, scale, camera, units)?;
    check_size(path, "background depth", (d.width(), d.height()), camera, k)?;
    if d.stats().is_none() {
        return Err(CliError::file(path, "background depth has no valid pixel"));
    }
    Ok(Background::Image(d))
}

/// Reads and checks the frame named by `args` (folder or explicit files).
pub fn load_frame(args: &PlanArgs) -> CliResult<LoadedFrame> {
    let t0 = Instant::now();
    let (color, depth, camera, label) = match &args.dir {
        Some(dir) => {
            if !dir.is_dir() {
                return Err(CliError::file(dir, "no such folder"));
            }
            let color = ["color.png", "color.jpg", "color.jpeg"]
                .iter()
                .map(|n| dir.join(n))
                .find(|p| p.exists())
                .ok_or_else(|| CliError::file(dir, "no color.png or color.jpg in the folder"))?;
            let depth = ["depth.npy", "depth.png"]
                .iter()
                .map(|n| dir.join(n))
                .find(|p| p.exists())
                .ok_or_else(|| CliError::file(dir, "no depth.npy or depth.png in the folder"))?;
            (
                color,
                depth,
                dir.join("camera.json"),
                dir.display().to_string(),
            )
        }
        None => {
            let need = |p: &Option<PathBuf>, o: &str| {
                p.clone()
                    .ok_or_else(|| CliError::option(o, "required without a folder argument"))
            };
            let color = need(&args.color, "--color")?;
            (
                color.clone(),
                need(&args.depth, "--depth")?,
                need(&args.camera, "--camera")?,
                color.display().to_string(),
            )
        }
    };
    if !camera.exists() {
        return Err(CliError::file(&camera, "no such file"));
    }
    let text = dispick::core::read_text_capped(&camera, "camera.json")
        .map_err(|e| CliError::from_core(&camera, e))?;
    let k = CameraIntrinsics::from_json_str_at(&text, &camera)
        .map_err(|e| CliError::from_core(&camera, e))?;
    let units =
        DepthUnits::from_json_str(&text, &camera).map_err(|e| CliError::from_core(&camera, e))?;
    // The colour header is checked against camera.json before the pixels are decoded.
    let rgb: RgbImage = dispick::core::load_rgb_sized(&color, Some((k.width, k.height)))
        .map_err(|e| CliError::from_core(&color, e))?;
    let d = load_depth(&depth, args.depth_scale, &camera, &units)?;
    check_size(&depth, "depth image", (d.width(), d.height()), &camera, &k)?;
    if d.stats().is_none() {
        return Err(CliError::file(&depth, "depth image has no valid pixel"));
    }
    let background = parse_background(&args.background, &k, args.depth_scale, &camera, &units)?;
    let mut frame = RgbdFrame::new(rgb, d, k)
        .map_err(|e| CliError::file(&color, e))?
        .with_background(background)
        .map_err(|e| CliError::option("--background", e))?;
    let ws = args.workspace.trim();
    let auto_workspace = ws == "auto";
    if !auto_workspace && ws != "none" {
        let r = parse_workspace(ws, frame.width(), frame.height())?;
        frame = frame
            .with_workspace(Workspace::Rect(r))
            .map_err(|e| CliError::option("--workspace", e))?;
    }
    Ok(LoadedFrame {
        frame,
        label,
        load_ms: t0.elapsed().as_secs_f64() * 1e3,
        auto_workspace,
    })
}

/// The parameters a variant starts from: the same as [`Picker::variant`] (the test
/// `background_file_and_config_overrides` checks that an empty params.toml changes nothing).
pub fn variant_params(v: Variant) -> (GdiParams, PolicyParams, PushParams) {
    let gdi = match v {
        Variant::Baseline => GdiParams::baseline(),
        Variant::GraspOptim => GdiParams {
            k_policy: KPolicy::Fixed(10),
            ..dispick::grasp_optim_params()
        },
        Variant::GraspOptimAdaptive | Variant::DisperseGrasp | Variant::DisperseGraspPlus => {
            dispick::grasp_optim_params()
        }
    };
    let policy = match v {
        Variant::DisperseGrasp => PolicyParams::default(),
        Variant::DisperseGraspPlus => PolicyParams::improved(),
        _ => PolicyParams::grasp_only(),
    };
    (gdi, policy, PushParams::default())
}

/// Overlays `user` onto `base` (both TOML values of the same parameter struct). Tables are merged
/// key by key; a key the defaults do not have is an error, except for an enum written as a
/// one-key table (`lct = { pixels = 18 }`), which replaces the default wholesale.
fn merge(base: &mut toml::Value, user: &toml::Value, at: &str) -> Result<(), String> {
    match (base, user) {
        (toml::Value::Table(b), toml::Value::Table(u)) => {
            let all_known = u.keys().all(|k| b.contains_key(k));
            if !all_known && b.len() == 1 && u.len() == 1 {
                b.clear();
                b.extend(u.clone());
                return Ok(());
            }
            for (k, uv) in u {
                let path = format!("{at}.{k}");
                match b.get_mut(k) {
                    Some(bv) => merge(bv, uv, &path)?,
                    None => return Err(format!("unknown parameter `{path}`")),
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

fn override_params<T>(defaults: &T, user: Option<&toml::Value>, table: &str) -> Result<T, String>
where
    T: serde::Serialize + serde::de::DeserializeOwned,
{
    let mut base = toml::Value::try_from(defaults).map_err(|e| format!("[{table}]: {e}"))?;
    if let Some(u) = user {
        if !u.is_table() {
            return Err(format!("`{table}` must be a table"));
        }
        merge(&mut base, u, table)?;
    }
    base.try_into()
        .map_err(|e| format!("[{table}]: {}", e.to_string().trim()))
}

/// Builds the picker of `variant`, with the overrides of a `params.toml` when given.
pub fn build_picker(variant: Variant, seed: u64, config: Option<&Path>) -> CliResult<Picker> {
    let Some(path) = config else {
        return Picker::variant(variant, seed).map_err(|e| CliError::option("--variant", e));
    };
    let text = dispick::core::read_text_capped(path, "parameter file")
        .map_err(|e| CliError::from_core(path, e))?;
    build_picker_from_str(variant, seed, &text, path)
}

/// Builds the picker of `variant` with the overrides of `params.toml` text (`path` names it in
/// errors): unknown tables and keys, wrong types, values the libraries reject and values outside
/// the bounds of [`crate::limits::check_params`] are errors.
pub fn build_picker_from_str(
    variant: Variant,
    seed: u64,
    text: &str,
    path: &Path,
) -> CliResult<Picker> {
    let doc: toml::Table = toml::from_str(text)
        .map_err(|e| CliError::file(path, format!("not TOML: {}", e.message())))?;
    if let Some(k) = doc
        .keys()
        .find(|k| !["gdi", "policy", "push", "singulate"].contains(&k.as_str()))
    {
        return Err(CliError::file(
            path,
            format!("unknown table [{k}] (expected [gdi], [policy], [push], [singulate])"),
        ));
    }
    let (gdi0, policy0, push0) = variant_params(variant);
    let bad = |m: String| CliError::file(path, m);
    let gdi: GdiParams = override_params(&gdi0, doc.get("gdi"), "gdi").map_err(bad)?;
    let policy: PolicyParams =
        override_params(&policy0, doc.get("policy"), "policy").map_err(bad)?;
    let push: PushParams = override_params(&push0, doc.get("push"), "push").map_err(bad)?;
    crate::limits::check_params(&gdi, &policy, &push).map_err(bad)?;
    let singulate: dispick::push::SingulateParams = override_params(
        &dispick::push::SingulateParams::default(),
        doc.get("singulate"),
        "singulate",
    )
    .map_err(bad)?;
    let planner = GdiPlanner::new(gdi).map_err(|e| CliError::file(path, format!("[gdi]: {e}")))?;
    let pusher =
        FreestPointPush::new(push).map_err(|e| CliError::file(path, format!("[push]: {e}")))?;
    let b = Picker::builder()
        .seed(seed)
        .grasp_planner(planner)
        .push_planner(pusher)
        .policy(policy);
    let b = match variant {
        Variant::Baseline | Variant::GraspOptim => {
            b.estimator(dispick::kestimate::KEstimator::naive(10))
        }
        Variant::GraspOptimAdaptive | Variant::DisperseGrasp => b,
        Variant::DisperseGraspPlus => b.push_planner(
            dispick::push::SingulatingPush::new(singulate)
                .map_err(|e| CliError::file(path, format!("[singulate]: {e}")))?,
        ),
    };
    b.build()
        .map_err(|e| CliError::file(path, format!("[policy]: {e}")))
}

fn px(p: dispick::core::Pixel) -> [f64; 2] {
    [p.u, p.v]
}

fn pt(p: &dispick::core::Point3<f64>) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// A grasp candidate as `dispick plan` prints it.
#[derive(Clone, Debug, Serialize)]
pub struct CandidateJson {
    /// Rectangle centre (u, v), pixels.
    pub center_px: [f64; 2],
    /// Closing-axis direction from +u toward +v, radians.
    pub angle_rad: f64,
    /// Rectangle length (gripper opening in the image), pixels.
    pub opening_px: f64,
    /// Gripper opening, metres.
    pub opening_m: f64,
    /// Rectangle width (finger plate in the image), pixels.
    pub width_px: f64,
    /// Camera-z of the grasped surface, metres.
    pub depth_m: f64,
    /// Grasp Decide Index, percent.
    pub gdi: f64,
    /// GDI+, percent.
    pub gdi_plus: f64,
    /// Ranking score.
    pub score: f64,
    /// Grasp point in the camera frame, metres.
    pub point_camera_m: [f64; 3],
    /// Cluster the candidate came from.
    pub cluster: usize,
}

impl From<&GraspCandidate> for CandidateJson {
    fn from(c: &GraspCandidate) -> Self {
        CandidateJson {
            center_px: px(c.center),
            angle_rad: c.angle_rad,
            opening_px: c.opening_px,
            opening_m: c.opening_m,
            width_px: c.width_px,
            depth_m: c.depth_m,
            gdi: c.gdi,
            gdi_plus: c.gdi_plus,
            score: c.score,
            point_camera_m: pt(&c.point_camera_m),
            cluster: c.cluster,
        }
    }
}

/// A push plan as `dispick plan` prints it.
#[derive(Clone, Debug, Serialize)]
pub struct PushJson {
    /// Push start (fingers go down), pixels.
    pub start_px: [f64; 2],
    /// Push end, pixels.
    pub end_px: [f64; 2],
    /// Freest point of the workspace, pixels.
    pub freest_px: [f64; 2],
    /// Push start in the camera frame at push height, metres.
    pub start_camera_m: [f64; 3],
    /// Push end in the camera frame at push height, metres.
    pub end_camera_m: [f64; 3],
    /// False when no gap behind the object was found (the start is a fallback).
    pub safe: bool,
    /// The cluttered point pushed from (a candidate centre), pixels.
    pub from_px: [f64; 2],
    /// Fingertip height above the support, metres.
    pub push_height_m: f64,
    /// Push length, metres.
    pub length_m: f64,
    /// Distance of the freest point to the nearest obstacle, pixels.
    pub freest_clearance_px: f64,
}

impl From<&PushPlan> for PushJson {
    fn from(p: &PushPlan) -> Self {
        PushJson {
            start_px: px(p.start),
            end_px: px(p.end),
            freest_px: px(p.freest),
            start_camera_m: pt(&p.start_camera_m),
            end_camera_m: pt(&p.end_camera_m),
            safe: p.safe,
            from_px: px(p.from),
            push_height_m: p.push_height_m,
            length_m: p.length_m,
            freest_clearance_px: p.freest_clearance_px,
        }
    }
}

/// Global and local clutter.
#[derive(Clone, Debug, Serialize)]
pub struct ClutterJson {
    /// Global score over the workspace (`null` when the variant computed none).
    pub global: Option<f64>,
    /// Local score of the top-N candidates, ranking order.
    pub local: Vec<f64>,
}

/// Stage timings of the decision, milliseconds (file loading excluded); with `--repeat N > 1`,
/// medians over runs 2..N.
#[derive(Clone, Debug, Serialize)]
pub struct TimingJson {
    /// Plausibility checks and workspace detection.
    pub workspace: f64,
    /// Clutter map.
    pub clutter: f64,
    /// Object area, k and grasp planning (with the support fit).
    pub grasp: f64,
    /// Push planning.
    pub push: f64,
    /// The whole decision.
    pub total: f64,
    /// Total of the first decision of the process (with its per-size set-up).
    pub first_call: f64,
    /// Decisions timed.
    pub runs: u32,
}

/// The workspace the decision was planned in.
#[derive(Clone, Debug, Serialize)]
pub struct WorkspaceJson {
    /// `auto` (detected), `none` (the whole image), `rect` (given) or `whole` (detection
    /// failed; see `warnings`).
    pub mode: &'static str,
    /// Bounding rectangle `[u0, v0, u1, v1]` of the workspace, pixels (half-open).
    pub bounds_px: [u32; 4],
    /// Workspace pixels.
    pub pixels: usize,
    /// What detection found (`null` unless `mode` is `auto`).
    pub detected: Option<dispick::core::DetectedWorkspace>,
}

/// Frame size.
#[derive(Clone, Debug, Serialize)]
pub struct FrameJson {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
}

/// The document `dispick plan` prints (keys in this order).
#[derive(Clone, Debug, Serialize)]
pub struct PlanDocument {
    /// "grasp", "push" or "done".
    pub decision: &'static str,
    /// Why the rule chose it.
    pub reason: dispick::Reason,
    /// The chosen grasp (`null` unless the decision is a grasp).
    pub grasp: Option<CandidateJson>,
    /// The push (`null` unless the decision is a push).
    pub push: Option<PushJson>,
    /// Clutter scores.
    pub clutter: ClutterJson,
    /// Ranked candidates.
    pub candidates: Vec<CandidateJson>,
    /// Decision time per stage.
    pub timing_ms: TimingJson,
    /// Time spent reading the files, milliseconds.
    pub load_ms: f64,
    /// Index in `candidates` of the grasped or pushed-from candidate.
    pub chosen: Option<usize>,
    /// k handed to the grasp planner.
    pub k: usize,
    /// Object pixels / workspace pixels.
    pub area_fraction: f64,
    /// The policy variant.
    pub variant: &'static str,
    /// Seed of this decision's random choices.
    pub seed: u64,
    /// Frame size.
    pub frame: FrameJson,
    /// The workspace.
    pub workspace: WorkspaceJson,
    /// Plausibility measurements and support quality (inlier fraction, residual, ...).
    pub quality: Option<dispick::core::FrameQuality>,
    /// Non-fatal findings about the frame or the decision (empty when none).
    pub warnings: Vec<dispick::core::Warning>,
    /// The robot side (with `--hand-eye`): `tcp_base` 4x4, `joints`, `reachable`, `motion_s`,
    /// `model`, the push end, skipped candidates.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robot: Option<dispick::RobotPlan>,
    /// The virtual top-down view planned on when the camera looks at the support at a slant:
    /// the virtual camera (tilt, distance, size, intrinsics, pose in the camera frame), the
    /// chosen grasp's pose (approach along −normal) and the view's outline in the image. Absent
    /// for top-down cameras (planned along the camera axis).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub topdown: Option<dispick::TopDownTrace>,
}

/// The document `dispick plan` prints, as a JSON value.
pub fn plan_document(
    decision: &Decision,
    trace: &DecisionTrace,
    variant: Variant,
    frame: &RgbdFrame,
    load_ms: f64,
) -> Value {
    serde_json::to_value(plan_struct(decision, trace, variant, frame, load_ms))
        .unwrap_or(Value::Null)
}

/// The document `dispick plan` prints.
pub fn plan_struct(
    decision: &Decision,
    trace: &DecisionTrace,
    variant: Variant,
    frame: &RgbdFrame,
    load_ms: f64,
) -> PlanDocument {
    let t = &trace.timing;
    PlanDocument {
        decision: decision.kind(),
        reason: trace.reason,
        grasp: match decision {
            Decision::Grasp(c) => Some(c.into()),
            _ => None,
        },
        push: match decision {
            Decision::Push(p) => Some(p.into()),
            _ => None,
        },
        clutter: ClutterJson {
            global: trace.global_clutter,
            local: trace.local_clutter.clone(),
        },
        candidates: trace.candidates.iter().map(CandidateJson::from).collect(),
        timing_ms: TimingJson {
            workspace: t.workspace_ms,
            clutter: t.clutter_ms,
            grasp: t.grasp_ms,
            push: t.push_ms,
            total: t.total_ms,
            first_call: t.total_ms,
            runs: 1,
        },
        load_ms,
        chosen: trace.chosen,
        k: trace.k,
        area_fraction: trace.area_fraction,
        variant: variant.name(),
        seed: trace.seed,
        frame: FrameJson {
            width: frame.width(),
            height: frame.height(),
        },
        workspace: workspace_json(frame, trace),
        quality: trace.quality,
        warnings: trace.warnings.clone(),
        robot: trace.robot.clone(),
        topdown: trace.topdown.clone(),
    }
}

fn workspace_json(frame: &RgbdFrame, trace: &DecisionTrace) -> WorkspaceJson {
    let (w, h) = (frame.width(), frame.height());
    if let Some(d) = &trace.workspace {
        let b = d.bounds;
        return WorkspaceJson {
            mode: "auto",
            bounds_px: [b.u0, b.v0, b.u1, b.v1],
            pixels: d.interior_pixels,
            detected: Some(d.clone()),
        };
    }
    let b = frame
        .workspace()
        .and_then(|ws| ws.bounds(w, h))
        .unwrap_or(PixelRect::full(w, h));
    let failed = trace.warnings.iter().any(|x| x.code == "no_workspace");
    WorkspaceJson {
        mode: match (frame.workspace(), failed) {
            (Some(_), _) => "rect",
            (None, true) => "whole",
            (None, false) => "none",
        },
        bounds_px: [b.u0, b.v0, b.u1, b.v1],
        pixels: frame.workspace_pixel_count(),
        detected: None,
    }
}

/// Refuses, before any work, outputs that name the same file twice or one of the inputs (the
/// scene's files, the background depth, the parameter file).
pub fn check_plan_outputs(args: &PlanArgs) -> CliResult<()> {
    let mut outputs: Vec<(&str, &Path)> = Vec::new();
    if let Some(p) = &args.json {
        outputs.push(("--json", p));
    }
    if let Some(p) = &args.overlay {
        outputs.push(("--overlay", p));
    }
    let mut inputs: Vec<PathBuf> = Vec::new();
    if let Some(dir) = &args.dir {
        for n in [
            "camera.json",
            "color.png",
            "color.jpg",
            "color.jpeg",
            "depth.npy",
            "depth.png",
        ] {
            inputs.push(dir.join(n));
        }
    }
    inputs.extend(
        [&args.color, &args.depth, &args.camera, &args.config]
            .into_iter()
            .flatten()
            .cloned(),
    );
    inputs.push(PathBuf::from(&args.background));
    let refs: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    output::check_outputs(&outputs, &refs)
}

/// Runs `dispick plan`: loads, decides, writes the requested files (all or none) and returns the
/// document.
pub fn run(args: &PlanArgs) -> CliResult<PlanDocument> {
    check_plan_outputs(args)?;
    // Validate the configuration before the (slower) loading.
    let mut picker = build_picker(args.variant, args.seed, args.config.as_deref())?;
    picker.set_robot(robot_cell(args)?);
    picker.set_fill_colour_holes(args.fill_holes);
    // The clutter map's per-size set-up (shared by every model of the process) is built on a
    // second thread while the files load.
    let camera = match &args.dir {
        Some(d) => d.join("camera.json"),
        None => args.camera.clone().unwrap_or_default(),
    };
    let warm = std::thread::spawn(move || {
        if let Ok(k) = CameraIntrinsics::from_json_file(&camera)
            && let Ok(fc) = dispick::clutter::FeatureCongestion::new(Default::default())
        {
            let _ = fc.prepare(k.width, k.height);
        }
    });
    let loaded = load_frame(args);
    let _ = warm.join();
    let loaded = loaded?;
    if loaded.auto_workspace {
        picker.set_auto_workspace(Some(Default::default()));
    }
    let pristine = loaded.frame.clone();
    let (decision, trace) = picker
        .decide_traced(&loaded.frame)
        .map_err(|source| match source {
            // Garbage in: bad input (exit 2), not a failure of the algorithms.
            dispick::core::Error::Implausible(m) => {
                CliError::file(&loaded.label, format!("implausible frame: {m}"))
            }
            source => CliError::Decision {
                context: loaded.label.clone(),
                source,
            },
        })?;
    let mut doc = plan_struct(
        &decision,
        &trace,
        args.variant,
        &loaded.frame,
        loaded.load_ms,
    );
    if args.repeat > 1 {
        let mut runs: Vec<dispick::StageTimings> = Vec::with_capacity(args.repeat as usize - 1);
        for _ in 1..args.repeat {
            picker.reset();
            let f = pristine.clone();
            let (_, t) = picker
                .decide_traced(&f)
                .map_err(|source| CliError::Decision {
                    context: loaded.label.clone(),
                    source,
                })?;
            runs.push(t.timing);
        }
        let med = |g: fn(&dispick::StageTimings) -> f64| {
            let mut v: Vec<f64> = runs.iter().map(g).collect();
            v.sort_by(f64::total_cmp);
            let n = v.len();
            if n % 2 == 1 {
                v[n / 2]
            } else {
                0.5 * (v[n / 2 - 1] + v[n / 2])
            }
        };
        doc.timing_ms = TimingJson {
            workspace: med(|t| t.workspace_ms),
            clutter: med(|t| t.clutter_ms),
            grasp: med(|t| t.grasp_ms),
            push: med(|t| t.push_ms),
            total: med(|t| t.total_ms),
            first_call: trace.timing.total_ms,
            runs: args.repeat,
        };
    }
    let mut files = Vec::new();
    if let Some(p) = &args.overlay {
        let img = crate::overlay::render(&loaded.frame, &decision, &trace, args.overlay_candidates);
        files.push((p.clone(), output::png_bytes(&img, p)?));
    }
    if let Some(p) = &args.json {
        let mut s = serde_json::to_string_pretty(&doc)
            .map_err(|e| CliError::file(p, format!("cannot encode JSON: {e}")))?;
        s.push('\n');
        files.push((p.clone(), s.into_bytes()));
    }
    output::write_all_or_nothing(&files)?;
    Ok(doc)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_config_is_the_variant_itself() {
        use dispick::core::{DepthImage, RgbImage};
        let (w, h) = (160u32, 120u32);
        let k = CameraIntrinsics::new(150.0, 150.0, 79.5, 59.5, w, h).unwrap();
        let mut z = vec![0.6f32; (w * h) as usize];
        for v in 40..80 {
            for u in 50..90 {
                z[(v * w + u) as usize] = if u < 70 { 0.55 } else { 0.57 };
            }
        }
        let rgb = RgbImage::from_fn(w, h, |u, v| image::Rgb([(u * 3) as u8, (v * 2) as u8, 90]));
        let frame = RgbdFrame::new(rgb, DepthImage::from_metres(w, h, z).unwrap(), k)
            .unwrap()
            .with_background(Background::Constant(0.6))
            .unwrap();
        let cfg = std::env::temp_dir().join(format!("dispick-empty-{}.toml", std::process::id()));
        std::fs::write(&cfg, "").unwrap();
        for v in Variant::ALL {
            let mut a = Picker::variant(v, 5).unwrap();
            let mut b = build_picker(v, 5, Some(&cfg)).unwrap();
            let (da, ta) = a.decide_traced(&frame).unwrap();
            let (db, tb) = b.decide_traced(&frame).unwrap();
            assert_eq!(da.kind(), db.kind(), "{v}");
            assert_eq!(ta.candidates, tb.candidates, "{v}");
            assert_eq!((ta.k, ta.reason), (tb.k, tb.reason), "{v}");
            assert_eq!(a.params(), b.params(), "{v}");
        }
        std::fs::remove_file(&cfg).unwrap();
    }

    #[test]
    fn workspace_parsing() {
        assert_eq!(
            parse_workspace("1, 2,30,40", 64, 48).unwrap(),
            PixelRect::new(1, 2, 30, 40).unwrap()
        );
        for bad in ["1,2,3", "a,b,c,d", "5,5,5,9", "0,0,65,10", "-1,0,4,4"] {
            let e = parse_workspace(bad, 64, 48).unwrap_err();
            assert!(e.one_line().starts_with("--workspace"), "{e}");
        }
    }

    #[test]
    fn config_overrides_merge_into_the_variant_defaults() {
        let (gdi0, _, _) = variant_params(Variant::Baseline);
        let user: toml::Value = toml::from_str(
            "hct_m = 0.03\nlct = { pixels = 18.0 }\ngripper = { max_opening_m = 0.1 }",
        )
        .unwrap();
        let g: GdiParams = override_params(&gdi0, Some(&user), "gdi").unwrap();
        assert_eq!(g.hct_m, 0.03);
        assert_eq!(g.lct, dispick::grasp::Lct::Pixels(18.0));
        assert_eq!(g.gripper.max_opening_m, 0.1);
        assert_eq!(g.gripper.finger_width_m, gdi0.gripper.finger_width_m);
        // Baseline's own values survive (fixed k, six angles).
        assert_eq!(g.k_policy, gdi0.k_policy);
        assert_eq!(g.angle_mode, gdi0.angle_mode);
        let typo: toml::Value = toml::from_str("hct = 0.03").unwrap();
        let e = override_params(&gdi0, Some(&typo), "gdi").unwrap_err();
        assert!(e.contains("gdi.hct"), "{e}");
        let wrong: toml::Value = toml::from_str("top_n = \"three\"").unwrap();
        assert!(override_params(&PolicyParams::default(), Some(&wrong), "policy").is_err());
    }
}
