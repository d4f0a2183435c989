//! The GDI planner on a synthetic 640×480 tabletop (a table at 0.6 m with 14 boxes of 3–12 cm,
//! fixed seed), k = 10: the paper's screen and the fitted screen, one thread. `cargo bench -p
//! dispick-grasp` needs nothing outside this crate (the real-frame benches are in the
//! workspace's `benches/`).

use criterion::{Criterion, criterion_group, criterion_main};
use dispick_core::{
    Background, CameraIntrinsics, DepthImage, GraspPlanner, PlanContext, RgbImage, RgbdFrame,
};
use dispick_grasp::{BorderCut, FittedScreen, GdiParams, GdiPlanner, KPolicy, Screen};
use std::hint::black_box;

fn tabletop() -> RgbdFrame {
    let (w, h) = (640u32, 480u32);
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut rnd = move |n: u64| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state % n
    };
    let mut z = vec![0.6f32; (w * h) as usize];
    for _ in 0..14 {
        let (cu, cv) = (80 + rnd(480) as i64, 60 + rnd(360) as i64);
        let (hu, hv) = (8 + rnd(30) as i64, 8 + rnd(30) as i64);
        let top = 0.6 - (0.03 + rnd(90) as f32 / 1000.0);
        for v in (cv - hv).max(0)..(cv + hv).min(i64::from(h)) {
            for u in (cu - hu).max(0)..(cu + hu).min(i64::from(w)) {
                let d = &mut z[(v as u32 * w + u as u32) as usize];
                *d = d.min(top);
            }
        }
    }
    let k = CameraIntrinsics::new(615.0, 615.0, 319.5, 239.5, w, h).expect("intrinsics");
    RgbdFrame::new(
        RgbImage::new(w, h),
        DepthImage::from_metres(w, h, z).expect("depth"),
        k,
    )
    .and_then(|f| f.with_background(Background::Constant(0.6)))
    .expect("frame")
}

fn plan(c: &mut Criterion) {
    let frame = tabletop();
    let ctx = PlanContext { k: 10, seed: 1 };
    let mut g = c.benchmark_group("gdi_plan");
    g.sample_size(30);
    for (name, screen) in [
        ("paper", Screen::Paper),
        ("fitted", Screen::Fitted(FittedScreen::default())),
        // The default without the one-object rule: what its segment labelling costs.
        (
            "fitted_no_segments",
            Screen::Fitted(FittedScreen {
                max_other_segment: 0.0,
                ..FittedScreen::default()
            }),
        ),
        // Session 13's options all on: segment sites, nothing on top (a default since session
        // 15), cut objects late.
        (
            "fitted_all_options",
            Screen::Fitted(FittedScreen {
                segment_sites: true,
                border_cut: BorderCut::Late,
                ..FittedScreen::default()
            }),
        ),
        // Session 14's: each grasp centred on its segment along the plates.
        (
            "fitted_centre_on_segment",
            Screen::Fitted(FittedScreen {
                centre_on_segment: true,
                ..FittedScreen::default()
            }),
        ),
        // Session 22's opt-in: closing angles from the cluster's samples on the object under
        // its centre.
        (
            "fitted_axes_on_segment",
            Screen::Fitted(FittedScreen {
                axes_on_segment: true,
                ..FittedScreen::default()
            }),
        ),
        // Session 20's Disperse+Grasp+ screen: centred, and the grasps that would close on a
        // second surface last (named `fitted_disperse_grasp_plus` in session 20).
        (
            "fitted_centred_thin_top_last",
            Screen::Fitted(FittedScreen {
                centre_on_segment: true,
                thin_top_last: true,
                ..FittedScreen::default()
            }),
        ),
        // The default before session 15: no sites on the segments no cluster covers, no
        // nothing-on-top rule, no long-axis rule (what the three cost the default).
        (
            "fitted_session14",
            Screen::Fitted(FittedScreen {
                uncovered_sites_m2: 0.0,
                max_on_top: 0.0,
                long_axis_late: 0.0,
                ..FittedScreen::default()
            }),
        ),
    ] {
        let planner = GdiPlanner::new(GdiParams {
            screen,
            k_policy: KPolicy::Fixed(10),
            ..GdiParams::default()
        })
        .expect("parameters");
        g.bench_function(format!("{name}/640x480"), |b| {
            b.iter(|| black_box(planner.plan(&frame, &ctx).expect("plan")))
        });
    }
    g.finish();
}

criterion_group!(benches, plan);
criterion_main!(benches);
