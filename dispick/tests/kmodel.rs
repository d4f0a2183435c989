//! The `[kmodel]` table of a parameter file sets the k of the regression variants and leaves the
//! fixed-k variants alone; bad coefficients are errors naming the key.

use dispick::Variant;
use dispick::config::{PickerConfig, picker_from_toml_str};

mod common;

fn frame() -> dispick::core::RgbdFrame {
    common::boxes_frame(
        &[
            (30, 30, 55, 70, 0.05),
            (90, 40, 110, 60, 0.04),
            (110, 70, 140, 95, 0.03),
        ],
        |u, v| [((u * 7) % 256) as u8, ((v * 5 + u) % 256) as u8, 90],
    )
}

fn k_of(v: Variant, text: &str) -> usize {
    let mut p = picker_from_toml_str(v, 3, text).unwrap();
    p.decide_traced(&frame()).unwrap().1.k
}

#[test]
fn a_kmodel_table_sets_k_for_the_regression_variants_only() {
    let constant = "[kmodel]\nb0 = 6.0\nb1 = 0.0\nb2 = 0.0\n";
    for v in [
        Variant::GraspOptimAdaptive,
        Variant::DisperseGrasp,
        Variant::DisperseGraspPlus,
    ] {
        assert_eq!(k_of(v, constant), 6, "{v}");
        // The cap applies to the model's output.
        assert_eq!(k_of(v, &format!("{constant}k_max = 4\n")), 4, "{v}");
        // Without the table the documented default model decides, which differs here.
        let default_k = k_of(v, "");
        let m = dispick::kestimate::KModel::default();
        assert!(default_k >= 1 && default_k <= m.k_max, "{v}: {default_k}");
        assert_ne!(default_k, 6, "{v}: pick another constant for this frame");
    }
    // Grasp-optim keeps its fixed k = 10.
    assert_eq!(k_of(Variant::GraspOptim, constant), 10);
    // Only the keys given change.
    let c = PickerConfig::with_overrides(
        Variant::GraspOptimAdaptive,
        &dispick::config::Overrides::from_toml_str("[kmodel]\nb0 = -6.0").unwrap(),
    );
    let p = c.params().unwrap();
    let d = dispick::kestimate::KModel::default();
    assert_eq!(
        (p.kmodel.b0, p.kmodel.b1, p.kmodel.k_max),
        (-6.0, d.b1, d.k_max)
    );
}

#[test]
fn bad_kmodel_values_are_errors_naming_the_key() {
    let e = |text: &str| match picker_from_toml_str(Variant::GraspOptimAdaptive, 0, text) {
        Ok(_) => panic!("accepted {text:?}"),
        Err(e) => e,
    };
    assert!(
        e("[kmodel]\nk_max = 0").contains("kmodel.k_max"),
        "{}",
        e("[kmodel]\nk_max = 0")
    );
    assert!(e("[kmodel]\nk_max = 5000").contains("kmodel.k_max"));
    assert!(e("[kmodel]\nb3 = 1.0").contains("unknown parameter `kmodel.b3`"));
    assert!(e("[kmodel]\nb1 = \"steep\"").contains("[kmodel]"));
    assert!(
        e("[kmodel]\nb2 = inf").contains("kmodel.b2"),
        "{}",
        e("[kmodel]\nb2 = inf")
    );
}
