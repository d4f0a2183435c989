//! The Picker's branches driven by test doubles, and end-to-end decisions on the shared frames.

use dispick::core::*;
use dispick::{Picker, PolicyParams, Reason, Variant};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A clutter model returning a constant map with one square hot spot.
struct ConstClutter {
    base: f32,
    hot: Option<(u32, u32, u32, f32)>,
}

impl ClutterModel for ConstClutter {
    fn clutter_map(&self, rgb: &RgbImage) -> Result<ClutterMap> {
        let (w, h) = rgb.dimensions();
        let mut d = vec![self.base; (w * h) as usize];
        if let Some((u0, v0, s, val)) = self.hot {
            for v in v0..(v0 + s).min(h) {
                for u in u0..(u0 + s).min(w) {
                    d[(v * w + u) as usize] = val;
                }
            }
        }
        ClutterMap::new(w, h, d)
    }
}

/// A grasp planner returning fixed candidates.
struct Fixed(Vec<Pixel>);

impl GraspPlanner for Fixed {
    fn plan(&self, frame: &RgbdFrame, _: &PlanContext) -> Result<Vec<GraspCandidate>> {
        Ok(self
            .0
            .iter()
            .enumerate()
            .map(|(i, &c)| {
                let mut g = GraspCandidate::new(frame.intrinsics(), c, 0.0, 0.05, 0.02, 0.55)
                    .unwrap()
                    .with_score(170.0 - i as f64);
                (g.opening_px, g.width_px) = (10.0, 4.0);
                (g.gdi, g.gdi_plus, g.cluster) = (90.0, 80.0, i);
                g
            })
            .collect())
    }
}

/// Candidates at fixed pixels whose plates would close on a second object over the given share.
struct Shared(Vec<(Pixel, f64)>);

impl GraspPlanner for Shared {
    fn plan(&self, frame: &RgbdFrame, ctx: &PlanContext) -> Result<Vec<GraspCandidate>> {
        let at: Vec<Pixel> = self.0.iter().map(|c| c.0).collect();
        let mut out = Fixed(at).plan(frame, ctx)?;
        for (c, &(_, share)) in out.iter_mut().zip(&self.0) {
            c.second_object_share = Some(share);
        }
        Ok(out)
    }
}

/// An estimator counting its calls.
struct CountingK(Arc<AtomicUsize>);

impl ObjectCountEstimator for CountingK {
    fn estimate(&self, _: &SceneObservation) -> usize {
        self.0.fetch_add(1, Ordering::SeqCst);
        4
    }
}

fn scene(with_object: bool) -> RgbdFrame {
    boxes(if with_object {
        &[(20, 20, 60, 50)]
    } else {
        &[]
    })
}

fn picker(clutter: ConstClutter, cands: Vec<Pixel>, p: PolicyParams) -> Picker {
    Picker::builder()
        .clutter_model(clutter)
        .grasp_planner(Fixed(cands))
        .estimator(CountingK(Arc::new(AtomicUsize::new(0))))
        .policy(p)
        .build()
        .unwrap()
}

fn cands() -> Vec<Pixel> {
    vec![
        Pixel::new(30.0, 30.0),
        Pixel::new(50.0, 40.0),
        Pixel::new(25.0, 45.0),
        Pixel::new(55.0, 22.0),
    ]
}

#[test]
fn sparse_scene_grasps_the_best() {
    let p = PolicyParams {
        t_global: 3.0,
        t_local: 3.0,
        ..Default::default()
    };
    let mut pk = picker(
        ConstClutter {
            base: 2.0,
            hot: None,
        },
        cands(),
        p,
    );
    let (d, t) = pk.decide_traced(&scene(true)).unwrap();
    assert_eq!(t.reason, Reason::SparseScene);
    match d {
        Decision::Grasp(g) => assert_eq!(g.center, Pixel::new(30.0, 30.0)),
        other => panic!("{other:?}"),
    }
    assert_eq!(t.local_clutter.len(), 3);
}

