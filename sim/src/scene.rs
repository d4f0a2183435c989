//! The simulated tabletop: physics world, table, optional bin walls, objects, lost-object detection.

use crate::convert::{iso_to_pose, pose_to_iso, vec_from_glam, vec_to_glam};
use crate::error::{Result, SimError, check_non_negative, check_positive};
use crate::objects::{ObjectSpec, PartShape};
use dispick_core::ParamError;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Identifier of an object in a [`Scene`] (never reused within a scene).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct ObjectId(pub u32);

impl std::fmt::Display for ObjectId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "#{}", self.0)
    }
}

/// Integration and contact parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PhysicsParams {
    /// Fixed time step (s); 1/240 is PyBullet's default.
    pub dt: f64,
    /// Solver iterations per step.
    pub solver_iterations: usize,
    /// Recycle contact manifolds between steps (rapier's default `true` lets fingers sink into
    /// objects by 20-37 mm; off by default here).
    pub contact_recycling: bool,
    /// Natural frequency of dynamic-dynamic contacts (Hz).
    pub contact_frequency_hz: f64,
    /// Damping ratio of dynamic-dynamic contacts.
    pub contact_damping_ratio: f64,
    /// Natural frequency of contacts with fixed bodies (Hz).
    pub static_contact_frequency_hz: f64,
    /// Damping ratio of contacts with fixed bodies.
    pub static_contact_damping_ratio: f64,
    /// Penetration allowed without correction (m).
    pub allowed_linear_error_m: f64,
    /// Linear damping of objects (1/s).
    pub object_linear_damping: f64,
    /// Angular damping of objects (1/s); helps cylinders and balls stop rolling.
    pub object_angular_damping: f64,
    /// Rolling resistance against the table, as a lever arm (m): an object rolling on the
    /// table feels a torque of this times its normal load, against its rolling (rapier has no
    /// rolling resistance; docs/SIMULATION.md gives the source). 0 turns it off.
    #[serde(default = "default_rolling_resistance")]
    pub rolling_resistance_m: f64,
    /// Gravity (m/s², along -z).
    pub gravity: f64,
    /// Any body faster than this (m/s) aborts the simulation with [`SimError::Explosion`].
    pub max_speed_m_s: f64,
}

/// Default rolling-resistance lever arm (m): hard plastic, wood, card and tinplate on a wooden
/// or laminate tabletop (docs/SIMULATION.md).
pub const DEFAULT_ROLLING_RESISTANCE_M: f64 = 0.0005;

fn default_rolling_resistance() -> f64 {
    DEFAULT_ROLLING_RESISTANCE_M
}

impl Default for PhysicsParams {
    fn default() -> Self {
        Self {
            dt: 1.0 / 240.0,
            solver_iterations: 4,
            contact_recycling: false,
            contact_frequency_hz: 240.0,
            contact_damping_ratio: 1.0,
            static_contact_frequency_hz: 240.0,
            static_contact_damping_ratio: 1.0,
            allowed_linear_error_m: 0.001,
            object_linear_damping: 0.1,
            object_angular_damping: 1.0,
            rolling_resistance_m: DEFAULT_ROLLING_RESISTANCE_M,
            gravity: 9.81,
            max_speed_m_s: 10.0,
        }
    }
}

impl PhysicsParams {
    /// Check ranges.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        check_positive("physics.dt", self.dt)?;
        if self.dt > 0.05 {
            return Err(ParamError::new(
                "physics.dt",
                format!("must be at most 0.05 s, got {}", self.dt),
            ));
        }
        if self.solver_iterations == 0 || self.solver_iterations > 100 {
            return Err(ParamError::new(
                "physics.solver_iterations",
                format!("must be in 1..=100, got {}", self.solver_iterations),
            ));
        }
        check_positive("physics.contact_frequency_hz", self.contact_frequency_hz)?;
        check_positive("physics.contact_damping_ratio", self.contact_damping_ratio)?;
        check_positive(
            "physics.static_contact_frequency_hz",
            self.static_contact_frequency_hz,
        )?;
        check_positive(
            "physics.static_contact_damping_ratio",
            self.static_contact_damping_ratio,
        )?;
        check_non_negative("physics.rolling_resistance_m", self.rolling_resistance_m)?;
        if self.rolling_resistance_m > 0.01 {
            return Err(ParamError::new(
                "physics.rolling_resistance_m",
                format!(
                    "{} m is not a rolling resistance (at most 0.01 m)",
                    self.rolling_resistance_m
                ),
            ));
        }
        check_non_negative(
            "physics.allowed_linear_error_m",
            self.allowed_linear_error_m,
        )?;
        check_non_negative("physics.object_linear_damping", self.object_linear_damping)?;
        check_non_negative(
            "physics.object_angular_damping",
            self.object_angular_damping,
        )?;
        check_non_negative("physics.gravity", self.gravity)?;
        check_positive("physics.max_speed_m_s", self.max_speed_m_s)
    }
}

