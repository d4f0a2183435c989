//! # dispick-sim
//!
//! The tabletop simulator every dispick experiment runs on: a rapier3d world with a table
//! (optionally a bin), a YCB-like object library, seeded heap generation, an exact ray-cast
//! RGB-D camera producing [`dispick_core::RgbdFrame`]s, and a force-limited parallel-jaw gripper
//! executing grasps and pushes given in the camera frame, as a planner emits them.
//!
//! ```
//! use dispick_sim::{generate_pile, ycb_library, Camera, PileParams, Renderer, SceneParams};
//!
//! let library = ycb_library();
//! let (scene, report) = generate_pile(&SceneParams::default(), &PileParams::with_count(3), &library, 7)?;
//! assert_eq!(report.requested, 3);
//! let mut renderer = Renderer::new(Camera::default().scaled(160, 120)?)?;
//! let frame = renderer.render_frame(&scene)?;
//! assert_eq!(frame.width(), 160);
//! # Ok::<(), dispick_sim::SimError>(())
//! ```
//!
//! [`Simulation`] bundles a [`SimConfig`] (scene, heap, gripper, camera) for experiment loops:
//! `new_heap(base_seed, i)` → `observe()` → `grasp(&candidate)` / `push(&plan)`.
//!
//! Units are SI, world z is up, the table top is z = 0. The public API uses f64 nalgebra types;
//! rapier's f32 glam types stay inside the crate.
//!
//! What it is not: a general robot simulator. The gripper floats (no arm dynamics); robot
//! motion time comes from a [`RobotTimeModel`].

mod camera;
mod convert;
mod error;
mod gripper;
mod object_set;
mod objects;
mod pile;
pub mod raycast;
mod robot_time;
mod scene;
mod simulation;
mod texture;

/// The old name of [`raycast`] (exact ray–primitive intersections, not a renderer: the renderer
/// is [`Renderer`]), kept so that code using `dispick_sim::render::...` still builds.
#[deprecated(since = "0.1.0", note = "renamed to `dispick_sim::raycast`")]
pub mod render {
    pub use crate::raycast::*;
}

pub use camera::{Camera, NO_OBJECT, NoiseParams, RenderOutput, Renderer};
pub use error::{Result, SimError};
pub use gripper::{
    EMPTY_CLOSE_OPENING_M, GraspCause, GraspCommand, GraspOutcome, Gripper, GripperParams,
    PushCommand, PushOutcome,
};
pub use object_set::{ObjFileParams, ObjectSet, ObjectSetOptions};
pub use objects::{ObjectSpec, Part, PartShape, ycb_library};
pub use pile::{PileParams, PileReport, generate_pile, heap_seed, pile_kinds, place_on_table};
pub use robot_time::{RobotTimeModel, UrTimeModel};
pub use scene::{
    BinParams, DEFAULT_ROLLING_RESISTANCE_M, FALLEN_BELOW_M, OBSERVE_REST_ANG_RAD_S,
    OBSERVE_REST_LIN_M_S, OBSERVE_RESTART_S, OBSERVE_SETTLE_CAP_S, ObjectId, PhysicsParams, Scene,
    SceneObject, SceneParams, StaticBox, StaticKind,
};
pub use simulation::{SimConfig, Simulation};
pub use texture::Texture;
