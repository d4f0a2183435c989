//! From a decision to robot motion: base-frame TCP poses, the closest analytic IK solution to the
//! current joints, reachability and motion time, with dispick-robot.
//!
//! A [`RobotCell`] knows the arm ([`UrModel`] and its TCP offset), where the camera is
//! ([`CameraMount`]: eye-to-hand `camera_to_base`, or eye-in-hand `camera_to_flange` plus the
//! current joints) and the current joints. [`RobotCell::plan_grasp`] turns a grasp candidate into
//! a top-down TCP pose in the base frame ([`dispick_robot::grasp_pose`]), solves the IK of the
//! pre-grasp pose above it and of the grasp itself, keeps the solution closest to the current
//! joints and times the move (joint move to the pre-grasp pose, then the straight descent).
//! Given to a [`crate::Picker`] ([`crate::PickerBuilder::robot`]), an unreachable grasp makes the
//! picker take the next candidate, with the reason in the trace.

use dispick_core::{CameraIntrinsics, Error, GraspCandidate, ParamError, PushPlan, Result};
use dispick_robot::{
    GraspPoseParams, Joints, MotionLimits, RobotError, TopDownPose, UrKinematics, UrModel,
    UrVariant, grasp_pose, linear_move, push_path,
};
use nalgebra::{Isometry3, Matrix3, Matrix4, Rotation3, Translation3, UnitQuaternion};
use serde::Serialize;
use std::f64::consts::{FRAC_PI_2, PI};

/// How long the robot takes to pick a grasp candidate: what a rule that weighs robot time asks
/// ([`crate::PolicyParams::quick_margin_s`], given with [`crate::PickerBuilder::pick_timer`]).
///
/// dispick-robot's [`UrMotionModel`](dispick_robot::UrMotionModel) is one: the full pick cycle (home, above, down, close,
/// lift, drop, open, home) of its cell, with the camera at its home (capture) pose. The
/// simulator's evaluation gives the picker its own cell's model.
///
/// ```
/// use dispick::robot::PickTimer;
/// use dispick::robot_kinematics::UrMotionModel;
/// use dispick::core::{CameraIntrinsics, GraspCandidate, Pixel};
///
/// let model = UrMotionModel::ur10_tabletop().unwrap();
/// let k = CameraIntrinsics::new(600.0, 600.0, 320.0, 240.0, 640, 480).unwrap();
/// // Two grasps on the table 0.6 m below the camera at home: the image centre and a corner.
/// let at = |u, v| GraspCandidate::new(&k, Pixel::new(u, v), 0.3, 0.06, 0.02, 0.6).unwrap();
/// let centre = model.pick_seconds(&at(320.0, 240.0), &k).unwrap();
/// let corner = model.pick_seconds(&at(600.0, 440.0), &k).unwrap();
/// assert!(centre > 1.0 && corner > 1.0 && (centre - corner).abs() > 0.01);
/// ```
pub trait PickTimer: Send + Sync {
    /// Seconds of the whole pick cycle for `candidate` (in the camera frame of `intrinsics`),
    /// `None` when the robot cannot do it or the model does not know.
    fn pick_seconds(
        &self,
        candidate: &GraspCandidate,
        intrinsics: &CameraIntrinsics,
    ) -> Option<f64>;
}

impl PickTimer for dispick_robot::UrMotionModel {
    fn pick_seconds(&self, c: &GraspCandidate, k: &CameraIntrinsics) -> Option<f64> {
        self.pick_cycle_for_candidate(c, k, &GraspPoseParams::default())
            .ok()
            .map(|t| t.total_s)
    }
}

/// Where the camera is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CameraMount {
    /// Eye-to-hand: the camera's optical frame in the robot base frame.
    ToBase(Isometry3<f64>),
    /// Eye-in-hand: the camera's optical frame in the flange frame (the hand-eye calibration);
    /// the camera pose then follows the current joints.
    ToFlange(Isometry3<f64>),
}