/// Walls of a bin around the workspace (bin-picking variant).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BinParams {
    /// Inner half size of the bin (m), square, centred at the origin.
    pub inner_half_m: f64,
    /// Wall height above the table (m).
    pub height_m: f64,
    /// Wall thickness (m).
    pub thickness_m: f64,
}

impl Default for BinParams {
    fn default() -> Self {
        Self {
            inner_half_m: 0.25,
            height_m: 0.10,
            thickness_m: 0.01,
        }
    }
}

/// Geometry of the tabletop.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SceneParams {
    /// Physics settings.
    pub physics: PhysicsParams,
    /// Half size of the (square) table top (m); its top is at z = 0.
    pub table_half_m: f64,
    /// Table thickness (m).
    pub table_thickness_m: f64,
    /// Table friction.
    pub table_friction: f64,
    /// Table colour (sRGB).
    pub table_colour: [u8; 3],
    /// Half size of the square workspace centred at the origin (m).
    pub workspace_half_m: f64,
    /// An object whose centre is farther than `workspace_half_m + lost_margin_m` from the centre
    /// (along x or y), or below the table top, is lost.
    pub lost_margin_m: f64,
    /// Optional bin walls.
    pub bin: Option<BinParams>,
}

impl Default for SceneParams {
    fn default() -> Self {
        Self {
            physics: PhysicsParams::default(),
            table_half_m: 0.5,
            table_thickness_m: 0.05,
            table_friction: 0.8,
            table_colour: [178, 168, 150],
            workspace_half_m: 0.25,
            lost_margin_m: 0.05,
            bin: None,
        }
    }
}

impl SceneParams {
    /// Check ranges and consistency.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        self.physics.validate()?;
        check_positive("table_half_m", self.table_half_m)?;
        check_positive("table_thickness_m", self.table_thickness_m)?;
        check_non_negative("table_friction", self.table_friction)?;
        check_positive("workspace_half_m", self.workspace_half_m)?;
        check_non_negative("lost_margin_m", self.lost_margin_m)?;
        if self.workspace_half_m > self.table_half_m {
            return Err(ParamError::new(
                "workspace_half_m",
                "the workspace must lie on the table",
            ));
        }
        if let Some(b) = &self.bin {
            check_positive("bin.inner_half_m", b.inner_half_m)?;
            check_positive("bin.height_m", b.height_m)?;
            check_positive("bin.thickness_m", b.thickness_m)?;
            if b.inner_half_m + b.thickness_m > self.table_half_m {
                return Err(ParamError::new(
                    "bin.inner_half_m",
                    "the bin must lie on the table",
                ));
            }
        }
        Ok(())
    }
}

/// What a fixed box of the scene is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum StaticKind {
    /// The table.
    Table,
    /// A bin wall.
    BinWall,
    /// A temporary wall of the pile generator.
    PileWall,
}

/// A fixed cuboid of the scene (table, walls).
#[derive(Clone, Debug)]
pub struct StaticBox {
    /// What it is.
    pub kind: StaticKind,
    /// Half extents (m).
    pub half_extents: [f64; 3],
    /// World pose.
    pub pose: Isometry3<f64>,
    /// Colour.
    pub colour: [u8; 3],
    /// Whether the camera sees it.
    pub visible: bool,
    pub(crate) collider: ColliderHandle,
}

