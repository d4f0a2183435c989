//! Soak test of the simulator: many seeded random actions on random heaps, checking after every
//! action that no state is NaN, no object moves faster than 10 m/s, and every object that left the
//! scene is accounted for (lifted or reported lost by the action that lost it).
//!
//! `cargo test -p dispick-sim --test soak` runs [`DEFAULT_ACTIONS`] actions; set
//! `DISPICK_SOAK_ACTIONS=10000` for the full figure recorded in docs/RELIABILITY.md.

use dispick_sim::{
    GraspCommand, ObjectId, PartShape, PileParams, PushCommand, SimConfig, SimError, Simulation,
};
use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeSet;

/// Actions of a plain `cargo test`.
const DEFAULT_ACTIONS: usize = 60;
/// Speed above which an object counts as exploding (also the scene's health limit).
const MAX_SPEED_M_S: f64 = 10.0;
/// A new heap is dropped after this many actions, or when fewer than two objects are left.
const ACTIONS_PER_HEAP: usize = 25;

fn actions_wanted() -> usize {
    std::env::var("DISPICK_SOAK_ACTIONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(DEFAULT_ACTIONS)
}

/// What the soak counted.
#[derive(Debug, Default)]
struct Tally {
    actions: usize,
    grasps: usize,
    pushes: usize,
    hostile: usize,
    refused: usize,
    unreachable: usize,
    lifted: usize,
    lost: usize,
    heaps: usize,
    max_speed: f64,
    /// Lost objects that were still rolling from an earlier action and far from this one.
    lost_rolling: usize,
    /// Round objects (balls, cans) at rest far from the action that rolled away during it.
    lost_round_at_rest: usize,
}

/// An object farther than this from the action's path (m) was not touched by it.
const UNTOUCHED_M: f64 = 0.3;
/// An object slower than this before the action (m/s) was at rest.
const AT_REST_M_S: f64 = 0.02;

/// True for an object with a round part (ball, cylinder, capsule): it can roll on the table.
fn can_roll(sim: &Simulation, id: ObjectId) -> bool {
    sim.scene()
        .objects()
        .iter()
        .find(|o| o.id == id)
        .is_some_and(|o| {
            o.spec.parts.iter().any(|p| {
                matches!(
                    p.shape,
                    PartShape::Ball { .. } | PartShape::Cylinder { .. } | PartShape::Capsule { .. }
                )
            })
        })
}

/// Distance (m) from `p` to the segment `a`-`b` in the table plane.
fn dist_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)).sqrt()
}

/// Ids of the objects in the scene.
fn ids(sim: &Simulation) -> BTreeSet<ObjectId> {
    sim.scene().object_ids().into_iter().collect()
}

/// Checks the state between actions: finite poses, speeds under the limit, nothing lost.
fn check_state(sim: &Simulation, t: &mut Tally, when: &str) {
    let scene = sim.scene();
    for id in scene.object_ids() {
        let pose = scene.object_pose(id).expect("listed object has a pose");
        let v = pose.translation.vector;
        assert!(
            v.iter().all(|x| x.is_finite()) && pose.rotation.coords.iter().all(|x| x.is_finite()),
            "{when}: object {id} has a non-finite pose {pose:?}"
        );
        let (lin, ang) = scene.object_speed(id).expect("listed object has a speed");
        assert!(
            lin.is_finite() && ang.is_finite(),
            "{when}: object {id} speed {lin} {ang}"
        );
        assert!(
            lin <= MAX_SPEED_M_S,
            "{when}: object {id} moves at {lin} m/s"
        );
        t.max_speed = t.max_speed.max(lin);
        assert!(
            !scene.is_lost(id).expect("listed object"),
            "{when}: object {id} is lost but still in the scene (lost without being reported)"
        );
    }
}

