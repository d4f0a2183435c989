//! An object whose centre lies past the workspace's edge (the camera sees it whole, the planner
//! plans on the workspace only): Disperse+Grasp+ pushes it back in from beyond the edge, then
//! grasps it. Before session 19 the pushes started inside the workspace, moved nothing, and
//! the heap ended with the object on the table.

use dispick::core::{Decision, Isometry3, Vector3};
use dispick::{Picker, Reason, Variant};
use dispick_eval::HeapSetup;

mod common;

#[test]
fn an_object_past_the_workspace_edge_is_pushed_back_in_then_grasped() {
    let (mut sim, id) = common::one_object("tennis_ball");
    let half = HeapSetup::default().sim.scene.workspace_half_m;
    // The ball (6.5 cm across) 1.6 cm past the workspace's edge in x: a sliver of it inside.
    let x0 = half + 0.016;
    let pose = Isometry3::new(Vector3::new(x0, 0.02, 0.0327), Vector3::zeros());
    sim.scene_mut().set_object_pose(id, pose).unwrap();
    let mut picker = Picker::variant(Variant::DisperseGraspPlus, 7).unwrap();
    let frame = sim.observe().unwrap();
    let (d, t) = picker.decide_traced(&frame).unwrap();
    let Decision::Push(plan) = &d else {
        panic!("expected a push, got {d:?} ({:?})", t.reason);
    };
    assert_eq!(t.reason, Reason::NoCandidate);
    // The fingers go down on the table beyond the ball, outside the workspace, and push in.
    let ws = frame
        .workspace()
        .and_then(|w| w.bounds(frame.width(), frame.height()));
    let ws = ws.expect("the simulator's frames carry the workspace");
    assert!(
        plan.start.u >= f64::from(ws.u1),
        "{:?} vs {ws:?}",
        plan.start
    );
    assert!(plan.end.u < plan.start.u, "{plan:?}");
    common::push_and_report(&mut sim, &mut picker, plan);
    let x = sim.scene().object_pose(id).unwrap().translation.x;
    assert!(x < half, "still at x = {x}");
    common::next_grasp_succeeds(&mut sim, &mut picker);
}
