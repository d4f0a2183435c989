//! The FC map of a synthetic tabletop-like frame at 640×480 and 320×240, one thread, workspace
//! reused (the 30 Hz loop case): `cargo bench -p dispick-clutter`.  Needs nothing outside this
//! crate (the cross-crate benches are in the workspace's `benches/`).

use criterion::{Criterion, criterion_group, criterion_main};
use dispick_clutter::{FcParams, FcWorkspace, FeatureCongestion};
use dispick_core::RgbImage;
use std::hint::black_box;

/// Grey background with a mild texture, 30 coloured rectangles and discs (fixed seed).
fn scene(w: u32, h: u32) -> RgbImage {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut img = RgbImage::from_fn(w, h, |u, v| {
        let t = ((u * 7 + v * 3) % 11) as u8;
        image::Rgb([120 + t, 122 + t, 118 + t])
    });
    for _ in 0..30 {
        let (cu, cv) = ((rnd() % u64::from(w)) as i64, (rnd() % u64::from(h)) as i64);
        let r = (8 + rnd() % (u64::from(w) / 12)) as i64;
        let col = [
            (rnd() % 256) as u8,
            (rnd() % 256) as u8,
            (rnd() % 256) as u8,
        ];
        let disc = rnd() % 2 == 0;
        for v in (cv - r).max(0)..(cv + r).min(i64::from(h)) {
            for u in (cu - r).max(0)..(cu + r).min(i64::from(w)) {
                let (du, dv) = (u - cu, v - cv);
                if !disc || du * du + dv * dv <= r * r {
                    img.put_pixel(u as u32, v as u32, image::Rgb(col));
                }
            }
        }
    }
    img
}

/// Both frame sizes with one model, in the group `name`.
fn sizes(c: &mut Criterion, name: &str, parallel: bool) {
    let model = FeatureCongestion::new(FcParams::default())
        .expect("default parameters")
        .with_parallel(parallel);
    let mut g = c.benchmark_group(name);
    g.sample_size(30);
    for (w, h) in [(640u32, 480u32), (320, 240)] {
        let img = scene(w, h);
        let mut ws = FcWorkspace::new();
        model.compute(&img, &mut ws).expect("first frame");
        g.bench_function(format!("{w}x{h}"), |b| {
            b.iter(|| black_box(model.compute(black_box(&img), &mut ws).expect("frame")))
        });
    }
    g.finish();
}

fn fc(c: &mut Criterion) {
    sizes(c, "fc", false);
}

/// With `--features parallel`: the same frames with the rows and bands on the rayon pool
/// (`RAYON_NUM_THREADS` threads): `cargo bench -p dispick-clutter --features parallel`.
#[cfg(feature = "parallel")]
fn fc_parallel(c: &mut Criterion) {
    sizes(
        c,
        &format!("fc_parallel_{}t", rayon::current_num_threads()),
        true,
    );
}

#[cfg(not(feature = "parallel"))]
criterion_group!(benches, fc);
#[cfg(feature = "parallel")]
criterion_group!(benches, fc, fc_parallel);
criterion_main!(benches);