#[test]
fn cluttered_scene_grasps_the_locally_clear_candidate() {
    // Global 4 > 3; everything locally 4 except a clear patch around candidate 2 (25, 45).
    let p = PolicyParams {
        t_global: 3.0,
        t_local: 3.0,
        ..Default::default()
    };
    let clutter = ConstClutter {
        base: 4.0,
        hot: Some((15, 35, 20, 1.0)),
    };
    let mut pk = picker(clutter, cands(), p);
    let (d, t) = pk.decide_traced(&scene(true)).unwrap();
    assert_eq!(t.reason, Reason::LocallyClear);
    assert_eq!(t.chosen, Some(2));
    assert!(t.local_clutter[2] < 3.0 && t.local_clutter[0] >= 3.0);
    assert!(matches!(d, Decision::Grasp(g) if g.center == Pixel::new(25.0, 45.0)));
}

#[test]
fn all_cluttered_pushes_from_the_top_candidate() {
    let p = PolicyParams {
        t_global: 3.0,
        t_local: 3.0,
        ..Default::default()
    };
    let mut pk = picker(
        ConstClutter {
            base: 4.0,
            hot: None,
        },
        cands(),
        p,
    );
    let (d, t) = pk.decide_traced(&scene(true)).unwrap();
    assert_eq!(t.reason, Reason::AllCluttered);
    match d {
        Decision::Push(plan) => {
            assert_eq!(plan.from, Pixel::new(30.0, 30.0));
            assert!(t.timing.push_ms > 0.0);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn three_failures_force_a_push_and_a_push_resets_the_count() {
    let p = PolicyParams {
        t_global: 3.0,
        ..Default::default()
    };
    let mut pk = picker(
        ConstClutter {
            base: 1.0,
            hot: None,
        },
        cands(),
        p,
    );
    let f = scene(true);
    for _ in 0..3 {
        assert!(matches!(pk.decide(&f).unwrap(), Decision::Grasp(_)));
        pk.report(&Outcome::GraspFailed);
    }
    let (d, t) = pk.decide_traced(&f).unwrap();
    assert_eq!(t.reason, Reason::RepeatedFailures);
    assert!(matches!(d, Decision::Push(_)));
    pk.report(&Outcome::Pushed { moved: true });
    assert_eq!(pk.consecutive_failures(), 0);
    assert!(matches!(pk.decide(&f).unwrap(), Decision::Grasp(_)));
}

#[test]
fn no_candidate_pushes_and_empty_scene_is_done() {
    let mut pk = picker(
        ConstClutter {
            base: 1.0,
            hot: None,
        },
        vec![],
        PolicyParams::default(),
    );
    let (d, t) = pk.decide_traced(&scene(true)).unwrap();
    assert_eq!(t.reason, Reason::NoCandidate);
    match d {
        Decision::Push(plan) => {
            // From an object pixel.
            let (u, v) = plan.from.to_index(120, 90).unwrap();
            assert!((20..60).contains(&u) && (20..50).contains(&v));
        }
        other => panic!("{other:?}"),
    }
    let (d, t) = pk.decide_traced(&scene(false)).unwrap();
    assert_eq!(t.reason, Reason::Empty);
    assert!(matches!(d, Decision::Done));
    let mut g = picker(
        ConstClutter {
            base: 1.0,
            hot: None,
        },
        vec![],
        PolicyParams::grasp_only(),
    );
    assert!(matches!(g.decide(&scene(true)).unwrap(), Decision::Done));
}

#[test]
fn grasp_only_never_pushes() {
    let mut pk = picker(
        ConstClutter {
            base: 9.0,
            hot: None,
        },
        cands(),
        PolicyParams::grasp_only(),
    );
    for _ in 0..5 {
        assert!(matches!(
            pk.decide(&scene(true)).unwrap(),
            Decision::Grasp(_)
        ));
        pk.report(&Outcome::GraspFailed);
    }
}

#[test]
fn invalid_policy_parameters_are_errors() {
    let r = Picker::builder()
        .policy(PolicyParams {
            top_n: 0,
            ..Default::default()
        })
        .build();
    assert!(r.is_err());
}

#[test]
fn same_seed_same_decision() {
    let f = scene(true);
    let a = Picker::variant(Variant::DisperseGrasp, 11)
        .unwrap()
        .decide_traced(&f)
        .unwrap()
        .1;
    let b = Picker::variant(Variant::DisperseGrasp, 11)
        .unwrap()
        .decide_traced(&f)
        .unwrap()
        .1;
    assert_eq!(a.candidates, b.candidates);
    assert_eq!(a.seed, b.seed);
}

#[test]
fn every_variant_decides_on_every_shared_frame() {
    let root = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/data/rgbd"
    ));
    let Ok(rd) = std::fs::read_dir(&root) else {
        eprintln!("skipping: ../shared/data/rgbd absent");
        return;
    };
    let mut dirs: Vec<PathBuf> = rd
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("camera.json").exists())
        .collect();
    dirs.sort();
    assert!(dirs.len() >= 11);
    for (checked, dir) in dirs.into_iter().enumerate() {
        let f = RgbdFrame::load_dir(&dir).unwrap();
        // Every variant on the first two frames, the paper's method on all of them (debug builds
        // are slow and the variants share all code but parameters).
        let variants: &[Variant] = if checked < 2 {
            &Variant::ALL
        } else {
            &[Variant::DisperseGrasp]
        };
        for &v in variants {
            let mut pk = Picker::variant(v, 0).unwrap();
            let (d, t) = pk
                .decide_traced(&f)
                .unwrap_or_else(|e| panic!("{} {v}: {e}", dir.display()));
            assert!(t.global_clutter.unwrap().is_finite());
            if v == Variant::DisperseGrasp {
                eprintln!(
                    "{}: {} ({:?}, {} candidates, {:.1} ms)",
                    dir.display(),
                    d.kind(),
                    t.reason,
                    t.candidates.len(),
                    t.timing.total_ms
                );
            }
        }
    }
}

