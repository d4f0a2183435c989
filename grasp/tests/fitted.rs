//! The gripper-consistent (fitted) screen on synthetic height fields: the opening fits the
//! object, the finger footprints see neighbours the paper's GDI would miss, the palm rejects
//! rectangles under a tall neighbour, and missing depth is never a grasp centre.

use dispick_core::{
    Background, CameraIntrinsics, DepthImage, GraspCandidate, GraspPlanner, PlanContext, RgbImage,
    RgbdFrame,
};
use dispick_grasp::{AngleMode, BorderCut, FittedScreen, GdiParams, GdiPlanner, KPolicy, Screen};

const W: u32 = 320;
const H: u32 = 240;
const TABLE: f32 = 0.6;
// f = 300 px at 0.6 m: 500 px per metre on the table, 1 px = 2 mm.

/// The `W x H` frame of depth `z` (camera-z, row-major) over the table at `TABLE`.
fn height_field(z: Vec<f32>) -> RgbdFrame {
    let k = CameraIntrinsics::new(300.0, 300.0, 159.5, 119.5, W, H).unwrap();
    RgbdFrame::new(
        RgbImage::new(W, H),
        DepthImage::from_metres(W, H, z).unwrap(),
        k,
    )
    .unwrap()
    .with_background(Background::Constant(TABLE))
    .unwrap()
}

fn frame(boxes: &[(u32, u32, u32, u32, f32)], holes: &[(u32, u32, u32, u32)]) -> RgbdFrame {
    let mut z = vec![TABLE; (W * H) as usize];
    for &(u0, v0, u1, v1, height) in boxes {
        for v in v0..v1 {
            for u in u0..u1 {
                let d = &mut z[(v * W + u) as usize];
                *d = d.min(TABLE - height);
            }
        }
    }
    for &(u0, v0, u1, v1) in holes {
        for v in v0..v1 {
            for u in u0..u1 {
                z[(v * W + u) as usize] = f32::NAN;
            }
        }
    }
    height_field(z)
}

fn fitted() -> GdiPlanner {
    GdiPlanner::new(GdiParams {
        screen: Screen::Fitted(FittedScreen::default()),
        hct_m: 0.005,
        k_policy: KPolicy::Fixed(1),
        ..GdiParams::default()
    })
    .unwrap()
}

/// A planner with `screen`, k fixed at `k` and the six fixed closing angles.
fn six_angles(screen: FittedScreen, k: usize) -> GdiPlanner {
    GdiPlanner::new(GdiParams {
        screen: Screen::Fitted(screen),
        hct_m: 0.005,
        k_policy: KPolicy::Fixed(k),
        angle_mode: AngleMode::Fixed6,
        ..GdiParams::default()
    })
    .unwrap()
}

/// The default fitted screen without the rules that read segments (one segment, sites on
/// what k-means missed, nothing on top, long objects across, the narrow side first): tests of
/// other rules see them alone.
fn alone() -> FittedScreen {
    FittedScreen {
        max_other_segment: 0.0,
        ..one_segment()
    }
}

/// The default fitted screen with the one-segment rule but without the uncovered-segment
/// sites, the nothing-on-top rule, the long-axis rule and the narrow-side rule.
fn one_segment() -> FittedScreen {
    FittedScreen {
        uncovered_sites_m2: 0.0,
        max_on_top: 0.0,
        long_axis_late: 0.0,
        narrow_first_m: 0.0,
        ..FittedScreen::default()
    }
}

fn fitted_k3() -> GdiPlanner {
    GdiPlanner::new(GdiParams {
        screen: Screen::Fitted(one_segment()),
        k_policy: KPolicy::Fixed(3),
        ..*fitted().params()
    })
    .unwrap()
}

/// Whether the planner refuses the fitted screen `s` (a parameter out of range).
fn rejected(s: FittedScreen) -> bool {
    GdiPlanner::new(GdiParams {
        screen: Screen::Fitted(s),
        ..GdiParams::default()
    })
    .is_err()
}

fn plan(p: &GdiPlanner, f: &RgbdFrame) -> Vec<GraspCandidate> {
    p.plan(f, &PlanContext { k: 1, seed: 3 }).unwrap()
}

#[test]
fn the_opening_fits_the_object_and_the_centre_its_middle() {
    // A 4 cm wide (20 px), 16 cm long, 5 cm tall bar alone on the table.
    let f = frame(&[(150, 80, 170, 160, 0.05)], &[]);
    let c = plan(&fitted(), &f);
    let best = &c[0];
    // Across the bar: 0.04 m at the top surface (0.55 m: 1 px = 1.83 mm) plus 2 x 8 mm.
    assert!(
        (best.opening_m - 0.056).abs() < 0.006,
        "opening {} m",
        best.opening_m
    );
    assert!(
        best.opening_m < 0.15,
        "never the full opening on a small object"
    );
    assert_eq!(best.gdi, 100.0);
    // The closing axis is across the bar (along u) and the centre in the bar's middle.
    assert!(best.angle_rad.cos().abs() > 0.9, "angle {}", best.angle_rad);
    assert!((best.center.u - 159.5).abs() < 1.5, "{:?}", best.center);
    assert!((best.center.v - 119.5).abs() < 3.0, "{:?}", best.center);
}

#[test]
fn a_neighbour_inside_the_fingertip_depth_blocks_a_footprint() {
    // The bar of the first test with a 3.5 cm tall neighbour 6 px (12 mm) to its left: 1.5 cm
    // below the bar's top (the paper's GDI with HCT 1 cm calls it free) but above the fingertips,
    // which go 3 cm below the bar's top.
    let alone = frame(&[(150, 80, 170, 160, 0.05)], &[]);
    let crowded = frame(
        &[(150, 80, 170, 160, 0.05), (120, 80, 144, 160, 0.035)],
        &[],
    );
    let across = |c: &[GraspCandidate]| {
        c.iter()
            .find(|c| c.angle_rad.cos().abs() > 0.9)
            .map(|c| c.gdi)
    };
    assert_eq!(across(&plan(&fitted(), &alone)), Some(100.0));
    let g = across(&plan(&fitted(), &crowded));
    assert!(
        g.is_none_or(|g| g < 100.0),
        "GDI {g:?} with a neighbour under a finger"
    );
}