/// A grasp aimed at a random object (centre of its bounding box top, random angle and opening).
fn grasp_at_object(sim: &Simulation, rng: &mut ChaCha8Rng) -> Option<GraspCommand> {
    let ids = sim.scene().object_ids();
    let id = ids[rng.gen_range(0..ids.len())];
    let (_, hi) = sim.scene().object_aabb(id).ok()?;
    let c = sim.scene().object_centre(id).ok()?;
    let target = Point3::new(
        c.x + rng.gen_range(-0.01..0.01),
        c.y + rng.gen_range(-0.01..0.01),
        hi.z,
    );
    Some(GraspCommand {
        point_camera_m: sim.camera().world_to_camera(&target),
        angle_rad: rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI),
        opening_m: rng.gen_range(0.01..0.12),
        grasp_depth_m: None,
    })
}

/// A push through a random object toward a random direction.
fn push_through_object(sim: &Simulation, rng: &mut ChaCha8Rng) -> Option<PushCommand> {
    let ids = sim.scene().object_ids();
    let id = ids[rng.gen_range(0..ids.len())];
    let c = sim.scene().object_centre(id).ok()?;
    let dir = rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI);
    let len = rng.gen_range(0.05..0.2);
    let back = rng.gen_range(0.04..0.1);
    let s = Point3::new(c.x - back * dir.cos(), c.y - back * dir.sin(), 0.0);
    let e = Point3::new(s.x + len * dir.cos(), s.y + len * dir.sin(), 0.0);
    Some(PushCommand {
        start_camera_m: sim.camera().world_to_camera(&s),
        end_camera_m: sim.camera().world_to_camera(&e),
        push_height_m: rng.gen_range(0.005..0.04),
    })
}

/// Commands a careless planner could send: points off the table, far above or below it, zero or
/// huge openings, long pushes. The simulator must refuse them (`InvalidAction`) or execute them
/// without blowing up.
fn hostile(sim: &Simulation, rng: &mut ChaCha8Rng) -> Result<(), GraspCommand> {
    let far = |rng: &mut ChaCha8Rng| -> f64 {
        match rng.gen_range(0..3) {
            0 => rng.gen_range(-0.3..0.3),
            1 => rng.gen_range(-2.0..2.0),
            _ => rng.gen_range(-0.02..0.02),
        }
    };
    let p = Point3::new(far(rng), far(rng), rng.gen_range(-0.1..0.6));
    Err(GraspCommand {
        point_camera_m: sim.camera().world_to_camera(&p),
        angle_rad: rng.gen_range(-10.0..10.0),
        opening_m: if rng.gen_bool(0.3) {
            0.0
        } else {
            rng.gen_range(0.0..1.0)
        },
        grasp_depth_m: rng.gen_bool(0.2).then(|| rng.gen_range(-0.1..0.2)),
    })
}

