//! dispick-core decisions (GraspCandidate, PushPlan) through the eye-in-hand camera at home.

use dispick_core::{CameraIntrinsics, GraspCandidate, Pixel, Point3, PushPlan};
use dispick_robot::{GraspPoseParams, RobotError, StepKind, UrMotionModel, grasp_pose};

fn candidate(u: f64, v: f64, angle: f64, depth: f64) -> GraspCandidate {
    let k = dispick_core::CameraIntrinsics::new(600.0, 600.0, 320.0, 240.0, 640, 480).unwrap();
    let mut c = GraspCandidate::new(&k, Pixel::new(u, v), angle, 0.08, 0.02, depth)
        .unwrap()
        .with_score(100.0);
    (c.opening_px, c.width_px) = (80.0, 20.0);
    (c.gdi, c.gdi_plus) = (60.0, 40.0);
    c.point_camera_m = Point3::new(0.0, 0.0, depth);
    c
}

#[test]
fn centre_candidate_is_picked_at_the_workspace_centre() {
    let robot = UrMotionModel::ur10_tabletop().unwrap();
    let k = CameraIntrinsics::realsense_d435_640x480();
    let h = robot.config().capture_height_m;
    // An object top 4 cm above the table, under the image centre.
    let c = candidate(k.cx, k.cy, 0.3, h - 0.04);
    let params = GraspPoseParams::default();
    let cam = robot.camera_in_base_at_home().unwrap();
    let g = grasp_pose(&c, &k, &cam, &params).unwrap();
    let centre = robot.world_to_base(&Point3::origin());
    assert!((g.position_m.x - centre.x).abs() < 1e-9);
    assert!((g.position_m.y - centre.y).abs() < 1e-9);
    assert!((g.position_m.z - (0.04 - params.finger_depth_m)).abs() < 1e-9);
    let cycle = robot.pick_cycle_for_candidate(&c, &k, &params).unwrap();
    assert_eq!(cycle.total_s, robot.pick_cycle(&g).unwrap().total_s);
    assert!(cycle.seconds_of(StepKind::ToDrop) > 0.0);
    // An image-corner candidate is farther from home than the centre one.
    let corner = candidate(40.0, 40.0, 0.3, h - 0.04);
    let far = robot
        .pick_cycle_for_candidate(&corner, &k, &params)
        .unwrap();
    assert!(far.seconds_of(StepKind::ToAbove) > cycle.seconds_of(StepKind::ToAbove));
    // Missing depth is a typed error, convertible into the core error.
    let mut bad = candidate(k.cx, k.cy, 0.0, 0.55);
    bad.depth_m = f64::NAN;
    let e = robot
        .pick_cycle_for_candidate(&bad, &k, &params)
        .unwrap_err();
    assert!(matches!(e, RobotError::Core(_)));
    let core: dispick_core::Error = e.into();
    assert!(matches!(core, dispick_core::Error::InvalidDepth(_)));
    let unreachable: dispick_core::Error = RobotError::OutsideJointLimits.into();
    assert!(matches!(unreachable, dispick_core::Error::Component(_)));
}

#[test]
fn push_plan_becomes_a_push_cycle() {
    let robot = UrMotionModel::ur10_tabletop().unwrap();
    let h = robot.config().capture_height_m;
    // 1 cm above the table, 0.1 m long along the camera x axis.
    let plan = PushPlan {
        from: Pixel::new(320.0, 240.0),
        start: Pixel::new(300.0, 240.0),
        end: Pixel::new(410.0, 240.0),
        freest: Pixel::new(500.0, 240.0),
        start_camera_m: Point3::new(-0.02, 0.0, h - 0.01),
        end_camera_m: Point3::new(0.08, 0.0, h - 0.01),
        push_height_m: 0.01,
        length_m: 0.1,
        safe: true,
        freest_clearance_px: 50.0,
        distance_map: None,
    };
    let cycle = robot.push_cycle_for_plan(&plan).unwrap();
    let path = dispick_robot::push_path(&plan, &robot.camera_in_base_at_home().unwrap()).unwrap();
    assert!((path.length_m() - 0.1).abs() < 1e-9);
    assert!((path.start_m.z - 0.01).abs() < 1e-9);
    assert_eq!(cycle.total_s, robot.push_cycle(&path).unwrap().total_s);
    assert!(cycle.seconds_of(StepKind::Push) > 0.0);
}