/// An object in the scene.
#[derive(Clone, Debug)]
pub struct SceneObject {
    /// Its id.
    pub id: ObjectId,
    /// Its specification.
    pub spec: Arc<ObjectSpec>,
    pub(crate) body: RigidBodyHandle,
    pub(crate) colliders: Vec<ColliderHandle>,
    pub(crate) hulls: Vec<Option<Arc<crate::raycast::HullPlanes>>>,
}

/// An object whose centre is this far below the table top has fallen off the table (m).
pub const FALLEN_BELOW_M: f64 = 0.2;

/// Longest wait for the scene to come to rest before a camera frame (s): the time a UR10 takes
/// to retreat from the workspace after an action (docs/SIMULATION.md).
pub const OBSERVE_SETTLE_CAP_S: f64 = 2.0;
/// Objects slower than this (m/s) count as at rest for a camera frame (5 mm/s: less than a
/// millimetre of travel during the ~0.2 s a grasp takes to reach the object).
pub const OBSERVE_REST_LIN_M_S: f64 = 0.005;
/// Angular rest threshold for a camera frame (rad/s).
pub const OBSERVE_REST_ANG_RAD_S: f64 = 0.05;
/// After [`OBSERVE_SETTLE_CAP_S`], objects still moving are stopped and the scene gets this
/// much longer to come to rest (s): what keeps an object moving that long here is the
/// contact solver, not physics (docs/SIMULATION.md, "Observation settling").
pub const OBSERVE_RESTART_S: f64 = 0.5;

/// Collider user data tags.
pub(crate) const TAG_STATIC: u128 = 1 << 64;
pub(crate) const TAG_GRIPPER: u128 = 2 << 64;

/// The simulated tabletop.
pub struct Scene {
    pub(crate) world: PhysicsWorld,
    params: SceneParams,
    statics: Vec<StaticBox>,
    statics_revision: u64,
    objects: Vec<SceneObject>,
    next_id: u32,
    time_s: f64,
    /// Objects stopped by [`Scene::settle_for_observation`] so far.
    observation_stops: usize,
}

impl std::fmt::Debug for Scene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scene")
            .field("objects", &self.objects.len())
            .field("time_s", &self.time_s)
            .finish_non_exhaustive()
    }
}

pub(crate) fn object_collider(shape: &PartShape) -> Result<SharedShape> {
    let f = |v: f64| v as f32;
    Ok(match shape {
        PartShape::Cuboid { half_extents: h } => SharedShape::cuboid(f(h[0]), f(h[1]), f(h[2])),
        PartShape::Ball { radius } => SharedShape::ball(f(*radius)),
        PartShape::Cylinder {
            radius,
            half_height,
        } => SharedShape::cylinder(f(*half_height), f(*radius)),
        PartShape::Capsule {
            radius,
            half_height,
        } => SharedShape::capsule_y(f(*half_height), f(*radius)),
        PartShape::ConvexHull { points } => {
            let pts: Vec<Vector> = points
                .iter()
                .map(|p| Vector::new(f(p[0]), f(p[1]), f(p[2])))
                .collect();
            SharedShape::convex_hull(&pts)
                .ok_or_else(|| ParamError::new("points", "degenerate convex hull"))?
        }
    })
}

/// Rotation taking parry's y-axis shapes (cylinder, capsule) to our z-axis convention.
pub(crate) fn y_to_z(shape: &PartShape) -> UnitQuaternion<f64> {
    match shape {
        PartShape::Cylinder { .. } | PartShape::Capsule { .. } => {
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2)
        }
        _ => UnitQuaternion::identity(),
    }
}

