//! The component traits every dispick planner implements.

use crate::clutter_map::ClutterMap;
use crate::error::Result;
use crate::frame::RgbdFrame;
use crate::geometry::Pixel;
use crate::types::{Decision, GraspCandidate, Outcome, PlanContext, PushPlan, SceneObservation};
use image::RgbImage;

/// Object height (metres above the support) used by the default
/// [`GraspPlanner::object_area_fraction`].
pub const DEFAULT_OBJECT_HEIGHT_M: f32 = 0.01;

/// Computes a per-pixel clutter map of a colour image.
pub trait ClutterModel: Send + Sync {
    /// The clutter map of `rgb`, same size as the image.
    fn clutter_map(&self, rgb: &RgbImage) -> Result<ClutterMap>;
}

/// Proposes top-down grasps on a frame.
///
/// A user-written planner is a few lines; this one grasps the highest point of the scene across
/// the image rows:
///
/// ```
/// use dispick_core::{GraspCandidate, GraspPlanner, PlanContext, RgbdFrame, Result, Pixel, Error};
///
/// struct Highest;
/// impl GraspPlanner for Highest {
///     fn plan(&self, frame: &RgbdFrame, _ctx: &PlanContext) -> Result<Vec<GraspCandidate>> {
///         let d = frame.depth();
///         let mut best: Option<(u32, u32, f32)> = None;
///         for v in 0..d.height() {
///             for u in 0..d.width() {
///                 if let Some(z) = d.get(u, v) {
///                     if frame.in_workspace(u, v) && best.is_none_or(|b| z < b.2) {
///                         best = Some((u, v, z));
///                     }
///                 }
///             }
///         }
///         let Some((u, v, z)) = best else {
///             return Err(Error::MissingDepth("no valid depth".into()));
///         };
///         let centre = Pixel::new(u as f64, v as f64);
///         let grasp = GraspCandidate::new(frame.intrinsics(), centre, 0.0, 0.1, 0.02, z as f64)?;
///         Ok(vec![grasp.with_score(-(z as f64))])
///     }
/// }
///
/// # let k = dispick_core::CameraIntrinsics::new(100.0, 100.0, 31.5, 23.5, 64, 48)?;
/// # let mut z = vec![0.6f32; 64 * 48];
/// # z[20 * 64 + 30] = 0.5;
/// # let depth = dispick_core::DepthImage::from_metres(64, 48, z)?;
/// # let frame = RgbdFrame::new(dispick_core::RgbImage::new(64, 48), depth, k)?;
/// let grasps = Highest.plan(&frame, &PlanContext::default())?;
/// assert_eq!(grasps[0].center, Pixel::new(30.0, 20.0));
/// # Ok::<(), dispick_core::Error>(())
/// ```
pub trait GraspPlanner: Send + Sync {
    /// Candidates best first; an empty list when the frame holds no object.
    fn plan(&self, frame: &RgbdFrame, ctx: &PlanContext) -> Result<Vec<GraspCandidate>>;

    /// Object pixels / workspace pixels, as this planner segments objects (the input `A` of the k
    /// estimator). The default counts pixels more than [`DEFAULT_OBJECT_HEIGHT_M`] above the
    /// support.
    fn object_area_fraction(&self, frame: &RgbdFrame) -> Result<f64> {
        let n = frame.object_mask(DEFAULT_OBJECT_HEIGHT_M)?.count();
        Ok(n as f64 / frame.workspace_pixel_count().max(1) as f64)
    }
}

/// Estimates how many objects (clusters) a scene holds.
pub trait ObjectCountEstimator: Send + Sync {
    /// Number of clusters, at least 1.
    fn estimate(&self, obs: &SceneObservation) -> usize;
}

/// Plans a push that disperses clutter around a pixel.
pub trait PushPlanner: Send + Sync {
    /// A push starting behind the clutter at `from` toward free space.
    fn plan(&self, frame: &RgbdFrame, from: Pixel) -> Result<PushPlan>;
}

/// Decides grasp, push or done for each frame, learning from reported outcomes.
pub trait Policy {
    /// The next action for `frame`.
    fn decide(&mut self, frame: &RgbdFrame) -> Result<Decision>;
    /// Feeds back what happened when the last decision was executed.
    fn report(&mut self, outcome: &Outcome);
}

impl<T: ClutterModel + ?Sized> ClutterModel for Box<T> {
    fn clutter_map(&self, rgb: &RgbImage) -> Result<ClutterMap> {
        (**self).clutter_map(rgb)
    }
}

impl<T: GraspPlanner + ?Sized> GraspPlanner for Box<T> {
    fn plan(&self, frame: &RgbdFrame, ctx: &PlanContext) -> Result<Vec<GraspCandidate>> {
        (**self).plan(frame, ctx)
    }
    fn object_area_fraction(&self, frame: &RgbdFrame) -> Result<f64> {
        (**self).object_area_fraction(frame)
    }
}

impl<T: ObjectCountEstimator + ?Sized> ObjectCountEstimator for Box<T> {
    fn estimate(&self, obs: &SceneObservation) -> usize {
        (**self).estimate(obs)
    }
}

impl<T: PushPlanner + ?Sized> PushPlanner for Box<T> {
    fn plan(&self, frame: &RgbdFrame, from: Pixel) -> Result<PushPlan> {
        (**self).plan(frame, from)
    }
}