/// A push planner that can never plan (no free space anywhere).
struct NoPush;

impl dispick::core::PushPlanner for NoPush {
    fn plan(&self, _: &RgbdFrame, _: Pixel) -> Result<dispick::core::PushPlan> {
        Err(dispick::core::Error::EmptyScene("no free space".into()))
    }
}

/// 120 x 90 px, 1 px = 5 mm: boxes 5 cm high at the given pixel rectangles.
fn boxes(rects: &[(u32, u32, u32, u32)]) -> RgbdFrame {
    let (w, h) = (120u32, 90u32);
    let k = CameraIntrinsics::new(120.0, 120.0, 59.5, 44.5, w, h).unwrap();
    let mut z = vec![0.6f32; (w * h) as usize];
    for &(u0, v0, u1, v1) in rects {
        for v in v0..v1 {
            for u in u0..u1 {
                z[(v * w + u) as usize] = 0.55;
            }
        }
    }
    RgbdFrame::new(
        RgbImage::new(w, h),
        DepthImage::from_metres(w, h, z).unwrap(),
        k,
    )
    .unwrap()
    .with_background(Background::Constant(0.6))
    .unwrap()
}

#[test]
fn no_candidate_pushes_an_object_with_room_behind_it_or_stops() {
    let no_candidates = || {
        picker(
            ConstClutter {
                base: 1.0,
                hot: None,
            },
            vec![],
            PolicyParams::default(),
        )
    };
    // The larger object leaves the image through its left edge: no room behind it for the
    // closed fingers. The push starts from the smaller one, which has room.
    let (d, t) = no_candidates()
        .decide_traced(&boxes(&[(0, 25, 20, 70), (60, 40, 70, 50)]))
        .unwrap();
    assert_eq!(t.reason, Reason::NoCandidate);
    match d {
        Decision::Push(plan) => {
            assert!(plan.safe);
            let (u, v) = plan.from.to_index(120, 90).unwrap();
            assert!(
                (60..70).contains(&u) && (40..50).contains(&v),
                "{:?}",
                plan.from
            );
        }
        other => panic!("{other:?}"),
    }
    // Only the object cut by the edge: nothing to grasp and no push that could move it, so
    // stop rather than push from on top of it again and again.
    let (d, t) = no_candidates()
        .decide_traced(&boxes(&[(0, 25, 20, 70)]))
        .unwrap();
    assert_eq!(t.reason, Reason::PushUnplannable);
    assert!(matches!(d, Decision::Done), "{d:?}");
}

