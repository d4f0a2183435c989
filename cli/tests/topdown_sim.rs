//! Tilted cameras in the simulator: the same heaps seen by the top-down camera and by a camera
//! looking at the table at 50° from the vertical. On the tilted frames the picker plans on the
//! virtual top-down view along the table normal; its grasps, executed top-down in the world,
//! must land on objects and succeed most of the time. They do worse than the top-down
//! camera's: on the heaps `Simulation::new_heap(7, 0..6)` (the experiments' heap seeds since
//! the seed functions were unified) 12/18 succeed and 14/18 touch an object against 18/18; the
//! bounds below are what a view that works at all clears, a broken one (grasps off the objects)
//! does not.

use dispick::core::{Background, Decision, Isometry3, PlaneFitParams, Point3, Policy, Vector3};
use dispick::{Picker, Variant};
use dispick_sim::{Camera, SimConfig, Simulation};

/// The default camera moved to look at the table centre from `dist_m` away, `tilt_deg` from
/// the vertical (leaning back along −y).
fn tilted(tilt_deg: f64, dist_m: f64) -> Camera {
    let t = tilt_deg.to_radians();
    let eye = Point3::new(0.0, -dist_m * t.sin(), dist_m * t.cos());
    // z toward the table centre, y down the image (toward −world z), x = y × z.
    let pose = Isometry3::face_towards(&eye, &Point3::origin(), &-Vector3::z());
    Camera {
        pose,
        ..Camera::default()
    }
}

struct Tally {
    attempts: usize,
    success: usize,
    on_object: usize,
    views: usize,
}

/// Up to `per_heap` grasps on each of `heaps` heaps with `camera`.
fn run(camera: Camera, heaps: u64, per_heap: usize) -> Tally {
    let config = SimConfig {
        camera,
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(config).unwrap();
    let mut t = Tally {
        attempts: 0,
        success: 0,
        on_object: 0,
        views: 0,
    };
    for heap in 0..heaps {
        sim.new_heap(7, heap).unwrap();
        let mut picker = Picker::variant(Variant::GraspOptim, heap).unwrap();
        for _ in 0..per_heap {
            if sim.objects_left() == 0 {
                break;
            }
            // The plane background, as for a real frame (the simulator also offers the
            // rendered empty table, which a real cell does not have).
            let frame = sim
                .observe()
                .unwrap()
                .with_background(Background::Plane(PlaneFitParams::default()))
                .unwrap();
            let (decision, trace) = picker.decide_traced(&frame).unwrap();
            t.views += usize::from(trace.topdown.is_some());
            let Decision::Grasp(c) = decision else { break };
            t.attempts += 1;
            let out = sim.grasp(&c).unwrap();
            t.on_object += usize::from(!out.descent_contacts.is_empty() || out.success);
            t.success += usize::from(out.success);
            picker.report(&if out.success {
                dispick::core::Outcome::Grasped {
                    objects: out.lifted.len(),
                }
            } else {
                dispick::core::Outcome::GraspFailed
            });
        }
    }
    t
}

#[test]
fn tilted_camera_grasps_land_on_objects_and_mostly_succeed() {
    let (heaps, per_heap) = (6, 3);
    let top = run(Camera::default(), heaps, per_heap);
    let tilt = run(tilted(50.0, 0.75), heaps, per_heap);
    let rate = |t: &Tally| t.success as f64 / t.attempts.max(1) as f64;
    eprintln!(
        "top-down: {}/{} succeeded ({} touched an object); tilted 50°: {}/{} ({} touched), {} \
         decisions on a top-down view",
        top.success,
        top.attempts,
        top.on_object,
        tilt.success,
        tilt.attempts,
        tilt.on_object,
        tilt.views
    );
    assert_eq!(top.views, 0, "a top-down camera keeps camera-axis planning");
    assert!(tilt.attempts >= 10, "only {} tilted grasps", tilt.attempts);
    assert_eq!(
        tilt.views, tilt.attempts,
        "every tilted decision used the view"
    );
    assert!(
        tilt.on_object * 10 >= tilt.attempts * 7,
        "{}/{} tilted grasps touched an object",
        tilt.on_object,
        tilt.attempts
    );
    assert!(
        rate(&tilt) >= rate(&top) - 0.4 && rate(&tilt) >= 0.5,
        "tilted {:.2} vs top-down {:.2}",
        rate(&tilt),
        rate(&top)
    );
}