impl Scene {
    /// An empty tabletop.
    pub fn new(params: SceneParams) -> Result<Self> {
        params.validate()?;
        let mut world = PhysicsWorld::new();
        let ph = &params.physics;
        world.gravity = Vector::new(0.0, 0.0, -(ph.gravity as f32));
        let ip = &mut world.integration_parameters;
        ip.dt = ph.dt as f32;
        ip.num_solver_iterations = ph.solver_iterations;
        ip.contact_recycling = ph.contact_recycling;
        ip.contact_softness = SpringCoefficients::new(
            ph.contact_frequency_hz as f32,
            ph.contact_damping_ratio as f32,
        );
        ip.static_contact_softness = SpringCoefficients::new(
            ph.static_contact_frequency_hz as f32,
            ph.static_contact_damping_ratio as f32,
        );
        ip.normalized_allowed_linear_error = ph.allowed_linear_error_m as f32;
        let mut scene = Self {
            world,
            params,
            statics: Vec::new(),
            statics_revision: 0,
            objects: Vec::new(),
            next_id: 0,
            time_s: 0.0,
            observation_stops: 0,
        };
        let (th, tt) = (scene.params.table_half_m, scene.params.table_thickness_m);
        let colour = scene.params.table_colour;
        scene.add_static(
            StaticKind::Table,
            [th, th, tt / 2.0],
            Isometry3::translation(0.0, 0.0, -tt / 2.0),
            colour,
            true,
        );
        if let Some(bin) = scene.params.bin.clone() {
            scene.add_walls(
                StaticKind::BinWall,
                [0.0, 0.0],
                bin.inner_half_m,
                bin.height_m,
                bin.thickness_m,
                true,
            );
        }
        Ok(scene)
    }

    pub(crate) fn add_static(
        &mut self,
        kind: StaticKind,
        half_extents: [f64; 3],
        pose: Isometry3<f64>,
        colour: [u8; 3],
        visible: bool,
    ) {
        let friction = self.params.table_friction as f32;
        let collider = ColliderBuilder::cuboid(
            half_extents[0] as f32,
            half_extents[1] as f32,
            half_extents[2] as f32,
        )
        .position(iso_to_pose(&pose))
        .friction(friction)
        .restitution(0.0)
        .user_data(TAG_STATIC | self.statics.len() as u128)
        .build();
        let collider = self.world.insert_collider(collider, None);
        self.statics.push(StaticBox {
            kind,
            half_extents,
            pose,
            colour,
            visible,
            collider,
        });
        self.statics_revision += 1;
    }

    pub(crate) fn add_walls(
        &mut self,
        kind: StaticKind,
        centre: [f64; 2],
        inner_half: f64,
        height: f64,
        thickness: f64,
        visible: bool,
    ) {
        let colour = [120, 125, 135];
        let (c, t, h) = (inner_half + thickness / 2.0, thickness / 2.0, height / 2.0);
        let long = inner_half + thickness;
        for (dx, dy, hx, hy) in [
            (c, 0.0, t, long),
            (-c, 0.0, t, long),
            (0.0, c, long, t),
            (0.0, -c, long, t),
        ] {
            self.add_static(
                kind,
                [hx, hy, h],
                Isometry3::translation(centre[0] + dx, centre[1] + dy, h),
                colour,
                visible,
            );
        }
    }

    pub(crate) fn remove_statics(&mut self, kind: StaticKind) {
        let mut kept = Vec::new();
        for s in std::mem::take(&mut self.statics) {
            if s.kind == kind {
                self.world.remove_collider(s.collider);
            } else {
                kept.push(s);
            }
        }
        self.statics = kept;
        self.statics_revision += 1;
        self.world.wake_up_all(true);
    }

    /// The parameters the scene was built with.
    pub fn params(&self) -> &SceneParams {
        &self.params
    }

    /// Simulated time since creation (s).
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// How many objects [`Scene::settle_for_observation`] has stopped since creation (objects
    /// still moving when the settling cap ran out).
    pub fn observation_stops(&self) -> usize {
        self.observation_stops
    }

    /// The fixed boxes (table, walls).
    pub fn statics(&self) -> &[StaticBox] {
        &self.statics
    }

    /// Bumped whenever the set of fixed boxes changes (for render caches).
    pub fn statics_revision(&self) -> u64 {
        self.statics_revision
    }

    /// The objects, in id order.
    pub fn objects(&self) -> &[SceneObject] {
        &self.objects
    }

    /// Number of objects.
    pub fn object_count(&self) -> usize {
        self.objects.len()
    }

    /// Ids of the objects, in order.
    pub fn object_ids(&self) -> Vec<ObjectId> {
        self.objects.iter().map(|o| o.id).collect()
    }

    pub(crate) fn object(&self, id: ObjectId) -> Result<&SceneObject> {
        self.objects
            .iter()
            .find(|o| o.id == id)
            .ok_or(SimError::UnknownObject(id.0))
    }

