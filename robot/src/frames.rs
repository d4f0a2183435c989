//! Frames: top-down TCP poses, the eye-in-hand camera (hand-eye calibration), and the conversion
//! of image-space decisions ([`GraspCandidate`], [`PushPlan`]) into base-frame TCP targets.
//!
//! Conventions (all right-handed, metres and radians):
//! * **base**: DH frame 0 of the arm, z up along joint 1 (UR's controller "Base" frame is this
//!   frame turned by π about z). The support (table) is assumed horizontal in it.
//! * **flange**: DH frame 6, z out of the tool flange.
//! * **TCP**: the fingertip centre of the gripper; the TCP offset
//!   ([`crate::UrKinematics::with_tcp`]) places it in the flange frame.
//!   For a top-down pose its z axis points down (approach) and its x axis is the jaw closing axis.
//! * **camera**: optical frame of the eye-in-hand camera: z along the optical axis, x toward +u,
//!   y toward +v, as used by [`CameraIntrinsics`].

use std::f64::consts::{FRAC_PI_2, PI};

use dispick_core::{CameraIntrinsics, GraspCandidate, PushPlan};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, RobotError};
use crate::kinematics::wrap_angle;
use dispick_core::ParamError;

/// Rotation of a top-down TCP: z = −z_base (approach), x = (cos yaw, sin yaw, 0) (closing axis),
/// y = z × x.
pub fn top_down_rotation(yaw_rad: f64) -> UnitQuaternion<f64> {
    let (s, c) = yaw_rad.sin_cos();
    let m = Matrix3::new(c, s, 0.0, s, -c, 0.0, 0.0, 0.0, -1.0);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
}

/// A top-down TCP pose in the base frame: fingertip centre and yaw of the closing axis about
/// base z (from +x toward +y).
///
/// This is what the simulator hands to [`crate::MotionTimeModel::pick_seconds`]: the TCP at
/// the bottom of the descent.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TopDownPose {
    /// TCP position in the base frame (m).
    pub position_m: Point3<f64>,
    /// Yaw of the jaw closing axis about base z (rad).
    pub yaw_rad: f64,
}

impl TopDownPose {
    /// A validated pose (finite position and yaw).
    pub fn new(position_m: Point3<f64>, yaw_rad: f64) -> Result<Self> {
        let p = Self {
            position_m,
            yaw_rad,
        };
        p.validate()?;
        Ok(p)
    }

    /// Checks that every value is finite.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        if self.position_m.iter().all(|x| x.is_finite()) && self.yaw_rad.is_finite() {
            Ok(())
        } else {
            Err(ParamError::new(
                "position_m, yaw_rad",
                format!("top-down pose must be finite: {self:?}"),
            ))
        }
    }

    /// The pose as an isometry (TCP in base).
    pub fn to_isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(self.position_m.coords),
            top_down_rotation(self.yaw_rad),
        )
    }

    /// The same pose moved by `dz_m` along base z.
    pub fn raised(&self, dz_m: f64) -> Self {
        let mut p = *self;
        p.position_m.z += dz_m;
        p
    }

    /// The physically identical grasp of a symmetric parallel gripper: yaw + π (wrapped).
    pub fn flipped(&self) -> Self {
        Self {
            position_m: self.position_m,
            yaw_rad: wrap_angle(self.yaw_rad + PI),
        }
    }
}

/// Eye-in-hand camera mounting: the camera's optical frame in the flange frame (the result of a
/// hand-eye calibration).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HandEye {
    /// Camera optical frame in the flange frame.
    pub camera_in_flange: Isometry3<f64>,
}

impl Default for HandEye {
    /// An assumed mount (not a calibration): the camera looks along the tool axis, 0.08 m off
    /// the flange axis along flange +y and 0.05 m in front of the flange.
    fn default() -> Self {
        Self {
            camera_in_flange: Isometry3::translation(0.0, 0.08, 0.05),
        }
    }
}

impl HandEye {
    /// Camera pose in the base frame for a flange pose: `flange_in_base · camera_in_flange`.
    pub fn camera_in_base(&self, flange_in_base: &Isometry3<f64>) -> Isometry3<f64> {
        flange_in_base * self.camera_in_flange
    }

