//! Motion time: synchronised trapezoidal joint moves (`movej`), straight-line Cartesian moves
//! sampled through IK (`movel`), and the pick and push cycles used for picks per hour.
//!
//! # Joint moves
//! A joint move from `q0` to `q1` follows the straight line `q(t) = q0 + s(t)·Δ` in joint space,
//! where `s` is one normalised trapezoid shared by every joint (as UR's `movej` does): its speed
//! and acceleration limits are `min_j v_j/|Δ_j|` and `min_j a_j/|Δ_j|`, so the leading joint
//! moves at its own limit and every joint starts and stops together.
//!
//! # Linear moves
//! The TCP goes along the straight segment (position interpolated linearly, orientation by slerp)
//! with one trapezoid over the path parameter limited by the tool's linear and angular speed and
//! acceleration. The segment is sampled every `linear_step_m` / `linear_step_rad`; each sample is
//! solved by IK, keeping the solution closest to the previous one. A sample interval takes the
//! longer of the tool profile's time and `max_j |Δq_j| / v_j`, so joint speed limits are honoured
//! near singularities (joint accelerations are not checked along linear moves). A joint step
//! larger than `max_joint_step_rad` between two samples (a branch change, or passing too close to
//! a singularity) is an error, as a protective stop would be on the real arm.

use std::f64::consts::{FRAC_PI_2, PI};

use dispick_core::{CameraIntrinsics, GraspCandidate, PushPlan};
use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, RobotError};
use crate::frames::{GraspPoseParams, HandEye, PushPath, TopDownPose, grasp_pose, push_path};
use crate::kinematics::{UrKinematics, check_joints, check_pose};
use crate::model::{DOF, Joints, UrModel};
use crate::profile::Trapezoid;
use dispick_core::ParamError;

/// Speed and acceleration limits of the time model, and the sampling of linear moves.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MotionLimits {
    /// Joint speed limits (rad/s). Default: the model's datasheet maxima (UR10: 120°/s for base
    /// and shoulder, 180°/s for elbow and wrists).
    pub joint_speed_rad_s: Joints,
    /// Joint acceleration limits (rad/s²). Default 1.4 rad/s² on every joint, URScript's
    /// default `movej` acceleration (UR publishes no acceleration maxima).
    pub joint_accel_rad_s2: Joints,
    /// TCP speed of linear moves (m/s). Default 0.25, URScript's default `movel` speed.
    pub tool_speed_m_s: f64,
    /// TCP acceleration of linear moves (m/s²). Default 1.2, URScript's default `movel`
    /// acceleration.
    pub tool_accel_m_s2: f64,
    /// TCP angular speed of linear moves (rad/s). Default 1.05 (an assumption; URScript's
    /// default joint speed).
    pub tool_angular_speed_rad_s: f64,
    /// TCP angular acceleration of linear moves (rad/s²). Default 1.4 (an assumption).
    pub tool_angular_accel_rad_s2: f64,
    /// Distance between IK samples along a linear move (m). Default 0.005.
    pub linear_step_m: f64,
    /// Rotation between IK samples along a linear move (rad). Default 0.02.
    pub linear_step_rad: f64,
    /// Largest joint change allowed between two samples (rad). Default 0.25.
    pub max_joint_step_rad: f64,
}

/// URScript's default `movej` acceleration (rad/s²), the default of every joint here.
pub const DEFAULT_JOINT_ACCEL_RAD_S2: f64 = 1.4;

impl MotionLimits {
    /// Datasheet speeds of `model` and the documented defaults for everything else.
    pub fn for_model(model: &UrModel) -> Self {
        Self {
            joint_speed_rad_s: model.max_speed_rad_s,
            joint_accel_rad_s2: [DEFAULT_JOINT_ACCEL_RAD_S2; DOF],
            tool_speed_m_s: 0.25,
            tool_accel_m_s2: 1.2,
            tool_angular_speed_rad_s: 1.05,
            tool_angular_accel_rad_s2: 1.4,
            linear_step_m: 0.005,
            linear_step_rad: 0.02,
            max_joint_step_rad: 0.25,
        }
    }

