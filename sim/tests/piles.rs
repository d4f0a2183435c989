//! Heaps: counts, workspace, rejection, and random piles never produce NaN or explosions.

mod common;

use dispick_sim::{
    Camera, GraspCommand, Gripper, GripperParams, PileParams, Scene, SceneParams, SimError,
    generate_pile, ycb_library,
};
use nalgebra::Point3;
use proptest::prelude::*;

#[test]
fn default_heap_is_in_range_and_in_the_workspace() {
    let library = ycb_library();
    assert!(library.len() >= 20);
    let (scene, report) = generate_pile(
        &SceneParams::default(),
        &PileParams::default(),
        &library,
        1234,
    )
    .unwrap();
    assert!((10..=20).contains(&report.requested));
    assert_eq!(
        report.placed.len() + report.rejected.len(),
        report.requested
    );
    assert_eq!(scene.object_count(), report.placed.len());
    for id in scene.object_ids() {
        let p = scene.object_pose(id).unwrap().translation.vector;
        assert!(scene.in_workspace(p.x, p.y) && p.z > 0.0, "{id} at {p:?}");
        let (l, _) = scene.object_speed(id).unwrap();
        assert!(l < 0.05, "{id} still moving at {l} m/s");
    }
    assert!(scene.lost_objects().is_empty());
}

#[test]
fn objects_outside_the_workspace_are_rejected_and_lost_detected() {
    let library = ycb_library();
    // A tiny workspace: most objects end outside and are rejected.
    let params = SceneParams {
        workspace_half_m: 0.03,
        ..SceneParams::default()
    };
    let (scene, report) = generate_pile(&params, &PileParams::with_count(8), &library, 3).unwrap();
    assert!(!report.rejected.is_empty());
    assert_eq!(scene.object_count(), report.placed.len());
    let mut scene = Scene::new(SceneParams::default()).unwrap();
    let spec = std::sync::Arc::new(library[0].clone());
    let id = scene
        .add_object(spec, nalgebra::Isometry3::translation(0.6, 0.0, 0.5))
        .unwrap();
    assert!(scene.is_lost(id).unwrap());
    assert_eq!(scene.remove_lost(), vec![id]);
    assert_eq!(scene.object_count(), 0);
}

#[test]
fn bin_walls_keep_a_heap_inside() {
    let library = ycb_library();
    let params = SceneParams {
        bin: Some(dispick_sim::BinParams::default()),
        ..SceneParams::default()
    };
    let (scene, report) = generate_pile(&params, &PileParams::with_count(10), &library, 8).unwrap();
    assert!(report.rejected.is_empty());
    assert_eq!(scene.statics().len(), 5);
}

#[test]
fn bad_parameters_are_typed_errors() {
    let library = ycb_library();
    let bad = PileParams {
        count_min: 5,
        count_max: 2,
        ..PileParams::default()
    };
    assert!(matches!(
        generate_pile(&SceneParams::default(), &bad, &library, 0),
        Err(SimError::InvalidParameter(p)) if p.name == "pile.count_min"
    ));
    let mut p = SceneParams::default();
    p.physics.dt = f64::NAN;
    let e = Scene::new(p).err().map(dispick_core::Error::from);
    assert!(
        matches!(&e, Some(dispick_core::Error::InvalidParameter(p)) if p.name == "physics.dt"),
        "{e:?}"
    );
    // An object spec names the object and the field.
    let mut duck = library[0].clone();
    duck.mass_kg = 0.0;
    assert!(matches!(duck.validate(), Err(p) if p.name == "mass_kg"));
    let e = dispick_sim::SimError::invalid_object(&duck.name, duck.validate().unwrap_err());
    assert!(e.to_string().contains("`mass_kg` must be"), "{e}");
    let kinds = PileParams {
        kinds: Some(vec!["no_such_thing".into()]),
        ..PileParams::default()
    };
    assert!(generate_pile(&SceneParams::default(), &kinds, &library, 0).is_err());
    let g = Gripper::new(GripperParams {
        grip_force_n: -1.0,
        ..GripperParams::default()
    });
    assert!(g.is_err());
    let gripper = Gripper::new(GripperParams::default()).unwrap();
    let camera = Camera::default();
    let mut scene = Scene::new(SceneParams::default()).unwrap();
    let nan = GraspCommand {
        point_camera_m: Point3::new(f64::NAN, 0.0, 0.5),
        angle_rad: 0.0,
        opening_m: 0.05,
        grasp_depth_m: None,
    };
    assert!(matches!(
        gripper.execute_grasp(&mut scene, &camera, &nan),
        Err(SimError::InvalidAction(_))
    ));
    let off = GraspCommand {
        point_camera_m: Point3::new(3.0, 0.0, 0.5),
        angle_rad: 0.0,
        opening_m: 0.05,
        grasp_depth_m: None,
    };
    assert!(matches!(
        gripper.execute_grasp(&mut scene, &camera, &off),
        Err(SimError::InvalidAction(_))
    ));
}

