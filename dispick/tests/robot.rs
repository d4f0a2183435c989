//! Decisions turned into robot motion: base-frame TCP poses, IK solutions of a UR10,
//! reachability with the next candidate taken when one is out of reach, push poses.

use dispick::core::*;
use dispick::robot::{CameraMount, DEFAULT_JOINTS, RobotCell, isometry_rows, ur_model};
use dispick::robot_kinematics::{UrMotionModel, top_down_rotation};
use dispick::{Picker, PolicyParams, Variant};
use nalgebra::{Isometry3, Translation3};

mod common;

/// A top-down view of a table 0.6 m below the camera with three boxes.
fn frame() -> RgbdFrame {
    common::boxes_frame(
        &[
            (30, 30, 55, 70, 0.05),
            (80, 40, 100, 60, 0.04),
            (110, 70, 140, 95, 0.03),
        ],
        |u, v| [(u * 3) as u8, (v * 2) as u8, 90],
    )
}

/// A camera `x_m` in front of the base, 0.6 m above the table (the base stands on it), looking
/// straight down.
fn camera_at(x_m: f64) -> CameraMount {
    CameraMount::ToBase(Isometry3::from_parts(
        Translation3::new(x_m, 0.0, 0.6),
        top_down_rotation(0.0),
    ))
}

fn cell(mount: CameraMount, joints: [f64; 6]) -> RobotCell {
    RobotCell::new("ur10", ur_model("ur10").unwrap(), 0.2, mount, joints).unwrap()
}

#[test]
fn camera_above_the_table_in_front_of_a_ur10_gives_reachable_joints() {
    let c = cell(camera_at(0.8), DEFAULT_JOINTS);
    let kin = c.kinematics().clone();
    let mut picker = Picker::builder()
        .policy(PolicyParams::grasp_only())
        .robot(c)
        .build()
        .unwrap();
    let (decision, trace) = picker.decide_traced(&frame()).unwrap();
    let Decision::Grasp(g) = decision else {
        panic!("expected a grasp, got {decision:?}");
    };
    let r = trace.robot.expect("robot plan");
    assert!(r.reachable, "{:?}", r.reason);
    assert_eq!(r.model, "ur10");
    let q = r.joints.unwrap();
    // The joints reach the reported TCP pose, which lies under the grasped point.
    let fk = isometry_rows(&kin.fk_tcp(&q).unwrap());
    for i in 0..4 {
        for j in 0..4 {
            assert!(
                (fk[i][j] - r.tcp_base[i][j]).abs() < 1e-6,
                "{fk:?} vs {:?}",
                r.tcp_base
            );
        }
    }
    // Camera (x right, y down, z forward) looking down from (0.8, 0, 0.6): base x = cam x,
    // base y = −cam y, base z = 0.6 − cam z; the fingertips go 2.5 cm below the surface.
    let p = g.point_camera_m;
    assert!((r.tcp_base[0][3] - (0.8 + p.x)).abs() < 1e-6);
    assert!((r.tcp_base[1][3] + p.y).abs() < 1e-6);
    assert!((r.tcp_base[2][3] - (0.6 - p.z - 0.025)).abs() < 1e-6);
    // Pointing down.
    assert!((r.tcp_base[2][2] + 1.0).abs() < 1e-6);
    let t = r.motion_s.unwrap();
    assert!(t > 0.1 && t < 10.0, "{t}");
    assert!(trace.warnings.is_empty(), "{:?}", trace.warnings);
}

#[test]
fn eye_in_hand_camera_follows_the_joints() {
    // The simulator cell's capture pose: camera 0.6 m above the workspace, mounted on the flange.
    let home = UrMotionModel::ur10_tabletop().unwrap();
    let mount = CameraMount::ToFlange(home.config().hand_eye.camera_in_flange);
    let c = cell(mount, *home.home_joints());
    let cam = c.camera_in_base().unwrap();
    let expected = home.camera_in_base_at_home().unwrap();
    assert!((cam.translation.vector - expected.translation.vector).norm() < 1e-9);
    let mut picker = Picker::variant(Variant::GraspOptim, 1).unwrap();
    picker.set_robot(Some(c));
    let (decision, trace) = picker.decide_traced(&frame()).unwrap();
    assert_eq!(decision.kind(), "grasp");
    let r = trace.robot.unwrap();
    assert!(r.reachable, "{:?}", r.reason);
    // The table is 0.6 m below the camera: the TCP is within a few centimetres of it.
    let table_z = expected.translation.vector.z - 0.6;
    assert!(
        (r.tcp_base[2][3] - table_z).abs() < 0.06,
        "{} vs {table_z}",
        r.tcp_base[2][3]
    );
}