    /// Checks that every limit is finite and positive.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        let scalars = [
            ("tool_speed_m_s", self.tool_speed_m_s),
            ("tool_accel_m_s2", self.tool_accel_m_s2),
            ("tool_angular_speed_rad_s", self.tool_angular_speed_rad_s),
            ("tool_angular_accel_rad_s2", self.tool_angular_accel_rad_s2),
            ("linear_step_m", self.linear_step_m),
            ("linear_step_rad", self.linear_step_rad),
            ("max_joint_step_rad", self.max_joint_step_rad),
        ];
        let joints = self
            .joint_speed_rad_s
            .iter()
            .map(|v| ("joint_speed_rad_s", *v))
            .chain(
                self.joint_accel_rad_s2
                    .iter()
                    .map(|v| ("joint_accel_rad_s2", *v)),
            );
        for (name, v) in scalars.into_iter().chain(joints) {
            if !v.is_finite() || v <= 0.0 {
                return Err(ParamError::new(
                    name,
                    format!("must be finite and positive, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

impl Default for MotionLimits {
    /// [`MotionLimits::for_model`] of the UR10.
    fn default() -> Self {
        Self::for_model(&UrModel::ur10())
    }
}

/// A synchronised trapezoidal joint move (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointMove {
    from: Joints,
    delta: Joints,
    profile: Trapezoid,
}

impl JointMove {
    /// The fastest synchronised move from `from` to `to` under `limits`.
    pub fn plan(from: &Joints, to: &Joints, limits: &MotionLimits) -> Result<Self> {
        check_joints(from)?;
        check_joints(to)?;
        let mut delta = [0.0; DOF];
        let (mut v, mut a) = (f64::INFINITY, f64::INFINITY);
        for j in 0..DOF {
            delta[j] = to[j] - from[j];
            let d = delta[j].abs();
            if d > 0.0 {
                v = v.min(limits.joint_speed_rad_s[j] / d);
                a = a.min(limits.joint_accel_rad_s2[j] / d);
            }
        }
        let profile = if v.is_finite() && a.is_finite() {
            Trapezoid::fastest(1.0, v, a)?
        } else {
            Trapezoid::fastest(0.0, 1.0, 1.0)?
        };
        Ok(Self {
            from: *from,
            delta,
            profile,
        })
    }

    /// Duration (s).
    pub fn duration(&self) -> f64 {
        self.profile.duration()
    }

    /// The normalised path profile `s(t)`, `s ∈ [0, 1]` (distance 0 for a null move).
    pub fn profile(&self) -> &Trapezoid {
        &self.profile
    }

    /// Joint positions at time `t` (clamped to the move).
    pub fn joints_at(&self, t: f64) -> Joints {
        let s = self.profile.position(t);
        std::array::from_fn(|j| self.from[j] + s * self.delta[j])
    }

    /// Joint velocities at time `t`.
    pub fn velocities_at(&self, t: f64) -> Joints {
        let sd = self.profile.velocity(t);
        self.delta.map(|d| sd * d)
    }

    /// Joint accelerations at time `t`.
    pub fn accelerations_at(&self, t: f64) -> Joints {
        let sdd = self.profile.acceleration(t);
        self.delta.map(|d| sdd * d)
    }
}

/// Result of a linear (Cartesian straight-line) move.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearMove {
    /// Duration (s).
    pub duration_s: f64,
    /// Joint configuration at the end of the move.
    pub end_joints: Joints,
    /// Number of IK samples along the move.
    pub samples: usize,
    /// Share of the duration added by joint speed limits on top of the tool profile (0 when the
    /// tool limits alone decide).
    pub joint_limited_s: f64,
}

/// Time of a straight TCP move from the pose of `start` (joints) to `target` (TCP in base),
/// with tool speed `tool_speed_m_s` (or `limits.tool_speed_m_s` when `None`).
pub fn linear_move(
    kin: &UrKinematics,
    limits: &MotionLimits,
    start: &Joints,
    target: &Isometry3<f64>,
    tool_speed_m_s: Option<f64>,
) -> Result<LinearMove> {
    let v_tool = tool_speed_m_s.unwrap_or(limits.tool_speed_m_s);
    if !v_tool.is_finite() || v_tool <= 0.0 {
        return Err(ParamError::new(
            "tool_speed_m_s",
            format!("tool speed must be finite and positive, got {v_tool}"),
        )
        .into());
    }
    let from = kin.fk_tcp(start)?;
    let len = (target.translation.vector - from.translation.vector).norm();
    let angle = from.rotation.angle_to(&target.rotation);
    if !len.is_finite() || !angle.is_finite() {
        return Err(RobotError::InvalidInput(
            "linear move target must be finite".into(),
        ));
    }
    let (mut v, mut a) = (f64::INFINITY, f64::INFINITY);
    // Below a nanometre / nanoradian the move is a no-op (FK round-off).
    if len > 1e-9 {
        v = v.min(v_tool / len);
        a = a.min(limits.tool_accel_m_s2 / len);
    }
    if angle > 1e-9 {
        v = v.min(limits.tool_angular_speed_rad_s / angle);
        a = a.min(limits.tool_angular_accel_rad_s2 / angle);
    }
    if !v.is_finite() {
        return Ok(LinearMove {
            duration_s: 0.0,
            end_joints: *start,
            samples: 0,
            joint_limited_s: 0.0,
        });
    }
    let profile = Trapezoid::fastest(1.0, v, a)?;
    let n = ((len / limits.linear_step_m).max(angle / limits.linear_step_rad))
        .ceil()
        .max(1.0);
    if n > 1e6 {
        return Err(ParamError::new(
            "linear_step_m",
            format!("linear move needs {n} samples; raise linear_step_m / linear_step_rad"),
        )
        .into());
    }
    let n = n as usize;
    let path_err = |sample: usize, reason: String| RobotError::CartesianPath {
        sample,
        samples: n,
        reason,
    };
    let mut prev = *start;
    let mut t_prev = 0.0;
    let mut total = 0.0;
    let mut joint_limited = 0.0;
    for k in 1..=n {
        let s = k as f64 / n as f64;
        let pos = from.translation.vector.lerp(&target.translation.vector, s);
        let rot = from
            .rotation
            .try_slerp(&target.rotation, s, 1e-9)
            .ok_or_else(|| path_err(k, "half-turn rotation has no unique slerp".into()))?;
        let pose = Isometry3::from_parts(pos.into(), rot);
        let q = kin
            .ik_tcp(&pose)
            .and_then(|sols| sols.closest_to(&prev))
            .map_err(|e| path_err(k, e.to_string()))?;
        let mut dt_joint: f64 = 0.0;
        for j in 0..DOF {
            let d = (q[j] - prev[j]).abs();
            if d > limits.max_joint_step_rad {
                return Err(path_err(
                    k,
                    format!(
                        "joint {} jumps by {d:.3} rad (branch change or singularity)",
                        j + 1
                    ),
                ));
            }
            dt_joint = dt_joint.max(d / limits.joint_speed_rad_s[j]);
        }
        let t_k = profile.time_at(s);
        let dt = t_k - t_prev;
        t_prev = t_k;
        if dt_joint > dt {
            joint_limited += dt_joint - dt;
            total += dt_joint;
        } else {
            total += dt;
        }
        prev = q;
    }
    Ok(LinearMove {
        duration_s: total,
        end_joints: prev,
        samples: n,
        joint_limited_s: joint_limited,
    })
}

/// Heights, gripper times and push speed of the pick and push cycles.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CycleParams {
    /// Height of the pre-grasp / pre-push pose above the target (m). Default 0.15.
    pub approach_height_m: f64,
    /// Lift after closing (m). Default 0.30 (docs/SIMULATION.md).
    pub lift_height_m: f64,
    /// Gripper closing time (s). Default 0.5 (an assumption for a WSG-50 class gripper closing
    /// over a few centimetres).
    pub gripper_close_s: f64,
    /// Gripper opening time (s). Default 0.5 (same assumption).
    pub gripper_open_s: f64,
    /// TCP speed of the push stroke (m/s). Default 0.10 ("a moderate speed").
    pub push_speed_m_s: f64,
    /// Lift after the push (m). Default 0.15.
    pub push_retreat_m: f64,
    /// A push closes the gripper while the arm moves from home to above the push's start, and
    /// opens it while the arm returns home: the gripper holds nothing, so its commands need not
    /// wait for the arm, and only the part of a gripper motion that outlasts the arm's move
    /// adds to the cycle. Default true; false = each waits for the other (a gripper whose
    /// commands block). A pick's close and open always wait: the close needs the fingers at
    /// the grasp pose, the release needs the arm at the drop pose.
    #[serde(default = "overlap_by_default")]
    pub overlap_push_gripper: bool,
}

fn overlap_by_default() -> bool {
    true
}

impl Default for CycleParams {
    fn default() -> Self {
        Self {
            approach_height_m: 0.15,
            lift_height_m: 0.30,
            gripper_close_s: 0.5,
            gripper_open_s: 0.5,
            push_speed_m_s: 0.10,
            push_retreat_m: 0.15,
            overlap_push_gripper: true,
        }
    }
}

impl CycleParams {
    /// Checks the values (heights and times finite and >= 0, push speed > 0).
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        for (name, v) in [
            ("approach_height_m", self.approach_height_m),
            ("lift_height_m", self.lift_height_m),
            ("gripper_close_s", self.gripper_close_s),
            ("gripper_open_s", self.gripper_open_s),
            ("push_retreat_m", self.push_retreat_m),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(ParamError::new(
                    name,
                    format!("must be finite and >= 0, got {v}"),
                ));
            }
        }
        if !self.push_speed_m_s.is_finite() || self.push_speed_m_s <= 0.0 {
            return Err(ParamError::new(
                "push_speed_m_s",
                format!("must be finite and positive, got {}", self.push_speed_m_s),
            ));
        }
        Ok(())
    }
}

