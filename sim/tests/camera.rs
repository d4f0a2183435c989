//! The camera against independent ground truth: ray marching with inside tests.

use dispick_core::CameraIntrinsics;
use dispick_sim::raycast::hull_planes;
use dispick_sim::{
    Camera, NoiseParams, ObjectSpec, Part, PartShape, Renderer, Scene, SceneParams, Texture,
};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use std::sync::Arc;

fn small_camera() -> Camera {
    Camera::top_down(
        CameraIntrinsics::new(153.75, 153.75, 80.0, 60.0, 160, 120).unwrap(),
        0.6,
    )
}

fn inside(
    shape: &PartShape,
    planes: Option<&dispick_sim::raycast::HullPlanes>,
    p: &Point3<f64>,
) -> bool {
    match shape {
        PartShape::Cuboid { half_extents: h } => (0..3).all(|k| p[k].abs() <= h[k]),
        PartShape::Ball { radius } => p.coords.norm() <= *radius,
        PartShape::Cylinder {
            radius,
            half_height,
        } => p.x * p.x + p.y * p.y <= radius * radius && p.z.abs() <= *half_height,
        PartShape::Capsule {
            radius,
            half_height,
        } => {
            let z = p.z.clamp(-half_height, *half_height);
            (p.coords - Vector3::new(0.0, 0.0, z)).norm() <= *radius
        }
        PartShape::ConvexHull { .. } => {
            planes.is_some_and(|h| h.planes.iter().all(|(n, d)| n.dot(&p.coords) <= *d))
        }
    }
}

fn planes_of(shape: &PartShape) -> Option<dispick_sim::raycast::HullPlanes> {
    match shape {
        PartShape::ConvexHull { points } => hull_planes(points).map(|(h, _)| h),
        _ => None,
    }
}

/// First entry of the ray (camera-frame direction with z = 1) into the object, by marching in
/// 0.25 mm steps and bisecting; `None` if it never enters.
fn march(camera: &Camera, scene: &Scene, dir: &Vector3<f64>) -> Option<f64> {
    let o = &scene.objects()[0];
    let poses = scene.part_poses(o.id).unwrap();
    let inv: Vec<Isometry3<f64>> = poses.iter().map(|p| p.inverse()).collect();
    let planes: Vec<_> = o.spec.parts.iter().map(|p| planes_of(&p.shape)).collect();
    let hit = |t: f64| {
        let w = camera.camera_to_world(&Point3::from(dir * t));
        o.spec
            .parts
            .iter()
            .zip(&inv)
            .zip(&planes)
            .any(|((part, iv), pl)| inside(&part.shape, pl.as_ref(), &(iv * w)))
    };
    let mut t = 0.3;
    while t < 0.6 {
        let t2 = t + 0.00025;
        if hit(t2) {
            let (mut a, mut b) = (t, t2);
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if hit(m) { b = m } else { a = m }
            }
            return Some(b);
        }
        t = t2;
    }
    None
}

fn one_part_scene(shape: PartShape, pose: Isometry3<f64>) -> Scene {
    let mut scene = Scene::new(SceneParams::default()).unwrap();
    let spec = ObjectSpec::single("probe", shape, 0.1, [200, 100, 50], Texture::Plain);
    scene.add_object(Arc::new(spec), pose).unwrap();
    scene
}

fn check_against_marching(name: &str, shape: PartShape, pose: Isometry3<f64>) {
    let camera = small_camera();
    let scene = one_part_scene(shape, pose);
    let out = Renderer::new(camera.clone()).unwrap().render_exact(&scene);
    let k = camera.intrinsics;
    let (mut hits, mut grazing, mut worst) = (0usize, 0usize, 0.0f64);
    for v in 0..k.height {
        for u in 0..k.width {
            let dir = Vector3::new((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0);
            let d = out.depth[(v * k.width + u) as usize] as f64;
            let on_object = out.labels[(v * k.width + u) as usize] != dispick_sim::NO_OBJECT;
            match march(&camera, &scene, &dir) {
                Some(t) => {
                    hits += 1;
                    assert!(on_object, "{name}: missed hit at ({u}, {v}), truth {t}");
                    worst = worst.max((d - t).abs());
                    assert!(
                        (d - t).abs() < 1e-5,
                        "{name}: depth {d} vs truth {t} at ({u}, {v})"
                    );
                }
                None if on_object => {
                    // A grazing hit the marcher stepped over: the hit must lie on the surface,
                    // i.e. just beyond it the ray is inside or the point is within 1e-6 of it.
                    let pt = |t: f64| camera.camera_to_world(&Point3::from(dir * t));
                    let o = &scene.objects()[0];
                    let iv = scene.part_poses(o.id).unwrap()[0].inverse();
                    let near = (-10..=10).any(|s| {
                        inside(
                            &o.spec.parts[0].shape,
                            planes_of(&o.spec.parts[0].shape).as_ref(),
                            &(iv * pt(d + s as f64 * 1e-7)),
                        )
                    });
                    assert!(near, "{name}: false hit at ({u}, {v}), depth {d}");
                    grazing += 1;
                }
                None => assert!(
                    (d - 0.6).abs() < 1e-6,
                    "{name}: table depth {d} at ({u}, {v})"
                ),
            }
        }
    }
    assert!(hits > 100, "{name}: the object covers only {hits} pixels");
    assert!(
        grazing * 100 <= hits,
        "{name}: {grazing} grazing hits of {hits}"
    );
    println!("{name}: {hits} pixels, worst error {worst:.2e} m, {grazing} grazing");
}

fn pose(t: [f64; 3], axis_angle: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_scaled_axis(Vector3::from(axis_angle)),
    )
}

