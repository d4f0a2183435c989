//! Behaviour of the push planner on synthetic height-field scenes.

use dispick_core::*;
use dispick_push::{FreestPointPush, PushParams, free_space};
use proptest::prelude::*;

const W: u32 = 200;
const H: u32 = 150;
const TABLE: f32 = 0.6;

fn frame_with(boxes: &[(u32, u32, u32, u32, f32)]) -> RgbdFrame {
    let k = CameraIntrinsics::new(200.0, 200.0, 99.5, 74.5, W, H).unwrap();
    let mut z = vec![TABLE; (W * H) as usize];
    for &(u0, v0, u1, v1, height) in boxes {
        for v in v0..v1 {
            for u in u0..u1 {
                z[(v * W + u) as usize] = TABLE - height;
            }
        }
    }
    RgbdFrame::new(
        RgbImage::new(W, H),
        DepthImage::from_metres(W, H, z).unwrap(),
        k,
    )
    .unwrap()
    .with_background(Background::Constant(TABLE))
    .unwrap()
}

#[test]
fn distance_transform_of_a_known_mask() {
    // Empty table: the distance is to the image boundary (one pixel outside the image).
    let f = frame_with(&[]);
    let fs = free_space(&f, 0.01).unwrap();
    assert_eq!(fs.distance[0], 1.0);
    assert_eq!(fs.distance[(10 * W + 30) as usize], 11.0);
    // Centre of a 200x150 image: 75 px to the top/bottom frame (rows -1 and 150).
    assert!((fs.clearance_px - 75.0).abs() < 1e-9, "{}", fs.clearance_px);
    // One obstacle pixel: distances around it are exact Euclidean.
    let f = frame_with(&[(100, 70, 101, 71, 0.05)]);
    let fs = free_space(&f, 0.01).unwrap();
    assert_eq!(fs.distance[(70 * W + 100) as usize], 0.0);
    assert!((fs.distance[(73 * W + 104) as usize] - 5.0).abs() < 1e-6);
}

#[test]
fn freest_point_is_far_from_a_corner_object() {
    // 1 px = 3 mm: 20 px (60 mm) between the object and the image's corner edges, room for
    // the closed fingers' 26 mm square.
    let f = frame_with(&[(20, 20, 60, 55, 0.05)]);
    let plan = FreestPointPush::default()
        .plan(&f, Pixel::new(40.0, 37.0))
        .unwrap();
    assert!(
        plan.freest.u > 100.0 && plan.freest.v > 60.0,
        "{:?}",
        plan.freest
    );
    // Start behind the object (up-left of it, away from the freest point), end toward E.
    assert!(plan.safe);
    assert!(
        plan.start.u < 20.0 || plan.start.v < 20.0,
        "{:?}",
        plan.start
    );
    assert!(plan.start.distance(&plan.freest) > plan.from.distance(&plan.freest));
    assert!(plan.end.distance(&plan.freest) < plan.from.distance(&plan.freest));
    assert!(plan.length_m > 0.0 && plan.length_m <= 0.30 + 1e-9);
    // Camera-frame points at push height above the table.
    assert!((plan.start_camera_m.z - (TABLE as f64 - 0.02)).abs() < 1e-6);
    // 5 px (15 mm) to the image's edges: the fingers do not fit behind it inside the image,
    // the depth beyond is unknown, so there is no push from there.
    let f = frame_with(&[(5, 5, 45, 40, 0.05)]);
    assert!(
        FreestPointPush::default()
            .plan(&f, Pixel::new(25.0, 22.0))
            .is_err()
    );
}

#[test]
fn dropping_the_distance_map_changes_nothing_else() {
    let f = frame_with(&[(20, 20, 60, 55, 0.05), (120, 90, 150, 120, 0.08)]);
    let full = FreestPointPush::default()
        .plan(&f, Pixel::new(40.0, 37.0))
        .unwrap();
    let lean = FreestPointPush::new(PushParams {
        keep_distance_map: false,
        ..Default::default()
    })
    .unwrap()
    .plan(&f, Pixel::new(40.0, 37.0))
    .unwrap();
    assert!(
        full.distance_map
            .as_ref()
            .is_some_and(|d| d.len() == (W * H) as usize)
    );
    assert!(lean.distance_map.is_none());
    assert_eq!(
        (full.start, full.end, full.freest),
        (lean.start, lean.end, lean.freest)
    );
    assert_eq!(full.freest_clearance_px, lean.freest_clearance_px);
}

#[test]
fn symmetric_scene_tie_breaks_deterministically() {
    // Two identical boxes mirrored about the vertical axis: two equally free spots.
    let f = frame_with(&[(20, 60, 40, 90, 0.05), (160, 60, 180, 90, 0.05)]);
    let a = FreestPointPush::default()
        .plan(&f, Pixel::new(30.0, 75.0))
        .unwrap();
    let b = FreestPointPush::default()
        .plan(&f, Pixel::new(30.0, 75.0))
        .unwrap();
    assert_eq!(a.freest, b.freest);
    let fs = free_space(&f, 0.01).unwrap();
    // The first maximum in row-major order wins.
    let max = fs.distance.iter().cloned().fold(0.0f32, f32::max);
    let first = fs.distance.iter().position(|&d| d == max).unwrap() as u32;
    assert_eq!(fs.freest, (first % W, first / W));
}