#[test]
fn a_tall_neighbour_under_the_palm_rejects_the_rectangle() {
    // A 2 cm cube with a 20 cm tall box 4 cm away along u: the palm (0.05 m above the
    // fingertips, spanning the full opening) would hit the box for a grasp closing along u.
    let f = frame(
        &[(155, 115, 165, 125, 0.02), (185, 60, 215, 180, 0.20)],
        &[],
    );
    let two = GdiPlanner::new(GdiParams {
        k_policy: KPolicy::Fixed(2),
        ..*fitted().params()
    })
    .unwrap();
    let c = two.plan(&f, &PlanContext { k: 2, seed: 3 }).unwrap();
    assert!(
        c.iter()
            .filter(|c| (c.center.u - 160.0).abs() < 8.0)
            .all(|c| c.angle_rad.cos().abs() < 0.9),
        "{c:?}"
    );
}

#[test]
fn missing_depth_is_never_a_grasp_centre_nor_free() {
    // The bar with a hole punched in its middle, and a hole where the left finger would go.
    let f = frame(&[(150, 80, 170, 160, 0.05)], &[(155, 115, 165, 125)]);
    for c in plan(&fitted(), &f) {
        let (u, v) = (c.center.u.round() as u32, c.center.v.round() as u32);
        assert!(f.depth().get(u, v).is_some(), "centre on a hole: {c:?}");
    }
    let f = frame(&[(150, 80, 170, 160, 0.05)], &[(138, 100, 148, 140)]);
    let c = plan(&fitted(), &f);
    // Either the footprint over the hole is not free, or the fitted opening encloses the
    // unknown pixels as if they were part of the object (a finger never goes down into them).
    let across = c.iter().find(|c| c.angle_rad.cos().abs() > 0.9);
    assert!(
        across.is_none_or(|c| c.gdi < 100.0 || c.opening_m > 0.07),
        "{across:?}"
    );
}

#[test]
fn bad_fitted_parameters_are_rejected() {
    for s in [
        FittedScreen {
            grasp_depth_m: f64::NAN,
            ..Default::default()
        },
        FittedScreen {
            clearance_m: -0.01,
            ..Default::default()
        },
        FittedScreen {
            max_palm_hit: 2.0,
            ..Default::default()
        },
    ] {
        assert!(rejected(s), "{s:?}");
    }
}

/// A fitted-screen planner with `screen` looking for two objects.
fn two_objects(screen: FittedScreen) -> GdiPlanner {
    GdiPlanner::new(GdiParams {
        screen: Screen::Fitted(screen),
        hct_m: 0.005,
        k_policy: KPolicy::Fixed(2),
        ..GdiParams::default()
    })
    .unwrap()
}

/// A gable ridge (45° faces, 5 cm tall, along v) left of centre and a flat 4 cm wide, 3 cm tall
/// bar right of it.
fn ridge_and_bar() -> RgbdFrame {
    let mut z = vec![TABLE; (W * H) as usize];
    let m_per_px = TABLE as f64 / 300.0;
    for v in 70..170u32 {
        for u in 0..W {
            let du = (u as f64 - 100.0).abs() * m_per_px;
            let h = (0.05 - du).max(0.0) as f32;
            let bar = if (200..220).contains(&u) { 0.03 } else { 0.0 };
            z[(v * W + u) as usize] = TABLE - h.max(bar);
        }
    }
    height_field(z)
}

#[test]
fn plates_on_a_wedge_rank_after_plates_on_steep_sides() {
    let f = ridge_and_bar();
    let planner = |min_wall_slope: f64| {
        two_objects(FittedScreen {
            min_wall_slope,
            ..alone()
        })
    };
    let on_ridge = |c: &GraspCandidate| c.center.u < 150.0;
    // Without the test the taller ridge wins (same scores, the shallower centre first) ...
    let off = planner(0.0)
        .plan(&f, &PlanContext { k: 2, seed: 3 })
        .unwrap();
    assert!(on_ridge(&off[0]), "{:?}", off[0].center);
    // ... with it the squeeze would push the wedge out: the bar comes first, the ridge's grasps
    // stay available after it.
    let on = planner(2.0)
        .plan(&f, &PlanContext { k: 2, seed: 3 })
        .unwrap();
    assert!(!on_ridge(&on[0]), "{:?}", on[0].center);
    assert!(
        on.iter().any(on_ridge),
        "the ridge's grasps are ranked last, not dropped"
    );
    let first_ridge = on.iter().position(on_ridge).unwrap();
    assert!(on[first_ridge..].iter().all(on_ridge));
}

#[test]
fn the_wall_slope_parameter_is_validated() {
    for bad in [-1.0, f64::NAN, 1e3] {
        let r = GdiPlanner::new(GdiParams {
            screen: Screen::Fitted(FittedScreen {
                min_wall_slope: bad,
                ..FittedScreen::default()
            }),
            ..GdiParams::default()
        });
        assert!(r.is_err(), "{bad} accepted");
    }
}

#[test]
fn a_dip_inside_the_opening_ranks_after_a_single_surface() {
    // Two 3 cm wide, 4 cm tall bars 3 cm apart with a 2 cm tall filler between them (two
    // objects side by side, one opening would close across both) left; one 1.5 cm tall bar right.
    let f = frame(
        &[
            (60, 80, 75, 160, 0.04),
            (75, 80, 91, 160, 0.02),
            (91, 80, 106, 160, 0.04),
            (200, 80, 220, 160, 0.015),
        ],
        &[],
    );
    let planner = |max_valley_m: f64| {
        two_objects(FittedScreen {
            max_valley_m,
            ..alone()
        })
    };
    let on_pair = |c: &GraspCandidate| c.center.u < 150.0;
    let off = planner(0.0)
        .plan(&f, &PlanContext { k: 2, seed: 3 })
        .unwrap();
    assert!(on_pair(&off[0]), "{:?}", off[0].center);
    let on = planner(0.005)
        .plan(&f, &PlanContext { k: 2, seed: 3 })
        .unwrap();
    assert!(!on_pair(&on[0]), "{:?}", on[0].center);
}

