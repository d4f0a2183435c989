//! Trapezoidal profiles, synchronised joint moves, linear moves and the pick/push cycles.

use std::f64::consts::PI;

use dispick_robot::{
    CellConfig, CycleParams, JointMove, MotionLimits, MotionTimeModel, PushPath, RobotError,
    StepKind, TopDownPose, Trapezoid, UrKinematics, UrModel, UrMotionModel, linear_move,
    trapezoid_time,
};
use nalgebra::{Isometry3, Point3};
use proptest::prelude::*;

#[test]
fn short_move_is_triangular() {
    // D = 0.5 < v²/a = 4/1 = 4: T = 2√(D/a), peak √(aD).
    let p = Trapezoid::fastest(0.5, 2.0, 1.0).unwrap();
    assert!(p.is_triangular());
    assert!((p.duration() - 2.0 * 0.5f64.sqrt()).abs() < 1e-12);
    assert!((p.peak_velocity() - 0.5f64.sqrt()).abs() < 1e-12);
    assert!(p.peak_velocity() < 2.0);
    assert!((p.position(p.duration()) - 0.5).abs() < 1e-12);
}

#[test]
fn long_move_reaches_max_speed() {
    // D = 10 > v²/a = 4: T = D/v + v/a = 5 + 2.
    let p = Trapezoid::fastest(10.0, 2.0, 1.0).unwrap();
    assert!(!p.is_triangular());
    assert!((p.duration() - 7.0).abs() < 1e-12);
    assert_eq!(p.peak_velocity(), 2.0);
    assert!((p.velocity(3.5) - 2.0).abs() < 1e-12);
    assert!((p.accel_time() - 2.0).abs() < 1e-12);
    assert!((p.position(7.0) - 10.0).abs() < 1e-12);
    assert!((p.position(2.0) - 2.0).abs() < 1e-12);
    // Exactly at the boundary D = v²/a both formulas agree: T = 2v/a.
    let b = Trapezoid::fastest(4.0, 2.0, 1.0).unwrap();
    assert!((b.duration() - 4.0).abs() < 1e-12);
    assert!((trapezoid_time(-10.0, 2.0, 1.0).unwrap() - 7.0).abs() < 1e-12);
}

#[test]
fn stretched_profile_lasts_the_requested_time() {
    let p = Trapezoid::with_duration(1.0, 4.0, 2.0).unwrap();
    assert!((p.duration() - 4.0).abs() < 1e-12);
    assert!((p.position(4.0) - 1.0).abs() < 1e-12);
    assert!(p.peak_velocity() < 1.0);
    // Asking for the fastest duration gives back the fastest profile.
    let f = Trapezoid::fastest(1.0, 0.8, 2.0).unwrap();
    let g = Trapezoid::with_duration(1.0, f.duration(), 2.0).unwrap();
    assert!((g.peak_velocity() - f.peak_velocity()).abs() < 1e-9);
}

proptest! {
    #[test]
    fn profile_is_time_symmetric(d in 0.0f64..10.0, v in 0.05f64..5.0, a in 0.05f64..10.0, u in 0.0f64..1.0) {
        let p = Trapezoid::fastest(d, v, a).unwrap();
        let t = u * p.duration();
        let tr = p.duration() - t;
        prop_assert!((p.velocity(t) - p.velocity(tr)).abs() < 1e-9);
        prop_assert!((p.position(t) + p.position(tr) - d).abs() < 1e-9);
        prop_assert!(p.velocity(t) <= v * (1.0 + 1e-12));
        prop_assert!(p.acceleration(t).abs() <= a * (1.0 + 1e-12));
        // Fastest: no profile that respects both limits is shorter than the analytic bound.
        let bound = if d >= v * v / a { d / v + v / a } else { 2.0 * (d / a).sqrt() };
        prop_assert!((p.duration() - bound).abs() < 1e-9);
    }

    #[test]
    fn joint_moves_are_synchronised(
        from in prop::array::uniform6(-3.0f64..3.0),
        to in prop::array::uniform6(-3.0f64..3.0),
        u in 0.0f64..1.0,
    ) {
        let lim = MotionLimits::default();
        let m = JointMove::plan(&from, &to, &lim).unwrap();
        let back = JointMove::plan(&to, &from, &lim).unwrap();
        prop_assert!((m.duration() - back.duration()).abs() < 1e-12);
        let end = m.joints_at(m.duration());
        for j in 0..6 { prop_assert!((end[j] - to[j]).abs() < 1e-9); }
        // The synchronised move is never faster than the slowest joint alone.
        let mut slowest: f64 = 0.0;
        for j in 0..6 {
            let t = trapezoid_time(to[j] - from[j], lim.joint_speed_rad_s[j], lim.joint_accel_rad_s2[j]).unwrap();
            slowest = slowest.max(t);
        }
        prop_assert!(m.duration() >= slowest - 1e-9);
        let t = u * m.duration();
        let v = m.velocities_at(t);
        let a = m.accelerations_at(t);
        for j in 0..6 {
            prop_assert!(v[j].abs() <= lim.joint_speed_rad_s[j] * (1.0 + 1e-9));
            prop_assert!(a[j].abs() <= lim.joint_accel_rad_s2[j] * (1.0 + 1e-9));
        }
    }
}