/// A row-major 4×4 homogeneous transform.
pub type Matrix4x4 = [[f64; 4]; 4];

/// A 4×4 rigid transform (row-major, metres) as an isometry; errors unless the last row is
/// `0 0 0 1`, every value finite and the rotation orthonormal with determinant +1 (within 1e-3).
pub fn isometry_from_rows(m: &Matrix4x4) -> Result<Isometry3<f64>> {
    if m.iter().flatten().any(|x| !x.is_finite()) {
        return Err(ParamError::new("m", "transform has a non-finite entry").into());
    }
    let last = m[3];
    if (last[0].abs() + last[1].abs() + last[2].abs() + (last[3] - 1.0).abs()) > 1e-9 {
        return Err(ParamError::new(
            "m",
            format!("the last row of a rigid transform must be 0 0 0 1, got {last:?}"),
        )
        .into());
    }
    let r = Matrix3::from_fn(|i, j| m[i][j]);
    let err = (r.transpose() * r - Matrix3::identity()).abs().max();
    if err > 1e-3 || (r.determinant() - 1.0).abs() > 1e-3 {
        return Err(ParamError::new(
            "m",
            format!(
                "the rotation part is not a rotation (|RᵀR − I| = {err:.2e}, det = {:.4})",
                r.determinant()
            ),
        )
        .into());
    }
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&r));
    Ok(Isometry3::from_parts(
        Translation3::new(m[0][3], m[1][3], m[2][3]),
        rot,
    ))
}

/// An isometry as a row-major 4×4 matrix.
pub fn isometry_rows(iso: &Isometry3<f64>) -> Matrix4x4 {
    let m: Matrix4<f64> = iso.to_homogeneous();
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

impl CameraMount {
    /// Reads `{"camera_to_base": 4×4}` or `{"camera_to_flange": 4×4}` (row-major, metres).
    pub fn from_json(text: &str) -> Result<Self> {
        let v: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| ParamError::new("text", format!("hand-eye file is not JSON: {e}")))?;
        let read = |key: &str| -> Result<Option<Isometry3<f64>>> {
            match v.get(key) {
                None => Ok(None),
                Some(x) => {
                    let m: Matrix4x4 = serde_json::from_value(x.clone())
                        .map_err(|e| ParamError::new(key, format!("must be a 4×4 array: {e}")))?;
                    isometry_from_rows(&m).map(Some).map_err(|e| match e {
                        Error::InvalidParameter(p) => ParamError::new(key, p.reason).into(),
                        other => other,
                    })
                }
            }
        };
        match (read("camera_to_base")?, read("camera_to_flange")?) {
            (Some(b), None) => Ok(CameraMount::ToBase(b)),
            (None, Some(f)) => Ok(CameraMount::ToFlange(f)),
            (Some(_), Some(_)) => Err(ParamError::new(
                "camera_to_flange",
                "give either `camera_to_base` (eye-to-hand) or `camera_to_flange` (eye-in-hand), \
                 not both",
            )
            .into()),
            (None, None) => Err(ParamError::new(
                "camera_to_base",
                "the hand-eye file needs `camera_to_base` or `camera_to_flange`",
            )
            .into()),
        }
    }
}

/// The UR arm named `name` (`ur3`, `ur5`, `ur10`, `ur3e`, `ur5e`, `ur10e`, `ur16e`).
pub fn ur_model(name: &str) -> Option<UrModel> {
    let v = match name.to_ascii_lowercase().as_str() {
        "ur3" => UrVariant::Ur3,
        "ur5" => UrVariant::Ur5,
        "ur10" => UrVariant::Ur10,
        "ur3e" => UrVariant::Ur3e,
        "ur5e" => UrVariant::Ur5e,
        "ur10e" => UrVariant::Ur10e,
        "ur16e" => UrVariant::Ur16e,
        _ => return None,
    };
    Some(UrModel::of(v))
}