    /// Direct access to the rapier world (advanced use: custom bodies, queries).
    pub fn physics(&self) -> &PhysicsWorld {
        &self.world
    }

    /// Add an object at a world pose; returns its id.
    pub fn add_object(&mut self, spec: Arc<ObjectSpec>, pose: Isometry3<f64>) -> Result<ObjectId> {
        spec.validate()
            .map_err(|e| SimError::invalid_object(&spec.name, e))?;
        if !(pose.translation.vector.iter().all(|v| v.is_finite())
            && pose.rotation.coords.iter().all(|v| v.is_finite()))
        {
            return Err(ParamError::new("pose", "object pose must be finite").into());
        }
        let ph = &self.params.physics;
        let body = RigidBodyBuilder::dynamic()
            .pose(iso_to_pose(&pose))
            .linear_damping(ph.object_linear_damping as f32)
            .angular_damping(ph.object_angular_damping as f32)
            .build();
        let body = self.world.insert_body(body);
        let id = ObjectId(self.next_id);
        self.next_id += 1;
        let total_volume = spec.volume();
        let mut colliders = Vec::new();
        for part in &spec.parts {
            let shape = object_collider(&part.shape)?;
            let local = Isometry3::from_parts(
                part.pose.translation,
                part.pose.rotation * y_to_z(&part.shape),
            );
            let mass = spec.mass_kg * part.shape.volume() / total_volume;
            let c = ColliderBuilder::new(shape)
                .position(iso_to_pose(&local))
                .mass(mass as f32)
                .friction(spec.friction as f32)
                .restitution(0.0)
                .user_data(id.0 as u128)
                .build();
            colliders.push(self.world.insert_collider(c, Some(body)));
        }
        let hulls = spec
            .parts
            .iter()
            .map(|p| match &p.shape {
                PartShape::ConvexHull { points } => {
                    crate::raycast::hull_planes(points).map(|(h, _)| Arc::new(h))
                }
                _ => None,
            })
            .collect();
        self.objects.push(SceneObject {
            id,
            spec,
            body,
            colliders,
            hulls,
        });
        Ok(id)
    }

    /// Remove an object; returns its spec.
    pub fn remove_object(&mut self, id: ObjectId) -> Result<Arc<ObjectSpec>> {
        let idx = self
            .objects
            .iter()
            .position(|o| o.id == id)
            .ok_or(SimError::UnknownObject(id.0))?;
        let o = self.objects.remove(idx);
        self.world.remove_body(o.body);
        self.world.wake_up_all(false);
        Ok(o.spec)
    }

    /// World pose of an object.
    pub fn object_pose(&self, id: ObjectId) -> Result<Isometry3<f64>> {
        let o = self.object(id)?;
        Ok(self.body_pose(o.body))
    }

    pub(crate) fn body_pose(&self, h: RigidBodyHandle) -> Isometry3<f64> {
        self.world
            .bodies
            .get(h)
            .map(|b| pose_to_iso(b.position()))
            .unwrap_or_else(Isometry3::identity)
    }

    /// Linear and angular speed of an object (m/s, rad/s).
    pub fn object_speed(&self, id: ObjectId) -> Result<(f64, f64)> {
        let o = self.object(id)?;
        let b = self
            .world
            .bodies
            .get(o.body)
            .ok_or(SimError::UnknownObject(id.0))?;
        Ok((
            vec_from_glam(b.linvel()).norm(),
            vec_from_glam(b.angvel()).norm(),
        ))
    }

    /// World-space centre of mass of an object.
    pub fn object_centre(&self, id: ObjectId) -> Result<Point3<f64>> {
        let o = self.object(id)?;
        let b = self
            .world
            .bodies
            .get(o.body)
            .ok_or(SimError::UnknownObject(id.0))?;
        Ok(Point3::from(vec_from_glam(b.center_of_mass())))
    }

    /// Whether a world point (x, y) is within the workspace square.
    pub fn in_workspace(&self, x: f64, y: f64) -> bool {
        let w = self.params.workspace_half_m;
        x.abs() <= w && y.abs() <= w
    }

