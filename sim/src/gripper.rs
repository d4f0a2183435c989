//! A floating parallel-jaw gripper (WSG-50-like) and the grasp and push actions.
//!
//! The palm is a kinematic body moved along the action's trajectory; the two fingers are dynamic
//! bodies on prismatic impulse joints (no palm-finger contacts) driven by force-based motors: a
//! velocity motor whose force limit is the grip force to close, a position motor to open. The
//! gripper frame has its origin at the fingertip centre (TCP), x along the closing axis and z
//! up (the approach is along -z).

use crate::camera::Camera;
use crate::convert::{iso_to_pose, vec_from_glam, vec_to_glam};
use crate::error::{Result, SimError, check_non_negative, check_positive};
use crate::robot_time::{RobotTimeModel, UrTimeModel};
use crate::scene::{ObjectId, Scene, TAG_GRIPPER, iso_xyz};
use dispick_core::ParamError;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Geometry, force and motion parameters of the gripper and its actions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GripperParams {
    /// Largest opening between the finger plates (m).
    pub max_opening_m: f64,
    /// Plate width, perpendicular to the closing axis (m).
    pub finger_width_m: f64,
    /// Plate thickness, along the closing axis (m).
    pub finger_thickness_m: f64,
    /// Finger length below the palm (m).
    pub finger_length_m: f64,
    /// Palm thickness (m).
    pub palm_thickness_m: f64,
    /// Mass of each finger (kg).
    pub finger_mass_kg: f64,
    /// Finger friction coefficient.
    pub finger_friction: f64,
    /// Grip force (N): the force limit of each finger's closing motor.
    pub grip_force_n: f64,
    /// Finger closing speed (m/s each).
    pub closing_speed_m_s: f64,
    /// Gain of the term that keeps the two fingers symmetric while closing (1/s).
    pub centring_gain: f64,
    /// Extra opening beyond the commanded one (m).
    pub opening_margin_m: f64,
    /// Fingertips go this far below the grasp point's surface (m).
    pub grasp_depth_m: f64,
    /// Fingertips never go lower than this above the table (m).
    pub table_clearance_m: f64,
    /// Start of the descent above the grasp point (m; raised above nearby objects).
    pub approach_clearance_m: f64,
    /// Fast descent speed (m/s), down to `slow_zone_m` above the target.
    pub descent_speed_m_s: f64,
    /// Slow descent speed near the target (m/s).
    pub slow_descent_speed_m_s: f64,
    /// Height of the slow zone above the grasp point's surface (m).
    pub slow_zone_m: f64,
    /// Force-guarded descent: stop when the contact force on palm and fingers exceeds this (N).
    pub contact_force_limit_n: f64,
    /// A finger slower than this (m/s) ...
    pub stall_speed_m_s: f64,
    /// ... for this long (s) has stalled; closing ends when both have.
    pub stall_time_s: f64,
    /// Closing gives up after this long (s).
    pub close_timeout_s: f64,
    /// Lift height (m).
    pub lift_height_m: f64,
    /// Peak lift speed (m/s; smooth profile).
    pub lift_speed_m_s: f64,
    /// Hold time after the lift (s).
    pub hold_s: f64,
    /// Objects whose centre is above this height (m) after the hold, near the fingers, are
    /// lifted, if they rose with the gripper (by half the lift: `LIFTED_RISE_SHARE`).
    pub lifted_min_height_m: f64,
    /// Push speed (m/s peak; smooth profile).
    pub push_speed_m_s: f64,
    /// Settling time cap after an action (s).
    pub settle_after_s: f64,
}

impl Default for GripperParams {
    fn default() -> Self {
        Self {
            max_opening_m: 0.15,
            finger_width_m: 0.02,
            finger_thickness_m: 0.01,
            finger_length_m: 0.05,
            palm_thickness_m: 0.02,
            finger_mass_kg: 0.1,
            finger_friction: 1.0,
            grip_force_n: 40.0,
            closing_speed_m_s: 0.15,
            centring_gain: 5.0,
            opening_margin_m: 0.01,
            grasp_depth_m: 0.03,
            table_clearance_m: 0.003,
            approach_clearance_m: 0.04,
            descent_speed_m_s: 0.3,
            slow_descent_speed_m_s: 0.08,
            slow_zone_m: 0.02,
            contact_force_limit_n: 10.0,
            stall_speed_m_s: 0.003,
            stall_time_s: 0.05,
            close_timeout_s: 1.0,
            lift_height_m: 0.30,
            lift_speed_m_s: 0.4,
            hold_s: 0.25,
            lifted_min_height_m: 0.10,
            push_speed_m_s: 0.15,
            settle_after_s: 0.5,
        }
    }
}