/// The default current joints: `(π, −π/2, π/2, −π/2, −π/2, 0)`, the arm turned toward base +x,
/// elbow up, wrist down (the simulator cell's home reference).
pub const DEFAULT_JOINTS: Joints = [PI, -FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, -FRAC_PI_2, 0.0];

/// A robot, its camera and its current joints.
#[derive(Clone, Debug)]
pub struct RobotCell {
    name: String,
    kin: UrKinematics,
    mount: CameraMount,
    joints: Joints,
    limits: MotionLimits,
    grasp: GraspPoseParams,
    approach_m: f64,
}

/// A base-frame TCP target with its joint solution.
#[derive(Clone, Debug, Serialize)]
pub struct RobotTarget {
    /// TCP pose in the base frame, row-major 4×4, metres.
    pub tcp_base: Matrix4x4,
    /// The IK solution closest to the current joints (`null` when unreachable), radians.
    pub joints: Option<Joints>,
}

/// What the robot makes of a decision (the `"robot"` object of `dispick plan`).
#[derive(Clone, Debug, Serialize)]
pub struct RobotPlan {
    /// The arm's name.
    pub model: String,
    /// The grasp TCP pose (bottom of the descent), or the push start, in the base frame,
    /// row-major 4×4, metres.
    pub tcp_base: Matrix4x4,
    /// Its IK solution closest to the current joints, radians (`null` when unreachable).
    pub joints: Option<Joints>,
    /// True when every pose of the action has an IK solution within the joint limits.
    pub reachable: bool,
    /// Motion time from the current joints: joint move to the pre-grasp (or pre-push) pose plus
    /// the straight descent (and the push stroke), seconds; `null` when unreachable.
    pub motion_s: Option<f64>,
    /// Why the action is unreachable (`null` when reachable).
    pub reason: Option<String>,
    /// The push end in the base frame, with its joints (`null` unless the decision is a push).
    pub push_end: Option<RobotTarget>,
    /// The camera pose in the base frame used for the conversion, row-major 4×4.
    pub camera_base: Matrix4x4,
    /// Index of the candidate the pose is for (grasp, or pushed from).
    pub candidate: Option<usize>,
    /// Candidates skipped as unreachable before this one: (index, reason).
    pub skipped: Vec<(usize, String)>,
}

impl RobotPlan {
    /// An unreachable plan without poses (the candidate could not even be converted).
    pub fn unreachable(cell: &RobotCell, candidate: Option<usize>, reason: String) -> Self {
        let nan = [[f64::NAN; 4]; 4];
        RobotPlan {
            model: cell.name.clone(),
            tcp_base: nan,
            joints: None,
            reachable: false,
            motion_s: None,
            reason: Some(reason),
            push_end: None,
            camera_base: cell.camera_in_base().map_or(nan, |c| isometry_rows(&c)),
            candidate,
            skipped: Vec::new(),
        }
    }
}

impl RobotCell {
    /// A cell with the arm `model`, its TCP `tcp_in_flange_m` metres along flange z, the camera
    /// mount and the current joints (radians). Default motion limits of the model, grasp pose
    /// parameters [`GraspPoseParams::default`], pre-grasp pose 0.10 m above the grasp.
    pub fn new(
        name: &str,
        model: UrModel,
        tcp_in_flange_m: f64,
        mount: CameraMount,
        joints: Joints,
    ) -> Result<Self> {
        if joints.iter().any(|q| !q.is_finite()) {
            return Err(ParamError::new(
                "joints",
                format!("current joints must be finite, got {joints:?}"),
            )
            .into());
        }
        if !tcp_in_flange_m.is_finite() || tcp_in_flange_m < 0.0 {
            return Err(ParamError::new(
                "tcp_in_flange_m",
                format!("TCP offset {tcp_in_flange_m} m must be finite and non-negative"),
            )
            .into());
        }
        let limits = MotionLimits::for_model(&model);
        let kin = UrKinematics::new(model)?.with_tcp(Isometry3::translation(
            0.0,
            0.0,
            tcp_in_flange_m,
        ))?;
        Ok(RobotCell {
            name: name.to_owned(),
            kin,
            mount,
            joints,
            limits,
            grasp: GraspPoseParams::default(),
            approach_m: 0.10,
        })
    }

