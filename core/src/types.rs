//! Result types shared by the components: grasp candidates, push plans, decisions, outcomes.

use crate::error::{Error, ParamError, Result};
use crate::geometry::Pixel;
use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A top-down parallel-jaw grasp proposed in the image.
///
/// Build one with [`GraspCandidate::new`] (the pixel sizes and the camera-frame point follow
/// from the intrinsics) and set what your planner scores with the `with_*` methods; the
/// fields stay public for reading and adjusting. The struct is `#[non_exhaustive]`: fields may
/// be added without breaking planners that use the constructor.
///
/// ```
/// use dispick_core::{CameraIntrinsics, GraspCandidate, Pixel};
/// let k = CameraIntrinsics::new(600.0, 600.0, 320.0, 240.0, 640, 480).unwrap();
/// let g = GraspCandidate::new(&k, Pixel::new(320.0, 240.0), 0.0, 0.08, 0.02, 0.55)
///     .unwrap()
///     .with_score(1.0);
/// assert!((g.opening_px - 0.08 * 600.0 / 0.55).abs() < 1e-9);
/// assert_eq!(g.point_camera_m.z, 0.55);
/// assert_eq!(g.gdi, 0.0); // GDI fields are the GDI planner's; 0 for others
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct GraspCandidate {
    /// Rectangle centre, sub-pixels.
    pub center: Pixel,
    /// Direction of the closing axis in the image, radians, measured from +u toward +v.
    pub angle_rad: f64,
    /// Gripper opening projected into the image (rectangle length), pixels.
    pub opening_px: f64,
    /// Gripper opening, metres.
    pub opening_m: f64,
    /// Finger plate extent projected into the image (rectangle width), pixels.
    pub width_px: f64,
    /// Camera-z of the grasped surface at the centre, metres.
    pub depth_m: f64,
    /// Grasp Decide Index: free share of the two finger landing zones, percent (0..=100).
    pub gdi: f64,
    /// GDI+: share of the central strip filled by the object, percent (0..=100).
    pub gdi_plus: f64,
    /// Ranking score (GDI + GDI+ for the GDI planner; larger is better).
    pub score: f64,
    /// The grasp point (centre at `depth_m`) in the camera frame, metres.
    pub point_camera_m: Point3<f64>,
    /// Index of the cluster (object hypothesis) the candidate came from.
    pub cluster: usize,
    /// How far below `depth_m` the fingertips should close, metres, when the planner chose
    /// it (the fitted screen deepens the grasp on rounded sides); `None` = the executor's
    /// default grasp depth.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grasp_depth_m: Option<f64>,
    /// Share of the surface the plates close over (the opening by the plate width, above
    /// fingertip level) that belongs to a second depth-connected segment — most often another
    /// object the plates would close on too — when the planner measured it (the GDI planner's
    /// fitted screen with its one-object rule on); `None` otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub second_object_share: Option<f64>,
    /// Whether the plates meet steep sides around one surface — the side tests of the GDI
    /// planner's fitted screen, which ranks the candidates that pass them first — when the
    /// planner tested it; `None` otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fits_sides: Option<bool>,
}

impl GraspCandidate {
    /// A grasp centred on image point `center`, closing along `angle_rad` (from +u toward +v),
    /// opened `opening_m` wide with plates `finger_width_m` wide, on the surface at camera-z
    /// `depth_m`: the rectangle's pixel sizes are those lengths at `depth_m`, and the grasp
    /// point is `center` back-projected there. GDI, GDI+, score and cluster are 0 (set them
    /// with [`GraspCandidate::with_score`] and the fields); the grasp depth is the executor's
    /// default.
    ///
    /// Errors: [`Error::InvalidParameter`] for a non-finite angle, or an opening or plate width
    /// that is negative or not finite; [`Error::InvalidDepth`] for a depth that is not finite
    /// and positive (from the back-projection, as for a non-finite centre).
    pub fn new(
        intrinsics: &crate::CameraIntrinsics,
        center: Pixel,
        angle_rad: f64,
        opening_m: f64,
        finger_width_m: f64,
        depth_m: f64,
    ) -> Result<Self> {
        if !angle_rad.is_finite() {
            return Err(ParamError::new(
                "angle_rad",
                format!("grasp angle {angle_rad} must be finite"),
            )
            .into());
        }
        for (name, v) in [("opening_m", opening_m), ("finger_width_m", finger_width_m)] {
            ParamError::check_non_negative(name, v)?;
        }
        let point_camera_m = intrinsics.deproject(center.u, center.v, depth_m)?;
        Ok(GraspCandidate {
            center,
            angle_rad,
            opening_px: intrinsics.metres_to_pixels(opening_m, depth_m),
            opening_m,
            width_px: intrinsics.metres_to_pixels(finger_width_m, depth_m),
            depth_m,
            gdi: 0.0,
            gdi_plus: 0.0,
            score: 0.0,
            point_camera_m,
            cluster: 0,
            grasp_depth_m: None,
            second_object_share: None,
            fits_sides: None,
        })
    }

    /// The same grasp with ranking score `score` (larger is better).
    pub fn with_score(mut self, score: f64) -> Self {
        self.score = score;
        self
    }