#[test]
fn explosions_are_reported() {
    let library = ycb_library();
    let mut scene = Scene::new(SceneParams::default()).unwrap();
    let id = scene
        .add_object(
            std::sync::Arc::new(library[0].clone()),
            nalgebra::Isometry3::translation(0.0, 0.0, 0.2),
        )
        .unwrap();
    scene
        .set_object_pose(id, nalgebra::Isometry3::translation(0.0, 0.0, 0.2))
        .unwrap();
    // Drop from far too high: the speed check fires once it passes 10 m/s.
    scene
        .set_object_pose(id, nalgebra::Isometry3::translation(0.0, 0.0, 20.0))
        .unwrap();
    let err = scene.settle(5.0, 1e-9, 1e-9).unwrap_err();
    assert!(matches!(err, SimError::Explosion { .. }), "{err}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4, ..ProptestConfig::default() })]
    #[test]
    fn random_piles_and_grasps_stay_finite(seed in 0u64..1_000_000, n in 1usize..=6, x in -0.1f64..0.1, y in -0.1f64..0.1, a in 0.0f64..std::f64::consts::PI) {
        let library = ycb_library();
        let (mut scene, report) = generate_pile(&SceneParams::default(), &PileParams::with_count(n), &library, seed).unwrap();
        prop_assert_eq!(report.requested, n);
        for id in scene.object_ids() {
            let p = scene.object_pose(id).unwrap().translation.vector;
            prop_assert!(p.iter().all(|v| v.is_finite()));
            let (l, w) = scene.object_speed(id).unwrap();
            prop_assert!(l < 10.0 && w.is_finite());
        }
        let camera = Camera::default();
        let gripper = Gripper::new(GripperParams::default()).unwrap();
        let z = scene.top_height().min(0.2);
        let cmd = GraspCommand { point_camera_m: camera.world_to_camera(&Point3::new(x, y, z * 0.5)), angle_rad: a, opening_m: 0.08, grasp_depth_m: None };
        let out = gripper.execute_grasp(&mut scene, &camera, &cmd).unwrap();
        prop_assert!(out.sim_seconds.is_finite() && out.robot_seconds > 0.0);
        scene.check_health().unwrap();
    }
}

#[test]
fn obj_meshes_become_convex_objects() {
    let dir = std::env::temp_dir().join(format!("dispick_sim_obj_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("tetra.obj");
    // A tetrahedron in millimetres.
    std::fs::write(
        &path,
        "v 0 0 0\nv 60 0 0\nv 0 60 0\nv 0 0 60\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
    )
    .unwrap();
    let spec = dispick_sim::ObjectSpec::from_obj("tetra", &path, 0.001, 0.05, [90, 90, 200], false)
        .unwrap();
    assert_eq!(spec.parts.len(), 1);
    assert!((spec.volume() - 0.06f64.powi(3) / 6.0).abs() < 1e-9);
    let mut scene = Scene::new(SceneParams::default()).unwrap();
    let id = scene
        .add_object(
            std::sync::Arc::new(spec),
            nalgebra::Isometry3::translation(0.0, 0.0, 0.05),
        )
        .unwrap();
    scene.settle(1.0, 0.005, 0.05).unwrap();
    assert!(scene.object_pose(id).unwrap().translation.z > -0.001);
    assert!(
        dispick_sim::ObjectSpec::from_obj(
            "missing",
            &dir.join("nope.obj"),
            0.001,
            0.05,
            [0, 0, 0],
            false
        )
        .is_err()
    );
    std::fs::remove_dir_all(&dir).ok();
}
