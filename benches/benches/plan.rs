//! The full decision (`Picker::decide_traced`: clutter map, support fit, object mask, k, GDI grasp
//! planning, local clutter, push planning when chosen) on every 640×480 frame of
//! `../shared/data/rgbd`, per variant, single thread. File loading is excluded; each iteration gets
//! a fresh copy of the frame so the support-plane fit is paid every time, as in `dispick plan`,
//! and the workspace is detected as `dispick plan` does by default (`--workspace auto`). On
//! the tilted frames that matters: without a workspace the top-down view spans every valid
//! pixel of the frame (818 × 1237 on uois_realsense_4, against 722 × 555 inside the detected
//! table), and its clutter map costs three times as much.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use dispick::core::RgbdFrame;
use dispick::{Picker, StageTimings, Variant};
use std::hint::black_box;
use std::time::Duration;

fn frames() -> Vec<(String, RgbdFrame)> {
    dispick_benches::shared_frames()
        .into_iter()
        .filter(|(_, f)| (f.width(), f.height()) == (640, 480))
        .collect()
}

fn full_decision(c: &mut Criterion) {
    let frames = frames();
    let mut g = c.benchmark_group("plan");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    let mut stages = Vec::new();
    for v in Variant::ALL {
        for (name, frame) in &frames {
            let mut picker = Picker::variant(v, 0).unwrap();
            picker.set_auto_workspace(Some(Default::default()));
            let mut seen: Vec<StageTimings> = Vec::new();
            g.bench_function(format!("{}/{name}", v.name()), |b| {
                b.iter_batched(
                    || frame.clone(),
                    |f| {
                        let r = picker.decide_traced(&f).unwrap();
                        seen.push(r.1.timing);
                        black_box(r)
                    },
                    BatchSize::LargeInput,
                )
            });
            stages.push((format!("{}/{name}", v.name()), seen));
        }
    }
    g.finish();
    // Where the time goes: the median of each stage over every timed call.
    eprintln!("stage medians, ms (checks + workspace / clutter / grasp / push / total):");
    for (name, seen) in &stages {
        let med = |f: fn(&StageTimings) -> f64| {
            let mut x: Vec<f64> = seen.iter().map(f).collect();
            x.sort_by(f64::total_cmp);
            x.get(x.len() / 2).copied().unwrap_or(f64::NAN)
        };
        eprintln!(
            "  {name:42} {:7.1} {:7.1} {:7.1} {:7.1} {:7.1}",
            med(|t| t.workspace_ms),
            med(|t| t.clutter_ms),
            med(|t| t.grasp_ms),
            med(|t| t.push_ms),
            med(|t| t.total_ms)
        );
    }
}

criterion_group!(benches, full_decision);
criterion_main!(benches);
