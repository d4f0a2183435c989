//! With the `parallel` feature the clutter map runs beside the frame checks and the workspace
//! detection: the decision and its trace must not depend on how many threads ran it.
//! `cargo test -p dispick --features parallel --test parallel`
#![cfg(feature = "parallel")]

use dispick::core::*;
use dispick::{Picker, Variant};

mod common;

/// A table 0.6 m below the camera with four textured boxes, one of them touching another.
fn frame() -> RgbdFrame {
    common::boxes_frame(
        &[
            (30, 30, 55, 70, 0.05),
            (55, 35, 75, 60, 0.04),
            (90, 40, 110, 60, 0.04),
            (110, 70, 140, 95, 0.03),
        ],
        |u, v| [((u * 7) % 256) as u8, ((v * 5 + u) % 256) as u8, 90],
    )
}

fn decide_on(threads: usize, variant: Variant) -> (serde_json::Value, serde_json::Value) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut p = Picker::variant(variant, 3).unwrap();
        p.set_auto_workspace(Some(WorkspaceDetectParams::default()));
        let (d, t) = p.decide_traced(&frame()).unwrap();
        let mut t = serde_json::to_value(&t).unwrap();
        t.as_object_mut().unwrap().remove("timing");
        (serde_json::to_value(&d).unwrap(), t)
    })
}

#[test]
fn one_thread_and_two_threads_decide_the_same() {
    for v in [
        Variant::DisperseGrasp,
        Variant::DisperseGraspPlus,
        Variant::GraspOptimAdaptive,
    ] {
        let (d1, t1) = decide_on(1, v);
        let (d2, t2) = decide_on(2, v);
        assert_eq!(d1, d2, "{v}");
        assert_eq!(t1, t2, "{v}");
        assert!(t1["global_clutter"].is_number(), "{v}: {t1}");
    }
}