/// Runs `n` actions from `seed` and returns the tally; panics on the first violation.
fn soak(n: usize, seed: u64) -> Tally {
    let config = SimConfig {
        pile: PileParams {
            count_min: 4,
            count_max: 12,
            ..PileParams::default()
        },
        ..SimConfig::default()
    };
    assert!(
        config.scene.physics.max_speed_m_s <= MAX_SPEED_M_S,
        "the scene's health check must trip at or below the soak's speed limit"
    );
    let mut sim = Simulation::new(config).expect("default simulation");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut t = Tally::default();
    let mut on_heap = usize::MAX;
    let mut heap = 0u64;
    while t.actions < n {
        if on_heap >= ACTIONS_PER_HEAP || sim.objects_left() < 2 {
            let report = sim
                .new_heap(seed, heap)
                .unwrap_or_else(|e| panic!("heap {heap}: {e}"));
            assert!(
                !report.placed.is_empty(),
                "heap {heap} placed nothing: {report:?}"
            );
            heap += 1;
            t.heaps += 1;
            on_heap = 0;
            check_state(&sim, &mut t, &format!("heap {heap} after dropping"));
        }
        let before = ids(&sim);
        // Where each object was and how fast it moved before the action.
        let state: std::collections::BTreeMap<ObjectId, ([f64; 2], f64, f64, bool)> = before
            .iter()
            .map(|&id| {
                let c = sim.scene().object_centre(id).expect("listed object");
                let (lin, _) = sim.scene().object_speed(id).expect("listed object");
                (id, ([c.x, c.y], lin, c.z, can_roll(&sim, id)))
            })
            .collect();
        let world_xy = |p: &Point3<f64>| {
            let w = sim.camera().camera_to_world(p);
            [w.x, w.y]
        };
        let kind = rng.gen_range(0..10);
        let when = format!(
            "action {} (heap {}, #{on_heap}, {})",
            t.actions,
            heap - 1,
            match kind {
                0..6 => "grasp",
                6..9 => "push",
                _ => "hostile grasp",
            }
        );
        let path: ([f64; 2], [f64; 2]);
        let (gone_lifted, gone_lost): (Vec<ObjectId>, Vec<ObjectId>) = if kind < 6 {
            t.grasps += 1;
            let Some(cmd) = grasp_at_object(&sim, &mut rng) else {
                continue;
            };
            let p = world_xy(&cmd.point_camera_m);
            path = (p, p);
            let out = sim
                .grasp_command(&cmd)
                .unwrap_or_else(|e| panic!("{when}: grasp {cmd:?}: {e}"));
            assert!(out.sim_seconds.is_finite() && out.robot_seconds.is_finite());
            assert_eq!(out.success, !out.lifted.is_empty(), "{when}");
            (out.lifted, out.lost)
        } else if kind < 9 {
            t.pushes += 1;
            let Some(cmd) = push_through_object(&sim, &mut rng) else {
                continue;
            };
            path = (world_xy(&cmd.start_camera_m), world_xy(&cmd.end_camera_m));
            let out = sim
                .push_command(&cmd)
                .unwrap_or_else(|e| panic!("{when}: push {cmd:?}: {e}"));
            assert!(
                out.displacements.iter().all(|(_, d)| d.is_finite()),
                "{when}: {out:?}"
            );
            (Vec::new(), out.lost)
        } else {
            t.hostile += 1;
            let cmd = hostile(&sim, &mut rng).unwrap_err();
            let p = world_xy(&cmd.point_camera_m);
            path = (p, p);
            match sim.grasp_command(&cmd) {
                Ok(out) => (out.lifted, out.lost),
                Err(SimError::InvalidAction(_)) => {
                    t.refused += 1;
                    (Vec::new(), Vec::new())
                }
                // Out of the arm's reach: the time model refuses it (after the physics ran).
                Err(SimError::Robot(_)) => {
                    t.unreachable += 1;
                    (Vec::new(), Vec::new())
                }
                Err(e) => panic!("{when}: hostile grasp {cmd:?}: {e}"),
            }
        };
        let after = ids(&sim);
        let gone: BTreeSet<ObjectId> = before.difference(&after).copied().collect();
        let reported: BTreeSet<ObjectId> = gone_lifted.iter().chain(&gone_lost).copied().collect();
        assert_eq!(
            reported.len(),
            gone_lifted.len() + gone_lost.len(),
            "{when}: an object is reported both lifted and lost"
        );
        assert_eq!(
            gone, reported,
            "{when}: objects that left the scene are not the lifted + lost ones"
        );
        assert!(after.is_subset(&before), "{when}: an object appeared");
        // A lost object was touched by the action (near its path) or was still moving from an
        // earlier one (a ball rolling away); an object at rest far from the action must stay.
        for id in &gone_lost {
            let (c, speed, z, round) = state[id];
            if dist_to_segment(c, path.0, path.1) > UNTOUCHED_M {
                if speed > AT_REST_M_S {
                    t.lost_rolling += 1;
                } else {
                    // A ball or a can lying on its side at rest can be set rolling by a distant
                    // contact (the simulator has no rolling resistance): counted, reported in
                    // docs/RELIABILITY.md. Anything else lost at rest far away has no reason.
                    assert!(
                        round,
                        "{when}: object {id} at rest at ({:.3}, {:.3}, {:.3}), {:.3} m from the \
                         action, was lost",
                        c[0],
                        c[1],
                        z,
                        dist_to_segment(c, path.0, path.1)
                    );
                    t.lost_round_at_rest += 1;
                }
            }
        }
        // Left alone, objects at rest stay on the table; one still rolling from the action may
        // roll off (it is then removed as the next action would).
        let speeds: std::collections::BTreeMap<ObjectId, f64> = after
            .iter()
            .map(|&id| (id, sim.scene().object_speed(id).expect("listed object").0))
            .collect();
        sim.scene_mut()
            .step_n(10)
            .unwrap_or_else(|e| panic!("{when}: idle steps: {e}"));
        assert_eq!(ids(&sim), after, "{when}: idle steps removed an object");
        for id in sim.scene().lost_objects() {
            assert!(
                speeds[&id] > AT_REST_M_S,
                "{when}: object {id} at rest ({:.4} m/s) was lost while nothing acted",
                speeds[&id]
            );
            t.lost_rolling += 1;
        }
        sim.scene_mut().remove_lost();
        check_state(&sim, &mut t, &format!("{when}, idle"));
        t.lifted += gone_lifted.len();
        t.lost += gone_lost.len();
        t.actions += 1;
        on_heap += 1;
    }
    t
}

