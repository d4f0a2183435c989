//! # dispick
//!
//! Learning-free robotic picking of unknown objects from clutter, after "Domain-Independent
//! Disperse and Pick method for Robotic Grasping". This facade composes the component crates:
//!
//! - [`clutter`] (dispick-clutter): Feature Congestion clutter map → global and local clutter;
//! - [`grasp`] (dispick-grasp): the GDI grasp planner;
//! - [`kestimate`] (dispick-kestimate): k for k-means from area and clutter;
//! - [`push`] (dispick-push): push-to-move toward the freest point;
//! - [`robot_kinematics`] (dispick-robot): UR kinematics and motion time, composed by
//!   [`robot`] into base-frame poses, IK and reachability for each decision;
//!
//! and adds the paper's decision rule ([`PolicyParams`], [`choose`]) in a [`Picker`], with the four
//! variants of the paper's Table I ([`Variant`]). Every component is a trait object, so any part
//! can be replaced by the user's own (`Picker::builder().grasp_planner(MyPlanner)`).
//!
//! ```
//! use dispick::{Picker, Variant, core::*};
//!
//! // A synthetic 160x120 top-down frame: a table at 0.6 m with one 4 x 8 cm box.
//! let (w, h) = (160u32, 120u32);
//! let k = CameraIntrinsics::new(150.0, 150.0, 79.5, 59.5, w, h)?;
//! let mut z = vec![0.6f32; (w * h) as usize];
//! for v in 40..80 { for u in 70..90 { z[(v * w + u) as usize] = 0.55; } }
//! let rgb = RgbImage::from_fn(w, h, |u, v| image::Rgb([(u * 3) as u8, (v * 2) as u8, 90]));
//! let frame = RgbdFrame::new(rgb, DepthImage::from_metres(w, h, z)?, k)?
//!     .with_background(Background::Constant(0.6))?;
//! let mut picker = Picker::variant(Variant::DisperseGrasp, 7)?;
//! let (decision, trace) = picker.decide_traced(&frame)?;
//! assert_ne!(decision.kind(), "done");
//! assert!(trace.global_clutter.is_some() && !trace.candidates.is_empty());
//! # Ok::<(), dispick::core::Error>(())
//! ```
//!
//! [`config`] reads the parameter files (`[gdi]`, `[policy]`, `[push]`, `[singulate]`,
//! `[kmodel]`) that override a variant, and [`document`] is the JSON decision document of `dispick plan --json`
//! (shared by the CLI and the Python package).
//!
//! Feature `parallel` (off by default): the clutter map's rows run on rayon's thread pool
//! (`dispick-clutter/parallel`), with identical output.
//!
//! Not for: driving a robot or a camera (the [`robot`] module computes poses, joints and times;
//! talking to the controller is the user's), or learned grasping.

pub use dispick_clutter as clutter;
pub use dispick_core as core;
pub use dispick_grasp as grasp;
pub use dispick_kestimate as kestimate;
pub use dispick_push as push;
pub use image;

pub mod config;
pub mod document;
mod picker;
mod policy;
pub mod robot;

pub use dispick_robot as robot_kinematics;
pub use picker::{
    DecisionTrace, Picker, PickerBuilder, StageTimings, TopDownTrace, Variant, grasp_optim_params,
    mix_seed,
};
pub use policy::{Choice, PolicyParams, Reason, RuleInput, choose, choose_with};
pub use robot::{CameraMount, PickTimer, RobotCell, RobotPlan};