/// One step of a cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum StepKind {
    /// Joint move from home to the pre-grasp / pre-push pose.
    ToAbove,
    /// Linear descent to the grasp pose or to push height.
    Descend,
    /// Gripper closing (in a push: the seconds it outlasts the move to above, see
    /// [`CycleParams::overlap_push_gripper`]).
    CloseGripper,
    /// Linear lift after the grasp.
    Lift,
    /// Joint move to the drop pose.
    ToDrop,
    /// Gripper opening (in a push: the seconds it outlasts the move home).
    OpenGripper,
    /// Joint move back to home (the camera capture pose).
    ToHome,
    /// Linear push stroke at push height.
    Push,
    /// Linear lift after the push.
    Retreat,
}

/// Duration of one cycle step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CycleStep {
    /// What the step is.
    pub kind: StepKind,
    /// How long it takes (s).
    pub seconds: f64,
}

/// The time of a full pick or push cycle, step by step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CycleTime {
    /// The steps in execution order.
    pub steps: Vec<CycleStep>,
    /// Sum of the steps (s).
    pub total_s: f64,
    /// TCP yaw used (of the two equivalent yaws of a symmetric gripper, the faster one), rad.
    pub yaw_rad: f64,
    /// Joints at the pre-grasp / pre-push pose.
    pub above_joints: Joints,
}

