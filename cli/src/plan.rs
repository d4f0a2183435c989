//! `dispick plan`: one grasp-or-push decision on an RGB-D frame, as a JSON document and an
//! optional overlay picture.

use crate::errors::{CliError, CliResult};
use crate::output;
use dispick::core::{
    Background, CameraFile, CameraIntrinsics, DepthImage, FrameFiles, PixelRect, RgbdFrame,
    Workspace,
};
use dispick::{Picker, Variant};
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
    /// TOML file with optional `[gdi]`, `[policy]` and `[push]` tables overriding the variant's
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

/// Loads a depth file of `camera` (`.npy` or 16-bit `.png`) with
/// [`dispick::core::CameraFile::load_depth`], under the one depth-scale rule of
/// [`dispick::core::DepthUnits`]: stored value x scale = metres, the scale being `--depth-scale`,
/// else camera.json's `depth_scale` / `depth_units`, else metres for a float `.npy` (a PNG then
/// needs one); its size must be the camera's (`what` names it in that message).
pub fn load_depth(
    path: &Path,
    explicit_scale: Option<f64>,
    camera: &CameraFile,
    what: &str,
) -> CliResult<DepthImage> {
    camera
        .load_depth(path, explicit_scale, what)
        .map_err(|e| load_error(e, path, camera))
}

/// The message of a loader error: a bad `--depth-scale` is the option's fault, a depth file
/// without a unit says where to give one, any other error names its file (`path` when the error
/// does not).
fn load_error(e: dispick::core::Error, path: &Path, camera: &CameraFile) -> CliError {
    match e {
        dispick::core::Error::InvalidParameter(p) => CliError::option("--depth-scale", p.reason),
        dispick::core::Error::Format { path: p, message } if message.contains("has no unit") => {
            CliError::file(
                p,
                format!(
                    "{message} (--depth-scale, or `depth_scale` in {})",
                    camera.path.display()
                ),
            )
        }
        other => CliError::from_core(path, other),
    }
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

fn parse_background(s: &str, scale: Option<f64>, camera: &CameraFile) -> CliResult<Background> {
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
    let d = load_depth(path, scale, camera, "background depth")?;
    if d.stats().is_none() {
        return Err(CliError::file(path, "background depth has no valid pixel"));
    }
    Ok(Background::Image(d))
}

/// Reads and checks the frame named by `args` (folder or explicit files) with the loaders of
/// [`dispick::core::FrameFiles`], then the background and workspace options.
pub fn load_frame(args: &PlanArgs) -> CliResult<LoadedFrame> {
    let t0 = Instant::now();
    let (files, label) = match &args.dir {
        Some(dir) => (
            FrameFiles::in_dir(dir).map_err(|e| CliError::from_core(dir, e))?,
            dir.display().to_string(),
        ),
        None => {
            let need = |p: &Option<PathBuf>, o: &str| {
                p.clone()
                    .ok_or_else(|| CliError::option(o, "required without a folder argument"))
            };
            let color = need(&args.color, "--color")?;
            let label = color.display().to_string();
            (
                FrameFiles::new(
                    color,
                    need(&args.depth, "--depth")?,
                    need(&args.camera, "--camera")?,
                ),
                label,
            )
        }
    };
    let camera =
        CameraFile::load(&files.camera).map_err(|e| CliError::from_core(&files.camera, e))?;
    // The colour header is checked against camera.json before the pixels are decoded.
    let frame = files
        .load_with_camera(&camera, args.depth_scale)
        .map_err(|e| load_error(e, &files.color, &camera))?;
    if frame.depth().stats().is_none() {
        return Err(CliError::file(
            &files.depth,
            "depth image has no valid pixel",
        ));
    }
    let background = parse_background(&args.background, args.depth_scale, &camera)?;
    let mut frame = frame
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
    dispick::config::picker_from_toml_str(variant, seed, text).map_err(|m| CliError::file(path, m))
}

pub use dispick::document::{
    CandidateJson, ClutterJson, FrameJson, PlanDocument, PushJson, TimingJson, WorkspaceJson,
    plan_document, plan_struct,
};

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
        inputs.extend(FrameFiles::candidates_in_dir(dir));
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
        Some(d) => d.join(FrameFiles::CAMERA_FILE_NAME),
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
    // Every decision runs on a fresh clone (no support cached): a clone shares the colour and
    // depth buffers, and what a decision caches on it (the support) goes with it.
    let (decision, mut trace) = picker
        .decide_traced(&loaded.frame.clone())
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
    // The overlay is drawn now: the first decision's clutter map (the size of the image it was
    // computed on) is not kept while the repeats run.
    let mut files = Vec::new();
    if let Some(p) = &args.overlay {
        let img = crate::overlay::render(&loaded.frame, &decision, &trace, args.overlay_candidates);
        files.push((p.clone(), output::png_bytes(&img, p)?));
    }
    trace.clutter_map = None;
    if args.repeat > 1 {
        let mut runs: Vec<dispick::StageTimings> = Vec::with_capacity(args.repeat as usize - 1);
        for _ in 1..args.repeat {
            picker.reset();
            let (_, t) = picker
                .decide_traced(&loaded.frame.clone())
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
}