#[test]
fn a_push_that_cannot_be_planned_grasps_instead() {
    let p = PolicyParams {
        t_global: 3.0,
        t_local: 3.0,
        ..Default::default()
    };
    let mut pk = Picker::builder()
        .clutter_model(ConstClutter {
            base: 4.0,
            hot: None,
        })
        .grasp_planner(Fixed(cands()))
        .estimator(CountingK(Arc::new(AtomicUsize::new(0))))
        .push_planner(NoPush)
        .policy(p)
        .build()
        .unwrap();
    let (d, t) = pk.decide_traced(&scene(true)).unwrap();
    assert_eq!(t.reason, Reason::PushUnplannable);
    assert!(matches!(d, Decision::Grasp(g) if g.center == Pixel::new(30.0, 30.0)));
}

#[test]
fn a_grasp_that_just_failed_is_not_repeated_on_the_unchanged_scene() {
    // The candidates' footprints are not all free: without `sparse_needs_clear` the sparse
    // scene grasps them (the repeat memory is what this test is about).
    let p = PolicyParams {
        t_global: 100.0,
        sparse_needs_clear: false,
        ..PolicyParams::improved()
    };
    let mut pk = picker(
        ConstClutter {
            base: 2.0,
            hot: None,
        },
        cands(),
        p,
    );
    let f = scene(true);
    let (d, _) = pk.decide_traced(&f).unwrap();
    assert!(matches!(&d, Decision::Grasp(g) if g.center == Pixel::new(30.0, 30.0)));
    pk.report(&Outcome::GraspFailed);
    // Same scene: the failed candidate goes to the end, the next one is grasped.
    let (d, t) = pk.decide_traced(&f).unwrap();
    assert_eq!(t.repeats_demoted, 1);
    assert!(
        matches!(&d, Decision::Grasp(g) if g.center == Pixel::new(50.0, 40.0)),
        "{d:?}"
    );
    // The paper's rule tries the same grasp again.
    let mut paper = picker(
        ConstClutter {
            base: 2.0,
            hot: None,
        },
        cands(),
        PolicyParams {
            t_global: 100.0,
            ..Default::default()
        },
    );
    paper.decide_traced(&f).unwrap();
    paper.report(&Outcome::GraspFailed);
    let (d, t) = paper.decide_traced(&f).unwrap();
    assert_eq!(t.repeats_demoted, 0);
    assert!(matches!(&d, Decision::Grasp(g) if g.center == Pixel::new(30.0, 30.0)));
}

/// Two grasps at one centre: across the u axis (ranked first) and across the v axis.
struct TwoAxes;

impl GraspPlanner for TwoAxes {
    fn plan(&self, frame: &RgbdFrame, _: &PlanContext) -> Result<Vec<GraspCandidate>> {
        [0.0, std::f64::consts::FRAC_PI_2]
            .iter()
            .enumerate()
            .map(|(i, &a)| {
                let g = GraspCandidate::new(
                    frame.intrinsics(),
                    Pixel::new(40.0, 35.0),
                    a,
                    0.05,
                    0.02,
                    0.55,
                )?;
                Ok(g.with_score(170.0 - i as f64))
            })
            .collect()
    }
}