impl GripperParams {
    /// Check ranges.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        for (n, v) in [
            ("gripper.max_opening_m", self.max_opening_m),
            ("gripper.finger_width_m", self.finger_width_m),
            ("gripper.finger_thickness_m", self.finger_thickness_m),
            ("gripper.finger_length_m", self.finger_length_m),
            ("gripper.palm_thickness_m", self.palm_thickness_m),
            ("gripper.finger_mass_kg", self.finger_mass_kg),
            ("gripper.grip_force_n", self.grip_force_n),
            ("gripper.closing_speed_m_s", self.closing_speed_m_s),
            ("gripper.descent_speed_m_s", self.descent_speed_m_s),
            (
                "gripper.slow_descent_speed_m_s",
                self.slow_descent_speed_m_s,
            ),
            ("gripper.contact_force_limit_n", self.contact_force_limit_n),
            ("gripper.stall_speed_m_s", self.stall_speed_m_s),
            ("gripper.close_timeout_s", self.close_timeout_s),
            ("gripper.lift_speed_m_s", self.lift_speed_m_s),
            ("gripper.push_speed_m_s", self.push_speed_m_s),
        ] {
            check_positive(n, v)?;
        }
        for (n, v) in [
            ("gripper.finger_friction", self.finger_friction),
            ("gripper.centring_gain", self.centring_gain),
            ("gripper.opening_margin_m", self.opening_margin_m),
            ("gripper.grasp_depth_m", self.grasp_depth_m),
            ("gripper.table_clearance_m", self.table_clearance_m),
            ("gripper.approach_clearance_m", self.approach_clearance_m),
            ("gripper.slow_zone_m", self.slow_zone_m),
            ("gripper.stall_time_s", self.stall_time_s),
            ("gripper.lift_height_m", self.lift_height_m),
            ("gripper.hold_s", self.hold_s),
            ("gripper.lifted_min_height_m", self.lifted_min_height_m),
            ("gripper.settle_after_s", self.settle_after_s),
        ] {
            check_non_negative(n, v)?;
        }
        if self.max_opening_m > 0.5 {
            return Err(ParamError::new(
                "gripper.max_opening_m",
                format!("must be <= 0.5 m, got {}", self.max_opening_m),
            ));
        }
        Ok(())
    }
}

/// A grasp as a planner emits it, in the camera frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraspCommand {
    /// Grasp centre on the object's surface, camera frame (m).
    pub point_camera_m: Point3<f64>,
    /// Closing axis in the image, from +u toward +v (rad).
    pub angle_rad: f64,
    /// Opening before the descent (m; clamped to the gripper's range).
    pub opening_m: f64,
    /// How far below the grasp point the fingertips close (m; clamped to
    /// `[0, finger_length_m]`); `None` = the gripper's `grasp_depth_m`.
    #[serde(default)]
    pub grasp_depth_m: Option<f64>,
}

impl GraspCommand {
    /// From a planner's candidate.
    pub fn from_candidate(c: &dispick_core::GraspCandidate) -> Self {
        Self {
            point_camera_m: c.point_camera_m,
            angle_rad: c.angle_rad,
            opening_m: c.opening_m,
            grasp_depth_m: c.grasp_depth_m,
        }
    }
}

/// A push as a planner emits it, in the camera frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PushCommand {
    /// Start of the push (camera frame, m; only its table-plane position is used).
    pub start_camera_m: Point3<f64>,
    /// End of the push (camera frame, m).
    pub end_camera_m: Point3<f64>,
    /// Height of the fingertips above the support (the table top) during the push (m).
    pub push_height_m: f64,
}

impl PushCommand {
    /// From a planner's push plan.
    pub fn from_plan(p: &dispick_core::PushPlan) -> Self {
        Self {
            start_camera_m: p.start_camera_m,
            end_camera_m: p.end_camera_m,
            push_height_m: p.push_height_m,
        }
    }
}

/// Why a grasp ended as it did, from the simulator's ground truth (never seen by a planner).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspCause {
    /// One object lifted and held.
    Success,
    /// Two or more objects lifted and held.
    MultiPick,
    /// The force-guarded descent stopped on contact above the target depth, and nothing was
    /// held (the contact may be with the target or a neighbour; see
    /// [`GraspOutcome::descent_contacts`]).
    DescentCollision,
    /// No object lay between the plates at closing height.
    Missed,
    /// Something lay between the plates, but the fingers closed on nothing (it was squeezed
    /// out).
    EmptyClose,
    /// The fingers closed on an object, which was not above the lift threshold after the lift.
    SlippedLift,
    /// Held after the lift, dropped during the hold.
    SlippedHold,
    /// The command could not be executed (off the table, a vertical closing axis).
    Invalid,
}

