//! GDI grasp planning on the shared real frames, k-means alone (native and linfa), and the k
//! estimator's least-squares fit.

use criterion::{Criterion, criterion_group, criterion_main};
use dispick_core::PlanContext;
use dispick_grasp::kmeans::{KMeansOptions, kmeans};
use dispick_grasp::{GdiParams, GdiPlanner, KMeansBackend, PlanScratch};
use std::hint::black_box;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let default = GdiPlanner::default();
    let baseline = GdiPlanner::baseline();
    // The optimised variants' planner: the fitted, gripper-consistent screen.
    let fitted = GdiPlanner::new(dispick::grasp_optim_params()).unwrap();
    let mut scratch = PlanScratch::default();
    for (name, f) in dispick_benches::shared_frames() {
        // The support plane fit is cached per frame; the benches measure the planner itself.
        if f.support().is_err() {
            continue;
        }
        for k in [10usize, 20] {
            let ctx = PlanContext { k, seed: 0 };
            c.bench_function(&format!("grasp/plan/default_k{k}/{name}"), |b| {
                b.iter(|| {
                    default
                        .plan_into(black_box(&f), &ctx, &mut scratch)
                        .unwrap()
                })
            });
        }
        let ctx = PlanContext { k: 10, seed: 0 };
        c.bench_function(&format!("grasp/plan/fitted_k10/{name}"), |b| {
            b.iter(|| fitted.plan_into(black_box(&f), &ctx, &mut scratch).unwrap())
        });
        c.bench_function(&format!("grasp/plan/baseline/{name}"), |b| {
            b.iter(|| {
                baseline
                    .plan_into(black_box(&f), &ctx, &mut scratch)
                    .unwrap()
            })
        });
        // k-means alone on the samples the planner clusters.
        let (_, diag) = default.plan_with_diagnostics(&f, &ctx).unwrap();
        let pts: Vec<[f32; 2]> = diag
            .samples
            .iter()
            .map(|p| [p.u as f32, p.v as f32])
            .collect();
        let p = GdiParams::default();
        for backend in [KMeansBackend::Native, KMeansBackend::Linfa] {
            let opts = KMeansOptions {
                k: 20,
                restarts: p.kmeans_restarts,
                max_iterations: p.kmeans_max_iterations,
                tolerance_px: p.kmeans_tolerance_px,
                seed: 1,
                backend,
            };
            let tag = match backend {
                KMeansBackend::Native => "native",
                KMeansBackend::Linfa => "linfa",
            };
            c.bench_function(&format!("grasp/kmeans_k20/{tag}/{name}"), |b| {
                b.iter(|| kmeans(black_box(&pts), &opts).unwrap())
            });
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(30)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