#[test]
fn a_gap_bridged_by_one_touching_spot_splits_the_run() {
    // Two 3 cm wide, 4 cm tall bars with a 4 mm table gap between them (narrower than a finger
    // footprint, so one opening encloses both) that touch over 4 mm at mid-length — inside the
    // plate width, so the highest-surface profile across the plates shows no dip — left; one
    // 1.5 cm tall bar right.
    let f = frame(
        &[
            (60, 80, 75, 160, 0.04),
            (77, 80, 92, 160, 0.04),
            (75, 119, 77, 121, 0.04),
            (200, 80, 220, 160, 0.015),
        ],
        &[],
    );
    let planner = |max_split_frac: f64| {
        two_objects(FittedScreen {
            max_split_frac,
            ..alone()
        })
    };
    let on_pair = |c: &GraspCandidate| c.center.u < 150.0;
    let off = planner(1.0)
        .plan(&f, &PlanContext { k: 2, seed: 3 })
        .unwrap();
    assert!(on_pair(&off[0]), "{:?}", off[0].center);
    assert!(
        off[0].opening_m > 0.06,
        "encloses both: {}",
        off[0].opening_m
    );
    let on = planner(0.5)
        .plan(&f, &PlanContext { k: 2, seed: 3 })
        .unwrap();
    assert!(!on_pair(&on[0]), "{:?}", on[0].center);
    assert!(on.iter().any(on_pair), "ranked last, not dropped");
    for bad in [-0.1, 1.5, f64::NAN] {
        assert!(rejected(FittedScreen {
            max_split_frac: bad,
            ..FittedScreen::default()
        }));
    }
}

/// An 11 cm square box (4 cm tall) with six 8 mm posts (3 cm tall) 7.3 cm from its centre at
/// 0°, 30°, ..., 150°: each of the six fixed closing angles has a plate on a post, the angles
/// in between (15°, 45°, ...) pass between them.
fn box_among_posts() -> RgbdFrame {
    let mut boxes = vec![(133, 93, 188, 148, 0.04)];
    for i in 0..6 {
        let th = (30.0 * i as f64).to_radians();
        let (u, v) = (160.5 + 36.5 * th.cos(), 120.5 + 36.5 * th.sin());
        let (u, v) = (u.round() as u32, v.round() as u32);
        boxes.push((u - 2, v - 2, u + 2, v + 2, 0.03));
    }
    frame(&boxes, &[])
}

#[test]
fn without_a_free_coarse_placement_a_finer_search_finds_one() {
    let f = box_among_posts();
    let planner = |refine_angles: usize| {
        six_angles(
            FittedScreen {
                refine_angles,
                ..FittedScreen::default()
            },
            1,
        )
    };
    let coarse = plan(&planner(0), &f);
    assert!(!coarse.is_empty());
    assert!(coarse.iter().all(|c| c.gdi < 100.0), "{:?}", coarse[0]);
    let fine = plan(&planner(12), &f);
    assert!(fine[0].gdi >= 100.0 - 1e-9, "{:?}", fine[0]);
    // Between two posts: 15° off a multiple of 30°.
    let a = fine[0].angle_rad.to_degrees().rem_euclid(30.0);
    assert!((a - 15.0).abs() < 1e-6, "{a}");
    assert!(rejected(FittedScreen {
        refine_angles: 10_000,
        ..FittedScreen::default()
    }));
}

/// A cylinder of radius `r` (m) lying on the table along v, its axis at u = 160, from v0 to v1.
fn lying_cylinder(r: f32, v0: u32, v1: u32) -> RgbdFrame {
    // 1 px = 2 mm on the table; the height field is good enough at that scale.
    let mut z = vec![TABLE; (W * H) as usize];
    for v in v0..v1 {
        for u in 0..W {
            let x = (u as f32 - 159.5) * 0.002;
            if x.abs() < r {
                let h = r + (r * r - x * x).sqrt();
                z[(v * W + u) as usize] = TABLE - h;
            }
        }
    }
    height_field(z)
}

#[test]
fn on_a_lying_can_the_fingers_go_down_to_its_steep_sides() {
    // A 10.2 cm can on its side: 3 cm below its top the sides are 24° off horizontal...
    let f = lying_cylinder(0.051, 60, 180);
    let across = |c: &[GraspCandidate]| {
        c.iter()
            .find(|c| c.angle_rad.cos().abs() > 0.95)
            .cloned()
            .expect("a grasp across the can")
    };
    let deep = across(&plan(&fitted(), &f));
    let d = deep
        .grasp_depth_m
        .expect("a deeper grasp carries its depth");
    // ... so the fingertips go deeper, within 5 mm of the finger length (0.05 m).
    assert!(d > 0.035 && d <= 0.0451, "grasp depth {d}");
    // The opening is the can's width at that depth (close to its diameter) plus clearances.
    assert!(
        deep.opening_m > 0.10 && deep.opening_m < 0.13,
        "{}",
        deep.opening_m
    );
    // Off: the default depth, and a narrower run.
    let flat = GdiPlanner::new(GdiParams {
        screen: Screen::Fitted(FittedScreen {
            deepen_below_slope: 0.0,
            ..FittedScreen::default()
        }),
        ..*fitted().params()
    })
    .unwrap();
    let shallow = plan(&flat, &f);
    if let Some(s) = shallow.iter().find(|c| c.angle_rad.cos().abs() > 0.95) {
        assert_eq!(s.grasp_depth_m, None);
        assert!(s.opening_m < deep.opening_m);
    }
    // A box with vertical sides keeps the default depth.
    let bar = frame(&[(150, 80, 170, 160, 0.05)], &[]);
    let b = &plan(&fitted(), &bar)[0];
    assert_eq!(b.grasp_depth_m, None);
}

#[test]
fn deepening_does_not_take_in_a_touching_neighbour() {
    // The lying can with a 2 cm wide, 6.5 cm tall box touching its side: 3-3.5 cm below the
    // can's top (fingertips 7.2-6.7 cm above the table) the box is below the tips, 4-4.5 cm
    // below it is above them and would join the run (an opening around both still fits the
    // gripper); whatever depth is taken, the opening stays the can's.
    let mut f = lying_cylinder(0.051, 60, 180);
    let mut z: Vec<f32> = f.depth().data().to_vec();
    for v in 60..180u32 {
        for u in 186..196u32 {
            z[(v * W + u) as usize] = TABLE - 0.065;
        }
    }
    f = RgbdFrame::new(
        RgbImage::new(W, H),
        DepthImage::from_metres(W, H, z).unwrap(),
        *f.intrinsics(),
    )
    .unwrap()
    .with_background(Background::Constant(TABLE))
    .unwrap();
    for c in plan(&fitted(), &f)
        .iter()
        .filter(|c| c.angle_rad.cos().abs() > 0.95 && (c.center.u - 160.0).abs() < 10.0)
    {
        assert!(
            c.opening_m < 0.13,
            "{} m at depth {:?}",
            c.opening_m,
            c.grasp_depth_m
        );
    }
}