    /// Camera pose in the base frame for a TCP pose and the TCP offset.
    pub fn camera_in_base_from_tcp(
        &self,
        tcp_in_base: &Isometry3<f64>,
        tcp_in_flange: &Isometry3<f64>,
    ) -> Isometry3<f64> {
        tcp_in_base * tcp_in_flange.inverse() * self.camera_in_flange
    }
}

/// How a grasp candidate becomes a TCP target.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraspPoseParams {
    /// How far below the grasped surface the fingertips go (m). Default 0.025, half the 0.05 m
    /// finger length of the default gripper (docs/SIMULATION.md).
    pub finger_depth_m: f64,
    /// Lowest TCP height in the base frame (m), for instance the table top plus a clearance;
    /// `None` for no floor.
    pub min_tcp_z_m: Option<f64>,
}

impl Default for GraspPoseParams {
    fn default() -> Self {
        Self {
            finger_depth_m: 0.025,
            min_tcp_z_m: None,
        }
    }
}

impl GraspPoseParams {
    /// Checks the values.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        if !self.finger_depth_m.is_finite() || self.finger_depth_m < 0.0 {
            return Err(ParamError::new(
                "finger_depth_m",
                format!("must be finite and >= 0, got {}", self.finger_depth_m),
            ));
        }
        if let Some(z) = self.min_tcp_z_m
            && !z.is_finite()
        {
            return Err(ParamError::new(
                "min_tcp_z_m",
                format!("must be finite, got {z}"),
            ));
        }
        Ok(())
    }
}

/// The top-down TCP pose in the base frame for a grasp candidate seen by a camera at
/// `camera_in_base`.
///
/// The grasp point is the candidate's centre pixel back-projected at `depth_m` with the
/// intrinsics; the closing axis is the image direction `angle_rad` mapped through the camera's
/// rotation (a pixel step `(cos a, sin a)` is the camera-frame direction
/// `(cos a / fx, sin a / fy, 0)`), projected onto the base xy plane. The yaw is wrapped into
/// `(−π/2, π/2]` (a parallel gripper is symmetric); the TCP goes the candidate's
/// `grasp_depth_m` (when the planner chose one; else `finger_depth_m`) below the surface, never
/// below `min_tcp_z_m`.
pub fn grasp_pose(
    candidate: &GraspCandidate,
    intrinsics: &CameraIntrinsics,
    camera_in_base: &Isometry3<f64>,
    params: &GraspPoseParams,
) -> Result<TopDownPose> {
    params.validate()?;
    intrinsics
        .validate()
        .map_err(dispick_core::Error::InvalidIntrinsics)?;
    if !candidate.angle_rad.is_finite() {
        return Err(RobotError::InvalidInput(format!(
            "grasp angle must be finite, got {}",
            candidate.angle_rad
        )));
    }
    let p_cam = intrinsics.deproject(candidate.center.u, candidate.center.v, candidate.depth_m)?;
    let (s, c) = candidate.angle_rad.sin_cos();
    let dir_cam = Vector3::new(c / intrinsics.fx, s / intrinsics.fy, 0.0);
    let p = camera_in_base * p_cam;
    let dir = camera_in_base.rotation * dir_cam;
    let horizontal = (dir.x * dir.x + dir.y * dir.y).sqrt();
    if horizontal < 1e-9 * dir.norm() {
        return Err(RobotError::InvalidInput(
            "the grasp's closing axis is vertical in the base frame (camera not looking down)"
                .into(),
        ));
    }
    let mut yaw = dir.y.atan2(dir.x);
    if yaw > FRAC_PI_2 {
        yaw -= PI;
    } else if yaw <= -FRAC_PI_2 {
        yaw += PI;
    }
    let below = match candidate.grasp_depth_m {
        Some(d) if d.is_finite() && d >= 0.0 => d,
        Some(d) => {
            return Err(RobotError::InvalidInput(format!(
                "the candidate's grasp depth must be finite and >= 0, got {d}"
            )));
        }
        None => params.finger_depth_m,
    };
    let mut z = p.z - below;
    if let Some(min) = params.min_tcp_z_m {
        z = z.max(min);
    }
    TopDownPose::new(Point3::new(p.x, p.y, z), yaw)
}