impl GraspCause {
    /// Every cause, in table order.
    pub const ALL: [GraspCause; 8] = [
        GraspCause::Success,
        GraspCause::MultiPick,
        GraspCause::DescentCollision,
        GraspCause::Missed,
        GraspCause::EmptyClose,
        GraspCause::SlippedLift,
        GraspCause::SlippedHold,
        GraspCause::Invalid,
    ];

    /// The snake_case name used in records and tables.
    pub fn name(&self) -> &'static str {
        match self {
            GraspCause::Success => "success",
            GraspCause::MultiPick => "multi_pick",
            GraspCause::DescentCollision => "descent_collision",
            GraspCause::Missed => "missed",
            GraspCause::EmptyClose => "empty_close",
            GraspCause::SlippedLift => "slipped_lift",
            GraspCause::SlippedHold => "slipped_hold",
            GraspCause::Invalid => "invalid",
        }
    }
}

/// Fingers closer than this (m) at the end of closing hold nothing between them.
pub const EMPTY_CLOSE_OPENING_M: f64 = 0.002;

/// An object counts as lifted only when its centre rose by at least this share of the lift
/// height with the gripper (docs/SIMULATION.md, "success test").
pub const LIFTED_RISE_SHARE: f64 = 0.5;

/// What a grasp did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraspOutcome {
    /// Why it ended as it did (ground truth).
    pub cause: GraspCause,
    /// Objects touching the gripper when the guarded descent stopped early (empty otherwise).
    pub descent_contacts: Vec<ObjectId>,
    /// Objects between the finger plates at closing height, before closing.
    pub between_plates: Vec<ObjectId>,
    /// Fingertip height (world z, m) where the descent ended.
    pub tip_height_m: f64,
    /// At least one object was lifted and held.
    pub success: bool,
    /// The lifted objects (removed from the scene).
    pub lifted: Vec<ObjectId>,
    /// Names of the lifted objects.
    pub lifted_names: Vec<String>,
    /// Two or more objects were lifted.
    pub multi_pick: bool,
    /// Objects lost during the action (removed from the scene).
    pub lost: Vec<ObjectId>,
    /// The force-guarded descent stopped before the target depth.
    pub contact_stopped_early: bool,
    /// Finger opening when closing ended (m).
    pub final_opening_m: f64,
    /// Simulated time of the action (s).
    pub sim_seconds: f64,
    /// Robot motion time from the time model (s).
    pub robot_seconds: f64,
}

/// What a push did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PushOutcome {
    /// Objects displaced by more than 5 mm.
    pub moved: Vec<ObjectId>,
    /// Displacement (m, horizontal) of every object that was present, in id order.
    pub displacements: Vec<(ObjectId, f64)>,
    /// Objects lost during the action (removed from the scene).
    pub lost: Vec<ObjectId>,
    /// The descent met an obstacle above push height: the push was not executed.
    pub blocked: bool,
    /// Simulated time of the action (s).
    pub sim_seconds: f64,
    /// Robot motion time from the time model (s).
    pub robot_seconds: f64,
}

impl PushOutcome {
    /// Whether any object moved.
    pub fn any_moved(&self) -> bool {
        !self.moved.is_empty()
    }
}

struct GripperBodies {
    palm: RigidBodyHandle,
    fingers: [RigidBodyHandle; 2],
    joints: [ImpulseJointHandle; 2],
    colliders: Vec<ColliderHandle>,
}

/// The gripper: parameters plus a robot time model.
#[derive(Debug, Clone)]
pub struct Gripper {
    params: GripperParams,
    time_model: Arc<dyn RobotTimeModel>,
}

/// Tag a physics failure with the action phase it happened in.
fn in_phase(e: SimError, phase: &str) -> SimError {
    match e {
        SimError::NonFinite { what, time_s } => SimError::NonFinite {
            what: format!("{what} during {phase}"),
            time_s,
        },
        SimError::Explosion {
            what,
            speed_m_s,
            limit_m_s,
            time_s,
        } => SimError::Explosion {
            what: format!("{what} during {phase}"),
            speed_m_s,
            limit_m_s,
            time_s,
        },
        other => other,
    }
}

fn smooth(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    0.5 - 0.5 * (std::f64::consts::PI * s).cos()
}

fn yaw_rot(yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
}

impl Gripper {
    /// A gripper timed by dispick-robot's UR10 model of the default tabletop cell.
    pub fn new(params: GripperParams) -> Result<Self> {
        Self::with_time_model(params, Arc::new(UrTimeModel::ur10_tabletop()?))
    }

    /// A gripper with a given robot time model.
    pub fn with_time_model(
        params: GripperParams,
        time_model: Arc<dyn RobotTimeModel>,
    ) -> Result<Self> {
        params.validate()?;
        Ok(Self { params, time_model })
    }

    /// The parameters.
    pub fn params(&self) -> &GripperParams {
        &self.params
    }