/// The fitted planner looking for three objects, with the stacked-object step `lower_step_m`
/// (and without the one-segment rule).
fn three_objects_with_lower_step(lower_step_m: f64) -> GdiPlanner {
    GdiPlanner::new(GdiParams {
        screen: Screen::Fitted(FittedScreen {
            lower_step_m,
            ..alone()
        }),
        k_policy: KPolicy::Fixed(3),
        ..*fitted().params()
    })
    .unwrap()
}

#[test]
fn on_a_stacked_object_the_fingertips_stop_above_the_one_below() {
    // A 1.4 cm thick pad (4.5 cm x 8 cm) on the left end of a 4 cm tall, 12 cm long box: at
    // the default depth (3 cm below the pad) the plates would reach the box's top and close
    // on both. The fingertips stop 4 mm above the box instead, and the opening fits the pad.
    let f = frame(
        &[(140, 100, 200, 140, 0.04), (140, 100, 165, 140, 0.054)],
        &[],
    );
    let planner = three_objects_with_lower_step;
    let on_pad = |c: &[GraspCandidate]| {
        c.iter()
            .find(|c| c.center.u < 163.0 && c.angle_rad.cos().abs() > 0.9)
            .cloned()
    };
    let ctx = PlanContext { k: 3, seed: 5 };
    let shallow = on_pad(&planner(0.008).plan(&f, &ctx).unwrap()).expect("a grasp on the pad");
    let d = shallow.grasp_depth_m.expect("a commanded depth");
    assert!((d - 0.010).abs() < 0.0025, "depth below the pad {d}");
    assert!(
        shallow.opening_m < 0.075,
        "opening {} m fits the pad (4.5 cm)",
        shallow.opening_m
    );
    // Without the test the same grasp spans the box too (or is not found at all).
    let deep = on_pad(&planner(0.0).plan(&f, &ctx).unwrap());
    assert!(
        deep.as_ref()
            .is_none_or(|c| c.opening_m > 0.1 && c.grasp_depth_m.is_none_or(|d| d > 0.02)),
        "{deep:?}"
    );
}

#[test]
fn a_single_object_keeps_the_default_depth() {
    // The bar alone: no step inside the run, so no commanded shallow depth.
    let f = frame(&[(150, 80, 170, 160, 0.05)], &[]);
    let c = plan(&fitted(), &f);
    assert!(c[0].grasp_depth_m.is_none_or(|d| d >= 0.03), "{:?}", c[0]);
}

/// A bad parameter is `GraspError::InvalidParameter` naming the field (dotted inside the
/// screen), and stays typed through the core envelope.
#[test]
fn parameter_errors_name_the_field() {
    use dispick_grasp::GraspError;
    for (field, p) in [
        (
            "screen.max_palm_hit",
            GdiParams {
                screen: Screen::Fitted(FittedScreen {
                    max_palm_hit: 2.0,
                    ..Default::default()
                }),
                ..GdiParams::default()
            },
        ),
        (
            "hct_m",
            GdiParams {
                hct_m: f64::NAN,
                ..GdiParams::default()
            },
        ),
    ] {
        let e = GdiPlanner::new(p).expect_err("rejected");
        assert!(
            matches!(&e, GraspError::InvalidParameter(p) if p.name == field),
            "{field}: {e}"
        );
        assert!(e.to_string().contains(&format!("`{field}`")), "{e}");
        let core: dispick_core::Error = e.into();
        assert!(matches!(&core, dispick_core::Error::InvalidParameter(p) if p.name == field));
    }
}

#[test]
fn a_pad_too_thin_to_grasp_above_the_box_below_is_not_deepened() {
    // A 1 cm pad on the left end of a 4 cm tall box: closing along the box, fingertips 4 mm
    // above the box would be only 6 mm into the pad (less than `min_grasp_depth_m`). Deeper
    // fingertips would close the plates on more of the box: the grasp keeps the default
    // depth. Without the step test the same grasp goes down past the box's top.
    let f = frame(
        &[
            (100, 100, 160, 140, 0.04),
            (100, 100, 125, 140, 0.05),
            (220, 80, 240, 160, 0.06),
        ],
        &[],
    );
    let ctx = PlanContext { k: 3, seed: 5 };
    let along_from_pad = |c: &&GraspCandidate| {
        (c.depth_m - (TABLE as f64 - 0.05)).abs() < 0.002 && c.angle_rad.cos().abs() > 0.9
    };
    let on = three_objects_with_lower_step(0.008).plan(&f, &ctx).unwrap();
    let c = on
        .iter()
        .find(along_from_pad)
        .expect("a grasp along the box");
    assert!(c.grasp_depth_m.is_none(), "{c:?}");
    let off = three_objects_with_lower_step(0.0).plan(&f, &ctx).unwrap();
    let c = off
        .iter()
        .find(along_from_pad)
        .expect("a grasp along the box");
    assert!(c.grasp_depth_m.is_some_and(|d| d > 0.03), "{c:?}");
    // With `thin_top_last` such a grasp (the plates would close on the box as well) goes
    // behind every grasp that passes the side tests.
    let last = GdiPlanner::new(GdiParams {
        screen: Screen::Fitted(FittedScreen {
            thin_top_last: true,
            ..alone()
        }),
        k_policy: KPolicy::Fixed(3),
        ..*fitted().params()
    })
    .unwrap()
    .plan(&f, &ctx)
    .unwrap();
    // The default one-segment rule sees the pad and the box as two surfaces across a 1 cm
    // step and ranks these grasps after the others as well.
    let segment = fitted_k3().plan(&f, &ctx).unwrap();
    // The pad's grasps closing along the box (within 60° of it) are the flagged ones.
    let first_along_pad = |c: &[GraspCandidate]| {
        c.iter().position(|c| {
            (c.depth_m - (TABLE as f64 - 0.05)).abs() < 0.002 && c.angle_rad.cos().abs() > 0.5
        })
    };
    let (before, after) = (
        first_along_pad(&on).unwrap(),
        first_along_pad(&last).unwrap(),
    );
    assert!(before < 3 && after > before + 3, "{before} -> {after}");
    let by_segment = first_along_pad(&segment).unwrap();
    assert!(by_segment > before + 3, "{before} -> {by_segment}");
}

