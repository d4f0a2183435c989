//! # dispick-grasp
//!
//! The learning-free GDI grasp planner of the paper's §III-B (Pharswan et al. 2019, improved):
//!
//! 1. object mask: valid depth, inside the workspace, more than HCT above the support
//!    ([`dispick_core::RgbdFrame::object_mask`]); its share of the workspace is `A`;
//! 2. a seeded random sample of the object pixels (10 %, at least a few hundred);
//! 3. seeded k-means++ with restarts on the samples' (u, v) (k from the context or fixed, clamped
//!    to the number of samples);
//! 4. per cluster: centroid (snapped onto the object when it misses it) and the major axis from
//!    second moments; candidate closing angles across it, ±45° and along it (or six fixed angles);
//! 5. every rectangle (length = the gripper's maximum opening, width = the finger plate, both
//!    converted from metres with the intrinsics at the support depth) gets a free map — a cell is
//!    free when its depth lies more than HCT below the centre depth — cleaned by a 5x5 median;
//!    GDI = free share of the finger landing zones (cells at least LCT from the centre), GDI+ =
//!    filled share of the central strip; GDI+ below the cut (20 %) is rejected;
//! 6. ranking by GDI + GDI+, then GDI+, then the shallower centre, then the candidate index;
//!    with the fitted screen ([`FittedScreen`]) grasps that pass its side tests come first,
//!    and among them those whose plates would close on a second depth-connected surface go
//!    behind the others with footprints at least as free.
//!
//! ```
//! use dispick_core::{Background, CameraIntrinsics, DepthImage, GraspPlanner, PlanContext,
//!                    RgbdFrame, RgbImage};
//! use dispick_grasp::GdiPlanner;
//!
//! // A 160x120 view of a table 0.6 m away with a 4 cm x 8 cm box, 5 cm tall, in the middle.
//! let (w, h) = (160u32, 120u32);
//! let k = CameraIntrinsics::new(150.0, 150.0, 79.5, 59.5, w, h)?;
//! let mut z = vec![0.6f32; (w * h) as usize];
//! for v in 50..70 { for u in 75..85 { z[(v * w + u) as usize] = 0.55; } }
//! let frame = RgbdFrame::new(RgbImage::new(w, h), DepthImage::from_metres(w, h, z)?, k)?
//!     .with_background(Background::Constant(0.6))?;
//! let planner = GdiPlanner::default();
//! let grasps = planner.plan(&frame, &PlanContext { k: 1, seed: 0 })?;
//! let best = &grasps[0];
//! // It closes across the narrow side (along u) near the box centre, with free finger zones.
//! assert!(best.angle_rad.sin().abs() < 0.2);
//! assert!((best.center.u - 79.5).abs() < 2.0 && (best.center.v - 59.5).abs() < 2.0);
//! assert_eq!(best.gdi, 100.0);
//! # Ok::<(), dispick_core::Error>(())
//! ```
//!
//! Not for: drawing (the CLI draws overlays), grasps that are not top-down parallel-jaw, or
//! choosing k — that is `dispick-kestimate`'s job ([`dispick_core::ObjectCountEstimator`]).

mod error;
mod gdi;
pub mod kmeans;
mod params;
mod planner;
mod segment;

pub use error::{GraspError, Result};
pub use params::{
    AngleMode, BorderCut, FittedScreen, GdiParams, GripperGeometry, KMeansBackend, KPolicy, Lct,
    Refinement, Screen,
};
pub use planner::{GdiDiagnostics, GdiPlanner, PlanScratch, RectangleScore, support_footprint};
