//! The decision document of `dispick plan --json` (and of the Python package's
//! `Decision.to_dict()`): the chosen grasp or push, clutter scores, ranked candidates, stage
//! timings, workspace, frame quality, warnings and the robot side, as serde structs whose field
//! order is the document's key order.

use crate::core::{Decision, GraspCandidate, PixelRect, PushPlan, RgbdFrame};
use crate::{DecisionTrace, Variant};
use serde::Serialize;
use serde_json::Value;

fn px(p: crate::core::Pixel) -> [f64; 2] {
    [p.u, p.v]
}

fn pt(p: &crate::core::Point3<f64>) -> [f64; 3] {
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
    /// How far below the surface the fingertips close, metres (when the planner chose it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub grasp_depth_m: Option<f64>,
    /// Share of the surface between the plates on a second depth-connected segment (when the
    /// planner measured it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub second_object_share: Option<f64>,
    /// Whether the plates meet steep sides around one surface (when the planner tested it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fits_sides: Option<bool>,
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
            grasp_depth_m: c.grasp_depth_m,
            second_object_share: c.second_object_share,
            fits_sides: c.fits_sides,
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
    pub detected: Option<crate::core::DetectedWorkspace>,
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
    pub reason: crate::Reason,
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
    pub quality: Option<crate::core::FrameQuality>,
    /// Non-fatal findings about the frame or the decision (empty when none).
    pub warnings: Vec<crate::core::Warning>,
    /// The robot side (with `--hand-eye`): `tcp_base` 4x4, `joints`, `reachable`, `motion_s`,
    /// `model`, the push end, skipped candidates.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robot: Option<crate::RobotPlan>,
    /// The virtual top-down view planned on when the camera looks at the support at a slant:
    /// the virtual camera (tilt, distance, size, intrinsics, pose in the camera frame), the
    /// chosen grasp's pose (approach along −normal) and the view's outline in the image. Absent
    /// for top-down cameras (planned along the camera axis).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub topdown: Option<crate::TopDownTrace>,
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
