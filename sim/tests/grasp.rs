//! Grasp and push behaviour of the gripper on single objects and simple arrangements.

mod common;

use common::{grasp_across, scene_with};
use dispick_sim::{
    Camera, GraspCause, Gripper, GripperParams, PushCommand, Scene, SceneParams, ycb_library,
};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use std::sync::Arc;

#[test]
fn each_kind_alone_is_lifted() {
    let camera = Camera::default();
    let gripper = Gripper::new(GripperParams::default()).unwrap();
    let kinds: Vec<_> = ycb_library()
        .into_iter()
        .filter(|s| s.in_default_mix)
        .collect();
    let mut ok = 0;
    let mut failed = Vec::new();
    for spec in &kinds {
        let (mut scene, id) = scene_with(spec, 0.3);
        let cmd = grasp_across(&scene, &camera, id);
        let out = gripper.execute_grasp(&mut scene, &camera, &cmd).unwrap();
        println!(
            "{:<16} success {} lifted {:?} early {} opening {:.3} sim {:.2}s robot {:.2}s",
            spec.name,
            out.success,
            out.lifted,
            out.contact_stopped_early,
            out.final_opening_m,
            out.sim_seconds,
            out.robot_seconds
        );
        if out.success && out.lifted == vec![id] {
            assert_eq!(out.cause, GraspCause::Success, "{}", spec.name);
            assert!(out.between_plates.contains(&id), "{}", spec.name);
            ok += 1;
            assert_eq!(scene.object_count(), 0, "lifted objects are removed");
        } else {
            failed.push(spec.name.clone());
        }
    }
    println!("lifted {ok}/{} kinds; failed: {failed:?}", kinds.len());
    assert!(
        ok * 10 >= kinds.len() * 9,
        "only {ok}/{} kinds lifted; failed {failed:?}",
        kinds.len()
    );
}

#[test]
fn empty_grasp_fails_cleanly() {
    let camera = Camera::default();
    let gripper = Gripper::new(GripperParams::default()).unwrap();
    let mut scene = Scene::new(SceneParams::default()).unwrap();
    let pc = camera.world_to_camera(&Point3::new(0.05, 0.0, 0.0));
    let cmd = dispick_sim::GraspCommand {
        point_camera_m: pc,
        angle_rad: 0.0,
        opening_m: 0.08,
        grasp_depth_m: None,
    };
    let planned = gripper.planned_pick_seconds(&camera, &cmd).unwrap();
    let out = gripper.execute_grasp(&mut scene, &camera, &cmd).unwrap();
    // Nothing stopped the descent: the time charged is the time planned.
    assert!(
        (out.robot_seconds - planned).abs() < 1e-3,
        "{} against {planned}",
        out.robot_seconds
    );
    let far = dispick_sim::GraspCommand {
        point_camera_m: camera.world_to_camera(&Point3::new(0.05, -0.22, 0.0)),
        ..cmd
    };
    let t_far = gripper.planned_pick_seconds(&camera, &far).unwrap();
    assert!(
        t_far.is_finite() && (t_far - planned).abs() > 0.05,
        "{t_far} vs {planned}"
    );
    let nan = dispick_sim::GraspCommand {
        angle_rad: f64::NAN,
        ..cmd
    };
    assert!(gripper.planned_pick_seconds(&camera, &nan).is_err());
    assert!(!out.success);
    assert!(out.lifted.is_empty());
    assert!(
        out.final_opening_m < 0.005,
        "fingers close fully on nothing: {}",
        out.final_opening_m
    );
    assert_eq!(out.cause, GraspCause::Missed);
    assert!(out.between_plates.is_empty() && out.descent_contacts.is_empty());
}

#[test]
fn landing_on_an_object_is_a_descent_collision() {
    // A narrow grasp beside a standing wood block: one finger lands on its top face.
    let camera = Camera::default();
    let gripper = Gripper::new(GripperParams::default()).unwrap();
    let lib = ycb_library();
    let spec = Arc::new(lib.iter().find(|s| s.name == "wood_block").unwrap().clone());
    let mut scene = Scene::new(SceneParams::default()).unwrap();
    let id = scene
        .add_object(spec, Isometry3::translation(0.0, 0.0, 0.1001))
        .unwrap();
    scene.settle(1.0, 0.005, 0.05).unwrap();
    let top = scene.object_aabb(id).unwrap().1.z;
    // Grasp point 1 cm beside the block's top edge, opening 2 cm: one finger lands on the top.
    let pc = camera.world_to_camera(&Point3::new(0.0525, 0.0, top));
    let cmd = dispick_sim::GraspCommand {
        point_camera_m: pc,
        angle_rad: 0.0,
        opening_m: 0.02,
        grasp_depth_m: None,
    };
    let out = gripper.execute_grasp(&mut scene, &camera, &cmd).unwrap();
    assert_eq!(out.cause, GraspCause::DescentCollision, "{out:?}");
    assert_eq!(out.descent_contacts, vec![id]);
    assert!(out.tip_height_m > 0.5 * top, "{out:?}");
}