impl CycleTime {
    fn new(yaw_rad: f64, above_joints: Joints) -> Self {
        Self {
            steps: Vec::with_capacity(7),
            total_s: 0.0,
            yaw_rad,
            above_joints,
        }
    }

    fn push(&mut self, kind: StepKind, seconds: f64) {
        self.steps.push(CycleStep { kind, seconds });
        self.total_s += seconds;
    }

    /// Seconds spent in steps of `kind`.
    pub fn seconds_of(&self, kind: StepKind) -> f64 {
        self.steps
            .iter()
            .filter(|s| s.kind == kind)
            .map(|s| s.seconds)
            .sum()
    }
}

/// Robot time of the simulator's actions.
///
/// Object safe and `Send + Sync`: hold a `Box<dyn MotionTimeModel>` or `Arc<dyn ..>`. Poses are
/// in the robot **base** frame (see [`UrMotionModel::grasp_from_world`] and
/// [`UrMotionModel::push_from_world`] to convert from a world frame).
pub trait MotionTimeModel: Send + Sync {
    /// Seconds of a full pick: home → above → down → close → lift → drop → open → home. `grasp` is
    /// the TCP (fingertip centre) at the bottom of the descent and the closing-axis yaw.
    fn pick_seconds(&self, grasp: &TopDownPose) -> Result<f64>;
    /// Seconds of a full push: close → home → above start → down → push → retreat → home → open.
    /// `push` holds the TCP at push height at both ends.
    fn push_seconds(&self, push: &PushPath) -> Result<f64>;
}