    /// Whether the object counts as lost (centre off the table, below the top, or beyond the
    /// workspace margin).
    pub fn is_lost(&self, id: ObjectId) -> Result<bool> {
        let c = self.object_pose(id)?.translation.vector;
        let lim = self.params.workspace_half_m + self.params.lost_margin_m;
        Ok(c.x.abs() > lim || c.y.abs() > lim || c.z < 0.0)
    }

    /// Ids of the lost objects.
    pub fn lost_objects(&self) -> Vec<ObjectId> {
        self.objects
            .iter()
            .filter(|o| self.is_lost(o.id).unwrap_or(false))
            .map(|o| o.id)
            .collect()
    }

    /// Remove the lost objects and return their ids.
    pub fn remove_lost(&mut self) -> Vec<ObjectId> {
        let lost = self.lost_objects();
        for id in &lost {
            let _ = self.remove_object(*id);
        }
        lost
    }

    /// Advance one step and check every body (NaN, speed limit).
    ///
    /// Objects that fell off the table (centre more than [`FALLEN_BELOW_M`] below the table
    /// top) are disabled: they are lost, and their free fall is not an explosion.
    pub fn step(&mut self) -> Result<()> {
        self.world.step();
        self.time_s += self.params.physics.dt;
        self.apply_rolling_resistance();
        for o in &self.objects {
            if let Some(b) = self.world.bodies.get_mut(o.body)
                && b.is_enabled()
                && b.translation().z < -(FALLEN_BELOW_M as f32)
            {
                b.set_enabled(false);
            }
        }
        self.check_health()
    }

    /// Rolling resistance against the table (rapier has none): every object touching a fixed
    /// body gets an angular impulse `b N dt` against the horizontal part of its spin, where `N`
    /// is the normal force of those contacts during the step and `b` the lever arm
    /// [`PhysicsParams::rolling_resistance_m`]; the impulse never reverses the spin, it stops
    /// it. Spin about the vertical (which rolling resistance does not oppose) is untouched.
    fn apply_rolling_resistance(&mut self) {
        let b = self.params.physics.rolling_resistance_m;
        if b <= 0.0 {
            return;
        }
        for o in &self.objects {
            let mut normal_impulse = 0.0f64;
            for c in &o.colliders {
                for pair in self.world.narrow_phase.contact_pairs_with(*c) {
                    let other = if pair.collider1 == *c {
                        pair.collider2
                    } else {
                        pair.collider1
                    };
                    let fixed = self.world.colliders.get(other).is_some_and(|oc| {
                        oc.parent()
                            .and_then(|h| self.world.bodies.get(h))
                            .is_none_or(|ob| ob.is_fixed())
                    });
                    if fixed {
                        for m in pair.manifolds() {
                            normal_impulse +=
                                m.points.iter().map(|p| p.data.impulse as f64).sum::<f64>();
                        }
                    }
                }
            }
            if normal_impulse <= 0.0 {
                continue;
            }
            let Some(body) = self.world.bodies.get_mut(o.body) else {
                continue;
            };
            if !body.is_enabled() || body.is_sleeping() {
                continue;
            }
            let w = vec_from_glam(body.angvel());
            let wh = Vector3::new(w.x, w.y, 0.0);
            let n = wh.norm();
            if n < 1e-9 {
                continue;
            }
            let dir = wh / n;
            body.apply_torque_impulse(vec_to_glam(&(-dir * (b * normal_impulse))), false);
            let after = vec_from_glam(body.angvel());
            // Never reverse the rolling: at most stop it.
            if after.dot(&dir) < 0.0 {
                body.set_angvel(vec_to_glam(&(after - dir * after.dot(&dir))), false);
            }
        }
    }