/// Two gable ridges along v whose faces are both flatter than the screen's `min_wall_slope`:
/// a 6 cm tall one with faces of slope 0.7 (35°) left of centre and a 4 cm tall one with faces
/// of slope 1.2 (50°) right of it.
fn two_wedges() -> RgbdFrame {
    let mut z = vec![TABLE; (W * H) as usize];
    let m_per_px = TABLE as f64 / 300.0;
    for v in 70..170u32 {
        for u in 0..W {
            let flat = (0.06 - 0.7 * (u as f64 - 100.0).abs() * m_per_px).max(0.0);
            let steep = (0.04 - 1.2 * (u as f64 - 230.0).abs() * m_per_px).max(0.0);
            z[(v * W + u) as usize] = TABLE - flat.max(steep) as f32;
        }
    }
    height_field(z)
}

#[test]
fn when_no_grasp_meets_steep_sides_the_steeper_sides_come_first() {
    // Both wedges fail the side test; the squeeze holds the one whose faces lie deeper inside
    // the friction cone, so its grasps lead, although the flatter wedge is taller (the
    // shallower centre wins ties otherwise).
    let out = two_objects(FittedScreen::default())
        .plan(&two_wedges(), &PlanContext { k: 2, seed: 3 })
        .unwrap();
    assert!(!out.is_empty());
    assert!(out[0].center.u > 165.0, "{:?}", out[0].center);
    assert!(
        out.iter().any(|c| c.center.u < 165.0),
        "the flatter wedge stays available"
    );
}

/// A 6 cm x 4 cm block 4 cm tall turned 30° on the table, seen from above.
fn turned_block() -> RgbdFrame {
    let mut z = vec![TABLE; (W * H) as usize];
    let (sn, cs) = 30f64.to_radians().sin_cos();
    for v in 0..H {
        for u in 0..W {
            let (du, dv) = (u as f64 - 160.0, v as f64 - 120.0);
            let (p, q) = (du * cs + dv * sn, -du * sn + dv * cs);
            if p.abs() <= 15.0 && q.abs() <= 10.0 {
                z[(v * W + u) as usize] = TABLE - 0.04;
            }
        }
    }
    height_field(z)
}

#[test]
fn plates_meet_faces_not_corners() {
    let f = turned_block();
    let planner = |max_face_skew_m: f64| {
        six_angles(
            FittedScreen {
                max_face_skew_m,
                // Alone: the narrow-side rule also puts a grasp across a face first.
                narrow_first_m: 0.0,
                ..FittedScreen::default()
            },
            1,
        )
    };
    // The closing angle's distance from a face normal (30° or 120°), degrees.
    let off_face = |c: &GraspCandidate| {
        let a = c.angle_rad.to_degrees().rem_euclid(90.0);
        (a - 30.0).abs()
    };
    // Without the test, plates closing along u (the first of the six angles) win the tie:
    // they meet the faces at 30° ...
    let off = plan(&planner(0.0), &f);
    assert!(
        off_face(&off[0]) > 25.0,
        "{}",
        off[0].angle_rad.to_degrees()
    );
    // ... with it, such a plate meets a face with one corner first (its columns end 1.2 cm
    // apart): grasps across the faces come first, the others stay behind them.
    let on = plan(&planner(0.008), &f);
    assert!(off_face(&on[0]) < 1.0, "{}", on[0].angle_rad.to_degrees());
    assert!(on.iter().any(|c| off_face(c) > 25.0));
}

#[test]
fn plates_close_on_one_object_first() {
    // Two blocks side by side: a 6 cm x 8 cm one 4 cm tall and, touching it, a 3 cm x 6 cm
    // one 6 mm lower — a step the lower-object test (8 mm) does not see.
    let f = frame(
        &[(120, 100, 150, 140, 0.04), (150, 105, 165, 135, 0.034)],
        &[],
    );
    let planner = |max_other_segment: f64| {
        six_angles(
            FittedScreen {
                max_other_segment,
                ..FittedScreen::default()
            },
            2,
        )
    };
    // Closing along u (across both blocks) encloses both.
    let across_both = |c: &GraspCandidate| c.angle_rad.sin().abs() < 0.6 && c.opening_m > 0.075;
    let off = planner(0.0)
        .plan(&f, &PlanContext { k: 2, seed: 3 })
        .unwrap();
    assert!(across_both(&off[0]), "{:?}", off[0]);
    let on = planner(0.15)
        .plan(&f, &PlanContext { k: 2, seed: 3 })
        .unwrap();
    assert!(!across_both(&on[0]), "{:?}", on[0]);
    assert!(on.iter().any(across_both), "ranked later, not dropped");
    // The measured share travels with each passing candidate: above the rule's threshold
    // across both blocks, below it on the best grasp (which grazes the lower block); not
    // measured with the rule off.
    let share = |c: &GraspCandidate| c.second_object_share.expect("measured");
    let both = on.iter().find(|c| across_both(c)).unwrap();
    assert!(share(both) > 0.15, "{both:?}");
    assert!(share(&on[0]) <= 0.15, "{:?}", on[0]);
    assert!(off.iter().all(|c| c.second_object_share.is_none()));
}

/// A `len` × `wid` pixel bar of height `height` centred at (`cu`, `cv`), its long axis at
/// `deg` degrees from the image u axis.
fn rotated_bar(cu: f64, cv: f64, len: f64, wid: f64, deg: f64, height: f32) -> RgbdFrame {
    let mut z = vec![TABLE; (W * H) as usize];
    draw_rotated_bar(&mut z, (cu, cv), (len, wid), deg, height);
    height_field(z)
}