#[test]
fn clearance_is_the_gap_between_objects() {
    let lib = ycb_library();
    let spec = Arc::new(lib.iter().find(|s| s.name == "foam_brick").unwrap().clone());
    let mut scene = Scene::new(SceneParams::default()).unwrap();
    // Bricks 50 mm wide along x, centres 80 mm apart: a 30 mm gap.
    let a = scene
        .add_object(spec.clone(), Isometry3::translation(-0.04, 0.0, 0.0252))
        .unwrap();
    assert_eq!(scene.clearance(a).unwrap(), None, "alone");
    let _b = scene
        .add_object(spec, Isometry3::translation(0.04, 0.0, 0.0252))
        .unwrap();
    let c = scene.clearance(a).unwrap().unwrap();
    assert!((c - 0.03).abs() < 0.002, "clearance {c}");
}

#[test]
fn two_touching_boxes_are_a_multi_pick() {
    let camera = Camera::default();
    let gripper = Gripper::new(GripperParams::default()).unwrap();
    let lib = ycb_library();
    let spec = Arc::new(lib.iter().find(|s| s.name == "foam_brick").unwrap().clone());
    let mut scene = Scene::new(SceneParams::default()).unwrap();
    // Two 50 x 75 x 50 bricks side by side along x: together 100 mm across.
    let a = scene
        .add_object(spec.clone(), Isometry3::translation(-0.0251, 0.0, 0.0252))
        .unwrap();
    let b = scene
        .add_object(spec, Isometry3::translation(0.0251, 0.0, 0.0252))
        .unwrap();
    scene.settle(1.0, 0.005, 0.05).unwrap();
    let pc = camera.world_to_camera(&Point3::new(0.0, 0.0, 0.05));
    let cmd = dispick_sim::GraspCommand {
        point_camera_m: pc,
        angle_rad: 0.0,
        opening_m: 0.11,
        grasp_depth_m: None,
    };
    let out = gripper.execute_grasp(&mut scene, &camera, &cmd).unwrap();
    println!("{out:?}");
    assert!(out.success && out.multi_pick, "{out:?}");
    assert_eq!(out.cause, GraspCause::MultiPick);
    let mut lifted = out.lifted.clone();
    lifted.sort();
    assert_eq!(lifted, vec![a, b]);
}

#[test]
fn an_object_high_on_the_pile_beside_the_fingers_is_not_lifted() {
    let camera = Camera::default();
    let gripper = Gripper::new(GripperParams::default()).unwrap();
    let lib = ycb_library();
    let find = |n: &str| Arc::new(lib.iter().find(|s| s.name == n).unwrap().clone());
    let mut scene = Scene::new(SceneParams::default()).unwrap();
    // The target: a 50 x 75 x 50 brick at the origin. 3 cm beside it, a wooden block lying
    // along x (85 mm tall) with a second brick on top: that brick's centre is 0.11 m high,
    // 0.11 m from the grasp across the closing axis, and the gripper never touches it.
    let target = scene
        .add_object(find("foam_brick"), Isometry3::translation(0.0, 0.0, 0.0252))
        .unwrap();
    let lying = Isometry3::from_parts(
        Translation3::new(0.0, 0.11, 0.0426),
        UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0),
    );
    scene.add_object(find("wood_block"), lying).unwrap();
    let high = scene
        .add_object(
            find("foam_brick"),
            Isometry3::translation(0.0, 0.11, 0.1103),
        )
        .unwrap();
    scene.settle(1.0, 0.005, 0.05).unwrap();
    let z_high = scene.object_pose(high).unwrap().translation.vector.z;
    assert!(
        z_high > 0.10,
        "the brick on the block stands above 0.10 m: {z_high}"
    );
    let cmd = dispick_sim::GraspCommand {
        point_camera_m: camera.world_to_camera(&Point3::new(0.0, 0.0, 0.05)),
        angle_rad: 0.0,
        opening_m: 0.07,
        grasp_depth_m: None,
    };
    let out = gripper.execute_grasp(&mut scene, &camera, &cmd).unwrap();
    assert_eq!(out.cause, GraspCause::Success, "{out:?}");
    assert_eq!(out.lifted, vec![target]);
}

