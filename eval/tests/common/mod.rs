//! Shared set-up of the simulator tests.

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