#[test]
fn a_failed_grasp_across_one_axis_leaves_the_other_axis_to_try() {
    let with = |repeat_angle_deg| {
        Picker::builder()
            .clutter_model(ConstClutter {
                base: 2.0,
                hot: None,
            })
            .grasp_planner(TwoAxes)
            .estimator(CountingK(Arc::new(AtomicUsize::new(0))))
            .policy(PolicyParams {
                t_global: 100.0,
                sparse_needs_clear: false,
                repeat_angle_deg,
                ..PolicyParams::improved()
            })
            .build()
            .unwrap()
    };
    let f = scene(true);
    let mut pk = with(Some(30.0));
    let (d, _) = pk.decide_traced(&f).unwrap();
    assert!(
        matches!(&d, Decision::Grasp(g) if g.angle_rad == 0.0),
        "{d:?}"
    );
    pk.report(&Outcome::GraspFailed);
    let (d, t) = pk.decide_traced(&f).unwrap();
    assert_eq!(t.repeats_demoted, 1);
    assert!(
        matches!(&d, Decision::Grasp(g) if g.angle_rad == std::f64::consts::FRAC_PI_2),
        "{d:?}"
    );
    // The centre alone: both are repeats, and the rule pushes instead.
    let mut pk = with(None);
    pk.decide_traced(&f).unwrap();
    pk.report(&Outcome::GraspFailed);
    let (d, t) = pk.decide_traced(&f).unwrap();
    assert_eq!((t.repeats_demoted, t.reason), (2, Reason::RepeatsOnly));
    assert!(matches!(d, Decision::Push(_)), "{d:?}");
}

/// The paper's push planner, with room behind the object only at one origin.
struct RoomOnlyAt(Pixel);

impl dispick::core::PushPlanner for RoomOnlyAt {
    fn plan(&self, frame: &RgbdFrame, from: Pixel) -> Result<dispick::core::PushPlan> {
        let mut plan = dispick::push::FreestPointPush::default().plan(frame, from)?;
        plan.safe = from == self.0;
        Ok(plan)
    }
}

#[test]
fn a_push_without_room_behind_the_top_candidate_pushes_another_cluttered_one() {
    let p = PolicyParams {
        t_global: 3.0,
        t_local: 3.0,
        ..Default::default()
    };
    let decide = |room: Pixel| {
        let mut pk = Picker::builder()
            .clutter_model(ConstClutter {
                base: 4.0,
                hot: None,
            })
            .grasp_planner(Fixed(cands()))
            .estimator(CountingK(Arc::new(AtomicUsize::new(0))))
            .push_planner(RoomOnlyAt(room))
            .policy(p)
            .build()
            .unwrap();
        pk.decide_traced(&scene(true)).unwrap()
    };
    // Room behind the third of the top three: it is pushed, and the trace says so.
    let (d, t) = decide(cands()[2]);
    assert_eq!(t.reason, Reason::AllCluttered);
    assert_eq!(t.chosen, Some(2));
    assert!(
        matches!(&d, Decision::Push(q) if q.from == cands()[2] && q.safe),
        "{d:?}"
    );
    // The fourth is outside the top N = 3: the top candidate's push, without room, stays.
    let (d, t) = decide(cands()[3]);
    assert_eq!(t.chosen, Some(0));
    assert!(
        matches!(&d, Decision::Push(q) if q.from == cands()[0] && !q.safe),
        "{d:?}"
    );
}

#[test]
fn a_grasp_near_the_image_border_on_a_cut_object_becomes_a_pull_into_view() {
    // 1 px = 5 mm. A box running off the top border (rows 0..12) and one inside the image.
    let frame = boxes(&[(40, 0, 80, 12), (40, 50, 80, 70)]);
    let pull = PolicyParams {
        t_global: 3.0,
        t_local: 3.0,
        pull_border_cut: true,
        ..Default::default()
    };
    let make = |p: PolicyParams, at: Pixel| {
        Picker::builder()
            .clutter_model(ConstClutter {
                base: 2.0,
                hot: None,
            })
            .grasp_planner(Fixed(vec![at]))
            .estimator(CountingK(Arc::new(AtomicUsize::new(0))))
            .push_planner(dispick::push::SingulatingPush::default())
            .policy(p)
            .build()
            .unwrap()
    };
    // Centred 3 cm from the border on the cut box: pulled in from past the border.
    let mut pk = make(pull, Pixel::new(60.0, 6.0));
    let (d, t) = pk.decide_traced(&frame).unwrap();
    assert_eq!(t.reason, Reason::BorderCut);
    let Decision::Push(plan) = d else {
        panic!("{d:?}")
    };
    assert!(plan.start.v < 0.0 && plan.end.v > 6.0, "{plan:?}");
    assert!((plan.start.u - 59.5).abs() < 1.0, "{plan:?}");
    // A pull that moved nothing is not tried again: the grasp.
    dispick::core::Policy::report(&mut pk, &Outcome::Pushed { moved: false });
    let (d, t) = pk.decide_traced(&frame).unwrap();
    assert!(matches!(d, Decision::Grasp(_)), "{d:?} {:?}", t.reason);
    // Off (the paper's rule and the default), farther than 5 cm from the border, or on an
    // object the border does not cut: the grasp.
    let off = PolicyParams {
        pull_border_cut: false,
        ..pull
    };
    for (p, at) in [
        (off, Pixel::new(60.0, 6.0)),
        (
            PolicyParams {
                pull_border_within_m: 0.02,
                ..pull
            },
            Pixel::new(60.0, 6.0),
        ),
        (pull, Pixel::new(60.0, 60.0)),
    ] {
        let (d, t) = make(p, at).decide_traced(&frame).unwrap();
        assert!(
            matches!(d, Decision::Grasp(_)),
            "{at:?}: {d:?} {:?}",
            t.reason
        );
    }
    assert!(
        PolicyParams {
            pull_border_within_m: -1.0,
            ..pull
        }
        .validate()
        .is_err()
    );
}

