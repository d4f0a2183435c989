//! Push planning (free space, exact distance transform, freest point, push line).

use criterion::{Criterion, criterion_group, criterion_main};
use dispick_core::{
    Background, CameraIntrinsics, DepthImage, Pixel, PushPlanner, RgbImage, RgbdFrame,
};
use dispick_push::{FreestPointPush, SingulatingPush, image_border_cut};
use std::hint::black_box;

fn synthetic_640() -> RgbdFrame {
    boxes_640(&[
        (100u32, 80u32, 60u32),
        (300, 200, 90),
        (420, 100, 50),
        (200, 330, 70),
    ])
}

/// Square 5 cm boxes `(u0, v0, side)` on a table 0.6 m below a D435 at 640 x 480.
fn boxes_640(boxes: &[(u32, u32, u32)]) -> RgbdFrame {
    let (w, h) = (640u32, 480u32);
    let mut z = vec![0.6f32; (w * h) as usize];
    for &(u0, v0, s) in boxes {
        for v in v0..v0 + s {
            for u in u0..u0 + s {
                z[(v * w + u) as usize] = 0.55;
            }
        }
    }
    RgbdFrame::new(
        RgbImage::new(w, h),
        DepthImage::from_metres(w, h, z).unwrap(),
        CameraIntrinsics::realsense_d435_640x480(),
    )
    .unwrap()
    .with_background(Background::Constant(0.6))
    .unwrap()
}

fn bench(c: &mut Criterion) {
    let planner = FreestPointPush::default();
    let f = synthetic_640();
    f.support().unwrap();
    // The exact distance transform alone (imageproc), on a 642x482 obstacle image.
    let obst = image::GrayImage::from_fn(642, 482, |u, v| {
        let edge = u == 0 || v == 0 || u == 641 || v == 481;
        image::Luma([if edge || (u / 90 + v / 70) % 5 == 0 {
            255
        } else {
            0
        }])
    });
    c.bench_function("push/edt_only/642x482", |b| {
        b.iter(|| {
            imageproc::distance_transform::euclidean_squared_distance_transform(black_box(&obst))
        })
    });
    c.bench_function("push/plan/synthetic_640x480", |b| {
        b.iter(|| {
            planner
                .plan(black_box(&f), Pixel::new(340.0, 240.0))
                .unwrap()
        })
    });
    let lean = FreestPointPush::new(dispick_push::PushParams {
        keep_distance_map: false,
        ..Default::default()
    })
    .unwrap();
    c.bench_function("push/plan_no_distance_map/synthetic_640x480", |b| {
        b.iter(|| lean.plan(black_box(&f), Pixel::new(340.0, 240.0)).unwrap())
    });
    // The singulating push, and the same planner's pull of a box the image's top border cuts
    // (its segment's flood fill, then the pull), and the flood fill alone.
    let singulate = SingulatingPush::default();
    let cut = boxes_640(&[(300, 200, 90), (280, 0, 80)]);
    cut.support().unwrap();
    c.bench_function("push/singulate/synthetic_640x480", |b| {
        b.iter(|| {
            singulate
                .plan(black_box(&cut), Pixel::new(345.0, 245.0))
                .unwrap()
        })
    });
    c.bench_function("push/singulate_pull/synthetic_640x480", |b| {
        b.iter(|| {
            let p = singulate
                .plan(black_box(&cut), Pixel::new(320.0, 40.0))
                .unwrap();
            assert!(p.start.v < 0.0);
            p
        })
    });
    // A box across the workspace's left edge (workspace u 100..540), pushed back in from the
    // bare table beyond it.
    let ws = dispick_core::PixelRect::new(100, 20, 540, 460).unwrap();
    let edge = boxes_640(&[(300, 200, 90), (70, 200, 60)])
        .with_workspace(dispick_core::Workspace::Rect(ws))
        .unwrap();
    edge.support().unwrap();
    c.bench_function("push/singulate_workspace_edge/synthetic_640x480", |b| {
        b.iter(|| {
            let p = singulate
                .plan(black_box(&edge), Pixel::new(115.0, 230.0))
                .unwrap();
            assert!(p.start.u < 100.0 && p.end.u > p.start.u);
            p
        })
    });
    c.bench_function("push/image_border_cut/synthetic_640x480", |b| {
        b.iter(|| {
            image_border_cut(black_box(&cut), Pixel::new(320.0, 40.0), 0.015, 0.005)
                .unwrap()
                .unwrap()
        })
    });
    for (name, f) in dispick_benches::shared_frames() {
        // The support plane fit is cached per frame; the bench measures the push itself.
        if f.support().is_err() {
            continue;
        }
        let c0 = Pixel::new(f.width() as f64 / 2.0, f.height() as f64 / 2.0);
        if planner.plan(&f, c0).is_err() {
            continue;
        }
        c.bench_function(&format!("push/plan/{name}"), |b| {
            b.iter(|| planner.plan(black_box(&f), c0).unwrap())
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