#[test]
fn table_reads_its_exact_depth() {
    let scene = Scene::new(SceneParams::default()).unwrap();
    let out = Renderer::new(Camera::top_down(
        CameraIntrinsics::realsense_d435_640x480(),
        0.6,
    ))
    .unwrap()
    .render_exact(&scene);
    assert!(out.depth.iter().all(|&d| d == 0.6f32));
    // A tilted camera: depth of the plane z = 0 along each pixel ray.
    let mut camera = small_camera();
    camera.pose = Isometry3::from_parts(
        Translation3::new(0.05, -0.02, 0.55),
        UnitQuaternion::from_scaled_axis(Vector3::new(std::f64::consts::PI - 0.3, 0.1, 0.0)),
    );
    let out = Renderer::new(camera.clone()).unwrap().render_exact(&scene);
    let k = camera.intrinsics;
    for v in 0..k.height {
        for u in 0..k.width {
            let dir = Vector3::new((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0);
            let wd = camera.pose.rotation * dir;
            let t = -camera.pose.translation.z / wd.z;
            let d = out.depth[(v * k.width + u) as usize] as f64;
            assert!((d - t).abs() < 1e-5, "({u}, {v}): {d} vs {t}");
        }
    }
}

#[test]
fn cuboid_depth_is_exact() {
    check_against_marching(
        "cuboid",
        PartShape::Cuboid {
            half_extents: [0.05, 0.03, 0.02],
        },
        pose([0.01, -0.02, 0.06], [0.3, 0.5, 0.7]),
    );
}

#[test]
fn ball_depth_is_exact() {
    check_against_marching(
        "ball",
        PartShape::Ball { radius: 0.04 },
        pose([-0.03, 0.02, 0.05], [0.0, 0.0, 0.0]),
    );
}

#[test]
fn cylinder_depth_is_exact_without_false_hits() {
    for (i, aa) in [
        [0.0, 0.0, 0.0],
        [std::f64::consts::FRAC_PI_2, 0.0, 0.0],
        [0.6, -0.4, 0.2],
    ]
    .iter()
    .enumerate()
    {
        check_against_marching(
            &format!("cylinder {i}"),
            PartShape::Cylinder {
                radius: 0.033,
                half_height: 0.05,
            },
            pose([0.02, 0.01, 0.07], *aa),
        );
    }
}

#[test]
fn capsule_depth_is_exact() {
    check_against_marching(
        "capsule",
        PartShape::Capsule {
            radius: 0.02,
            half_height: 0.04,
        },
        pose([0.0, 0.0, 0.05], [0.9, 0.3, 0.0]),
    );
}

#[test]
fn convex_hull_depth_is_exact() {
    let points = vec![
        [0.05, 0.0, 0.0],
        [-0.05, 0.0, 0.0],
        [0.0, 0.04, 0.0],
        [0.0, -0.04, 0.0],
        [0.0, 0.0, 0.045],
        [0.0, 0.0, -0.045],
        [0.02, 0.02, 0.02],
    ];
    check_against_marching(
        "hull",
        PartShape::ConvexHull { points },
        pose([0.01, 0.0, 0.06], [0.2, 0.1, 0.4]),
    );
}

#[test]
fn compound_parts_are_all_rendered() {
    let spec = ObjectSpec {
        parts: vec![
            Part::new(PartShape::Cuboid {
                half_extents: [0.03, 0.03, 0.01],
            }),
            Part::new(PartShape::Ball { radius: 0.02 }).at([0.06, 0.0, 0.0], [0.0; 3]),
        ],
        ..ObjectSpec::single(
            "compound",
            PartShape::Ball { radius: 0.01 },
            0.1,
            [10, 200, 10],
            Texture::Plain,
        )
    };
    let mut scene = Scene::new(SceneParams::default()).unwrap();
    scene
        .add_object(Arc::new(spec), pose([0.0, 0.0, 0.05], [0.0; 3]))
        .unwrap();
    let camera = Camera::top_down(CameraIntrinsics::realsense_d435_640x480(), 0.6);
    let out = Renderer::new(camera.clone()).unwrap().render_exact(&scene);
    let k = camera.intrinsics;
    // Depth at the pixel of each part's top point (the first hit along that ray).
    let at = |x: f64, y: f64, z: f64| {
        let p = k
            .project(&camera.world_to_camera(&Point3::new(x, y, z)))
            .unwrap();
        out.depth[(p.v.round() as u32 * k.width + p.u.round() as u32) as usize] as f64
    };
    assert!((at(0.0, 0.0, 0.06) - (0.6 - 0.06)).abs() < 1e-5);
    assert!((at(0.06, 0.0, 0.07) - (0.6 - 0.07)).abs() < 2e-4);
}

/// Needs `--features parallel` (without it both renders are sequential).
#[cfg(feature = "parallel")]
#[test]
fn parallel_rendering_is_identical_to_one_thread() {
    let library = dispick_sim::ycb_library();
    let (scene, _) = dispick_sim::generate_pile(
        &SceneParams::default(),
        &dispick_sim::PileParams::with_count(6),
        &library,
        3,
    )
    .unwrap();
    let camera = small_camera().with_noise(NoiseParams {
        seed: 9,
        ..NoiseParams::default()
    });
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let a = one.install(|| Renderer::new(camera.clone()).unwrap().render(&scene));
    let b = two.install(|| Renderer::new(camera.clone()).unwrap().render(&scene));
    assert_eq!(a.rgb, b.rgb);
    assert_eq!(a.labels, b.labels);
    let bits = |d: &[f32]| d.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.depth), bits(&b.depth));
}