#[test]
fn a_grasp_that_would_close_on_two_objects_pushes_them_apart_first() {
    // 1 px = 5 mm: two boxes side by side, the chosen grasp on the left one.
    let frame = boxes(&[(40, 40, 60, 60), (60, 44, 70, 56)]);
    let two = PolicyParams {
        t_global: 3.0,
        t_local: 3.0,
        push_two_objects: Some(0.05),
        ..Default::default()
    };
    let make = |p: PolicyParams, share: f64| {
        Picker::builder()
            .clutter_model(ConstClutter {
                base: 2.0,
                hot: None,
            })
            .grasp_planner(Shared(vec![(Pixel::new(50.0, 50.0), share)]))
            .estimator(CountingK(Arc::new(AtomicUsize::new(0))))
            .push_planner(dispick::push::SingulatingPush::default())
            .policy(p)
            .build()
            .unwrap()
    };
    let mut pk = make(two, 0.2);
    let (d, t) = pk.decide_traced(&frame).unwrap();
    assert_eq!(t.reason, Reason::TwoObjects);
    let Decision::Push(plan) = d else {
        panic!("{d:?}")
    };
    // From the chosen grasp's object.
    assert_eq!((plan.from.u, plan.from.v), (50.0, 50.0), "{plan:?}");
    // Once: right after that push, the grasp.
    dispick::core::Policy::report(&mut pk, &Outcome::Pushed { moved: true });
    let (d, t) = pk.decide_traced(&frame).unwrap();
    assert!(matches!(d, Decision::Grasp(_)), "{d:?} {:?}", t.reason);
    // A share at or below the threshold, the rule off (the paper's rule), or grasp-only: grasp.
    for (p, share) in [
        (two, 0.05),
        (
            PolicyParams {
                push_two_objects: None,
                ..two
            },
            0.9,
        ),
        (
            PolicyParams {
                disperse: false,
                ..two
            },
            0.9,
        ),
    ] {
        let (d, t) = make(p, share).decide_traced(&frame).unwrap();
        assert!(
            matches!(d, Decision::Grasp(_)),
            "{share}: {d:?} {:?}",
            t.reason
        );
    }
    for bad in [-0.1, 1.5, f64::NAN] {
        let p = PolicyParams {
            push_two_objects: Some(bad),
            ..two
        };
        assert!(p.validate().is_err(), "{bad}");
    }
}

/// Candidates at fixed pixels with the given GDI and second-object share (a negative share:
/// none measured, and the plates meet no steep sides).
struct Scored(Vec<(Pixel, f64, f64)>);