#[test]
fn single_joint_move_matches_the_datasheet_profile() {
    let lim = MotionLimits::default();
    let v = 120f64.to_radians();
    let a = lim.joint_accel_rad_s2[0];
    // Base joint: 2 rad < v²/a ≈ 3.13 rad, triangular.
    let m = JointMove::plan(&[0.0; 6], &[2.0, 0.0, 0.0, 0.0, 0.0, 0.0], &lim).unwrap();
    assert!((m.duration() - 2.0 * (2.0 / a).sqrt()).abs() < 1e-12);
    // Base joint: 6 rad, reaches 120°/s.
    let m = JointMove::plan(&[0.0; 6], &[6.0, 0.0, 0.0, 0.0, 0.0, 0.0], &lim).unwrap();
    assert!((m.duration() - (6.0 / v + v / a)).abs() < 1e-12);
    // A wrist joint is allowed 180°/s: 10 rad > π²/a ≈ 7.05 rad reaches it.
    let m = JointMove::plan(&[0.0; 6], &[0.0, 0.0, 0.0, 10.0, 0.0, 0.0], &lim).unwrap();
    assert!((m.duration() - (10.0 / PI + PI / a)).abs() < 1e-12);
    // With the base joint moving 2 rad too, the wrist still leads.
    let m2 = JointMove::plan(&[0.0; 6], &[2.0, 0.0, 0.0, 10.0, 0.0, 0.0], &lim).unwrap();
    assert!((m2.duration() - m.duration()).abs() < 1e-12);
    assert_eq!(
        JointMove::plan(&[0.1; 6], &[0.1; 6], &lim)
            .unwrap()
            .duration(),
        0.0
    );
    assert!(JointMove::plan(&[f64::NAN; 6], &[0.0; 6], &lim).is_err());
}

fn kin() -> UrKinematics {
    UrKinematics::new(UrModel::ur10())
        .unwrap()
        .with_tcp(Isometry3::translation(0.0, 0.0, 0.2))
        .unwrap()
}

#[test]
fn vertical_descent_follows_the_tool_profile() {
    let k = kin();
    let lim = MotionLimits::default();
    let above = TopDownPose::new(Point3::new(0.75, 0.05, 0.30), 0.4).unwrap();
    let q0 = k
        .ik_tcp(&above.to_isometry())
        .unwrap()
        .closest_to(&[PI, -1.5, 1.5, -1.5, -1.5, 0.0])
        .unwrap();
    let down = above.raised(-0.15);
    let m = linear_move(&k, &lim, &q0, &down.to_isometry(), None).unwrap();
    let expect = trapezoid_time(0.15, lim.tool_speed_m_s, lim.tool_accel_m_s2).unwrap();
    assert!(
        (m.duration_s - expect).abs() < 1e-9,
        "{} vs {expect}",
        m.duration_s
    );
    assert_eq!(m.joint_limited_s, 0.0);
    assert_eq!(m.samples, 30);
    let reached = k.fk_tcp(&m.end_joints).unwrap();
    assert!((reached.translation.vector - down.to_isometry().translation.vector).norm() < 1e-9);
    // A slower tool speed takes longer.
    let slow = linear_move(&k, &lim, &q0, &down.to_isometry(), Some(0.05)).unwrap();
    assert!(slow.duration_s > m.duration_s);
    // Null move.
    let z = linear_move(&k, &lim, &q0, &above.to_isometry(), None).unwrap();
    assert_eq!(z.duration_s, 0.0);
}

