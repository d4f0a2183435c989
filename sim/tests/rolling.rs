//! Rolling resistance: objects that roll on the table come to rest, as on a real table.

use dispick_sim::{
    OBSERVE_REST_ANG_RAD_S, OBSERVE_REST_LIN_M_S, OBSERVE_SETTLE_CAP_S, PileParams, SceneParams,
    generate_pile, ycb_library,
};

/// Seconds the observation settling takes for a lone large marker (a capsule with a wider cap,
/// which rolls in circles) dropped with `seed`, and whether it came to rest.
fn marker_settles(params: &SceneParams, seed: u64) -> (f64, bool) {
    let pile = PileParams {
        kinds: Some(vec!["large_marker".into()]),
        ..PileParams::with_count(1)
    };
    let (mut scene, _) = generate_pile(params, &pile, &ycb_library(), seed).unwrap();
    let t = scene.settle_for_observation().unwrap();
    let (lin, ang) = scene.max_object_speed();
    (
        t,
        lin < OBSERVE_REST_LIN_M_S && ang < OBSERVE_REST_ANG_RAD_S,
    )
}

#[test]
fn rolling_markers_come_to_rest_before_the_camera_frame() {
    let with = SceneParams::default();
    assert!(with.physics.rolling_resistance_m > 0.0);
    let mut without = SceneParams::default();
    without.physics.rolling_resistance_m = 0.0;
    let mut still_rolling_without = 0;
    for seed in 1..7 {
        let (t, rest) = marker_settles(&with, seed);
        assert!(
            rest && t < OBSERVE_SETTLE_CAP_S,
            "seed {seed}: the marker still moves after {t} s with rolling resistance"
        );
        if !marker_settles(&without, seed).1 {
            still_rolling_without += 1;
        }
    }
    // Without it (damping alone) these drops keep rolling past the settling cap: the case the
    // parameter exists for (docs/SIMULATION.md).
    assert!(
        still_rolling_without >= 3,
        "only {still_rolling_without} of 6 markers kept rolling without rolling resistance"
    );
}

#[test]
fn rolling_resistance_is_validated() {
    for bad in [-1e-3, f64::NAN, 0.5] {
        let mut p = SceneParams::default();
        p.physics.rolling_resistance_m = bad;
        assert!(p.validate().is_err(), "{bad} accepted");
    }
}