impl GraspPlanner for Scored {
    fn plan(&self, frame: &RgbdFrame, ctx: &PlanContext) -> Result<Vec<GraspCandidate>> {
        let at: Vec<Pixel> = self.0.iter().map(|c| c.0).collect();
        let mut out = Fixed(at).plan(frame, ctx)?;
        for (c, &(_, gdi, share)) in out.iter_mut().zip(&self.0) {
            (c.gdi, c.second_object_share, c.fits_sides) = match share {
                s if s < 0.0 => (gdi, None, Some(false)),
                s => (gdi, Some(s), Some(true)),
            };
        }
        Ok(out)
    }
}

/// 1 px = 5 mm: four boxes inside the image, 5 cm apart.
fn four_boxes() -> RgbdFrame {
    boxes(&[
        (20, 20, 35, 35),
        (45, 20, 60, 35),
        (20, 45, 35, 60),
        (45, 45, 60, 60),
    ])
}

#[test]
fn a_push_waits_while_a_grasp_further_down_needs_none() {
    // A sparse scene (global clutter 2 < 3).
    let frame = four_boxes();
    let p = PolicyParams {
        t_global: 3.0,
        t_local: 3.0,
        free_grasp_before_push: true,
        ..PolicyParams::improved()
    };
    let make = |p: PolicyParams, cands: Vec<(Pixel, f64, f64)>| {
        Picker::builder()
            .clutter_model(ConstClutter {
                base: 2.0,
                hot: None,
            })
            .grasp_planner(Scored(cands))
            .estimator(CountingK(Arc::new(AtomicUsize::new(0))))
            .push_planner(dispick::push::SingulatingPush::default())
            .policy(p)
            .build()
            .unwrap()
    };
    let at = [
        Pixel::new(27.0, 27.0),
        Pixel::new(52.0, 27.0),
        Pixel::new(27.0, 52.0),
        Pixel::new(52.0, 52.0),
    ];
    // The top three touch something; the fourth is free.
    let blocked_top = vec![
        (at[0], 90.0, 0.0),
        (at[1], 95.0, 0.0),
        (at[2], 80.0, 0.0),
        (at[3], 100.0, 0.0),
    ];
    let (d, t) = make(p, blocked_top.clone()).decide_traced(&frame).unwrap();
    assert_eq!(t.reason, Reason::FreeGraspFirst);
    assert_eq!(t.chosen, Some(3));
    assert!(
        matches!(&d, Decision::Grasp(c) if c.center == at[3]),
        "{d:?}"
    );
    // Off (the paper's rule looks at the top N only): the push.
    let off = PolicyParams {
        free_grasp_before_push: false,
        ..p
    };
    let (d, t) = make(off, blocked_top.clone())
        .decide_traced(&frame)
        .unwrap();
    assert_eq!(t.reason, Reason::SparseBlocked);
    assert!(matches!(d, Decision::Push(_)), "{d:?}");
    // A free candidate whose plates meet no steep sides (the planner ranked it behind those
    // that do) is no grasp to wait on.
    let mut loose = blocked_top.clone();
    loose[3].2 = -1.0;
    let (d, t) = make(p, loose).decide_traced(&frame).unwrap();
    assert_eq!(t.reason, Reason::SparseBlocked);
    assert!(matches!(d, Decision::Push(_)), "{d:?}");
    // A free candidate whose plates would close on two objects needs a push too: none waits.
    let mut two = blocked_top.clone();
    two[3].2 = 0.5;
    let (d, t) = make(p, two).decide_traced(&frame).unwrap();
    assert_eq!(t.reason, Reason::SparseBlocked);
    assert!(matches!(d, Decision::Push(_)), "{d:?}");
    // The chosen grasp would close on two objects: a free one-object grasp further down first.
    let mut first_two = blocked_top;
    first_two[0] = (at[0], 100.0, 0.5);
    let (d, t) = make(p, first_two.clone()).decide_traced(&frame).unwrap();
    assert_eq!(t.reason, Reason::FreeGraspFirst);
    assert!(
        matches!(&d, Decision::Grasp(c) if c.center == at[3]),
        "{d:?}"
    );
    let (_, t) = make(off, first_two).decide_traced(&frame).unwrap();
    assert_eq!(t.reason, Reason::TwoObjects);
    // Without `clear_gdi` there is no test of a free grasp: the option does nothing.
    let (_, t) = make(
        PolicyParams {
            clear_gdi: None,
            ..p
        },
        vec![(at[0], 90.0, 0.5), (at[3], 100.0, 0.0)],
    )
    .decide_traced(&frame)
    .unwrap();
    assert_eq!(t.reason, Reason::TwoObjects);
}