#[test]
fn frame_has_background_workspace_and_objects() {
    let library = dispick_sim::ycb_library();
    let (scene, report) = dispick_sim::generate_pile(
        &SceneParams::default(),
        &dispick_sim::PileParams::with_count(5),
        &library,
        11,
    )
    .unwrap();
    let mut r = Renderer::new(small_camera()).unwrap();
    let frame = r.render_frame(&scene).unwrap();
    match frame.background() {
        dispick_core::Background::Image(d) => assert!(d.data().iter().all(|&z| z == 0.6f32)),
        other => panic!("unexpected background {other:?}"),
    }
    assert!(frame.workspace().is_some());
    let again = small_camera().render_frame(&scene).unwrap();
    assert_eq!(again.depth(), frame.depth());
    let mask = frame.object_mask(0.005).unwrap();
    assert!(mask.count() > 200, "objects visible: {}", mask.count());
    let visible = Renderer::visible_objects(&r.render_exact(&scene));
    assert!(!visible.is_empty() && visible.len() <= report.placed.len());
}

#[test]
fn noise_is_seeded_and_bounded() {
    let library = dispick_sim::ycb_library();
    let (scene, _) = dispick_sim::generate_pile(
        &SceneParams::default(),
        &dispick_sim::PileParams::with_count(4),
        &library,
        5,
    )
    .unwrap();
    let noise = NoiseParams {
        seed: 4,
        ..NoiseParams::default()
    };
    let cam = small_camera().with_noise(noise.clone());
    let exact = Renderer::new(small_camera()).unwrap().render_exact(&scene);
    let a = Renderer::new(cam.clone()).unwrap().render(&scene);
    let b = Renderer::new(cam).unwrap().render(&scene);
    assert_eq!(a.rgb, b.rgb);
    let mut dropped = 0;
    for (i, (&n, &e)) in a.depth.iter().zip(&exact.depth).enumerate() {
        assert_eq!(n.to_bits(), b.depth[i].to_bits());
        if n.is_nan() {
            dropped += 1;
            continue;
        }
        let sigma = noise.depth_sigma_m + noise.depth_sigma_quad * (e as f64).powi(2);
        assert!(
            ((n - e) as f64).abs() < 6.0 * sigma,
            "noise too large at {i}"
        );
    }
    assert!(
        dropped > 0 && dropped < a.depth.len() / 10,
        "{dropped} dropouts"
    );
}

#[test]
fn invalid_cameras_are_rejected() {
    let mut c = Camera::default();
    c.pose.translation.vector.x = f64::NAN;
    assert!(Renderer::new(c).is_err());
    let c = Camera::default().with_noise(NoiseParams {
        edge_dropout_prob: 2.0,
        ..NoiseParams::default()
    });
    assert!(Renderer::new(c).is_err());
}