/// Draws the bar of [`rotated_bar`] into the `W x H` depth buffer `z`.
fn draw_rotated_bar(
    z: &mut [f32],
    (cu, cv): (f64, f64),
    (len, wid): (f64, f64),
    deg: f64,
    height: f32,
) {
    let (s, c) = deg.to_radians().sin_cos();
    for v in 0..H {
        for u in 0..W {
            let (du, dv) = (u as f64 - cu, v as f64 - cv);
            let (along, across) = (du * c + dv * s, -du * s + dv * c);
            if along.abs() <= 0.5 * len && across.abs() <= 0.5 * wid {
                z[(v * W + u) as usize] = TABLE - height;
            }
        }
    }
}

#[test]
fn segment_sites_centre_the_grasp_on_an_object_k_means_splits() {
    // A 4 × 16 cm bar (20 × 80 px on the table) at 30°, split into four pieces by k = 4: a
    // piece's centre lies off the bar's middle. The segment site grasps the middle, across.
    let f = rotated_bar(160.0, 120.0, 80.0, 20.0, 30.0, 0.05);
    let planner = |segment_sites: bool| {
        GdiPlanner::new(GdiParams {
            screen: Screen::Fitted(FittedScreen {
                segment_sites,
                ..FittedScreen::default()
            }),
            hct_m: 0.005,
            k_policy: KPolicy::Fixed(4),
            ..GdiParams::default()
        })
        .unwrap()
    };
    let off_centre = |g: &GraspCandidate| (g.center.u - 160.0).hypot(g.center.v - 120.0);
    // Closing across the bar: the closing axis at 30° + 90° (mod 180°).
    let misalign = |g: &GraspCandidate| {
        let d = (g.angle_rad.to_degrees() - 120.0).rem_euclid(180.0);
        d.min(180.0 - d)
    };
    let with = plan(&planner(true), &f);
    let best = &with[0];
    assert!(off_centre(best) < 3.0, "centre {:?}", best.center);
    assert!(
        misalign(best) < 2.0,
        "angle {}°",
        best.angle_rad.to_degrees()
    );
    assert!(best.opening_m < 0.08, "opening {} m", best.opening_m);
    // Without the sites the best grasp is a piece's: its axes are not the bar's.
    let without = plan(&planner(false), &f);
    assert!(
        misalign(&without[0]) > 5.0,
        "angle {}°",
        without[0].angle_rad.to_degrees()
    );
    // Along the bar, 16 cm does not fit the 15 cm opening: one more candidate, not two.
    assert_eq!(with.len(), without.len() + 1);
}

#[test]
fn an_object_lying_on_the_target_is_picked_first_or_the_target_waits() {
    // A 6 x 10 cm box, 4 cm tall, with a 1.2 cm bar lying across it 1.5 cm above its top,
    // and a second free box of the same height 20 cm away.
    let boxes = [
        (100, 80, 130, 150, 0.04),
        (92, 124, 138, 130, 0.055),
        (220, 90, 240, 140, 0.04),
    ];
    let f = frame(&boxes, &[]);
    let planner = |max_on_top: f64| {
        six_angles(
            FittedScreen {
                max_on_top,
                ..FittedScreen::default()
            },
            3,
        )
    };
    let on_lower_box = |g: &GraspCandidate| {
        (100.0..130.0).contains(&g.center.u)
            && (80.0..150.0).contains(&g.center.v)
            && !(123.0..131.0).contains(&g.center.v)
    };
    let without = plan(&planner(0.0), &f);
    let with = plan(&planner(0.03), &f);
    // Without the rule the box under the bar comes first (the highest surface between its
    // plates is the bar's); with it, the free box, and the box under the bar still follows.
    assert!(on_lower_box(&without[0]), "{:?}", without[0].center);
    assert!(!on_lower_box(&with[0]), "{:?}", with[0].center);
    assert!(with.iter().any(on_lower_box));
    assert_eq!(with.len(), without.len());
}

#[test]
fn an_object_the_image_border_cuts_waits_or_is_skipped() {
    // A 4 cm tall box 5 cm wide (25 px) running out of the bottom of the image, 7 cm of it
    // in view, and a free 5 x 5 cm box of the same height well inside the view.
    let f = frame(&[(140, 205, 165, 240, 0.04), (60, 60, 85, 85, 0.04)], &[]);
    let planner = |border_cut: BorderCut| {
        six_angles(
            FittedScreen {
                border_cut,
                ..FittedScreen::default()
            },
            2,
        )
    };
    let on_cut = |g: &GraspCandidate| g.center.v > 200.0;
    let keep = plan(&planner(BorderCut::Keep), &f);
    let late = plan(&planner(BorderCut::Late), &f);
    let skip = plan(&planner(BorderCut::Skip), &f);
    // Kept, the cut box comes first (its cluster's index is the lower); late, the free box.
    assert!(on_cut(&keep[0]), "{:?}", keep[0].center);
    assert!(!on_cut(&late[0]), "{:?}", late[0].center);
    assert_eq!(late.len(), keep.len());
    assert!(!skip.is_empty() && !skip.iter().any(on_cut));
}

#[test]
fn an_object_k_means_misses_gets_sites_and_is_picked_before_the_one_under_it() {
    // A flat 12 x 8 cm box, 1.5 cm tall, with a 1.6 cm bar lying across its top edge and
    // running 18 cm on past it (1.2 cm above the box's top). With k = 1 the only cluster's
    // centre lies on the box: the bar has no candidate of its own.
    let f = frame(
        &[(100, 80, 160, 120, 0.015), (130, 83, 250, 91, 0.027)],
        &[],
    );
    let planner = |uncovered_sites_m2: f64, max_on_top: f64| {
        six_angles(
            FittedScreen {
                uncovered_sites_m2,
                max_on_top,
                ..FittedScreen::default()
            },
            1,
        )
    };
    let on_bar = |g: &GraspCandidate| (83.0..91.0).contains(&g.center.v);
    let plain = plan(&planner(0.0, 0.0), &f);
    let sites = plan(&planner(0.0004, 0.0), &f);
    let both = plan(&planner(0.0004, 0.03), &f);
    assert!(!plain.iter().any(on_bar), "no cluster on the bar");
    // The bar's sites exist (closing across it at its centroid) and come after the box's
    // candidates in ties; with the nothing-on-top rule the bar is grasped first.
    let bar = sites.iter().find(|g| on_bar(g)).expect("a site on the bar");
    assert!((bar.center.u - 190.0).abs() < 3.0, "{:?}", bar.center);
    assert!(
        bar.angle_rad.sin().abs() > 0.9,
        "across the bar: {}",
        bar.angle_rad
    );
    assert!(on_bar(&both[0]), "{:?}", both[0].center);
    // A threshold above the bar's area leaves the plan as it was.
    assert_eq!(plan(&planner(0.01, 0.0), &f), plain);
}

