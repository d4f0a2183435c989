//! # dispick-push
//!
//! The push-to-move planner of dispick (paper §III-A, spec ALGORITHMS.md §4). When every good
//! grasp sits in clutter, the robot closes its fingers, lowers them behind the clutter and pushes
//! toward the **freest point** of the workspace: the free pixel farthest from any obstacle, found
//! with an exact Euclidean distance transform of the free-space mask.
//!
//! ```
//! use dispick_core::{Background, CameraIntrinsics, DepthImage, Pixel, PushPlanner, RgbdFrame, RgbImage};
//! use dispick_push::{FreestPointPush, PushParams};
//!
//! // A 0.6 m high top-down view of a table with an 8 cm box near the top-left corner.
//! let (w, h) = (160u32, 120u32);
//! let k = CameraIntrinsics::new(150.0, 150.0, 79.5, 59.5, w, h)?;
//! let mut z = vec![0.6f32; (w * h) as usize];
//! for v in 20..40 { for u in 20..40 { z[(v * w + u) as usize] = 0.54; } }
//! let frame = RgbdFrame::new(RgbImage::new(w, h), DepthImage::from_metres(w, h, z)?, k)?
//!     .with_background(Background::Constant(0.6))?;
//! let plan = FreestPointPush::new(PushParams::default())?.plan(&frame, Pixel::new(30.0, 30.0))?;
//! assert!(plan.freest.u > 80.0 && plan.freest.v > 50.0); // far from the box
//! assert!(plan.safe && plan.start.u < 20.0);           // fingers go down behind the box
//! # Ok::<(), dispick_core::Error>(())
//! ```
//!
//! Not for: pushing with a model of object dynamics (this is a geometric heuristic), grasp
//! planning, or anything that needs the colour image.

mod border;
mod planner;
mod singulate;

pub use border::{BorderCut, ImageSide, image_border_cut};
pub use planner::{FreeSpace, FreestPointPush, PushError, PushParams, free_space, free_space_with};
pub use singulate::{SingulateParams, SingulatingPush};
