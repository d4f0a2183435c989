//! Rolling resistance: objects that roll on the table come to rest, as on a real table.

use dispick_sim::{
    OBSERVE_REST_ANG_RAD_S, OBSERVE_REST_LIN_M_S, OBSERVE_SETTLE_CAP_S, PileParams, Scene,
    SceneParams, SimConfig, Simulation, generate_pile, ycb_library,
};

/// A lone object of `kind` dropped with `seed`.
fn lone(params: &SceneParams, kind: &str, seed: u64) -> Scene {
    let pile = PileParams {
        kinds: Some(vec![kind.into()]),
        ..PileParams::with_count(1)
    };
    generate_pile(params, &pile, &ycb_library(), seed)
        .unwrap()
        .0
}

/// Whether every object is slower than the observation thresholds.
fn at_rest(scene: &Scene) -> bool {
    let (lin, ang) = scene.max_object_speed();
    lin < OBSERVE_REST_LIN_M_S && ang < OBSERVE_REST_ANG_RAD_S
}

/// Settles as the observation does before stopping anything: until at rest, at most the cap.
fn settle_to_cap(scene: &mut Scene) -> f64 {
    scene
        .settle(
            OBSERVE_SETTLE_CAP_S,
            OBSERVE_REST_LIN_M_S,
            OBSERVE_REST_ANG_RAD_S,
        )
        .unwrap()
}

/// Seconds a lone large marker (a capsule with a wider cap, which rolls in circles) dropped
/// with `seed` takes to come to rest, at most the settling cap, and whether it did.
fn marker_settles(params: &SceneParams, seed: u64) -> (f64, bool) {
    let mut scene = lone(params, "large_marker", seed);
    let t = settle_to_cap(&mut scene);
    (t, at_rest(&scene))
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
fn the_frame_shows_a_scene_at_rest_even_past_the_solvers_limit_cycles() {
    // A lone master chef can that lands tilted can go on rolling on its rim at a constant
    // speed, the rolling resistance's loss balanced by what the contact solver feeds in: a
    // limit cycle no real can shows (docs/SIMULATION.md, "Observation settling").
    let heap = |index: u64| -> Simulation {
        let mut config = SimConfig::default();
        config.pile = PileParams {
            kinds: Some(vec!["master_chef_can".into()]),
            count_min: 1,
            count_max: 1,
            ..config.pile
        };
        let mut sim = Simulation::new(config).unwrap();
        sim.new_heap(0, index).unwrap();
        sim
    };
    let mut cycles = 0;
    for index in 0..40 {
        let mut sim = heap(index);
        let plain = sim.scene_mut();
        settle_to_cap(plain);
        if at_rest(plain) {
            continue;
        }
        // Ten more seconds: still moving (the cycle, not a slow stop).
        plain.settle(10.0, 1e-9, 1e-9).unwrap();
        if at_rest(plain) {
            continue;
        }
        cycles += 1;
        let mut sim = heap(index);
        let observed = sim.scene_mut();
        observed.settle_for_observation().unwrap();
        assert!(at_rest(observed), "heap {index}: still moving in the frame");
        assert_eq!(observed.observation_stops(), 1, "heap {index}");
    }
    assert!(cycles >= 1, "no dropped can ended in a limit cycle");
    // A scene that comes to rest by itself is not touched.
    let mut calm = lone(&SceneParams::default(), "large_marker", 1);
    calm.settle_for_observation().unwrap();
    assert!(at_rest(&calm));
    assert_eq!(calm.observation_stops(), 0);
}

#[test]
fn rolling_resistance_is_validated() {
    for bad in [-1e-3, f64::NAN, 0.5] {
        let mut p = SceneParams::default();
        p.physics.rolling_resistance_m = bad;
        assert!(p.validate().is_err(), "{bad} accepted");
    }
}