#[test]
fn centring_on_the_segment_moves_a_piece_grasp_to_the_object_s_middle() {
    // A 4 cm wide, 24 cm long, 5 cm tall bar (20 x 120 px) alone: with k = 2 each cluster is
    // half the bar, 6 cm from its middle, and the run along the plates reaches past the
    // 12 cm the screen's own centring searches, so without the option the grasp stays on
    // the piece's centre.
    let f = frame(&[(150, 60, 170, 180, 0.05)], &[]);
    let planner = |centre_on_segment: bool| {
        six_angles(
            FittedScreen {
                centre_on_segment,
                ..FittedScreen::default()
            },
            2,
        )
    };
    let across = |g: &GraspCandidate| g.angle_rad.cos().abs() > 0.9;
    let off_middle = |g: &GraspCandidate| (g.center.v - 119.5).abs();
    let without = plan(&planner(false), &f);
    let with = plan(&planner(true), &f);
    let w0 = without.iter().find(|g| across(g)).unwrap();
    let w1 = with.iter().find(|g| across(g)).unwrap();
    assert!(off_middle(w0) > 20.0, "{:?}", w0.center);
    assert!(off_middle(w1) < 2.0, "{:?}", w1.center);
    assert!((w1.center.u - 159.5).abs() < 1.5, "{:?}", w1.center);
    assert!(
        across(&with[0]),
        "the best closes across the bar: {}",
        with[0].angle_rad
    );
}

#[test]
fn a_patch_of_support_in_the_mask_gets_no_uncovered_site() {
    // With k = 1 the only cluster's centre lies on a 12 x 8 cm box; 12 cm beside it stands
    // either a 6 cm square box, 2 cm tall, or a hill of the same height whose sides fall
    // 1 mm per pixel — a warped table's bump, whose edge runs on flush into the table
    // around it. The box k-means missed gets a site, the hill none.
    let hill = |z: &mut [f32]| {
        for v in 155..196u32 {
            for u in 210..251u32 {
                let r = u.abs_diff(230).max(v.abs_diff(175)) as f32;
                let d = &mut z[(v * W + u) as usize];
                *d = d.min(TABLE - (0.02 - 0.001 * r).max(0.0));
            }
        }
    };
    let mut z = vec![TABLE; (W * H) as usize];
    for v in 80..120u32 {
        for u in 100..160u32 {
            z[(v * W + u) as usize] = TABLE - 0.015;
        }
    }
    hill(&mut z);
    let with_hill = height_field(z);
    let with_box = frame(
        &[(100, 80, 160, 120, 0.015), (215, 160, 245, 190, 0.02)],
        &[],
    );
    let planner = six_angles(
        FittedScreen {
            uncovered_sites_m2: 0.0004,
            ..FittedScreen::default()
        },
        1,
    );
    let beside = |g: &GraspCandidate| g.center.u > 200.0 && g.center.v > 150.0;
    assert!(
        plan(&planner, &with_box).iter().any(beside),
        "a site on the box"
    );
    assert!(
        !plan(&planner, &with_hill).iter().any(beside),
        "no site on the hill"
    );
}

#[test]
fn a_long_round_object_is_grasped_across_not_end_to_end() {
    // A marker: a 2 cm thick, 12 cm long cylinder lying along v. Its round sides meet the
    // plates at a slant, its flat ends squarely, so the steepness tie-break puts the grasp
    // closing end to end first; the long-axis rule puts the one closing across it first.
    let f = lying_cylinder(0.01, 90, 150);
    let planner = |long_axis_late: f64| {
        six_angles(
            FittedScreen {
                long_axis_late,
                // Alone: the narrow-side rule also puts the grasp across first.
                narrow_first_m: 0.0,
                ..FittedScreen::default()
            },
            1,
        )
    };
    let along = |g: &GraspCandidate| g.angle_rad.sin().abs() > 0.8;
    let off = plan(&planner(0.0), &f);
    assert!(along(&off[0]), "end to end first: {:?}", off[0]);
    let on = plan(&planner(2.5), &f);
    assert!(!along(&on[0]), "across first: {:?}", on[0]);
    assert!(
        on.iter().any(along),
        "the end-to-end grasp is still a candidate"
    );
    // On a square block the rule changes nothing; a NaN elongation is an error.
    let square = frame(&[(140, 100, 180, 140, 0.03)], &[]);
    assert_eq!(plan(&planner(0.0), &square), plan(&planner(2.5), &square));
    assert!(rejected(FittedScreen {
        long_axis_late: f64::NAN,
        ..FittedScreen::default()
    }));
}

#[test]
fn a_long_block_is_grasped_near_its_middle() {
    // A wood block lying along u: 21 cm long, 4.6 cm wide, 4 cm tall (table at 0.6 m: 1 px =
    // 1.83 mm at the top surface). k = 5 puts cluster centres all along it (seed 3: one near
    // an end ranks first);
    // every grasp across it passes, and without the rule the ranking's ties decide which.
    let f = frame(&[(100, 108, 215, 133, 0.04)], &[]);
    let planner = |lever_arm_late_m: f64| {
        six_angles(
            FittedScreen {
                lever_arm_late_m,
                ..FittedScreen::default()
            },
            6,
        )
    };
    // Distance (px) of the block's middle from the closing line.
    let lever = |g: &GraspCandidate| {
        let (sn, cs) = g.angle_rad.sin_cos();
        (cs * (120.0 - g.center.v) - sn * (157.0 - g.center.u)).abs()
    };
    let off = plan(&planner(0.0), &f);
    assert!(
        lever(&off[0]) > 15.0,
        "an end first without the rule: {:?}",
        off[0]
    );
    let on = plan(&planner(0.02), &f);
    // 2 cm at 0.56 m is 11 px.
    assert!(lever(&on[0]) < 11.0, "the middle first: {:?}", on[0]);
    assert_eq!(on.len(), off.len(), "the rule only reorders");
    // On a square block the rule changes nothing; a negative lever arm is an error.
    let square = frame(&[(140, 100, 180, 140, 0.03)], &[]);
    assert_eq!(plan(&planner(0.0), &square), plan(&planner(0.02), &square));
    assert!(rejected(FittedScreen {
        lever_arm_late_m: -0.01,
        ..FittedScreen::default()
    }));
}

