//! UR10 kinematics: forward, the analytic inverse (all solutions) and the closest solution.
//! `cargo bench -p dispick-robot` needs nothing outside this crate (the cycle-time benches are in
//! the workspace's `benches/`).

use criterion::{Criterion, criterion_group, criterion_main};
use dispick_robot::{Joints, UrKinematics, UrModel};
use std::hint::black_box;

/// A spread of regular configurations (deterministic).
fn configurations() -> Vec<Joints> {
    (0..64)
        .map(|i| {
            let t = i as f64;
            [
                (0.37 * t).sin() * 3.0,
                -1.5 + (0.23 * t).cos() * 1.2,
                (0.41 * t).sin() * 2.5 + 0.3,
                (0.17 * t).cos() * 2.8,
                -1.57 + (0.29 * t).sin() * 1.2,
                (0.53 * t).cos() * 3.0,
            ]
        })
        .collect()
}

fn kinematics(c: &mut Criterion) {
    let kin = UrKinematics::new(UrModel::ur10()).expect("UR10");
    let qs = configurations();
    let poses: Vec<_> = qs.iter().map(|q| kin.fk_flange(q).expect("fk")).collect();
    let mut i = 0usize;
    c.bench_function("robot/fk_ur10", |b| {
        b.iter(|| {
            i = (i + 1) % qs.len();
            black_box(kin.fk_flange(black_box(&qs[i])).expect("fk"))
        })
    });
    let mut i = 0usize;
    c.bench_function("robot/ik_all_solutions_ur10", |b| {
        b.iter(|| {
            i = (i + 1) % poses.len();
            black_box(kin.ik_flange(black_box(&poses[i])).expect("ik"))
        })
    });
    let mut i = 0usize;
    c.bench_function("robot/ik_closest_ur10", |b| {
        b.iter(|| {
            i = (i + 1) % poses.len();
            let sols = kin.ik_flange(black_box(&poses[i])).expect("ik");
            black_box(sols.closest_to(&qs[i]).expect("a solution"))
        })
    });
}

criterion_group!(benches, kinematics);
criterion_main!(benches);