/// The layout of a tabletop picking cell and the robot in it.
///
/// The world frame is the simulator's: z up, table top at z = 0, workspace centred at
/// `workspace_centre_world`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellConfig {
    /// The arm.
    pub model: UrModel,
    /// TCP (fingertip centre) in the flange frame. Default 0.20 m along flange z (an assumed
    /// WSG-50 with long fingers).
    pub tcp_in_flange: Isometry3<f64>,
    /// Eye-in-hand camera mount.
    pub hand_eye: HandEye,
    /// Robot base in the world frame. Default: on the table, 0.75 m behind the workspace centre
    /// along world −x, axes parallel to the world's.
    pub base_in_world: Isometry3<f64>,
    /// Centre of the workspace (on the table) in the world frame. Default the origin.
    pub workspace_centre_world: Point3<f64>,
    /// Camera height above the workspace centre at home, the capture pose (m). Default 0.60
    /// (0.50–0.70 in docs/SIMULATION.md).
    pub capture_height_m: f64,
    /// TCP pose above the drop bin, in the base frame. Default 0.75 m to the base's +y side,
    /// 0.35 m high.
    pub drop_tcp_base: TopDownPose,
    /// Posture whose nearest IK solution becomes home. Default `(π, −π/2, π/2, −π/2, −π/2, 0)`:
    /// the arm turned toward base +x (at θ1 = 0 a UR arm points along −x), elbow up, wrist down.
    pub home_reference: Joints,
    /// Speed and acceleration limits.
    pub limits: MotionLimits,
    /// Heights, gripper times and push speed.
    pub cycle: CycleParams,
}

impl Default for CellConfig {
    fn default() -> Self {
        let model = UrModel::ur10();
        let limits = MotionLimits::for_model(&model);
        Self {
            model,
            tcp_in_flange: Isometry3::translation(0.0, 0.0, 0.20),
            hand_eye: HandEye::default(),
            base_in_world: Isometry3::translation(-0.75, 0.0, 0.0),
            workspace_centre_world: Point3::origin(),
            capture_height_m: 0.60,
            drop_tcp_base: TopDownPose {
                position_m: Point3::new(0.0, 0.75, 0.35),
                yaw_rad: 0.0,
            },
            home_reference: [PI, -FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, -FRAC_PI_2, 0.0],
            limits,
            cycle: CycleParams::default(),
        }
    }
}

/// The UR motion-time model of a tabletop cell: pick and push cycle times.
///
/// ```
/// use dispick_robot::{MotionTimeModel, UrMotionModel};
/// use nalgebra::Point3;
/// let model = UrMotionModel::ur10_tabletop().unwrap();
/// // A grasp 2 cm above the table, 5 cm from the workspace centre, world frame.
/// let grasp = model.grasp_from_world(&Point3::new(0.05, 0.0, 0.02), 0.3).unwrap();
/// let cycle = model.pick_cycle(&grasp).unwrap();
/// assert!(cycle.total_s > 1.0 && cycle.total_s < 30.0);
/// let dynm: &dyn MotionTimeModel = &model;
/// assert_eq!(dynm.pick_seconds(&grasp).unwrap(), cycle.total_s);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct UrMotionModel {
    config: CellConfig,
    kin: UrKinematics,
    home: Joints,
    drop: Joints,
    world_in_base: Isometry3<f64>,
}

