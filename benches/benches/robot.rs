//! UR10 motion time (dispick-robot): pick and push cycles, and a grasp candidate timed the way
//! the quick choice (`PolicyParams::quick_margin_s`) asks it, up to `top_n` times a decision.
//! The kinematics benches (FK, IK) are the crate's own: `cargo bench -p dispick-robot`.

use criterion::{Criterion, criterion_group, criterion_main};
use dispick_core::Point3;
use dispick_robot::{TopDownPose, UrMotionModel};
use std::hint::black_box;

fn cycles(c: &mut Criterion) {
    let cell = UrMotionModel::ur10_tabletop().unwrap();
    let grasps: Vec<TopDownPose> = (0..16)
        .map(|i| {
            let t = i as f64;
            cell.grasp_from_world(
                &Point3::new(0.2 * (0.7 * t).sin(), 0.2 * (1.3 * t).cos(), 0.02),
                (0.9 * t).sin() * 1.5,
            )
            .unwrap()
        })
        .collect();
    let mut i = 0usize;
    c.bench_function("robot/pick_cycle_ur10", |b| {
        b.iter(|| {
            i = (i + 1) % grasps.len();
            black_box(cell.pick_cycle(black_box(&grasps[i])).unwrap().total_s)
        })
    });
    let k = dispick_core::CameraIntrinsics::new(600.0, 600.0, 320.0, 240.0, 640, 480).unwrap();
    let candidates: Vec<dispick_core::GraspCandidate> = (0..16)
        .map(|i| {
            let t = i as f64;
            let at = dispick_core::Pixel::new(
                320.0 + 250.0 * (0.7 * t).sin(),
                240.0 + 180.0 * (1.3 * t).cos(),
            );
            dispick_core::GraspCandidate::new(&k, at, (0.9 * t).sin() * 1.5, 0.06, 0.02, 0.58)
                .unwrap()
        })
        .collect();
    c.bench_function("robot/pick_timer_candidate", |b| {
        b.iter(|| {
            i = (i + 1) % candidates.len();
            black_box(dispick::PickTimer::pick_seconds(
                &cell,
                black_box(&candidates[i]),
                &k,
            ))
        })
    });
    let push = cell
        .push_from_world(&Point3::new(0.0, 0.0, 0.01), &Point3::new(0.1, 0.05, 0.01))
        .unwrap();
    c.bench_function("robot/push_cycle_ur10", |b| {
        b.iter(|| black_box(cell.push_cycle(black_box(&push)).unwrap().total_s))
    });
}

criterion_group!(benches, cycles);
criterion_main!(benches);