#[test]
fn a_flat_object_is_grasped_across_its_narrow_side() {
    // A flat box: 11 cm along u, 7 cm along v, 2 cm tall (1 px = 1.8 mm at its top). Both closings pass with free footprints; without the rule the first fixed angle
    // (0°, along u: across the length) wins the tie.
    let f = frame(&[(130, 101, 190, 139, 0.02)], &[]);
    let planner = |narrow_first_m: f64| {
        six_angles(
            FittedScreen {
                narrow_first_m,
                ..FittedScreen::default()
            },
            1,
        )
    };
    let along_u = |g: &GraspCandidate| g.angle_rad.cos().abs() > 0.8;
    let off = plan(&planner(0.0), &f);
    assert!(along_u(&off[0]), "across the length first: {:?}", off[0]);
    let on = plan(&planner(0.02), &f);
    assert!(
        !along_u(&on[0]),
        "across the narrow side first: {:?}",
        on[0]
    );
    assert!(
        on[0].opening_m + 0.02 <= off[0].opening_m,
        "{:?} {:?}",
        on[0],
        off[0]
    );
    assert_eq!(on.len(), off.len(), "the rule only reorders");
    assert!(rejected(FittedScreen {
        narrow_first_m: f64::INFINITY,
        ..FittedScreen::default()
    }));
}

#[test]
fn the_across_axis_elongation_is_validated() {
    for bad in [-1.0, f64::NAN, 101.0] {
        assert!(
            rejected(FittedScreen {
                across_axis_late: bad,
                ..FittedScreen::default()
            }),
            "{bad}"
        );
    }
    assert!(!rejected(FittedScreen {
        across_axis_late: 1.3,
        ..FittedScreen::default()
    }));
}

#[test]
fn candidates_say_whether_their_plates_meet_steep_sides() {
    // A 6 cm x 8 cm block, and a low dome 8 cm across whose flanks rise gently: no rectangle
    // on the dome meets steep sides.
    let mut z = vec![TABLE; (W * H) as usize];
    for v in 0..H {
        for u in 0..W {
            let (du, dv) = (u as f32 - 80.0, v as f32 - 120.0);
            let r = (du * du + dv * dv).sqrt() / 20.0;
            let i = (v * W + u) as usize;
            if r < 1.0 {
                z[i] = TABLE - 0.03 * (1.0 - r * r);
            }
            if (220..250).contains(&u) && (100..140).contains(&v) {
                z[i] = TABLE - 0.04;
            }
        }
    }
    let f = height_field(z);
    let fitted = six_angles(FittedScreen::default(), 2)
        .plan(&f, &PlanContext { k: 2, seed: 3 })
        .unwrap();
    let flags: Vec<bool> = fitted.iter().map(|c| c.fits_sides.unwrap()).collect();
    assert!(flags[0], "{:?}", fitted[0]);
    assert!(flags.contains(&false), "{flags:?}");
    // The fitted screen ranks every candidate that meets them first.
    let first_loose = flags.iter().position(|&b| !b).unwrap();
    assert!(flags[first_loose..].iter().all(|&b| !b), "{flags:?}");
    // The paper's screen has no side test.
    let paper = GdiPlanner::new(GdiParams {
        k_policy: KPolicy::Fixed(2),
        ..GdiParams::default()
    })
    .unwrap()
    .plan(&f, &PlanContext { k: 2, seed: 3 })
    .unwrap();
    assert!(!paper.is_empty());
    assert!(paper.iter().all(|c| c.fits_sides.is_none()));
}

#[test]
fn axes_on_segment_close_square_on_the_object_under_the_centre() {
    // A 6 × 12 cm box (30 × 60 px) turned 45°, and 28 cm from it, 22.5° off its long axis, a
    // 4 cm cube: one cluster (k = 1) takes in both, and its axes follow the line between
    // them, not the box's sides.
    let mut z = vec![TABLE; (W * H) as usize];
    draw_rotated_bar(&mut z, (100.0, 100.0), (60.0, 30.0), 45.0, 0.03);
    draw_rotated_bar(&mut z, (230.0, 154.0), (20.0, 20.0), 0.0, 0.04);
    let f = height_field(z);
    let on_box = |g: &GraspCandidate| {
        let (du, dv) = (g.center.u - 100.0, g.center.v - 100.0);
        du.hypot(dv) < 35.0
    };
    // How far the closing axis is from square to the box's sides (45° or 135°), degrees.
    let off_square = |g: &GraspCandidate| {
        let d = (g.angle_rad.to_degrees() - 45.0).rem_euclid(90.0);
        d.min(90.0 - d)
    };
    let plan = |axes_on_segment: bool| {
        GdiPlanner::new(GdiParams {
            screen: Screen::Fitted(FittedScreen {
                axes_on_segment,
                ..FittedScreen::default()
            }),
            hct_m: 0.005,
            k_policy: KPolicy::Fixed(1),
            ..GdiParams::default()
        })
        .unwrap()
        .plan(&f, &PlanContext { k: 1, seed: 3 })
        .unwrap()
    };
    let off: Vec<GraspCandidate> = plan(false).into_iter().filter(on_box).collect();
    let on: Vec<GraspCandidate> = plan(true).into_iter().filter(on_box).collect();
    assert!(!off.is_empty() && !on.is_empty(), "{off:?} {on:?}");
    let squarest = |cs: &[GraspCandidate]| cs.iter().map(off_square).fold(f64::MAX, f64::min);
    assert!(
        squarest(&off) > 10.0,
        "{:?}",
        off.iter()
            .map(|g| g.angle_rad.to_degrees())
            .collect::<Vec<_>>()
    );
    // The box's own samples: square to its sides (within the sampling's few degrees).
    assert!(off_square(&on[0]) < 5.0, "{:?}", on[0]);
}