/// A straight push of the closed fingers in the base frame: TCP at push height at both ends.
///
/// This is what the simulator hands to [`crate::MotionTimeModel::push_seconds`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PushPath {
    /// Where the closed fingers are lowered (TCP, base frame, m).
    pub start_m: Point3<f64>,
    /// Where the push ends (TCP, base frame, m).
    pub end_m: Point3<f64>,
}

impl PushPath {
    /// A validated push path (finite points).
    pub fn new(start_m: Point3<f64>, end_m: Point3<f64>) -> Result<Self> {
        let p = Self { start_m, end_m };
        p.validate()?;
        Ok(p)
    }

    /// Checks that both points are finite.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        if self
            .start_m
            .iter()
            .chain(self.end_m.iter())
            .all(|x| x.is_finite())
        {
            Ok(())
        } else {
            Err(ParamError::new(
                "start_m, end_m",
                format!("push path must be finite: {self:?}"),
            ))
        }
    }

    /// Length of the push (m).
    pub fn length_m(&self) -> f64 {
        (self.end_m - self.start_m).norm()
    }

    /// TCP yaw during the push: the closing axis across the push direction, so that both closed
    /// finger plates meet the object side by side. 0 for a zero-length push.
    pub fn yaw_rad(&self) -> f64 {
        let d = self.end_m - self.start_m;
        if d.x == 0.0 && d.y == 0.0 {
            return 0.0;
        }
        wrap_angle(d.y.atan2(d.x) + FRAC_PI_2)
    }

    /// The four TCP waypoints of the push: above the start (`approach_m` higher), start, end,
    /// above the end (`retreat_m` higher).
    pub fn waypoints(&self, approach_m: f64, retreat_m: f64) -> Result<[TopDownPose; 4]> {
        self.validate()?;
        if !approach_m.is_finite() || !retreat_m.is_finite() {
            return Err(ParamError::new(
                "approach_m, retreat_m",
                "approach and retreat heights must be finite",
            )
            .into());
        }
        let yaw = self.yaw_rad();
        let start = TopDownPose::new(self.start_m, yaw)?;
        let end = TopDownPose::new(self.end_m, yaw)?;
        Ok([start.raised(approach_m), start, end, end.raised(retreat_m)])
    }
}

