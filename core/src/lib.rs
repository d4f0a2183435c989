//! # dispick-core
//!
//! The small crate every dispick component builds on: RGB-D frames and their loaders, pinhole
//! camera intrinsics, the workspace and background (support surface) models, the per-pixel
//! [`ClutterMap`], the shared result types ([`GraspCandidate`], [`PushPlan`], [`Decision`],
//! [`Outcome`]) and the component traits ([`ClutterModel`], [`GraspPlanner`],
//! [`ObjectCountEstimator`], [`PushPlanner`], [`Policy`]).
//!
//! Conventions: metres, radians, seconds; pixels are (u, v) = (column, row) with the origin at the
//! top-left; depth is camera-z in metres and `NaN` inside a [`DepthImage`] means missing.
//!
//! ```
//! use dispick_core::{Background, CameraIntrinsics, DepthImage, RgbdFrame, RgbImage};
//!
//! // A 64x48 view of a table 0.6 m away with a 4 cm tall box in the middle.
//! let k = CameraIntrinsics::new(60.0, 60.0, 31.5, 23.5, 64, 48)?;
//! let mut z = vec![0.6f32; 64 * 48];
//! for v in 20..28 { for u in 28..36 { z[v * 64 + u] = 0.56; } }
//! let frame = RgbdFrame::new(RgbImage::new(64, 48), DepthImage::from_metres(64, 48, z)?, k)?
//!     .with_background(Background::Constant(0.6))?;
//! let objects = frame.object_mask(0.02)?;
//! assert_eq!(objects.count(), 64);
//! let p = k.deproject(31.5, 23.5, 0.56)?;
//! assert!(p.x.abs() < 1e-12 && (p.z - 0.56).abs() < 1e-12);
//! # Ok::<(), dispick_core::Error>(())
//! ```
//!
//! Not for: image processing beyond what frames need (use `image`/`imageproc`), point-cloud
//! processing, or camera drivers — dispick-core reads files and in-memory buffers only.

mod camera;
mod clutter_map;
mod depth;
mod detect;
mod error;
mod files;
mod frame;
mod geometry;
mod holes;
mod io;
mod npy;
mod quality;
mod seed;
mod topdown;
mod traits;
mod types;

pub use camera::CameraIntrinsics;
pub use clutter_map::{ClutterComponents, ClutterMap};
pub use depth::{
    DepthFormat, DepthImage, DepthStats, DepthUnits, REALSENSE_METRES_PER_UNIT, check_depth_scale,
    median_in_place,
};
pub use detect::{DetectedWorkspace, WorkspaceDetectParams, WorkspaceKind, detect_workspace};
pub use error::{Error, ParamError, Result};
pub use files::{CameraFile, FrameFiles};
pub use frame::{Background, Plane, PlaneFitParams, RgbdFrame, Support, fit_plane_ransac};
pub use geometry::{Mask, Pixel, PixelRect, Workspace, neighbours4};
pub use holes::fill_colour_holes;
pub use image::RgbImage;
pub use io::{
    MAX_IMAGE_FILE_BYTES, MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE, MAX_TEXT_FILE_BYTES, check_image_size,
    decode_rgb, image_dimensions, load_rgb, load_rgb_sized, read_capped, read_text_capped,
};
pub use nalgebra::{Isometry3, Point3, Vector3};
pub use npy::MAX_NPY_HEADER_BYTES;
pub use quality::{FrameQuality, PlausibilityParams, Warning, assess_frame};
pub use seed::mix_seed;
pub use topdown::{TopDownGrasp, TopDownInfo, TopDownParams, TopDownView, plane_tilt_deg};
pub use traits::{
    ClutterModel, DEFAULT_OBJECT_HEIGHT_M, GraspPlanner, ObjectCountEstimator, Policy, PushPlanner,
};
pub use types::{
    Decision, DistanceMap, GraspCandidate, Outcome, PlanContext, PushPlan, SceneObservation,
};