    fn spawn(&self, scene: &mut Scene, tcp: &Isometry3<f64>, half_gap: f64) -> GripperBodies {
        let p = &self.params;
        let t = p.finger_thickness_m;
        let l = p.finger_length_m;
        let palm_half = [
            p.max_opening_m / 2.0 + t,
            p.finger_width_m / 2.0,
            p.palm_thickness_m / 2.0,
        ];
        let world = &mut scene.world;
        let palm = world.insert_body(
            RigidBodyBuilder::kinematic_position_based()
                .pose(iso_to_pose(tcp))
                .build(),
        );
        let palm_c = ColliderBuilder::cuboid(
            palm_half[0] as f32,
            palm_half[1] as f32,
            palm_half[2] as f32,
        )
        .translation(Vector::new(0.0, 0.0, (l + p.palm_thickness_m / 2.0) as f32))
        .friction(p.finger_friction as f32)
        .user_data(TAG_GRIPPER)
        .build();
        let mut colliders = vec![world.insert_collider(palm_c, Some(palm))];
        let mut fingers = Vec::new();
        let mut joints = Vec::new();
        let volume = t * p.finger_width_m * l;
        for sign in [1.0f64, -1.0] {
            let c = half_gap + t / 2.0;
            let pose = tcp * Translation3::new(sign * c, 0.0, l / 2.0);
            let body = world.insert_body(
                RigidBodyBuilder::dynamic()
                    .pose(iso_to_pose(&pose))
                    .can_sleep(false)
                    .build(),
            );
            let col = ColliderBuilder::cuboid(
                (t / 2.0) as f32,
                (p.finger_width_m / 2.0) as f32,
                (l / 2.0) as f32,
            )
            .density((p.finger_mass_kg / volume) as f32)
            .friction(p.finger_friction as f32)
            .restitution(0.0)
            .user_data(TAG_GRIPPER)
            .build();
            colliders.push(world.insert_collider(col, Some(body)));
            let axis = Vector::new(sign as f32, 0.0, 0.0);
            let lo = t / 2.0;
            let hi = p.max_opening_m / 2.0 + t / 2.0;
            let joint = PrismaticJointBuilder::new(axis)
                .local_anchor1(Vector::new(0.0, 0.0, (l / 2.0) as f32))
                .local_anchor2(Vector::ZERO)
                .limits([lo as f32, hi as f32])
                .motor_model(MotorModel::ForceBased)
                .motor_position(c as f32, 2000.0, 100.0)
                .motor_max_force(200.0)
                .contacts_enabled(false)
                .build();
            joints.push(world.insert_impulse_joint(palm, body, joint));
            fingers.push(body);
        }
        GripperBodies {
            palm,
            fingers: [fingers[0], fingers[1]],
            joints: [joints[0], joints[1]],
            colliders,
        }
    }

    fn remove(&self, scene: &mut Scene, g: GripperBodies) {
        for b in g.fingers {
            scene.world.remove_body(b);
        }
        scene.world.remove_body(g.palm);
        scene.world.wake_up_all(false);
    }

    /// Finger coordinates (distance of each finger centre from the TCP along its axis) and
    /// their outward speeds.
    fn finger_state(&self, scene: &Scene, g: &GripperBodies) -> ([f64; 2], [f64; 2]) {
        let palm = scene.body_pose(g.palm);
        let axis = palm.rotation * Vector3::x();
        let mut a = [0.0; 2];
        let mut v = [0.0; 2];
        for (i, (f, s)) in g.fingers.iter().zip([1.0, -1.0]).enumerate() {
            if let Some(b) = scene.world.bodies.get(*f) {
                let p = vec_from_glam(b.translation()) - palm.translation.vector;
                a[i] = s * p.dot(&axis);
                v[i] = s * vec_from_glam(b.linvel()).dot(&axis);
            }
        }
        (a, v)
    }

    fn set_motors(
        &self,
        scene: &mut Scene,
        g: &GripperBodies,
        close: Option<[f64; 2]>,
        open_to: f64,
    ) {
        for (i, j) in g.joints.iter().enumerate() {
            if let Some(joint) = scene.world.impulse_joints.get_mut(*j, true) {
                match close {
                    Some(vel) => {
                        joint
                            .data
                            .set_motor(JointAxis::LinX, 0.0, vel[i] as f32, 0.0, 2000.0);
                        joint
                            .data
                            .set_motor_max_force(JointAxis::LinX, self.params.grip_force_n as f32);
                    }
                    None => {
                        joint
                            .data
                            .set_motor(JointAxis::LinX, open_to as f32, 0.0, 2000.0, 100.0);
                        joint.data.set_motor_max_force(JointAxis::LinX, 200.0);
                    }
                }
            }
        }
    }