/// The push path in the base frame for a push plan whose points are in the frame of a camera at
/// `camera_in_base` (the plan's points are already at push height).
pub fn push_path(plan: &PushPlan, camera_in_base: &Isometry3<f64>) -> Result<PushPath> {
    PushPath::new(
        camera_in_base * plan.start_camera_m,
        camera_in_base * plan.end_camera_m,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use dispick_core::Pixel;

    fn candidate(u: f64, v: f64, angle: f64, depth: f64) -> GraspCandidate {
        let k = dispick_core::CameraIntrinsics::new(600.0, 600.0, 320.0, 240.0, 640, 480).unwrap();
        let mut c = GraspCandidate::new(&k, Pixel::new(u, v), angle, 0.08, 0.02, depth)
            .unwrap()
            .with_score(100.0);
        (c.opening_px, c.width_px) = (80.0, 20.0);
        (c.gdi, c.gdi_plus) = (50.0, 50.0);
        c.point_camera_m = Point3::new(0.0, 0.0, depth);
        c
    }

    /// A camera 0.6 m above the base origin looking straight down, image +u along base +x and
    /// +v along base −y.
    fn camera_down() -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::new(0.5, 0.0, 0.6), top_down_rotation(0.0))
    }

    #[test]
    fn top_down_rotation_is_proper() {
        for yaw in [-3.0, -1.0, 0.0, 0.5, 2.0] {
            let r = top_down_rotation(yaw);
            let z = r * Vector3::z();
            let x = r * Vector3::x();
            assert!((z - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
            assert!((x - Vector3::new(yaw.cos(), yaw.sin(), 0.0)).norm() < 1e-12);
        }
    }

    #[test]
    fn centre_pixel_maps_below_the_camera() {
        let k = CameraIntrinsics::realsense_d435_640x480();
        let c = candidate(320.0, 240.0, 0.0, 0.55);
        let params = GraspPoseParams::default();
        let g = grasp_pose(&c, &k, &camera_down(), &params).unwrap();
        assert!((g.position_m - Point3::new(0.5, 0.0, 0.05 - 0.025)).norm() < 1e-12);
        assert!(g.yaw_rad.abs() < 1e-12);
        // +v in the image is base −y: a closing axis along +v has yaw −π/2 ≡ π/2.
        let c = candidate(320.0, 240.0, FRAC_PI_2, 0.55);
        let g = grasp_pose(&c, &k, &camera_down(), &params).unwrap();
        assert!((g.yaw_rad - FRAC_PI_2).abs() < 1e-9);
        // 45° in the image is −45° in the base (y flips).
        let c = candidate(320.0, 240.0, PI / 4.0, 0.55);
        let g = grasp_pose(&c, &k, &camera_down(), &params).unwrap();
        assert!((g.yaw_rad + PI / 4.0).abs() < 1e-9);
        // A pixel 61.5 px right of the centre at 0.5 m is 0.05 m along +x.
        let c = candidate(381.5, 240.0, 0.0, 0.5);
        let g = grasp_pose(&c, &k, &camera_down(), &params).unwrap();
        assert!((g.position_m.x - 0.55).abs() < 1e-12);
        // The floor clamps the descent.
        let floor = GraspPoseParams {
            min_tcp_z_m: Some(0.05),
            ..params
        };
        let c = candidate(320.0, 240.0, 0.0, 0.58);
        let g = grasp_pose(&c, &k, &camera_down(), &floor).unwrap();
        assert!((g.position_m.z - 0.05).abs() < 1e-12);
    }

    #[test]
    fn bad_grasp_inputs_are_errors() {
        let k = CameraIntrinsics::realsense_d435_640x480();
        let params = GraspPoseParams::default();
        // Candidates the constructor would refuse, as a deserialised one could be.
        let mut c = candidate(320.0, 240.0, 0.0, 0.55);
        c.angle_rad = f64::NAN;
        assert!(grasp_pose(&c, &k, &camera_down(), &params).is_err());
        let mut c = candidate(320.0, 240.0, 0.0, 0.55);
        c.depth_m = -1.0;
        assert!(grasp_pose(&c, &k, &camera_down(), &params).is_err());
        // A camera looking horizontally along base x with its x axis vertical.
        let side = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.5),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::new(
                0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.0,
            ))),
        );
        let c = candidate(320.0, 240.0, 0.0, 0.55);
        assert!(matches!(
            grasp_pose(&c, &k, &side, &params),
            Err(RobotError::InvalidInput(_))
        ));
        let bad = GraspPoseParams {
            finger_depth_m: -0.1,
            ..params
        };
        assert!(grasp_pose(&c, &k, &camera_down(), &bad).is_err());
    }

    #[test]
    fn hand_eye_composes() {
        let he = HandEye::default();
        let tcp = Isometry3::translation(0.0, 0.0, 0.2);
        let pose = TopDownPose::new(Point3::new(0.7, 0.1, 0.4), 0.3).unwrap();
        let cam = he.camera_in_base_from_tcp(&pose.to_isometry(), &tcp);
        // The flange sits 0.2 m above the TCP; the camera 0.05 m below the flange.
        assert!((cam.translation.vector.z - (0.4 + 0.2 - 0.05)).abs() < 1e-12);
        // Looking down.
        assert!(((cam.rotation * Vector3::z()).z + 1.0).abs() < 1e-12);
    }

    #[test]
    fn push_path_waypoints() {
        let p = PushPath::new(Point3::new(0.6, 0.0, 0.02), Point3::new(0.6, 0.1, 0.02)).unwrap();
        assert!((p.length_m() - 0.1).abs() < 1e-12);
        // Push along +y: closing axis along ±x.
        assert!((p.yaw_rad().abs() - PI).abs() < 1e-12 || p.yaw_rad().abs() < 1e-12);
        let w = p.waypoints(0.1, 0.05).unwrap();
        assert!((w[0].position_m.z - 0.12).abs() < 1e-12);
        assert!((w[3].position_m.z - 0.07).abs() < 1e-12);
        assert_eq!(w[1].position_m, p.start_m);
        assert_eq!(w[2].position_m, p.end_m);
        assert!(PushPath::new(Point3::new(f64::NAN, 0.0, 0.0), Point3::origin()).is_err());
    }
}