    /// Advance `n` steps.
    pub fn step_n(&mut self, n: usize) -> Result<()> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// Check all dynamic bodies for non-finite state or excessive speed.
    pub fn check_health(&self) -> Result<()> {
        if !self.world.quarantine().bodies().is_empty() {
            return Err(SimError::NonFinite {
                what: "a body (quarantined by rapier)".into(),
                time_s: self.time_s,
            });
        }
        let limit = self.params.physics.max_speed_m_s;
        for (h, b) in self.world.bodies.iter() {
            if !b.is_dynamic() || !b.is_enabled() {
                continue;
            }
            let v = vec_from_glam(b.linvel());
            let p = vec_from_glam(b.translation());
            let name = || self.describe_body(h);
            if !(v.iter().all(|x| x.is_finite())
                && p.iter().all(|x| x.is_finite())
                && b.angvel().is_finite())
            {
                return Err(SimError::NonFinite {
                    what: name(),
                    time_s: self.time_s,
                });
            }
            let speed = v.norm();
            if speed > limit {
                return Err(SimError::Explosion {
                    what: name(),
                    speed_m_s: speed,
                    limit_m_s: limit,
                    time_s: self.time_s,
                });
            }
        }
        Ok(())
    }

    fn describe_body(&self, h: RigidBodyHandle) -> String {
        match self.objects.iter().find(|o| o.body == h) {
            Some(o) => format!("object {} ({})", o.id, o.spec.name),
            None => "gripper finger".to_string(),
        }
    }

    /// Largest linear and angular speed over the objects.
    pub fn max_object_speed(&self) -> (f64, f64) {
        let mut lin: f64 = 0.0;
        let mut ang: f64 = 0.0;
        for o in &self.objects {
            if let Some(b) = self.world.bodies.get(o.body) {
                if b.is_sleeping() || !b.is_enabled() {
                    continue;
                }
                lin = lin.max(vec_from_glam(b.linvel()).norm());
                ang = ang.max(vec_from_glam(b.angvel()).norm());
            }
        }
        (lin, ang)
    }

    /// Step until every object is slower than the thresholds (checked each step) or
    /// `max_time_s` has passed; returns the simulated time spent.
    /// Lets the scene come to rest before a camera frame is taken, as it does on a real cell
    /// while the robot retreats out of the camera's view (more than a second of UR10 motion):
    /// until every object is slower than [`OBSERVE_REST_LIN_M_S`] and
    /// [`OBSERVE_REST_ANG_RAD_S`], at most [`OBSERVE_SETTLE_CAP_S`]. Without it, an object still
    /// rolling at the end of the previous action's settling (up to 0.02 m/s) is seen in one place
    /// and grasped in another (docs/SIMULATION.md). Objects still moving when the cap runs out
    /// are stopped (velocities zeroed; counted in [`Scene::observation_stops`]) and the scene
    /// settles once more, at most [`OBSERVE_RESTART_S`]. Returns the simulated seconds.
    pub fn settle_for_observation(&mut self) -> Result<f64> {
        let mut t = self.settle(
            OBSERVE_SETTLE_CAP_S,
            OBSERVE_REST_LIN_M_S,
            OBSERVE_REST_ANG_RAD_S,
        )?;
        // Still moving after the cap: a limit cycle of the contact solver (a can rolling on
        // its rim, a ball spinning in a heap, for tens of seconds at constant speed), which
        // a real object would have left long before. Stopped, then settled once more.
        let mut stopped = 0;
        for o in &self.objects {
            if let Some(b) = self.world.bodies.get_mut(o.body)
                && b.is_enabled()
                && !b.is_sleeping()
                && (f64::from(b.linvel().length()) >= OBSERVE_REST_LIN_M_S
                    || f64::from(b.angvel().length()) >= OBSERVE_REST_ANG_RAD_S)
            {
                b.set_linvel(Default::default(), true);
                b.set_angvel(Default::default(), true);
                stopped += 1;
            }
        }
        if stopped > 0 {
            self.observation_stops += stopped;
            t += self.settle(
                OBSERVE_RESTART_S,
                OBSERVE_REST_LIN_M_S,
                OBSERVE_REST_ANG_RAD_S,
            )?;
        }
        Ok(t)
    }

    /// Steps until every object is slower than `lin_m_s` and `ang_rad_s` (at least 4 steps), at
    /// most `max_time_s`; returns the simulated seconds.
    pub fn settle(&mut self, max_time_s: f64, lin_m_s: f64, ang_rad_s: f64) -> Result<f64> {
        let dt = self.params.physics.dt;
        let max_steps = (max_time_s / dt).ceil() as usize;
        let mut steps = 0;
        // At least a few steps so that fresh contacts are resolved.
        while steps < max_steps {
            self.step()?;
            steps += 1;
            if steps >= 4 {
                let (l, a) = self.max_object_speed();
                if l < lin_m_s && a < ang_rad_s {
                    break;
                }
            }
        }
        Ok(steps as f64 * dt)
    }

