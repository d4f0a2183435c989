//! The episode loop and the runner with a policy that is not a `Picker`, and with a `Picker`.

use dispick::core::*;
use dispick::{Picker, Variant};
use dispick_eval::{Config, EvalError, HeapLabels, HeapSetup, Shard, TrialRecord, run_heap};

/// Grasps straight down at the image centre; stops after `grasps` grasps.
struct Centre {
    grasps: usize,
    reports: Vec<Outcome>,
}

impl Policy for Centre {
    fn decide(&mut self, frame: &RgbdFrame) -> Result<Decision> {
        if self.reports.len() >= self.grasps {
            return Ok(Decision::Done);
        }
        let k = frame.intrinsics();
        let (u, v) = (frame.width() as f64 / 2.0, frame.height() as f64 / 2.0);
        let z = 0.9;
        let mut g = GraspCandidate::new(k, Pixel::new(u, v), 0.0, 0.08, 0.02, z)?.with_score(1.0);
        (g.gdi, g.gdi_plus) = (50.0, 50.0);
        Ok(Decision::Grasp(g))
    }

    fn report(&mut self, outcome: &Outcome) {
        self.reports.push(*outcome);
    }
}

fn setup() -> HeapSetup {
    HeapSetup {
        objects: Some((3, 3)),
        resolution: (160, 120),
        ..HeapSetup::default()
    }
}

fn labels(heap: u64) -> HeapLabels {
    HeapLabels {
        experiment: "test".into(),
        config: "centre".into(),
        base_seed: 3,
        heap,
    }
}

/// The records without the wall-clock planning time.
fn timeless(mut r: Vec<TrialRecord>) -> Vec<TrialRecord> {
    for x in &mut r {
        x.planning_ms = 0.0;
    }
    r
}

#[test]
fn any_policy_runs_on_the_heap_and_hears_every_outcome() {
    let mut p = Centre {
        grasps: 2,
        reports: Vec::new(),
    };
    let recs = run_heap(&mut p, &setup(), &labels(1), |_| {}).unwrap();
    // Two grasps, then done (or an earlier end when the heap emptied or failed twice... the
    // paper protocol allows 10 failures, so both grasps run).
    assert_eq!(recs.iter().filter(|r| r.is_grasp()).count(), 2, "{recs:?}");
    assert_eq!(p.reports.len(), 2);
    for (r, o) in recs.iter().filter(|r| r.is_grasp()).zip(&p.reports) {
        assert_eq!(
            r.success,
            matches!(o, Outcome::Grasped { .. }),
            "{r:?} {o:?}"
        );
        // A policy that is not a Picker has no trace: no clutter score, no reason.
        assert_eq!(r.global_clutter, None);
        assert_eq!(r.reason, "");
        assert_eq!(r.gdi, Some(50.0));
        assert!(r.cause.is_some());
        // Where the policy put the grasp: the image centre of the 160 x 120 frame, at 0°.
        assert_eq!(r.centre_px, Some([80.0, 60.0]));
        assert_eq!(r.angle_deg, Some(0.0));
        // The target's centre of mass against the grasp: logged exactly when there is a
        // target, and within the object's reach of the grasp centre.
        assert_eq!(r.com_offset_m.is_some(), r.target.is_some(), "{r:?}");
        assert_eq!(r.lifted_kinds.len(), r.lifted, "{r:?}");
        if let Some([across, along]) = r.com_offset_m {
            assert!((0.0..0.15).contains(&across) && along.abs() < 0.15, "{r:?}");
        }
    }
    assert_eq!(recs.last().unwrap().action, "done");
    assert!(recs.iter().all(|r| r.heap_actions == recs.len()));
    assert!(
        recs.iter()
            .all(|r| r.heap_seed == dispick_sim::heap_seed(3, 1) && r.heap_objects == 3)
    );
    // Same seed, same heap, same records.
    let mut q = Centre {
        grasps: 2,
        reports: Vec::new(),
    };
    let again = run_heap(&mut q, &setup(), &labels(1), |_| {}).unwrap();
    assert_eq!(timeless(recs), timeless(again));
}

#[test]
fn the_loop_builds_the_heap_simulation_new_heap_builds() {
    // The loop's heap is Simulation::new_heap's: same objects at the same places.
    let mut sim = dispick_sim::Simulation::new(dispick_sim::SimConfig {
        pile: dispick_sim::PileParams::with_count(3),
        camera: dispick_sim::Camera::default().scaled(160, 120).unwrap(),
        ..Default::default()
    })
    .unwrap();
    sim.new_heap(3, 1).unwrap();
    let kinds: Vec<String> = sim
        .scene()
        .objects()
        .iter()
        .map(|o| o.spec.name.clone())
        .collect();
    let mut p = Centre {
        grasps: 0,
        reports: Vec::new(),
    };
    let mut seen = Vec::new();
    run_heap(&mut p, &setup(), &labels(1), |s| {
        seen.push(s.frame.rgb().clone());
    })
    .unwrap();
    let frame = sim.observe().unwrap();
    assert_eq!(seen.len(), 1);
    assert_eq!(seen[0], *frame.rgb(), "heap objects {kinds:?}");
}