    /// The same grasp with the fingertips closing `depth_m` below the surface (instead of the
    /// executor's default).
    pub fn with_grasp_depth(mut self, depth_m: f64) -> Self {
        self.grasp_depth_m = Some(depth_m);
        self
    }
}

/// Inputs to a grasp planner beyond the frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PlanContext {
    /// Number of clusters (object hypotheses) to look for.
    pub k: usize,
    /// Seed of every random choice the planner makes.
    pub seed: u64,
}

impl Default for PlanContext {
    fn default() -> Self {
        PlanContext { k: 10, seed: 0 }
    }
}

/// What an [`crate::ObjectCountEstimator`] sees of a scene.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneObservation {
    /// Object pixels / workspace pixels (0..=1).
    pub area_fraction: f64,
    /// Global clutter score of the frame.
    pub global_clutter: f64,
    /// The true number of objects, when known (simulation).
    pub true_count: Option<usize>,
}

/// A push that moves objects toward the freest part of the workspace.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PushPlan {
    /// The cluttered point the push was planned from (a grasp centre), pixels.
    pub from: Pixel,
    /// Where the closed fingers go down, pixels.
    pub start: Pixel,
    /// Where the push ends, pixels.
    pub end: Pixel,
    /// The freest point of the workspace (maximum of the distance map), pixels.
    pub freest: Pixel,
    /// Push start in the camera frame at push height, metres.
    pub start_camera_m: Point3<f64>,
    /// Push end in the camera frame at push height, metres.
    pub end_camera_m: Point3<f64>,
    /// Height of the fingertips above the support during the push, metres.
    pub push_height_m: f64,
    /// Length of the push, metres.
    pub length_m: f64,
    /// False when no gap behind the object was found for the fingers (start is a fallback).
    pub safe: bool,
    /// Distance of the freest point to the nearest obstacle, pixels.
    pub freest_clearance_px: f64,
    /// The distance map the freest point was taken from (pixels to the nearest obstacle, with
    /// its width and height), for pictures; `None` when the planner was asked not to keep it.
    #[serde(skip)]
    pub distance_map: Option<Arc<DistanceMap>>,
}

/// Distance of each pixel of a frame to the nearest obstacle or workspace boundary, pixels
/// (0 on obstacles and outside the workspace), row-major, with the frame's width and height.
///
/// ```
/// use dispick_core::DistanceMap;
///
/// let map = DistanceMap::new(3, 2, vec![0.0, 1.0, 2.0, 0.0, 1.0, 1.5])?;
/// assert_eq!((map.width(), map.height(), map.len()), (3, 2, 6));
/// assert_eq!(map.get(2, 1), Some(1.5)); // column u = 2 of row v = 1
/// assert_eq!(map.get(3, 0), None);
/// # Ok::<(), dispick_core::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct DistanceMap {
    width: u32,
    height: u32,
    data: Vec<f32>,
}

impl DistanceMap {
    /// A map from row-major values; `data` must hold `width * height` values.
    pub fn new(width: u32, height: u32, data: Vec<f32>) -> Result<Self> {
        if data.len() != width as usize * height as usize {
            return Err(Error::SizeMismatch(format!(
                "distance map has {} values for {width}x{height}",
                data.len()
            )));
        }
        Ok(DistanceMap {
            width,
            height,
            data,
        })
    }

    /// Width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Number of pixels (`width * height`).
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// True for a map without pixels.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The distance at column `u`, row `v`; `None` outside the map.
    pub fn get(&self, u: u32, v: u32) -> Option<f32> {
        (u < self.width && v < self.height)
            .then(|| self.data[v as usize * self.width as usize + u as usize])
    }

    /// The values, row-major.
    pub fn as_slice(&self) -> &[f32] {
        &self.data
    }

    /// The values, row-major, without copying.
    pub fn into_vec(self) -> Vec<f32> {
        self.data
    }
}

/// What the robot should do next.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "decision", rename_all = "lowercase")]
pub enum Decision {
    /// Grasp at this candidate.
    Grasp(GraspCandidate),
    /// Push along this plan.
    Push(PushPlan),
    /// The workspace is empty.
    Done,
}

impl Decision {
    /// "grasp", "push" or "done".
    pub fn kind(&self) -> &'static str {
        match self {
            Decision::Grasp(_) => "grasp",
            Decision::Push(_) => "push",
            Decision::Done => "done",
        }
    }
}

/// What happened when a decision was executed; fed back to a [`crate::Policy`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Outcome {
    /// A grasp lifted `objects` objects (1 = a clean pick, more = a multi-pick).
    Grasped {
        /// Number of objects lifted.
        objects: usize,
    },
    /// A grasp lifted nothing.
    GraspFailed,
    /// A push was executed; `moved` tells whether any object moved.
    Pushed {
        /// True when at least one object moved.
        moved: bool,
    },
    /// A push could not be executed.
    PushFailed,
}

impl Outcome {
    /// True for a grasp that lifted nothing.
    pub fn is_failed_grasp(&self) -> bool {
        matches!(self, Outcome::GraspFailed)
    }
}
