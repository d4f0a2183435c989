//! Workspace detection, plausibility checks, the clutter map's per-size set-up, the robot step
//! and the full decision with `--workspace auto` (the default of `dispick plan`), single thread.
//!
//! Frames: every frame of `../shared/data/rgbd` of 640×480 and the 516×386 PhoXi bins (skipped
//! when `../shared` is absent); file loading excluded. The top-down view's render
//! (`topdown/render/{name}`) runs on the tilted frames (support tilted more than
//! [`TopDownParams::min_tilt_deg`]), the 1280×720 one included, with their detected workspace.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use dispick::core::{
    PlausibilityParams, RgbdFrame, TopDownParams, TopDownView, WorkspaceDetectParams, assess_frame,
    detect_workspace, plane_tilt_deg,
};
use dispick::robot::{CameraMount, DEFAULT_JOINTS, RobotCell, ur_model};
use dispick::{Picker, Variant};
use nalgebra::{Isometry3, Translation3};
use std::hint::black_box;
use std::time::Duration;

fn frames() -> Vec<(String, RgbdFrame)> {
    dispick_benches::shared_frames()
        .into_iter()
        .filter(|(name, f)| (f.width(), f.height()) == (640, 480) || name.contains("phoxi"))
        .collect()
}

fn stages(c: &mut Criterion) {
    let frames = frames();
    let mut g = c.benchmark_group("workspace");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    for (name, frame) in &frames {
        frame.support().unwrap();
        g.bench_function(format!("detect/{name}"), |b| {
            b.iter(|| black_box(detect_workspace(frame, &WorkspaceDetectParams::default())))
        });
        g.bench_function(format!("assess/{name}"), |b| {
            b.iter(|| black_box(assess_frame(frame, &PlausibilityParams::default())))
        });
        g.bench_function(format!("support_fit/{name}"), |b| {
            b.iter_batched(
                || frame.clone().with_background(Default::default()).unwrap(),
                |f| black_box(f.support().map(|s| s.depth().len())),
                BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

fn topdown(c: &mut Criterion) {
    let params = TopDownParams::default();
    let mut g = c.benchmark_group("topdown");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for (name, frame) in dispick_benches::shared_frames() {
        let Ok((restricted, _)) = frame.with_detected_workspace(&WorkspaceDetectParams::default())
        else {
            continue;
        };
        let Some(plane) = restricted.support().ok().and_then(|s| s.plane().copied()) else {
            continue;
        };
        if plane_tilt_deg(&plane) <= params.min_tilt_deg {
            continue;
        }
        g.bench_function(format!("render/{name}"), |b| {
            b.iter(|| {
                black_box(TopDownView::render(&restricted, &plane, &params).map(|v| v.info()))
            })
        });
    }
    g.finish();
}

fn setup(c: &mut Criterion) {
    // Six sizes cycled through a cache of four: every call builds the per-size set-up.
    let fc = dispick::clutter::FeatureCongestion::new(Default::default()).unwrap();
    let mut i = 0u32;
    let mut g = c.benchmark_group("clutter_setup");
    g.sample_size(10).measurement_time(Duration::from_secs(2));
    g.bench_function("640x480", |b| {
        b.iter(|| {
            i = (i + 1) % 6;
            black_box(fc.prepare(640 + i, 480))
        })
    });
    g.finish();
}

fn decisions(c: &mut Criterion) {
    let frames = frames();
    let mut g = c.benchmark_group("plan_auto");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    let mount = CameraMount::ToBase(Isometry3::from_parts(
        Translation3::new(0.8, 0.0, 0.8),
        dispick::robot_kinematics::top_down_rotation(0.0),
    ));
    for (name, frame) in &frames {
        for robot in [false, true] {
            let mut picker = Picker::variant(Variant::DisperseGrasp, 0).unwrap();
            picker.set_auto_workspace(Some(WorkspaceDetectParams::default()));
            if robot {
                let ur10 = ur_model("ur10").unwrap();
                picker.set_robot(Some(
                    RobotCell::new("ur10", ur10, 0.2, mount, DEFAULT_JOINTS).unwrap(),
                ));
            }
            let label = if robot { "with_robot" } else { "decide" };
            g.bench_function(format!("{label}/{name}"), |b| {
                b.iter_batched(
                    || frame.clone(),
                    |f| black_box(picker.decide_traced(&f).map(|r| r.1.timing)),
                    BatchSize::LargeInput,
                )
            });
        }
    }
    g.finish();
}

criterion_group!(benches, stages, topdown, setup, decisions);
criterion_main!(benches);