#[test]
fn push_never_leaves_the_workspace() {
    let f = frame_with(&[(60, 40, 90, 70, 0.05)])
        .with_workspace(Workspace::Rect(PixelRect::new(50, 30, 150, 120).unwrap()))
        .unwrap();
    let planner = FreestPointPush::new(PushParams {
        max_length_m: 0.3,
        end_margin_m: 0.5,
        ..Default::default()
    })
    .unwrap();
    let plan = planner.plan(&f, Pixel::new(75.0, 55.0)).unwrap();
    for p in [plan.start, plan.end, plan.freest] {
        let (u, v) = p.to_index(W, H).unwrap();
        assert!(f.in_workspace(u, v), "{p:?} outside");
    }
    // Origin outside the workspace: a typed error.
    assert!(planner.plan(&f, Pixel::new(10.0, 10.0)).is_err());
    assert!(planner.plan(&f, Pixel::new(f64::NAN, 10.0)).is_err());
}

#[test]
fn walled_in_object_is_unsafe_or_refused() {
    // A low object surrounded by a tall ring: nothing behind it is deeper than the object by 2 cm
    // within the search distance. The spec's line test plans an unsafe push; with the closed
    // fingers' square there is nowhere to put them down, and the push is refused.
    let f = frame_with(&[(40, 30, 160, 120, 0.08), (90, 65, 110, 85, 0.07)]);
    let line_only = FreestPointPush::new(PushParams {
        finger_half_m: 0.0,
        ..Default::default()
    })
    .unwrap();
    assert!(!line_only.plan(&f, Pixel::new(100.0, 75.0)).unwrap().safe);
    assert!(
        FreestPointPush::default()
            .plan(&f, Pixel::new(100.0, 75.0))
            .is_err()
    );
}

#[test]
fn an_object_cut_by_the_image_edge_has_no_room_behind() {
    // A box leaving the image through its left edge, the freest point to its right: the line
    // behind it runs out of the image on the box, so the closed fingers have nowhere to come
    // down and the push is refused (it would stop on the box and move nothing).
    let f = frame_with(&[(0, 60, 12, 90, 0.05)]);
    let err = FreestPointPush::default()
        .plan(&f, Pixel::new(6.0, 75.0))
        .unwrap_err();
    assert!(err.to_string().contains("no room behind"), "{err}");
    // The spec's 1-pixel line test alone plans it, unsafe.
    let line_only = FreestPointPush::new(PushParams {
        finger_half_m: 0.0,
        ..Default::default()
    })
    .unwrap()
    .plan(&f, Pixel::new(6.0, 75.0))
    .unwrap();
    assert!(!line_only.safe);
    // The same box 10 cm inside the image has room behind it.
    let inside = frame_with(&[(40, 60, 52, 90, 0.05)]);
    let plan = FreestPointPush::default()
        .plan(&inside, Pixel::new(46.0, 75.0))
        .unwrap();
    assert!(plan.safe && plan.start.u < 40.0, "{:?}", plan.start);
}

/// On a tilted view the 3-D push length still respects the metric cap.
#[test]
fn push_length_cap_is_metric_on_a_tilted_camera() {
    let k = CameraIntrinsics::new(200.0, 200.0, 99.5, 74.5, W, H).unwrap();
    let n = Vector3::new(0.0, 0.6f64.sin(), -0.6f64.cos());
    let plane = Plane {
        normal: n,
        offset: n.dot(&Vector3::new(0.0, 0.0, 0.7)),
        inlier_fraction: 1.0,
    };
    let mut z = vec![0f32; (W * H) as usize];
    for v in 0..H {
        for u in 0..W {
            let d = plane.depth_at(&k, u as f64, v as f64) as f32;
            let obj = (90..110).contains(&u) && (20..40).contains(&v);
            z[(v * W + u) as usize] = if obj { d - 0.05 } else { d };
        }
    }
    let bg = DepthImage::from_metres(
        W,
        H,
        z.iter()
            .enumerate()
            .map(|(i, &d)| {
                let (u, v) = ((i as u32) % W, (i as u32) / W);
                plane.depth_at(&k, u as f64, v as f64) as f32 + 0.0 * d
            })
            .collect(),
    )
    .unwrap();
    let f = RgbdFrame::new(
        RgbImage::new(W, H),
        DepthImage::from_metres(W, H, z).unwrap(),
        k,
    )
    .unwrap()
    .with_background(Background::Image(bg))
    .unwrap();
    let p = PushParams {
        max_length_m: 0.1,
        end_margin_m: 1.0,
        ..Default::default()
    };
    let plan = FreestPointPush::new(p)
        .unwrap()
        .plan(&f, Pixel::new(100.0, 30.0))
        .unwrap();
    assert!(plan.length_m <= 0.1 + 1e-6, "{}", plan.length_m);
    assert!(plan.length_m > 0.05, "{}", plan.length_m);
}

