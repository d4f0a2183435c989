//! The k regression: a least-squares fit on 2000 synthetic scenes and one prediction.
//! `cargo bench -p dispick-kestimate` needs nothing outside this crate.

use criterion::{Criterion, criterion_group, criterion_main};
use dispick_kestimate::{KModel, Sample};
use std::hint::black_box;

fn fit(c: &mut Criterion) {
    let samples: Vec<Sample> = (0..2000)
        .map(|i| {
            let a = (i % 97) as f64 / 160.0;
            let g = 0.5 + (i % 31) as f64 / 10.0;
            Sample {
                area_fraction: a,
                global_clutter: g,
                count: 1.0 + 30.0 * a + 1.5 * g + ((i * 7919) % 11) as f64 / 10.0 - 0.5,
            }
        })
        .collect();
    c.bench_function("kestimate/fit_2000", |b| {
        b.iter(|| KModel::fit(black_box(&samples), 30).expect("fit"))
    });
    let model = KModel::fit(&samples, 30).expect("fit").model;
    c.bench_function("kestimate/predict", |b| {
        b.iter(|| black_box(model.predict(black_box(0.3), black_box(2.5))))
    });
}

criterion_group!(benches, fit);
criterion_main!(benches);