    /// Highest point of any object (world z of the top of its bounding sphere), or 0.
    pub fn top_height(&self) -> f64 {
        self.objects
            .iter()
            .map(|o| self.body_pose(o.body).translation.z + o.spec.bounding_radius())
            .fold(0.0, f64::max)
    }

    /// World-space AABB of an object (from its rapier colliders).
    pub fn object_aabb(&self, id: ObjectId) -> Result<(Point3<f64>, Point3<f64>)> {
        let o = self.object(id)?;
        let mut lo = Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut hi = Point3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for c in &o.colliders {
            if let Some(c) = self.world.colliders.get(*c) {
                let a = c.compute_aabb();
                let (mn, mx) = (vec_from_glam(a.mins), vec_from_glam(a.maxs));
                for k in 0..3 {
                    lo[k] = lo[k].min(mn[k]);
                    hi[k] = hi[k].max(mx[k]);
                }
            }
        }
        Ok((lo, hi))
    }

    /// World poses of each part of an object (body pose composed with the part pose; z-axis
    /// convention of [`PartShape`]).
    pub fn part_poses(&self, id: ObjectId) -> Result<Vec<Isometry3<f64>>> {
        let o = self.object(id)?;
        let body = self.body_pose(o.body);
        Ok(o.spec.parts.iter().map(|p| body * p.pose).collect())
    }

    /// Objects (in id order) whose colliders overlap a box of half extents `half` (m) at `pose`
    /// (world frame). Used to tell what lies between the finger plates.
    pub fn objects_in_box(&self, pose: &Isometry3<f64>, half: [f64; 3]) -> Vec<ObjectId> {
        let probe = rapier3d::parry::shape::Cuboid::new(Vector::new(
            half[0] as f32,
            half[1] as f32,
            half[2] as f32,
        ));
        let at = iso_to_pose(pose);
        let mut out = Vec::new();
        for o in &self.objects {
            let hit = o.colliders.iter().any(|c| {
                self.world.colliders.get(*c).is_some_and(|c| {
                    rapier3d::parry::query::intersection_test(&at, &probe, c.position(), c.shape())
                        .is_ok_and(|r| r.intersecting)
                })
            });
            if hit {
                out.push(o.id);
            }
        }
        out
    }

    /// Clearance of an object: the smallest distance (m) between its colliders and those of
    /// any other object; `None` when it is alone on the table. Touching objects give 0.
    pub fn clearance(&self, id: ObjectId) -> Result<Option<f64>> {
        let me = self.object(id)?;
        let mut best: Option<f64> = None;
        for o in self.objects.iter().filter(|o| o.id != id) {
            for a in me
                .colliders
                .iter()
                .filter_map(|c| self.world.colliders.get(*c))
            {
                for b in o
                    .colliders
                    .iter()
                    .filter_map(|c| self.world.colliders.get(*c))
                {
                    let d = rapier3d::parry::query::distance(
                        a.position(),
                        a.shape(),
                        b.position(),
                        b.shape(),
                    )
                    .map_or(f64::INFINITY, |d| d.distance as f64);
                    best = Some(best.map_or(d, |x| x.min(d)));
                }
            }
        }
        Ok(best)
    }

    /// Teleport an object (zero velocity).
    pub fn set_object_pose(&mut self, id: ObjectId, pose: Isometry3<f64>) -> Result<()> {
        let h = self.object(id)?.body;
        if let Some(b) = self.world.bodies.get_mut(h) {
            b.set_position(iso_to_pose(&pose), true);
            b.set_linvel(vec_to_glam(&Vector3::zeros()), true);
            b.set_angvel(vec_to_glam(&Vector3::zeros()), true);
        }
        Ok(())
    }
}

/// A translation-only isometry helper.
pub(crate) fn iso_xyz(x: f64, y: f64, z: f64, rot: UnitQuaternion<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(x, y, z), rot)
}