#[test]
fn linear_move_through_the_base_axis_fails() {
    let k = kin();
    let lim = MotionLimits::default();
    let a = TopDownPose::new(Point3::new(0.6, 0.0, 0.4), 0.0).unwrap();
    let b = TopDownPose::new(Point3::new(-0.6, 0.0, 0.4), 0.0).unwrap();
    let q0 = k
        .ik_tcp(&a.to_isometry())
        .unwrap()
        .closest_to(&[PI, -1.5, 1.5, -1.5, -1.5, 0.0])
        .unwrap();
    let r = linear_move(&k, &lim, &q0, &b.to_isometry(), None);
    assert!(matches!(r, Err(RobotError::CartesianPath { .. })), "{r:?}");
}

fn model() -> UrMotionModel {
    UrMotionModel::ur10_tabletop().unwrap()
}

#[test]
fn home_looks_down_on_the_workspace_centre() {
    let m = model();
    let cam = m.camera_in_world_at_home().unwrap();
    let c = m.config();
    assert!(cam.translation.vector.x.abs() < 1e-9);
    assert!(cam.translation.vector.y.abs() < 1e-9);
    assert!((cam.translation.vector.z - c.capture_height_m).abs() < 1e-9);
    let axis = cam.rotation * nalgebra::Vector3::z();
    assert!((axis.z + 1.0).abs() < 1e-9);
    // Elbow-up, wrist-down home.
    let h = m.home_joints();
    assert!(h[2] > 0.0 && h[4] < 0.0);
}

#[test]
fn pick_cycle_has_every_step() {
    let m = model();
    let g = m
        .grasp_from_world(&Point3::new(0.1, -0.05, 0.02), 0.7)
        .unwrap();
    let c = m.pick_cycle(&g).unwrap();
    let kinds: Vec<StepKind> = c.steps.iter().map(|s| s.kind).collect();
    assert_eq!(
        kinds,
        [
            StepKind::ToAbove,
            StepKind::Descend,
            StepKind::CloseGripper,
            StepKind::Lift,
            StepKind::ToDrop,
            StepKind::OpenGripper,
            StepKind::ToHome
        ]
    );
    let sum: f64 = c.steps.iter().map(|s| s.seconds).sum();
    assert!((sum - c.total_s).abs() < 1e-12);
    let cp = m.config().cycle;
    assert_eq!(c.seconds_of(StepKind::CloseGripper), cp.gripper_close_s);
    let lim = m.config().limits;
    let descend = trapezoid_time(
        cp.approach_height_m,
        lim.tool_speed_m_s,
        lim.tool_accel_m_s2,
    )
    .unwrap();
    assert!((c.seconds_of(StepKind::Descend) - descend).abs() < 1e-6);
    for s in &c.steps {
        assert!(s.seconds > 0.0, "{s:?}");
    }
    // The two yaws of the symmetric gripper are the same grasp.
    let c2 = m.pick_cycle(&g.flipped()).unwrap();
    assert!((c.total_s - c2.total_s).abs() < 1e-9);
    // Through the trait object.
    let dynm: Box<dyn MotionTimeModel> = Box::new(m.clone());
    assert_eq!(dynm.pick_seconds(&g).unwrap(), c.total_s);
}

#[test]
fn gripper_times_add_up() {
    let base = model();
    let g = base
        .grasp_from_world(&Point3::new(0.0, 0.1, 0.03), -0.4)
        .unwrap();
    let t0 = base.pick_cycle(&g).unwrap().total_s;
    let cfg = CellConfig {
        cycle: CycleParams {
            gripper_close_s: 1.5,
            gripper_open_s: 1.5,
            ..CycleParams::default()
        },
        ..CellConfig::default()
    };
    let slow = UrMotionModel::new(cfg).unwrap();
    let t1 = slow.pick_cycle(&g).unwrap().total_s;
    assert!((t1 - t0 - 2.0).abs() < 1e-9);
}

#[test]
fn farther_grasps_take_longer_from_home() {
    let m = model();
    let near = m
        .grasp_from_world(&Point3::new(0.0, 0.0, 0.02), 0.0)
        .unwrap();
    let far = m
        .grasp_from_world(&Point3::new(0.25, -0.25, 0.02), 0.0)
        .unwrap();
    let a = m.pick_cycle(&near).unwrap();
    let b = m.pick_cycle(&far).unwrap();
    assert!(b.seconds_of(StepKind::ToAbove) > a.seconds_of(StepKind::ToAbove));
}

#[test]
fn unreachable_grasp_is_an_error() {
    let m = model();
    let g = TopDownPose::new(Point3::new(3.0, 0.0, 0.1), 0.0).unwrap();
    assert!(matches!(m.pick_cycle(&g), Err(RobotError::Unreachable(_))));
    assert!(TopDownPose::new(Point3::new(f64::NAN, 0.0, 0.0), 0.0).is_err());
    let bad = TopDownPose {
        position_m: Point3::new(0.7, 0.0, f64::INFINITY),
        yaw_rad: 0.0,
    };
    assert!(m.pick_seconds(&bad).is_err());
}

