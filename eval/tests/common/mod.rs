//! Shared set-up of the simulator tests.

use dispick::Picker;
use dispick::core::{Decision, Policy, PushPlan};
use dispick_eval::{HeapSetup, Protocol, default_library};
use dispick_sim::{ObjectId, PileParams, SimConfig, Simulation};

/// A simulation of the evaluation's default scene holding one object of `kind` (the singles
/// protocol's heap 0 at seed 0), and that object's id.
pub fn one_object(kind: &str) -> (Simulation, ObjectId) {
    let setup = HeapSetup {
        protocol: Protocol::Singles,
        ..HeapSetup::default()
    };
    let base: SimConfig = setup.sim.clone();
    let pile = PileParams {
        kinds: Some(vec![kind.into()]),
        count_min: 1,
        count_max: 1,
        ..base.pile.clone()
    };
    let mut sim =
        Simulation::with_shared_library(SimConfig { pile, ..base }, default_library()).unwrap();
    sim.new_heap(0, 0).unwrap();
    let id = sim.scene().object_ids()[0];
    (sim, id)
}

/// Executes `plan`, checks that it moved something without losing anything, and reports it.
pub fn push_and_report(sim: &mut Simulation, picker: &mut Picker, plan: &PushPlan) {
    let out = sim.push(plan).unwrap();
    assert!(!out.blocked && out.lost.is_empty(), "{out:?}");
    assert!(!out.moved.is_empty(), "{out:?}");
    picker.report(&dispick::core::Outcome::from(&out));
}

/// The picker's next decision on a fresh frame must be a grasp, and the grasp must succeed.
pub fn next_grasp_succeeds(sim: &mut Simulation, picker: &mut Picker) {
    let frame = sim.observe().unwrap();
    let (d, t) = picker.decide_traced(&frame).unwrap();
    let Decision::Grasp(c) = &d else {
        panic!("expected a grasp, got {d:?} ({:?})", t.reason);
    };
    let g = sim.grasp(c).unwrap();
    assert!(g.success, "{:?}", g.cause);
}