#[test]
fn push_moves_a_box_along_the_push() {
    let camera = Camera::default();
    let gripper = Gripper::new(GripperParams::default()).unwrap();
    let lib = ycb_library();
    let spec = Arc::new(
        lib.iter()
            .find(|s| s.name == "potted_meat_can")
            .unwrap()
            .clone(),
    );
    let mut scene = Scene::new(SceneParams::default()).unwrap();
    // 50 x 97 x 82 box standing on its 50 x 97 face at x = 0.
    let id = scene
        .add_object(spec, Isometry3::translation(0.0, 0.0, 0.0412))
        .unwrap();
    scene.settle(1.0, 0.005, 0.05).unwrap();
    let x0 = scene.object_pose(id).unwrap().translation.vector;
    // Start 1 cm before the box's face (half size 25 mm + finger 10 mm), push 0.10 m along +x.
    let start = Point3::new(-0.025 - 0.01 - 0.01, 0.0, 0.0);
    let dist = 0.10;
    let end = Point3::new(start.x + dist, 0.0, 0.0);
    let cmd = PushCommand {
        start_camera_m: camera.world_to_camera(&start),
        end_camera_m: camera.world_to_camera(&end),
        push_height_m: 0.02,
    };
    let out = gripper.execute_push(&mut scene, &camera, &cmd).unwrap();
    let x1 = scene.object_pose(id).unwrap().translation.vector;
    let along = x1.x - x0.x;
    println!(
        "{out:?} moved {along:.4} m along, {:.4} m across",
        (x1.y - x0.y).abs()
    );
    assert!(out.moved.contains(&id));
    // The free travel before contact (10 mm) is excluded from the commanded distance.
    assert!(along >= 0.8 * (dist - 0.01), "moved only {along} m");
    assert!((x1.y - x0.y).abs() < 0.02);
}

#[test]
fn image_angle_convention_matches_the_planner() {
    // A sugar box (38 x 89 x 175 mm) lying flat with its long side along world x. Seen from the
    // default top-down camera, world x is image +u and world y is image -v: closing along the
    // image v axis (angle pi/2) closes across the 89 mm side; closing along u (angle 0) would
    // need 175 mm and cannot grasp it.
    let camera = Camera::default();
    let gripper = Gripper::new(GripperParams::default()).unwrap();
    let lib = ycb_library();
    let spec = Arc::new(lib.iter().find(|s| s.name == "sugar_box").unwrap().clone());
    let lying = nalgebra::UnitQuaternion::from_axis_angle(
        &nalgebra::Vector3::y_axis(),
        std::f64::consts::FRAC_PI_2,
    );
    let pose = Isometry3::from_parts(nalgebra::Translation3::new(0.0, 0.0, 0.0195), lying);
    let outcome = |angle: f64| {
        let mut scene = Scene::new(SceneParams::default()).unwrap();
        scene.add_object(spec.clone(), pose).unwrap();
        scene.settle(1.0, 0.005, 0.05).unwrap();
        let (lo, hi) = scene.object_aabb(scene.object_ids()[0]).unwrap();
        assert!(
            hi.x - lo.x > 0.17 && hi.y - lo.y < 0.1,
            "box along x: {lo:?} {hi:?}"
        );
        // The planner's view: pixel of the box centre and its depth.
        let k = camera.intrinsics;
        let px = k
            .project(&camera.world_to_camera(&Point3::new(0.0, 0.0, hi.z)))
            .unwrap();
        let p = k
            .deproject(px.u, px.v, camera.pose.translation.z - hi.z)
            .unwrap();
        let cmd = dispick_sim::GraspCommand {
            point_camera_m: p,
            angle_rad: angle,
            opening_m: 0.15,
            grasp_depth_m: None,
        };
        gripper.execute_grasp(&mut scene, &camera, &cmd).unwrap()
    };
    assert!(outcome(std::f64::consts::FRAC_PI_2).success);
    assert!(outcome(-std::f64::consts::FRAC_PI_2).success);
    assert!(!outcome(0.0).success);
}

#[test]
fn the_commanded_grasp_depth_sets_the_fingertip_height() {
    // Closing on nothing 5 cm above the table: the fingertips stop where the command says.
    let camera = Camera::default();
    let gripper = Gripper::new(GripperParams::default()).unwrap();
    for (depth, want) in [(None, 0.02), (Some(0.045), 0.005), (Some(0.01), 0.04)] {
        let mut scene = Scene::new(SceneParams::default()).unwrap();
        let cmd = dispick_sim::GraspCommand {
            point_camera_m: camera.world_to_camera(&Point3::new(0.05, 0.0, 0.05)),
            angle_rad: 0.0,
            opening_m: 0.08,
            grasp_depth_m: depth,
        };
        let out = gripper.execute_grasp(&mut scene, &camera, &cmd).unwrap();
        assert!(
            (out.tip_height_m - want).abs() < 2e-3,
            "{depth:?}: tips at {} m",
            out.tip_height_m
        );
    }
    let mut scene = Scene::new(SceneParams::default()).unwrap();
    let bad = dispick_sim::GraspCommand {
        point_camera_m: camera.world_to_camera(&Point3::new(0.05, 0.0, 0.05)),
        angle_rad: 0.0,
        opening_m: 0.08,
        grasp_depth_m: Some(f64::NAN),
    };
    assert!(gripper.execute_grasp(&mut scene, &camera, &bad).is_err());
}