#[test]
fn push_cycle_has_every_step_and_scales_with_length() {
    let m = model();
    let short = m
        .push_from_world(&Point3::new(0.0, 0.0, 0.01), &Point3::new(0.05, 0.0, 0.01))
        .unwrap();
    let long = m
        .push_from_world(&Point3::new(0.0, 0.0, 0.01), &Point3::new(0.2, 0.0, 0.01))
        .unwrap();
    let a = m.push_cycle(&short).unwrap();
    let b = m.push_cycle(&long).unwrap();
    let kinds: Vec<StepKind> = a.steps.iter().map(|s| s.kind).collect();
    assert_eq!(
        kinds,
        [
            StepKind::CloseGripper,
            StepKind::ToAbove,
            StepKind::Descend,
            StepKind::Push,
            StepKind::Retreat,
            StepKind::ToHome,
            StepKind::OpenGripper
        ]
    );
    let lim = m.config().limits;
    let v = m.config().cycle.push_speed_m_s;
    let stroke = trapezoid_time(0.2, v, lim.tool_accel_m_s2).unwrap();
    assert!((b.seconds_of(StepKind::Push) - stroke).abs() < 1e-6);
    assert!(b.seconds_of(StepKind::Push) > a.seconds_of(StepKind::Push));
    assert_eq!(m.push_seconds(&long).unwrap(), b.total_s);
    // The gripper moves while the arm does: the joint moves (over a second here) hide the
    // 0.5 s close and open; a blocking gripper adds both.
    assert!(b.seconds_of(StepKind::ToAbove) > m.config().cycle.gripper_close_s);
    assert_eq!(b.seconds_of(StepKind::CloseGripper), 0.0);
    assert_eq!(b.seconds_of(StepKind::OpenGripper), 0.0);
    let mut cfg = m.config().clone();
    cfg.cycle.overlap_push_gripper = false;
    let blocking = UrMotionModel::new(cfg).unwrap().push_cycle(&long).unwrap();
    let g = m.config().cycle.gripper_close_s + m.config().cycle.gripper_open_s;
    assert!((blocking.total_s - b.total_s - g).abs() < 1e-9);
    // A close slower than the move adds what outlasts it.
    let mut cfg = m.config().clone();
    cfg.cycle.gripper_close_s = 10.0;
    let slow = UrMotionModel::new(cfg).unwrap().push_cycle(&long).unwrap();
    let extra = 10.0 - b.seconds_of(StepKind::ToAbove);
    assert!((slow.seconds_of(StepKind::CloseGripper) - extra).abs() < 1e-9);
    assert!(PushPath::new(Point3::new(0.0, 0.0, f64::NAN), Point3::origin()).is_err());
}

#[test]
fn every_workspace_point_is_pickable() {
    // The default cell must serve the whole 0.5 m x 0.5 m workspace with any yaw.
    let m = model();
    for i in 0..5 {
        for j in 0..5 {
            for yaw in [-1.5, -0.5, 0.0, 0.8, 1.5] {
                let x = -0.25 + 0.125 * i as f64;
                let y = -0.25 + 0.125 * j as f64;
                let g = m.grasp_from_world(&Point3::new(x, y, 0.01), yaw).unwrap();
                let c = m.pick_cycle(&g).unwrap();
                assert!(
                    c.total_s > 5.0 && c.total_s < 20.0,
                    "{x} {y} {yaw}: {}",
                    c.total_s
                );
            }
        }
    }
}

#[test]
fn config_round_trips_through_json() {
    let cfg = CellConfig::default();
    let s = serde_json::to_string(&cfg).unwrap();
    let back: CellConfig = serde_json::from_str(&s).unwrap();
    assert_eq!(cfg, back);
    let bad = CellConfig {
        capture_height_m: -1.0,
        ..CellConfig::default()
    };
    assert!(UrMotionModel::new(bad).is_err());
    let bad = CellConfig {
        base_in_world: Isometry3::translation(f64::NAN, 0.0, 0.0),
        ..CellConfig::default()
    };
    assert!(UrMotionModel::new(bad).is_err());
    let mut lim = MotionLimits::default();
    lim.joint_accel_rad_s2[3] = 0.0;
    let bad = CellConfig {
        limits: lim,
        ..CellConfig::default()
    };
    assert!(UrMotionModel::new(bad).is_err());
}