#[test]
fn no_free_space_is_an_error() {
    let f = frame_with(&[(0, 0, W, H, 0.05)]);
    assert!(
        FreestPointPush::default()
            .plan(&f, Pixel::new(10.0, 10.0))
            .is_err()
    );
    assert!(
        FreestPointPush::new(PushParams {
            gap_fraction: 0.0,
            ..Default::default()
        })
        .is_err()
    );
    assert!(
        FreestPointPush::new(PushParams {
            max_length_m: f64::NAN,
            ..Default::default()
        })
        .is_err()
    );
}

/// A bad parameter is `PushError::InvalidParameter` naming the field from `validate()`, and
/// `Error::InvalidParameter` with the same field from the planners' constructors.
#[test]
fn parameter_errors_name_the_field() {
    use dispick_push::{PushError, SingulateParams, SingulatingPush};
    let p = PushParams {
        gap_fraction: 0.0,
        ..Default::default()
    };
    let e = PushError::from(p.validate().unwrap_err());
    assert!(
        matches!(&e, PushError::InvalidParameter(p) if p.name == "gap_fraction"),
        "{e}"
    );
    let e = FreestPointPush::new(p).unwrap_err();
    assert!(
        matches!(&e, Error::InvalidParameter(p) if p.name == "gap_fraction"),
        "{e}"
    );
    let s = SingulateParams {
        directions: 2,
        ..Default::default()
    };
    let e = SingulatingPush::new(s).unwrap_err();
    assert!(
        matches!(&e, Error::InvalidParameter(p) if p.name == "directions"),
        "{e}"
    );
    assert!(
        e.to_string()
            .starts_with("invalid parameter `directions`: "),
        "{e}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn random_scenes_never_panic_and_stay_inside(
        boxes in prop::collection::vec((0u32..190, 0u32..140, 4u32..60, 4u32..60, 0.0f32..0.2), 0..6),
        from in (0.0f64..200.0, 0.0f64..150.0),
    ) {
        let bx: Vec<_> = boxes.iter().map(|&(u, v, w, h, z)| (u, v, (u + w).min(W), (v + h).min(H), z)).collect();
        let f = frame_with(&bx);
        if let Ok(plan) = FreestPointPush::default().plan(&f, Pixel::new(from.0, from.1)) {
            prop_assert!(plan.end.to_index(W, H).is_some());
            prop_assert!(plan.start_camera_m.z.is_finite() && plan.length_m.is_finite());
            prop_assert!(plan.length_m <= 0.3 + 1e-6);
        }
    }
}

/// The start needs room for the closed fingers, not just a gap on the push line: behind the
/// target a 9 mm slot between two neighbours is deep along the line (the spec's test) but
/// narrower than the fingers, which would stop on the neighbours.
#[test]
fn the_start_has_room_for_the_closed_fingers() {
    // 1 px = 3 mm. Target u 60..75; neighbours u 30..58 above and below a 3 px slot at v 73..76,
    // all symmetric about the image's middle row; two bars on the right make the freest
    // point lie on that row, so the push runs along it.
    let f = frame_with(&[
        (80, 0, 200, 40, 0.03),
        (80, 109, 200, 150, 0.03),
        (60, 64, 75, 85, 0.06),
        (30, 49, 58, 73, 0.05),
        (30, 76, 58, 100, 0.05),
    ]);
    let origin = Pixel::new(67.0, 74.5);
    let line_only = FreestPointPush::new(PushParams {
        finger_half_m: 0.0,
        ..Default::default()
    })
    .unwrap()
    .plan(&f, origin)
    .unwrap();
    assert!(line_only.freest.u > 75.0, "{:?}", line_only.freest);
    assert!(
        line_only.start.u > 30.0 && line_only.start.u < 58.0,
        "the line test starts in the slot: {:?}",
        line_only.start
    );
    let plan = FreestPointPush::default().plan(&f, origin).unwrap();
    assert!(plan.safe);
    assert!(plan.start.u < 30.0 - 4.0, "{:?}", plan.start);
    // Every pixel of the fingers' square at the start is below push height.
    let half = (0.013f64 * 200.0 / 0.6).ceil() as i64;
    for dv in -half..=half {
        for du in -half..=half {
            let (u, v) = (
                (plan.start.u.round() as i64 + du) as u32,
                (plan.start.v.round() as i64 + dv) as u32,
            );
            assert!(f.depth().get(u, v).unwrap() > TABLE - 0.017, "({u}, {v})");
        }
    }
    // A negative finger size is refused.
    assert!(
        FreestPointPush::new(PushParams {
            finger_half_m: -0.01,
            ..Default::default()
        })
        .is_err()
    );
}