#[test]
fn a_picker_logs_its_trace() {
    let mut picker = Picker::variant(Variant::DisperseGrasp, 0).unwrap();
    let mut steps = 0;
    let recs = run_heap(&mut picker, &setup(), &labels(0), |s| {
        assert!(s.trace.is_some());
        steps += 1;
    })
    .unwrap();
    assert_eq!(steps, recs.len());
    let first = &recs[0];
    assert!(first.global_clutter.is_some(), "{first:?}");
    assert!(!first.reason.is_empty());
    assert!(first.area_fraction > 0.0);
}

#[test]
fn factories_errors_and_resumption() {
    let dir = std::env::temp_dir().join(format!("dispick-eval-runner-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let bad: Config<Centre> =
        Config::new("bad", |_| Err("no policy today".to_string()), setup(), 1, 0);
    let e = dispick_eval::run("t", &[bad], Shard::ALL, &dir, false, 1, |_, _, _| {}).unwrap_err();
    assert!(
        matches!(e, EvalError::Policy(ref m) if m == "no policy today"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);

    let make = || {
        Config::new(
            "centre",
            |_| {
                Ok(Centre {
                    grasps: 1,
                    reports: Vec::new(),
                })
            },
            setup(),
            2,
            5,
        )
        .per_heap()
    };
    let path = dispick_eval::run("t", &[make()], Shard::ALL, &dir, false, 2, |_, _, _| {}).unwrap();
    let heaps = dispick_eval::runner::merge_dirs(std::slice::from_ref(&dir)).unwrap();
    assert_eq!(heaps.len(), 2);
    let s = dispick_eval::summarise_configs("t", &[make()], &heaps, "test").unwrap();
    assert_eq!(s.configs[0].heaps, 2);
    assert_eq!(s.configs[0].metrics.attempts, 2);
    // A second run into the same folder needs --resume; resuming a finished run adds nothing.
    let again = dispick_eval::run("t", &[make()], Shard::ALL, &dir, false, 2, |_, _, _| {});
    assert!(matches!(again, Err(EvalError::Records(_))), "{again:?}");
    let load = || -> Vec<TrialRecord> {
        let heaps = dispick_eval::records::load_complete(&path).unwrap();
        timeless(heaps.into_values().flatten().collect())
    };
    let before = load();
    dispick_eval::run("t", &[make()], Shard::ALL, &dir, true, 2, |_, _, _| {}).unwrap();
    // The same records (the rewrite re-encodes the wall-clock planning times).
    assert_eq!(load(), before);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Singles heap `heap` at base seed 0 (the `singles` experiment's), cleared by `variant`.
fn singles_heap(variant: Variant, heap: u64) -> Vec<TrialRecord> {
    let setup = HeapSetup {
        protocol: dispick_eval::Protocol::Singles,
        ..HeapSetup::default()
    };
    let labels = HeapLabels {
        experiment: "singles".into(),
        config: variant.name().into(),
        base_seed: 0,
        heap,
    };
    let mut p = Picker::variant(variant, dispick_sim::heap_seed(0, heap)).unwrap();
    run_heap(&mut p, &setup, &labels, |_| {}).unwrap()
}

#[test]
fn a_lying_can_is_grasped_across_its_body_not_across_an_end_corner() {
    // Singles heap 0 is a master chef can lying on its side. With k fixed (Grasp-optim) it is
    // split into pieces, and a grasp across one end's corner opens 2.6 cm less than one across
    // the can: the narrow-side rule once ranked it first, and the plates closed on air
    // 6 cm from the can's centre of mass. Plates that meet faces squarely come first now.
    let r = singles_heap(Variant::GraspOptim, 0);
    let g = r.iter().find(|r| r.is_grasp()).expect("a grasp");
    assert_eq!(g.target.as_deref(), Some("master_chef_can"));
    let across = g.com_offset_m.expect("logged")[0].abs();
    assert!(g.success && across < 0.03, "{:?} {across}", g.cause);
}

#[test]
fn the_fig7_sweep_covers_its_grid_with_valid_planners() {
    use dispick_eval::protocols::{SWEEP_HCT_M, SWEEP_LCT_M, configs};
    let c = configs(
        dispick_eval::Experiment::GdiSweep,
        10,
        0,
        &HeapSetup::default(),
        None,
    );
    assert_eq!(c.len(), SWEEP_LCT_M.len() * SWEEP_HCT_M.len());
    let mut labels: Vec<&str> = c.iter().map(|x| x.label.as_str()).collect();
    labels.sort_unstable();
    labels.dedup();
    assert_eq!(labels.len(), c.len(), "labels repeat");
    // Every cell builds (LCT below half the 0.15 m opening, HCT non-negative), and the grid
    // reaches HCT 0 and the finger length, and LCT within 5 mm of half the opening.
    for x in &c {
        assert!((x.make)(1).is_ok(), "{}", x.label);
    }
    assert_eq!(SWEEP_HCT_M[0], 0.0);
    assert!(SWEEP_HCT_M.iter().any(|&h| h >= 0.05));
    assert!(SWEEP_LCT_M.iter().any(|&l| l > 0.07 && l < 0.075));
}