    /// The arm's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The current joints.
    pub fn joints(&self) -> &Joints {
        &self.joints
    }

    /// Sets the current joints (after a move, or read from the robot).
    pub fn set_joints(&mut self, joints: Joints) {
        self.joints = joints;
    }

    /// The kinematics (with the TCP offset).
    pub fn kinematics(&self) -> &UrKinematics {
        &self.kin
    }

    /// The camera pose in the base frame now.
    pub fn camera_in_base(&self) -> Result<Isometry3<f64>> {
        Ok(match self.mount {
            CameraMount::ToBase(c) => c,
            CameraMount::ToFlange(c) => self.kin.fk_flange(&self.joints)? * c,
        })
    }

    fn solve(&self, pose: &TopDownPose, from: &Joints) -> std::result::Result<Joints, RobotError> {
        // A parallel gripper is symmetric: try both yaws, keep the nearer solution.
        let mut best: Option<(f64, Joints)> = None;
        let mut err = None;
        for p in [*pose, pose.flipped()] {
            match self
                .kin
                .ik_tcp(&p.to_isometry())
                .and_then(|s| s.closest_to(from))
            {
                Ok(q) => {
                    let d: f64 = q.iter().zip(from).map(|(a, b)| (a - b).abs()).sum();
                    if best.is_none_or(|(d0, _)| d < d0) {
                        best = Some((d, q));
                    }
                }
                Err(e) => err = Some(e),
            }
        }
        match (best, err) {
            (Some((_, q)), _) => Ok(q),
            (None, Some(e)) => Err(e),
            (None, None) => Err(RobotError::OutsideJointLimits),
        }
    }

    /// Time and joints of: joint move from the current joints to `above`, straight move to
    /// `target`.
    fn approach(
        &self,
        target: &TopDownPose,
    ) -> std::result::Result<(Joints, Joints, f64), RobotError> {
        let above = target.raised(self.approach_m);
        let q_above = self.solve(&above, &self.joints)?;
        let to_above = dispick_robot::JointMove::plan(&self.joints, &q_above, &self.limits)?;
        let down = linear_move(
            &self.kin,
            &self.limits,
            &q_above,
            &self.kin.fk_tcp(&q_above)?.rotation_and(target.position_m),
            None,
        )?;
        Ok((
            q_above,
            down.end_joints,
            to_above.duration() + down.duration_s,
        ))
    }

    /// The robot side of a grasp on `candidate` (index `index` in the ranking).
    pub fn plan_grasp(
        &self,
        candidate: &GraspCandidate,
        intrinsics: &CameraIntrinsics,
        index: Option<usize>,
    ) -> Result<RobotPlan> {
        let cam = self.camera_in_base()?;
        let pose = grasp_pose(candidate, intrinsics, &cam, &self.grasp)?;
        let mut plan = RobotPlan {
            model: self.name.clone(),
            tcp_base: isometry_rows(&pose.to_isometry()),
            joints: None,
            reachable: false,
            motion_s: None,
            reason: None,
            push_end: None,
            camera_base: isometry_rows(&cam),
            candidate: index,
            skipped: Vec::new(),
        };
        match self.approach(&pose) {
            Ok((_, q, t)) => {
                plan.tcp_base = isometry_rows(&self.kin.fk_tcp(&q)?);
                plan.joints = Some(q);
                plan.reachable = true;
                plan.motion_s = Some(t);
            }
            Err(e) => plan.reason = Some(e.to_string()),
        }
        Ok(plan)
    }