impl UrMotionModel {
    /// Validates the configuration and solves the home (capture) and drop configurations.
    ///
    /// Home puts the camera `capture_height_m` above the workspace centre looking straight down
    /// (TCP yaw 0), in the IK solution closest to `home_reference`; drop is the IK solution of
    /// `drop_tcp_base` with the fastest joint move from home.
    pub fn new(config: CellConfig) -> Result<Self> {
        config.limits.validate().map_err(|e| e.within("limits"))?;
        config.cycle.validate().map_err(|e| e.within("cycle"))?;
        config
            .drop_tcp_base
            .validate()
            .map_err(|e| e.within("drop_tcp_base"))?;
        check_joints(&config.home_reference)?;
        check_pose(&config.hand_eye.camera_in_flange, "camera_in_flange")?;
        check_pose(&config.base_in_world, "base_in_world")?;
        if !config.workspace_centre_world.iter().all(|x| x.is_finite()) {
            return Err(ParamError::new("workspace_centre_world", "must be finite").into());
        }
        if !config.capture_height_m.is_finite() || config.capture_height_m <= 0.0 {
            return Err(ParamError::new(
                "capture_height_m",
                format!(
                    "must be finite and positive, got {}",
                    config.capture_height_m
                ),
            )
            .into());
        }
        let kin = UrKinematics::new(config.model.clone())?.with_tcp(config.tcp_in_flange)?;
        let world_in_base = config.base_in_world.inverse();
        // Camera optical centre wanted at c; TCP = c − R_tcp · (camera offset in TCP frame).
        let centre = world_in_base * config.workspace_centre_world;
        let up = world_in_base.rotation * Vector3::z();
        let c = centre + up * config.capture_height_m;
        let cam_in_tcp = config.tcp_in_flange.inverse() * config.hand_eye.camera_in_flange;
        let rot = crate::frames::top_down_rotation(0.0);
        let tcp_pos = c - rot * cam_in_tcp.translation.vector;
        let home_tcp = TopDownPose::new(tcp_pos, 0.0)?;
        let home = kin
            .ik_tcp(&home_tcp.to_isometry())?
            .closest_to(&config.home_reference)?;
        let limits = config.limits;
        let drop = kin
            .ik_tcp(&config.drop_tcp_base.to_isometry())?
            .best_by(&home, |a, b| joint_time(a, b, &limits))?;
        Ok(Self {
            config,
            kin,
            home,
            drop,
            world_in_base,
        })
    }

    /// The default UR10 tabletop cell ([`CellConfig::default`]).
    pub fn ur10_tabletop() -> Result<Self> {
        Self::new(CellConfig::default())
    }

    /// The configuration.
    pub fn config(&self) -> &CellConfig {
        &self.config
    }

    /// The kinematics (with the TCP offset).
    pub fn kinematics(&self) -> &UrKinematics {
        &self.kin
    }

    /// Home (camera capture) joints.
    pub fn home_joints(&self) -> &Joints {
        &self.home
    }

    /// Drop joints.
    pub fn drop_joints(&self) -> &Joints {
        &self.drop
    }

    /// The camera pose in the base frame at home, where the picture is taken.
    pub fn camera_in_base_at_home(&self) -> Result<Isometry3<f64>> {
        Ok(self
            .config
            .hand_eye
            .camera_in_base(&self.kin.fk_flange(&self.home)?))
    }

    /// The camera pose in the world frame at home.
    pub fn camera_in_world_at_home(&self) -> Result<Isometry3<f64>> {
        Ok(self.config.base_in_world * self.camera_in_base_at_home()?)
    }