    /// Every contact of the gripper with something else during the last step: (impulse, the
    /// other collider).
    fn contacts<'a>(
        &self,
        scene: &'a Scene,
        g: &'a GripperBodies,
    ) -> impl Iterator<Item = (f64, ColliderHandle)> + 'a {
        g.colliders.iter().flat_map(move |c| {
            scene
                .world
                .narrow_phase
                .contact_pairs_with(*c)
                .filter_map(move |pair| {
                    let other = if pair.collider1 == *c {
                        pair.collider2
                    } else {
                        pair.collider1
                    };
                    (!g.colliders.contains(&other))
                        .then(|| (pair.total_impulse_magnitude() as f64, other))
                })
        })
    }

    /// Sum of the contact forces (N) between the gripper and everything else during the last step.
    fn contact_force(&self, scene: &Scene, g: &GripperBodies) -> f64 {
        let dt = scene.params().physics.dt;
        self.contacts(scene, g).map(|(i, _)| i / dt).sum()
    }

    /// Objects (id order) in contact with the gripper during the last step.
    fn contact_objects(&self, scene: &Scene, g: &GripperBodies) -> Vec<ObjectId> {
        let mut ids: Vec<ObjectId> = self
            .contacts(scene, g)
            .filter(|(i, _)| *i > 0.0)
            .filter_map(|(_, other)| {
                let col = scene.world.colliders.get(other)?;
                (col.user_data < (1u128 << 64)).then_some(ObjectId(col.user_data as u32))
            })
            .collect();
        ids.sort();
        ids.dedup();
        ids
    }

    fn move_palm(&self, scene: &mut Scene, g: &GripperBodies, tcp: &Isometry3<f64>) -> Result<()> {
        if let Some(b) = scene.world.bodies.get_mut(g.palm) {
            b.set_next_kinematic_position(iso_to_pose(tcp));
        }
        scene.step()
    }

    /// Highest object point (AABB top) within `radius` of (x, y), or the table top.
    fn top_near(&self, scene: &Scene, x: f64, y: f64, radius: f64) -> f64 {
        let mut top: f64 = 0.0;
        for id in scene.object_ids() {
            if let Ok((lo, hi)) = scene.object_aabb(id) {
                let dx = (x - x.clamp(lo.x, hi.x)).abs();
                let dy = (y - y.clamp(lo.y, hi.y)).abs();
                if dx * dx + dy * dy <= radius * radius {
                    top = top.max(hi.z);
                }
            }
        }
        top
    }

    /// Descend from `start` toward `target_z` with the force guard; returns (stopped early, tip z).
    fn guarded_descent(
        &self,
        scene: &mut Scene,
        g: &GripperBodies,
        start: &Isometry3<f64>,
        target_z: f64,
        slow_from_z: f64,
    ) -> Result<(bool, f64)> {
        let p = &self.params;
        let dt = scene.params().physics.dt;
        let mut z = start.translation.z;
        let max_steps =
            (((z - target_z).max(0.0) / p.slow_descent_speed_m_s) / dt).ceil() as usize + 10;
        for _ in 0..max_steps {
            if z <= target_z {
                return Ok((false, z));
            }
            let v = if z > slow_from_z {
                p.descent_speed_m_s
            } else {
                p.slow_descent_speed_m_s
            };
            z = (z - v * dt).max(target_z);
            let tcp = iso_xyz(start.translation.x, start.translation.y, z, start.rotation);
            self.move_palm(scene, g, &tcp)
                .map_err(|e| in_phase(e, "descent"))?;
            if self.contact_force(scene, g) > p.contact_force_limit_n {
                return Ok((z > target_z + 1e-4, z));
            }
        }
        Ok((false, z))
    }

    fn lift(
        &self,
        scene: &mut Scene,
        g: &GripperBodies,
        from: &Isometry3<f64>,
        height: f64,
    ) -> Result<Isometry3<f64>> {
        let p = &self.params;
        let dt = scene.params().physics.dt;
        let duration = std::f64::consts::PI * height / (2.0 * p.lift_speed_m_s);
        let steps = (duration / dt).ceil().max(1.0) as usize;
        let mut tcp = *from;
        for k in 1..=steps {
            let z = from.translation.z + height * smooth(k as f64 / steps as f64);
            tcp = iso_xyz(from.translation.x, from.translation.y, z, from.rotation);
            self.move_palm(scene, g, &tcp)
                .map_err(|e| in_phase(e, "lift"))?;
        }
        Ok(tcp)
    }

    fn finish(&self, scene: &mut Scene, g: GripperBodies) -> Result<Vec<ObjectId>> {
        self.remove(scene, g);
        let p = &self.params;
        scene
            .settle(p.settle_after_s, 0.02, 0.2)
            .map_err(|e| in_phase(e, "settling after the action"))?;
        Ok(scene.remove_lost())
    }

    /// Where a grasp command goes in the world: the point on the surface, the closing axis's yaw
    /// about world z and the height the descent aims for (the grasp depth below the surface,
    /// never closer to the table than the clearance).
    fn grasp_target(&self, camera: &Camera, cmd: &GraspCommand) -> Result<(Point3<f64>, f64, f64)> {
        let p = &self.params;
        let pw = camera.camera_to_world(&cmd.point_camera_m);
        let axis_w = camera.camera_dir_to_world(&Vector3::new(
            cmd.angle_rad.cos(),
            cmd.angle_rad.sin(),
            0.0,
        ));
        if axis_w.xy().norm() < 1e-6 {
            return Err(SimError::InvalidAction(
                "closing axis is vertical in the world".into(),
            ));
        }
        let depth = cmd
            .grasp_depth_m
            .unwrap_or(p.grasp_depth_m)
            .clamp(0.0, p.finger_length_m);
        let target_z = (pw.z - depth).max(p.table_clearance_m);
        Ok((pw, axis_w.y.atan2(axis_w.x), target_z))
    }

    /// The robot seconds [`Gripper::execute_grasp`] would charge for `cmd` if the descent
    /// reached its target height: the time model's pick cycle, computed without touching a
    /// scene (a rule that weighs time asks this before it chooses). Errors: a non-finite
    /// command, a vertical closing axis, an unreachable pose.
    pub fn planned_pick_seconds(&self, camera: &Camera, cmd: &GraspCommand) -> Result<f64> {
        if !(cmd.point_camera_m.iter().all(|v| v.is_finite()) && cmd.angle_rad.is_finite()) {
            return Err(SimError::InvalidAction(
                "grasp command must be finite".into(),
            ));
        }
        let (pw, yaw, target_z) = self.grasp_target(camera, cmd)?;
        self.time_model
            .pick_seconds(&Point3::new(pw.x, pw.y, target_z), yaw)
    }

    /// Execute a grasp given in the camera frame: open, move above the point, turn to the angle,
    /// force-guarded descent, close until both fingers stall, lift, hold; lifted objects are
    /// removed from the scene.
    pub fn execute_grasp(
        &self,
        scene: &mut Scene,
        camera: &Camera,
        cmd: &GraspCommand,
    ) -> Result<GraspOutcome> {
        let p = &self.params;
        if !(cmd.point_camera_m.iter().all(|v| v.is_finite())
            && cmd.angle_rad.is_finite()
            && cmd.opening_m.is_finite())
        {
            return Err(SimError::InvalidAction(
                "grasp command must be finite".into(),
            ));
        }
        if cmd.grasp_depth_m.is_some_and(|d| !d.is_finite()) {
            return Err(SimError::InvalidAction("grasp depth must be finite".into()));
        }
        if cmd.opening_m < 0.0 {
            return Err(SimError::InvalidAction(format!(
                "negative opening {}",
                cmd.opening_m
            )));
        }
        let (pw, yaw, target_z) = self.grasp_target(camera, cmd)?;
        let th = scene.params().table_half_m;
        if pw.x.abs() > th || pw.y.abs() > th {
            return Err(SimError::InvalidAction(format!(
                "grasp point ({:.3}, {:.3}) is off the table",
                pw.x, pw.y
            )));
        }
        let rot = yaw_rot(yaw);
        let t0 = scene.time_s();
        let half_gap =
            ((cmd.opening_m + p.opening_margin_m) / 2.0).clamp(0.0, p.max_opening_m / 2.0);
        let footprint = p.max_opening_m / 2.0 + p.finger_thickness_m + 0.02;
        let start_z =
            (pw.z + p.approach_clearance_m).max(self.top_near(scene, pw.x, pw.y, footprint) + 0.01);
        // An unreachable grasp is refused before anything moves: refused after the physics, the
        // objects it lifted would leave the scene with the error, unreported.
        let planned_seconds = self
            .time_model
            .pick_seconds(&Point3::new(pw.x, pw.y, target_z), yaw)?;
        let start = iso_xyz(pw.x, pw.y, start_z, rot);
        let g = self.spawn(scene, &start, half_gap);
        let (stopped_early, tip_z) =
            match self.guarded_descent(scene, &g, &start, target_z, pw.z + p.slow_zone_m) {
                Ok(r) => r,
                Err(e) => {
                    self.remove(scene, g);
                    return Err(e);
                }
            };
        let descent_contacts = if stopped_early {
            self.contact_objects(scene, &g)
        } else {
            Vec::new()
        };
        let at = iso_xyz(pw.x, pw.y, tip_z, rot);
        let between_plates = scene.objects_in_box(
            &(at * Translation3::new(0.0, 0.0, p.finger_length_m / 2.0)),
            [half_gap, p.finger_width_m / 2.0, p.finger_length_m / 2.0],
        );
        let result = self.close_lift_hold(scene, &g, &at);
        let (final_opening, held_after_lift, lifted) = match result {
            Ok(r) => r,
            Err(e) => {
                self.remove(scene, g);
                return Err(e);
            }
        };
        let mut names = Vec::new();
        for id in &lifted {
            names.push(scene.remove_object(*id)?.name.clone());
        }
        let lost = self.finish(scene, g)?;
        let robot_seconds = self
            .time_model
            .pick_seconds(&Point3::new(pw.x, pw.y, tip_z), yaw)
            .unwrap_or(planned_seconds);
        let cause = match lifted.len() {
            1 => GraspCause::Success,
            n if n >= 2 => GraspCause::MultiPick,
            _ if stopped_early => GraspCause::DescentCollision,
            _ if between_plates.is_empty() => GraspCause::Missed,
            _ if final_opening < EMPTY_CLOSE_OPENING_M => GraspCause::EmptyClose,
            _ if held_after_lift == 0 => GraspCause::SlippedLift,
            _ => GraspCause::SlippedHold,
        };
        Ok(GraspOutcome {
            cause,
            descent_contacts,
            between_plates,
            tip_height_m: tip_z,
            success: !lifted.is_empty(),
            multi_pick: lifted.len() >= 2,
            lifted,
            lifted_names: names,
            lost,
            contact_stopped_early: stopped_early,
            final_opening_m: final_opening,
            sim_seconds: scene.time_s() - t0,
            robot_seconds,
        })
    }

    fn close_lift_hold(
        &self,
        scene: &mut Scene,
        g: &GripperBodies,
        at: &Isometry3<f64>,
    ) -> Result<(f64, usize, Vec<ObjectId>)> {
        let p = &self.params;
        let dt = scene.params().physics.dt;
        let stall_steps = ((p.stall_time_s / dt).round() as usize).max(1);
        let max_steps = (p.close_timeout_s / dt).ceil() as usize;
        let mut still = 0usize;
        for k in 0..max_steps {
            let (a, v) = self.finger_state(scene, g);
            let e = a[0] - a[1];
            let vc = p.closing_speed_m_s;
            let corr = (p.centring_gain * e).clamp(-vc, vc);
            self.set_motors(scene, g, Some([-(vc + corr), -(vc - corr)]), 0.0);
            self.move_palm(scene, g, at)
                .map_err(|e| in_phase(e, "closing"))?;
            if k >= stall_steps && v[0].abs() < p.stall_speed_m_s && v[1].abs() < p.stall_speed_m_s
            {
                still += 1;
                if still >= stall_steps {
                    break;
                }
            } else {
                still = 0;
            }
        }
        let (a, _) = self.finger_state(scene, g);
        let opening = (a[0] + a[1] - p.finger_thickness_m).max(0.0);
        // Each object's height before the lift: held objects rise with the gripper.
        let before: Vec<(ObjectId, f64)> = scene
            .object_ids()
            .into_iter()
            .map(|id| Ok((id, scene.object_pose(id)?.translation.vector.z)))
            .collect::<Result<_>>()?;
        let top = self.lift(scene, g, at, p.lift_height_m)?;
        let after_lift = self.held(scene, &top, &before)?.len();
        let hold_steps = (p.hold_s / dt).round() as usize;
        for _ in 0..hold_steps {
            self.move_palm(scene, g, &top)
                .map_err(|e| in_phase(e, "hold"))?;
        }
        let lifted = self.held(scene, &top, &before)?;
        Ok((opening, after_lift, lifted))
    }

    /// Objects above the lift threshold whose centre is near the fingers at `top` and that
    /// rose with the gripper: at least half the lift above their height `before` it (an
    /// object standing tall on the table, or resting high on the pile, next to the fingers
    /// is not lifted).
    fn held(
        &self,
        scene: &Scene,
        top: &Isometry3<f64>,
        before: &[(ObjectId, f64)],
    ) -> Result<Vec<ObjectId>> {
        let p = &self.params;
        let inv = top.inverse();
        let mut lifted = Vec::new();
        for &(id, z0) in before {
            let c = scene.object_pose(id)?.translation.vector;
            let local = inv * Point3::from(c);
            if c.z > p.lifted_min_height_m
                && c.z - z0 >= LIFTED_RISE_SHARE * p.lift_height_m
                && local.x.abs() <= p.max_opening_m / 2.0 + 0.05
                && local.y.abs() <= 0.12
                && local.z > -0.25
            {
                lifted.push(id);
            }
        }
        Ok(lifted)
    }

    /// Execute a push given in the camera frame: close, move above the start, descend to push
    /// height above the table (force guarded: an obstacle above push height blocks the push),
    /// move straight to the end, lift.
    pub fn execute_push(
        &self,
        scene: &mut Scene,
        camera: &Camera,
        cmd: &PushCommand,
    ) -> Result<PushOutcome> {
        let p = &self.params;
        if !(cmd.start_camera_m.iter().all(|v| v.is_finite())
            && cmd.end_camera_m.iter().all(|v| v.is_finite())
            && cmd.push_height_m.is_finite())
        {
            return Err(SimError::InvalidAction(
                "push command must be finite".into(),
            ));
        }
        if cmd.push_height_m < 0.0 {
            return Err(SimError::InvalidAction(format!(
                "negative push height {}",
                cmd.push_height_m
            )));
        }
        let s = camera.camera_to_world(&cmd.start_camera_m);
        let e = camera.camera_to_world(&cmd.end_camera_m);
        let th = scene.params().table_half_m;
        for q in [&s, &e] {
            if q.x.abs() > th || q.y.abs() > th {
                return Err(SimError::InvalidAction(format!(
                    "push point ({:.3}, {:.3}) is off the table",
                    q.x, q.y
                )));
            }
        }
        let dir = Vector3::new(e.x - s.x, e.y - s.y, 0.0);
        let length = dir.norm();
        // Closing axis across the push: the long palm then trails behind the closed fingers
        // instead of sweeping over the objects ahead.
        let yaw = if length > 1e-9 {
            dir.y.atan2(dir.x) + std::f64::consts::FRAC_PI_2
        } else {
            0.0
        };
        let rot = yaw_rot(yaw);
        let t0 = scene.time_s();
        let before: Vec<(ObjectId, Vector3<f64>)> = scene
            .object_ids()
            .into_iter()
            .filter_map(|id| {
                scene
                    .object_pose(id)
                    .ok()
                    .map(|q| (id, q.translation.vector))
            })
            .collect();
        let z_push = cmd.push_height_m.max(p.table_clearance_m);
        let footprint = p.finger_thickness_m + p.finger_width_m + 0.01;
        let start_z =
            (z_push + p.approach_clearance_m).max(self.top_near(scene, s.x, s.y, footprint) + 0.01);
        // As for a grasp: an unreachable push is refused before anything moves.
        let planned_seconds = self.time_model.push_seconds(
            &Point3::new(s.x, s.y, z_push),
            &Point3::new(e.x, e.y, z_push),
        )?;
        let start = iso_xyz(s.x, s.y, start_z, rot);
        let g = self.spawn(scene, &start, 0.0);
        let run = (|| -> Result<(bool, f64, Isometry3<f64>)> {
            self.set_motors(
                scene,
                &g,
                Some([-p.closing_speed_m_s, -p.closing_speed_m_s]),
                0.0,
            );
            let (blocked, z) =
                self.guarded_descent(scene, &g, &start, z_push, z_push + p.slow_zone_m)?;
            let mut tcp = iso_xyz(s.x, s.y, z, rot);
            if !blocked && length > 1e-9 {
                let dt = scene.params().physics.dt;
                let duration = std::f64::consts::PI * length / (2.0 * p.push_speed_m_s);
                let steps = (duration / dt).ceil().max(1.0) as usize;
                for k in 1..=steps {
                    let f = smooth(k as f64 / steps as f64);
                    tcp = iso_xyz(s.x + f * dir.x, s.y + f * dir.y, z, rot);
                    self.move_palm(scene, &g, &tcp)
                        .map_err(|e| in_phase(e, "push stroke"))?;
                }
            }
            let up = self.lift(scene, &g, &tcp, 0.1)?;
            Ok((blocked, z, up))
        })();
        let (blocked, z, up) = match run {
            Ok(r) => r,
            Err(err) => {
                self.remove(scene, g);
                return Err(err);
            }
        };
        let lost = self.finish(scene, g)?;
        let mut displacements = Vec::new();
        let mut moved = Vec::new();
        for (id, p0) in before {
            if lost.contains(&id) {
                continue;
            }
            if let Ok(q) = scene.object_pose(id) {
                let d = (q.translation.vector - p0).xy().norm();
                displacements.push((id, d));
                if d > 0.005 {
                    moved.push(id);
                }
            }
        }
        let robot_seconds = self
            .time_model
            .push_seconds(
                &Point3::new(s.x, s.y, z),
                &Point3::new(up.translation.x, up.translation.y, z),
            )
            .unwrap_or(planned_seconds);
        Ok(PushOutcome {
            moved,
            displacements,
            lost,
            blocked,
            sim_seconds: scene.time_s() - t0,
            robot_seconds,
        })
    }
}

#[allow(dead_code)]
fn _unused(v: Vector3<f64>) -> Vector {
    vec_to_glam(&v)
}