    /// The robot side of a push: start and end poses at push height, the closed fingers across
    /// the push direction.
    pub fn plan_push(&self, push: &PushPlan, index: Option<usize>) -> Result<RobotPlan> {
        let cam = self.camera_in_base()?;
        let path = push_path(push, &cam)?;
        let yaw = path.yaw_rad();
        let start = TopDownPose::new(path.start_m, yaw)?;
        let end = TopDownPose::new(path.end_m, yaw)?;
        let mut plan = RobotPlan {
            model: self.name.clone(),
            tcp_base: isometry_rows(&start.to_isometry()),
            joints: None,
            reachable: false,
            motion_s: None,
            reason: None,
            push_end: Some(RobotTarget {
                tcp_base: isometry_rows(&end.to_isometry()),
                joints: None,
            }),
            camera_base: isometry_rows(&cam),
            candidate: index,
            skipped: Vec::new(),
        };
        let stroke = |q_start: &Joints| {
            linear_move(
                &self.kin,
                &self.limits,
                q_start,
                &self.kin.fk_tcp(q_start)?.rotation_and(end.position_m),
                Some(0.1),
            )
        };
        match self
            .approach(&start)
            .and_then(|(_, q, t)| stroke(&q).map(|s| (q, s, t)))
        {
            Ok((q, s, t)) => {
                plan.tcp_base = isometry_rows(&self.kin.fk_tcp(&q)?);
                plan.joints = Some(q);
                plan.push_end = Some(RobotTarget {
                    tcp_base: isometry_rows(&self.kin.fk_tcp(&s.end_joints)?),
                    joints: Some(s.end_joints),
                });
                plan.reachable = true;
                plan.motion_s = Some(t + s.duration_s);
            }
            Err(e) => plan.reason = Some(e.to_string()),
        }
        Ok(plan)
    }
}

/// The same orientation at another position.
trait RotationAnd {
    fn rotation_and(&self, p: nalgebra::Point3<f64>) -> Isometry3<f64>;
}

impl RotationAnd for Isometry3<f64> {
    fn rotation_and(&self, p: nalgebra::Point3<f64>) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(p.coords), self.rotation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transforms_round_trip_and_bad_ones_are_refused() {
        let iso = Isometry3::new(
            nalgebra::Vector3::new(0.7, -0.1, 0.6),
            nalgebra::Vector3::new(0.2, PI * 0.9, -0.3),
        );
        let back = isometry_from_rows(&isometry_rows(&iso)).unwrap();
        assert!((back.to_homogeneous() - iso.to_homogeneous()).abs().max() < 1e-12);
        let mut m = isometry_rows(&iso);
        m[0][0] *= 2.0;
        assert!(isometry_from_rows(&m).is_err());
        let mut m = isometry_rows(&iso);
        m[3][0] = 1.0;
        assert!(isometry_from_rows(&m).is_err());
        let mut m = isometry_rows(&iso);
        m[1][3] = f64::NAN;
        assert!(isometry_from_rows(&m).is_err());
        // A reflection is not a rotation.
        let mut m = isometry_rows(&Isometry3::identity());
        m[2][2] = -1.0;
        assert!(isometry_from_rows(&m).is_err());
        for bad in [
            "{}",
            "[1]",
            r#"{"camera_to_base": [[1,0,0,0],[0,1,0,0],[0,0,1,0]]}"#,
            r#"{"camera_to_base": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]],
                "camera_to_flange": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}"#,
        ] {
            assert!(CameraMount::from_json(bad).is_err(), "{bad}");
        }
        let ok = r#"{"camera_to_flange": [[1,0,0,0],[0,1,0,0.08],[0,0,1,0.05],[0,0,0,1]]}"#;
        assert!(matches!(
            CameraMount::from_json(ok).unwrap(),
            CameraMount::ToFlange(_)
        ));
        assert!(ur_model("UR10").is_some() && ur_model("ur11").is_none());
    }
}