    /// A world-frame point in the base frame.
    pub fn world_to_base(&self, p_world: &Point3<f64>) -> Point3<f64> {
        self.world_in_base * p_world
    }

    /// A world-frame yaw (about world z, from +x toward +y) as a base-frame yaw.
    pub fn yaw_world_to_base(&self, yaw_world_rad: f64) -> f64 {
        let (s, c) = yaw_world_rad.sin_cos();
        let d = self.world_in_base.rotation * Vector3::new(c, s, 0.0);
        d.y.atan2(d.x)
    }

    /// A grasp given in the world frame (TCP at the bottom of the descent, closing-axis yaw).
    pub fn grasp_from_world(
        &self,
        position_world_m: &Point3<f64>,
        yaw_world_rad: f64,
    ) -> Result<TopDownPose> {
        TopDownPose::new(
            self.world_to_base(position_world_m),
            self.yaw_world_to_base(yaw_world_rad),
        )
    }

    /// A push given in the world frame (TCP at push height at both ends).
    pub fn push_from_world(
        &self,
        start_world_m: &Point3<f64>,
        end_world_m: &Point3<f64>,
    ) -> Result<PushPath> {
        PushPath::new(
            self.world_to_base(start_world_m),
            self.world_to_base(end_world_m),
        )
    }

    /// The pick cycle for a grasp candidate seen from home (eye-in-hand).
    pub fn pick_cycle_for_candidate(
        &self,
        candidate: &GraspCandidate,
        intrinsics: &CameraIntrinsics,
        params: &GraspPoseParams,
    ) -> Result<CycleTime> {
        let cam = self.camera_in_base_at_home()?;
        self.pick_cycle(&grasp_pose(candidate, intrinsics, &cam, params)?)
    }

    /// The push cycle for a push plan seen from home (eye-in-hand).
    pub fn push_cycle_for_plan(&self, plan: &PushPlan) -> Result<CycleTime> {
        let cam = self.camera_in_base_at_home()?;
        self.push_cycle(&push_path(plan, &cam)?)
    }

    /// Time of a full pick: home → above → down → close → lift → drop → open → home.
    ///
    /// Both equivalent yaws of the symmetric gripper are tried, and for each the IK solutions
    /// of the pre-grasp pose in order of joint-move time from home until one gives a feasible
    /// cycle; the faster yaw wins.
    pub fn pick_cycle(&self, grasp: &TopDownPose) -> Result<CycleTime> {
        grasp.validate()?;
        self.best_of_yaws(grasp, |pose, q_above| self.pick_from(pose, q_above))
    }

    /// Time of a full push: close → home → above start → down → push → retreat → home → open
    /// (with [`CycleParams::overlap_push_gripper`], the close and the open during the joint
    /// moves; their steps then hold only the seconds that outlast the move).
    pub fn push_cycle(&self, push: &PushPath) -> Result<CycleTime> {
        push.validate()?;
        let start = TopDownPose::new(push.start_m, push.yaw_rad())?;
        self.best_of_yaws(&start, |pose, q_above| {
            self.push_from(pose, &TopDownPose::new(push.end_m, pose.yaw_rad)?, q_above)
        })
    }

    fn best_of_yaws<F>(&self, target: &TopDownPose, mut run: F) -> Result<CycleTime>
    where
        F: FnMut(&TopDownPose, &Joints) -> Result<CycleTime>,
    {
        let mut best: Option<CycleTime> = None;
        let mut first_err: Option<RobotError> = None;
        let limits = self.config.limits;
        for pose in [*target, target.flipped()] {
            let above = pose.raised(self.config.cycle.approach_height_m);
            let sols = match self.kin.ik_tcp(&above.to_isometry()) {
                Ok(s) => s,
                Err(e) => {
                    first_err.get_or_insert(e);
                    continue;
                }
            };
            let near = sols.near_all(&self.home)?;
            let mut order: Vec<(f64, Joints)> = near
                .iter()
                .map(|q| (joint_time(&self.home, q, &limits), *q))
                .collect();
            order.sort_by(|a, b| a.0.total_cmp(&b.0));
            for (_, q_above) in order {
                match run(&pose, &q_above) {
                    Ok(c) => {
                        if best.as_ref().is_none_or(|b| c.total_s < b.total_s) {
                            best = Some(c);
                        }
                        break;
                    }
                    Err(e) => {
                        first_err.get_or_insert(e);
                    }
                }
            }
        }
        match (best, first_err) {
            (Some(b), _) => Ok(b),
            (None, Some(e)) => Err(e),
            (None, None) => Err(RobotError::OutsideJointLimits),
        }
    }