/// Pick seconds growing with the candidate's image column, counting the calls.
struct ByColumn(Arc<AtomicUsize>);

impl dispick::PickTimer for ByColumn {
    fn pick_seconds(&self, c: &GraspCandidate, _: &CameraIntrinsics) -> Option<f64> {
        self.0.fetch_add(1, Ordering::SeqCst);
        (c.center.u < 70.0).then_some(8.0 + 0.02 * c.center.u)
    }
}

#[test]
fn a_quick_margin_grasps_the_free_candidate_the_robot_reaches_sooner() {
    let frame = four_boxes();
    let calls = Arc::new(AtomicUsize::new(0));
    let ranked = vec![
        (Pixel::new(52.0, 27.0), 100.0, 0.0),
        (Pixel::new(52.0, 52.0), 100.0, 0.0),
        (Pixel::new(27.0, 52.0), 99.5, 0.0),
        (Pixel::new(27.0, 27.0), 100.0, 0.0),
    ];
    let make_with = |p: PolicyParams, timed: bool, cands: Vec<(Pixel, f64, f64)>| {
        let b = Picker::builder()
            .clutter_model(ConstClutter {
                base: 2.0,
                hot: None,
            })
            .grasp_planner(Scored(cands))
            .policy(p);
        let b = if timed {
            b.pick_timer(ByColumn(calls.clone()))
        } else {
            b
        };
        b.build().unwrap()
    };
    let make = |p: PolicyParams, timed: bool| make_with(p, timed, ranked.clone());
    // Column 52 → 9.04 s, column 27 → 8.54 s: the third candidate (free, 0.5 s sooner), not
    // the fourth (outside the top three).
    let quick = PolicyParams {
        clear_gdi: Some(99.0),
        quick_margin_s: Some(0.3),
        ..PolicyParams::grasp_only()
    };
    let (d, t) = make(quick, true).decide_traced(&frame).unwrap();
    assert_eq!((t.reason, t.chosen), (Reason::GraspOnly, Some(2)));
    assert!(
        matches!(&d, Decision::Grasp(c) if c.center == Pixel::new(27.0, 52.0)),
        "{d:?}"
    );
    assert_eq!(calls.load(Ordering::SeqCst), 3);
    // A quicker candidate on an object the image border cuts is never taken: a box running
    // off the left border (columns 0..12), the third candidate on it.
    let cut = boxes(&[(0, 20, 12, 35), (45, 20, 60, 35), (45, 45, 60, 60)]);
    let on_cut = vec![ranked[0], ranked[1], (Pixel::new(6.0, 27.0), 100.0, 0.0)];
    let (_, t) = make_with(quick, true, on_cut).decide_traced(&cut).unwrap();
    assert_eq!(t.chosen, Some(0));
    // No timer: a warning, and the rule's choice.
    let (_, t) = make(quick, false).decide_traced(&frame).unwrap();
    assert_eq!(t.chosen, Some(0));
    assert!(
        t.warnings.iter().any(|w| w.code == "no_pick_timer"),
        "{:?}",
        t.warnings
    );
    // A margin above the gain, or the option off: the best-ranked candidate, and the timer is
    // not asked without the option.
    let wide = PolicyParams {
        quick_margin_s: Some(0.6),
        ..quick
    };
    for (p, timed) in [
        (wide, true),
        (
            PolicyParams {
                quick_margin_s: None,
                ..quick
            },
            true,
        ),
    ] {
        let before = calls.load(Ordering::SeqCst);
        let (_, t) = make(p, timed).decide_traced(&frame).unwrap();
        assert_eq!(t.chosen, Some(0), "{p:?}");
        if p.quick_margin_s.is_none() {
            assert_eq!(calls.load(Ordering::SeqCst), before);
        }
    }
}
