//! Helpers shared by the integration tests.
#![allow(dead_code)]

use dispick_sim::{Camera, GraspCommand, ObjectId, ObjectSpec, PartShape, Scene, SceneParams};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use std::sync::Arc;

/// Rotation that puts the smallest local AABB extent of `spec` vertical.
pub fn lying_rotation(spec: &ObjectSpec) -> UnitQuaternion<f64> {
    let (lo, hi) = spec.local_aabb();
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let k = (0..3).min_by(|a, b| ext[*a].total_cmp(&ext[*b])).unwrap();
    match k {
        0 => UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
        1 => UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
        _ => UnitQuaternion::identity(),
    }
}

/// Sample points on the surface of the object's parts (world frame) for footprint estimates.
pub fn object_points(scene: &Scene, id: ObjectId) -> Vec<Point3<f64>> {
    let spec = scene
        .objects()
        .iter()
        .find(|o| o.id == id)
        .unwrap()
        .spec
        .clone();
    let poses = scene.part_poses(id).unwrap();
    let mut pts = Vec::new();
    for (part, pose) in spec.parts.iter().zip(poses) {
        let local: Vec<Point3<f64>> = match &part.shape {
            PartShape::Cuboid { half_extents: h } => (0..8)
                .map(|c| {
                    Point3::new(
                        if c & 1 == 0 { -h[0] } else { h[0] },
                        if c & 2 == 0 { -h[1] } else { h[1] },
                        if c & 4 == 0 { -h[2] } else { h[2] },
                    )
                })
                .collect(),
            PartShape::Ball { radius } => sphere_points(*radius, 0.0),
            PartShape::Cylinder {
                radius,
                half_height,
            } => ring_points(*radius, *half_height),
            PartShape::Capsule {
                radius,
                half_height,
            } => {
                let mut v = sphere_points(*radius, *half_height);
                v.extend(sphere_points(*radius, -*half_height));
                v
            }
            PartShape::ConvexHull { points } => points
                .iter()
                .map(|p| Point3::new(p[0], p[1], p[2]))
                .collect(),
        };
        pts.extend(local.into_iter().map(|p| pose * p));
    }
    pts
}

fn sphere_points(r: f64, z0: f64) -> Vec<Point3<f64>> {
    let mut v = Vec::new();
    for i in 0..=8 {
        let th = std::f64::consts::PI * i as f64 / 8.0;
        for j in 0..16 {
            let ph = std::f64::consts::TAU * j as f64 / 16.0;
            v.push(Point3::new(
                r * th.sin() * ph.cos(),
                r * th.sin() * ph.sin(),
                z0 + r * th.cos(),
            ));
        }
    }
    v
}

fn ring_points(r: f64, hh: f64) -> Vec<Point3<f64>> {
    let mut v = Vec::new();
    for z in [-hh, hh] {
        for j in 0..32 {
            let ph = std::f64::consts::TAU * j as f64 / 32.0;
            v.push(Point3::new(r * ph.cos(), r * ph.sin(), z));
        }
    }
    v
}

/// Narrowest horizontal axis of an object: (yaw, width, centre x, centre y, top z).
pub fn narrow_axis(scene: &Scene, id: ObjectId) -> (f64, f64, f64, f64, f64) {
    let pts = object_points(scene, id);
    let top = pts.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
    let mut best = (0.0, f64::INFINITY, 0.0, 0.0);
    for k in 0..72 {
        let yaw = std::f64::consts::PI * k as f64 / 72.0;
        let (c, s) = (yaw.cos(), yaw.sin());
        let proj: Vec<f64> = pts.iter().map(|p| p.x * c + p.y * s).collect();
        let perp: Vec<f64> = pts.iter().map(|p| -p.x * s + p.y * c).collect();
        let (lo, hi) = proj
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let (plo, phi) = perp
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        if hi - lo < best.1 {
            let (m, pm) = ((lo + hi) / 2.0, (plo + phi) / 2.0);
            best = (yaw, hi - lo, m * c - pm * s, m * s + pm * c);
        }
    }
    (best.0, best.1, best.2, best.3, top)
}

/// A top-down grasp command at the object's centre across its narrow axis.
pub fn grasp_across(scene: &Scene, camera: &Camera, id: ObjectId) -> GraspCommand {
    let (yaw, width, x, y, top) = narrow_axis(scene, id);
    // Highest surface point near the centre line: use the centre at the top height.
    let pc = camera.world_to_camera(&Point3::new(x, y, top));
    let axis_cam = camera
        .pose
        .inverse_transform_vector(&Vector3::new(yaw.cos(), yaw.sin(), 0.0));
    GraspCommand {
        point_camera_m: pc,
        angle_rad: axis_cam.y.atan2(axis_cam.x),
        opening_m: width + 0.01,
        grasp_depth_m: None,
    }
}

/// A scene with one object lying on its largest face at the origin, settled.
pub fn scene_with(spec: &ObjectSpec, yaw: f64) -> (Scene, ObjectId) {
    let mut scene = Scene::new(SceneParams::default()).unwrap();
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) * lying_rotation(spec);
    let mut probe = Scene::new(SceneParams::default()).unwrap();
    let pid = probe
        .add_object(
            Arc::new(spec.clone()),
            Isometry3::from_parts(Translation3::new(0.0, 0.0, 1.0), rot),
        )
        .unwrap();
    let low = object_points(&probe, pid)
        .iter()
        .map(|p| p.z)
        .fold(f64::INFINITY, f64::min);
    let id = scene
        .add_object(
            Arc::new(spec.clone()),
            Isometry3::from_parts(Translation3::new(0.0, 0.0, 1.0 - low + 0.002), rot),
        )
        .unwrap();
    scene.settle(1.5, 0.005, 0.05).unwrap();
    (scene, id)
}
