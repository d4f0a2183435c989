//! dispick-sim: heap generation, a full grasp action, RGB-D rendering.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use dispick_sim::{
    Camera, GraspCommand, Gripper, GripperParams, PileParams, Renderer, Scene, SceneParams,
    generate_pile, ycb_library,
};
use nalgebra::{Point3, Vector3};
use std::hint::black_box;
use std::time::Duration;

/// A top-down grasp on the highest object, across the narrower side of its AABB.
fn grasp_on_top(scene: &Scene, camera: &Camera) -> GraspCommand {
    let mut best = None;
    for id in scene.object_ids() {
        let (lo, hi) = scene.object_aabb(id).unwrap();
        if best
            .as_ref()
            .is_none_or(|(_, _, h): &(_, _, Point3<f64>)| hi.z > h.z)
        {
            best = Some((id, lo, hi));
        }
    }
    let (_, lo, hi) = best.unwrap();
    let (wx, wy) = (hi.x - lo.x, hi.y - lo.y);
    let axis = if wx < wy { Vector3::x() } else { Vector3::y() };
    let axis_cam = camera.pose.inverse_transform_vector(&axis);
    let p = Point3::new((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0, hi.z);
    GraspCommand {
        point_camera_m: camera.world_to_camera(&p),
        angle_rad: axis_cam.y.atan2(axis_cam.x),
        opening_m: wx.min(wy) + 0.01,
        grasp_depth_m: None,
    }
}

fn bench(c: &mut Criterion) {
    let library = ycb_library();
    let params = SceneParams::default();
    let mut g = c.benchmark_group("sim");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    let mut seed = 0u64;
    g.bench_function("pile/generate_settle_20", |b| {
        b.iter(|| {
            seed += 1;
            black_box(generate_pile(&params, &PileParams::with_count(20), &library, seed).unwrap())
        })
    });
    let camera = Camera::default();
    let gripper = Gripper::new(GripperParams::default()).unwrap();
    let mut seed = 100u64;
    g.bench_function("grasp/full_action_heap_15", |b| {
        b.iter_batched(
            || {
                seed += 1;
                let (scene, _) =
                    generate_pile(&params, &PileParams::with_count(15), &library, seed).unwrap();
                let cmd = grasp_on_top(&scene, &camera);
                (scene, cmd)
            },
            |(mut scene, cmd)| black_box(gripper.execute_grasp(&mut scene, &camera, &cmd).unwrap()),
            BatchSize::PerIteration,
        )
    });
    g.finish();
    let (scene, _) = generate_pile(&params, &PileParams::with_count(20), &library, 7).unwrap();
    let mut g = c.benchmark_group("sim");
    g.sample_size(30);
    for (w, h) in [(640u32, 480u32), (320, 240)] {
        let mut renderer = Renderer::new(Camera::default().scaled(w, h).unwrap()).unwrap();
        renderer.render_frame(&scene).unwrap();
        g.bench_function(format!("render/frame_heap20_{w}x{h}"), |b| {
            b.iter(|| black_box(renderer.render_frame(&scene).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