    fn pick_from(&self, pose: &TopDownPose, q_above: &Joints) -> Result<CycleTime> {
        let c = &self.config.cycle;
        let l = &self.config.limits;
        let mut out = CycleTime::new(pose.yaw_rad, *q_above);
        out.push(
            StepKind::ToAbove,
            JointMove::plan(&self.home, q_above, l)?.duration(),
        );
        let down = linear_move(&self.kin, l, q_above, &pose.to_isometry(), None)?;
        out.push(StepKind::Descend, down.duration_s);
        out.push(StepKind::CloseGripper, c.gripper_close_s);
        let lifted = pose.raised(c.lift_height_m);
        let lift = linear_move(&self.kin, l, &down.end_joints, &lifted.to_isometry(), None)?;
        out.push(StepKind::Lift, lift.duration_s);
        out.push(
            StepKind::ToDrop,
            JointMove::plan(&lift.end_joints, &self.drop, l)?.duration(),
        );
        out.push(StepKind::OpenGripper, c.gripper_open_s);
        out.push(
            StepKind::ToHome,
            JointMove::plan(&self.drop, &self.home, l)?.duration(),
        );
        Ok(out)
    }

    fn push_from(
        &self,
        start: &TopDownPose,
        end: &TopDownPose,
        q_above: &Joints,
    ) -> Result<CycleTime> {
        let c = &self.config.cycle;
        let l = &self.config.limits;
        let mut out = CycleTime::new(start.yaw_rad, *q_above);
        let to_above = JointMove::plan(&self.home, q_above, l)?.duration();
        // With the overlap the gripper closes during the move; what outlasts it is waited for.
        let hidden = |gripper_s: f64, move_s: f64| {
            if c.overlap_push_gripper {
                (gripper_s - move_s).max(0.0)
            } else {
                gripper_s
            }
        };
        out.push(StepKind::CloseGripper, hidden(c.gripper_close_s, to_above));
        out.push(StepKind::ToAbove, to_above);
        let down = linear_move(&self.kin, l, q_above, &start.to_isometry(), None)?;
        out.push(StepKind::Descend, down.duration_s);
        let stroke = linear_move(
            &self.kin,
            l,
            &down.end_joints,
            &end.to_isometry(),
            Some(c.push_speed_m_s),
        )?;
        out.push(StepKind::Push, stroke.duration_s);
        let up = end.raised(c.push_retreat_m);
        let retreat = linear_move(&self.kin, l, &stroke.end_joints, &up.to_isometry(), None)?;
        out.push(StepKind::Retreat, retreat.duration_s);
        let to_home = JointMove::plan(&retreat.end_joints, &self.home, l)?.duration();
        out.push(StepKind::ToHome, to_home);
        out.push(StepKind::OpenGripper, hidden(c.gripper_open_s, to_home));
        Ok(out)
    }
}

fn joint_time(a: &Joints, b: &Joints, limits: &MotionLimits) -> f64 {
    JointMove::plan(a, b, limits).map_or(f64::INFINITY, |m| m.duration())
}

impl MotionTimeModel for UrMotionModel {
    fn pick_seconds(&self, grasp: &TopDownPose) -> Result<f64> {
        Ok(self.pick_cycle(grasp)?.total_s)
    }

    fn push_seconds(&self, push: &PushPath) -> Result<f64> {
        Ok(self.push_cycle(push)?.total_s)
    }
}