#[test]
fn out_of_reach_is_reported_and_a_reachable_candidate_is_taken_instead() {
    // 3 m away: nothing reachable.
    let mut picker = Picker::variant(Variant::GraspOptim, 1).unwrap();
    picker.set_robot(Some(cell(camera_at(3.0), DEFAULT_JOINTS)));
    let (decision, trace) = picker.decide_traced(&frame()).unwrap();
    assert_eq!(decision.kind(), "grasp");
    let r = trace.robot.unwrap();
    assert!(!r.reachable && r.joints.is_none() && r.motion_s.is_none());
    assert!(
        r.reason.as_deref().unwrap().contains("reach"),
        "{:?}",
        r.reason
    );
    assert_eq!(r.skipped.len(), trace.candidates.len());
    assert!(trace.warnings.iter().any(|w| w.code == "unreachable"));

    // At the edge of the reach, the candidates on the far side are out of it: the first
    // reachable candidate in ranking order is grasped instead, the skipped ones named.
    let mut found = false;
    // The camera in front of or behind the base (image +u along base +x), so that whichever box
    // the chosen candidate is on, some position puts it just out of reach with another box in it.
    let xs = (100..170).flat_map(|c| [c as f64 * 0.01, -(c as f64) * 0.01]);
    for x in xs {
        let mut picker = Picker::variant(Variant::GraspOptim, 1).unwrap();
        picker.set_robot(Some(cell(camera_at(x), DEFAULT_JOINTS)));
        let (decision, trace) = picker.decide_traced(&frame()).unwrap();
        let r = trace.robot.unwrap();
        if r.reachable && !r.skipped.is_empty() {
            let Decision::Grasp(g) = decision else {
                panic!()
            };
            let j = trace.chosen.unwrap();
            assert_eq!(r.candidate, Some(j));
            assert_eq!(trace.candidates[j], g);
            assert!(r.skipped.iter().all(|(i, why)| *i != j && !why.is_empty()));
            assert!(
                trace
                    .warnings
                    .iter()
                    .any(|w| w.code == "unreachable_skipped")
            );
            found = true;
            break;
        }
    }
    assert!(found, "no camera position split the candidates by reach");
}

#[test]
fn pushes_get_start_and_end_poses() {
    let mut picker = Picker::builder()
        .policy(PolicyParams {
            t_global: 0.0,
            t_local: 0.0,
            ..PolicyParams::default()
        })
        .robot(cell(camera_at(0.8), DEFAULT_JOINTS))
        .build()
        .unwrap();
    let (decision, trace) = picker.decide_traced(&frame()).unwrap();
    let Decision::Push(p) = decision else {
        panic!("expected a push, got {decision:?}");
    };
    let r = trace.robot.unwrap();
    assert!(r.reachable, "{:?}", r.reason);
    let end = r.push_end.unwrap();
    assert!(end.joints.is_some());
    // Base = camera frame turned about x by π, shifted: the push's length is kept.
    let d = ((end.tcp_base[0][3] - r.tcp_base[0][3]).powi(2)
        + (end.tcp_base[1][3] - r.tcp_base[1][3]).powi(2))
    .sqrt();
    assert!((d - p.length_m).abs() < 1e-3, "{d} vs {}", p.length_m);
    // Both at push height: 2 cm above the table (z = 0).
    assert!((r.tcp_base[2][3] - 0.02).abs() < 1e-3 && (end.tcp_base[2][3] - 0.02).abs() < 1e-3);
}

/// One fixed candidate.
struct OneCandidate(Pixel);

impl GraspPlanner for OneCandidate {
    fn plan(&self, frame: &RgbdFrame, _: &PlanContext) -> Result<Vec<GraspCandidate>> {
        let mut g = GraspCandidate::new(frame.intrinsics(), self.0, 0.0, 0.05, 0.02, 0.55)?
            .with_score(100.0);
        (g.opening_px, g.width_px, g.gdi, g.gdi_plus) = (12.0, 5.0, 100.0, 100.0);
        Ok(vec![g])
    }
}

#[test]
fn a_pull_into_view_out_of_the_robots_reach_grasps_instead() {
    // A box running off the top of the image, the candidate 2.4 cm from the border: the rule
    // pulls it in from 10 cm past the border. With the camera far enough along base y the pull's
    // start is out of reach while the grasp is not: the grasp, never an unreachable pull.
    let f = common::boxes_frame(&[(60, 0, 100, 12, 0.05)], |_, _| [120, 120, 120]);
    let p = PolicyParams {
        t_global: 1e9,
        pull_border_cut: true,
        ..PolicyParams::default()
    };
    let (mut pulled, mut grasped) = (false, false);
    for c in 40..170 {
        // Image rows grow toward base −y: the top border, and the pull's start past it, lie
        // farther from the base than the box.
        let y = c as f64 * 0.01;
        let mount = CameraMount::ToBase(Isometry3::from_parts(
            Translation3::new(0.0, y, 0.6),
            top_down_rotation(0.0),
        ));
        let mut picker = Picker::builder()
            .grasp_planner(OneCandidate(Pixel::new(80.0, 6.0)))
            .push_planner(dispick::push::SingulatingPush::default())
            .policy(p)
            .robot(cell(mount, DEFAULT_JOINTS))
            .build()
            .unwrap();
        let (d, t) = picker.decide_traced(&f).unwrap();
        let r = t.robot.unwrap();
        match (&d, t.reason) {
            (Decision::Push(_), dispick::Reason::BorderCut) => {
                assert!(r.reachable, "{:?}", r.reason);
                pulled = true;
            }
            (Decision::Grasp(_), dispick::Reason::PushUnplannable) => grasped |= r.reachable,
            _ => {}
        }
    }
    assert!(
        pulled && grasped,
        "pulled {pulled}, grasped instead {grasped}"
    );
}