#[test]
fn random_actions_keep_the_simulation_sane() {
    let n = actions_wanted();
    let t0 = std::time::Instant::now();
    let t = soak(n, 20261216);
    println!(
        "soak: {} actions ({} grasps, {} pushes, {} hostile of which {} refused and {} unreachable) on {} heaps, \
         {} lifted, {} lost by actions (all reported), {} rolled away still moving from an earlier \
         action, {} round objects at rest set rolling from afar, max object speed between \
         actions {:.3} m/s, {:.1} s",
        t.actions,
        t.grasps,
        t.pushes,
        t.hostile,
        t.refused,
        t.unreachable,
        t.heaps,
        t.lifted,
        t.lost,
        t.lost_rolling,
        t.lost_round_at_rest,
        t.max_speed,
        t0.elapsed().as_secs_f64()
    );
    assert_eq!(t.actions, n);
    assert!(t.lifted > 0, "no grasp ever lifted anything: {t:?}");
}

/// Found by the soak (action 3891 of the 10^4 run): a grasp the robot cannot reach used to run
/// its physics first and fail on the time model after, so an object it lifted left the scene with
/// the error. It is now refused before anything moves.
#[test]
fn an_unreachable_grasp_is_refused_before_anything_moves() {
    let config = SimConfig {
        pile: PileParams::with_count(3),
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(config).expect("default simulation");
    sim.new_heap(5, 0).expect("heap");
    let id = sim.scene().object_ids()[0];
    let c = sim.scene().object_centre(id).unwrap();
    for z in [0.5, 1.0, 1.5, 2.0, 3.0, 5.0] {
        let before = ids(&sim);
        let t0 = sim.scene().time_s();
        let cmd = GraspCommand {
            point_camera_m: sim.camera().world_to_camera(&Point3::new(c.x, c.y, z)),
            angle_rad: 0.3,
            opening_m: 0.08,
            grasp_depth_m: None,
        };
        match sim.grasp_command(&cmd) {
            Err(SimError::Robot(_)) => {
                assert_eq!(
                    sim.scene().time_s(),
                    t0,
                    "the physics ran before the refusal"
                );
                assert_eq!(ids(&sim), before);
                return;
            }
            Ok(out) => assert!(out.lifted.is_empty(), "lifted from {z} m up: {out:?}"),
            Err(e) => panic!("grasp from {z} m: {e}"),
        }
    }
    panic!("no grasp height up to 5 m is out of the arm's reach");
}
