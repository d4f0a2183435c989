//! An object lying past the image border: Disperse+Grasp+ pulls it into view, then grasps it.

use dispick::core::{Decision, Isometry3, Vector3};
use dispick::{Picker, Reason, Variant};

mod common;

#[test]
fn an_object_past_the_image_border_is_pulled_into_view_then_grasped() {
    let (mut sim, id) = common::one_object("wood_block");
    // The 8.5 x 8.5 x 20 cm block lying along x, its centre 0.255 m out in y: at 0.7 m the image
    // reaches 0.273 m, so the camera sees a 6 cm strip of it.
    let lying = Vector3::y() * std::f64::consts::FRAC_PI_2;
    let pose = Isometry3::new(Vector3::new(0.05, 0.255, 0.0430), lying);
    sim.scene_mut().set_object_pose(id, pose).unwrap();
    let mut picker = Picker::variant(Variant::DisperseGraspPlus, 7).unwrap();
    let frame = sim.observe().unwrap();
    let (d, t) = picker.decide_traced(&frame).unwrap();
    let Decision::Push(plan) = &d else {
        panic!("expected a pull, got {d:?} ({:?})", t.reason);
    };
    assert!(
        matches!(t.reason, Reason::BorderCut | Reason::NoCandidate),
        "{:?}",
        t.reason
    );
    // The fingers go down past the image border and push in.
    let h = frame.height() as f64;
    assert!(plan.start.v < 0.0 || plan.start.v > h, "{:?}", plan.start);
    common::push_and_report(&mut sim, &mut picker, plan);
    let y = sim.scene().object_pose(id).unwrap().translation.y;
    assert!(y.abs() < 0.20, "still at y = {y}");
    // Now wholly in view: grasped.
    common::next_grasp_succeeds(&mut sim, &mut picker);
}
