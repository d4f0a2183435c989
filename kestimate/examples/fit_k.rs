//! Fit the k estimator on a few synthetic observations and use it.
//!
//! `cargo run -p dispick-kestimate --example fit_k`
//!
//! Each sample is a scene seen by the planner: its object area fraction `A`, its global clutter
//! score `Gcs` and the true number of objects. Here the scenes are made up (counts that grow with
//! `A` and `Gcs`, plus a little noise); in practice they come from logged simulator decisions
//! (`dispick fit-k trials.jsonl`).

use dispick_core::{ObjectCountEstimator, SceneObservation};
use dispick_kestimate::{KEstimator, KModel, Sample};

fn main() -> Result<(), dispick_kestimate::KEstimateError> {
    // Twelve scenes of 1 to 12 objects: more objects cover more of the workspace and look more
    // cluttered.
    let scenes = [
        // (area fraction, global clutter, true count)
        (0.04, 0.9, 1.0),
        (0.06, 1.1, 2.0),
        (0.09, 1.2, 3.0),
        (0.10, 1.6, 4.0),
        (0.14, 1.5, 5.0),
        (0.15, 1.9, 6.0),
        (0.19, 1.9, 7.0),
        (0.20, 2.3, 8.0),
        (0.24, 2.3, 9.0),
        (0.25, 2.7, 10.0),
        (0.29, 2.7, 11.0),
        (0.31, 2.9, 12.0),
    ];
    let samples: Vec<Sample> = scenes
        .iter()
        .map(|&(area_fraction, global_clutter, count)| Sample {
            area_fraction,
            global_clutter,
            count,
        })
        .collect();

    // Ordinary least squares; k is clamped to [1, 30].
    let fit = KModel::fit(&samples, 30)?;
    let m = &fit.model;
    println!(
        "k = round({:.3} + {:.3} A + {:.3} Gcs), R² = {:.3}, RMS residual {:.2} objects",
        m.b0, m.b1, m.b2, fit.r2, fit.rmse
    );

    // Use it on a new scene, directly or through the estimator the picker takes.
    let obs = SceneObservation {
        area_fraction: 0.17,
        global_clutter: 2.0,
        true_count: None,
    };
    let estimator = KEstimator::regression(fit.model);
    println!(
        "a scene with A = {:.2} and Gcs = {:.1} holds about {} objects (unrounded {:.2})",
        obs.area_fraction,
        obs.global_clutter,
        estimator.estimate(&obs),
        m.predict_raw(obs.area_fraction, obs.global_clutter)
    );

    // The model is plain JSON: save it next to the experiment, load it in the picker.
    let json = fit.model.to_json();
    let back = KModel::from_json(&json)?;
    assert_eq!(back.estimate(&obs), estimator.estimate(&obs));
    println!("as JSON:\n{json}");
    Ok(())
}
