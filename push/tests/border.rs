//! `image_border_cut`: which objects run off the camera's view.

use dispick_core::{Pixel, PushPlanner, RgbdFrame};
use dispick_push::{ImageSide, SingulatingPush, image_border_cut};
use proptest::prelude::*;

mod common;

/// A 0.6 m top-down 200 x 150 view with boxes (u0, v0, u1, v1, height m).
fn frame(boxes: &[(u32, u32, u32, u32, f32)]) -> RgbdFrame {
    common::table_with_blocks(200, 150, 200.0, boxes)
}

#[test]
fn a_box_off_the_top_is_cut_one_inside_is_not() {
    let f = frame(&[(50, 0, 90, 20, 0.04), (120, 60, 150, 90, 0.04)]);
    let cut = image_border_cut(&f, Pixel::new(70.0, 10.0), 0.015, 0.005)
        .unwrap()
        .expect("cut");
    assert_eq!(cut.side, ImageSide::Top);
    assert_eq!(cut.span, (50, 89));
    assert_eq!(cut.reach_px, 20);
    assert_eq!(cut.pixels, 40 * 20);
    assert_eq!(
        image_border_cut(&f, Pixel::new(135.0, 75.0), 0.015, 0.005).unwrap(),
        None
    );
    // Bare table under the point and nothing within 3 pixels: no object, no cut.
    assert_eq!(
        image_border_cut(&f, Pixel::new(100.0, 120.0), 0.015, 0.005).unwrap(),
        None
    );
}

#[test]
fn a_taller_neighbour_touching_it_is_another_segment() {
    // An object in the middle touching (no gap) a 10 cm box that runs off the right border:
    // the depth step between them separates the two, so only the box is cut.
    let f = frame(&[(120, 60, 170, 90, 0.04), (170, 50, 200, 100, 0.10)]);
    assert_eq!(
        image_border_cut(&f, Pixel::new(140.0, 75.0), 0.015, 0.005).unwrap(),
        None
    );
    let cut = image_border_cut(&f, Pixel::new(185.0, 75.0), 0.015, 0.005)
        .unwrap()
        .expect("cut");
    assert_eq!(
        (cut.side, cut.span, cut.reach_px),
        (ImageSide::Right, (50, 99), 30)
    );
    // The same height: one segment, and it reaches the border.
    let g = frame(&[(120, 60, 170, 90, 0.04), (170, 50, 200, 100, 0.04)]);
    assert!(
        image_border_cut(&g, Pixel::new(140.0, 75.0), 0.015, 0.005)
            .unwrap()
            .is_some()
    );
}

#[test]
fn grazing_the_border_with_two_pixels_is_not_a_cut() {
    let f = frame(&[(60, 0, 62, 30, 0.04), (62, 1, 90, 30, 0.04)]);
    assert_eq!(
        image_border_cut(&f, Pixel::new(75.0, 15.0), 0.015, 0.005).unwrap(),
        None
    );
}

#[test]
fn bad_input_is_an_error() {
    let f = frame(&[(50, 0, 90, 20, 0.04)]);
    assert!(image_border_cut(&f, Pixel::new(-1.0, 10.0), 0.015, 0.005).is_err());
    assert!(image_border_cut(&f, Pixel::new(70.0, 10.0), f64::NAN, 0.005).is_err());
    assert!(image_border_cut(&f, Pixel::new(70.0, 10.0), 0.015, 0.0).is_err());
}

#[test]
fn a_wall_along_the_border_is_not_an_object_to_pull() {
    // A 10 cm wall along the whole top border with an object leaning on it at the same height.
    let f = frame(&[(0, 0, 200, 8, 0.10), (80, 8, 110, 30, 0.10)]);
    assert_eq!(
        image_border_cut(&f, Pixel::new(95.0, 20.0), 0.015, 0.005).unwrap(),
        None
    );
    // An object running off the border next to another that does: bare support on one side
    // is enough.
    let g = frame(&[(40, 0, 70, 20, 0.04), (70, 0, 100, 20, 0.08)]);
    let cut = image_border_cut(&g, Pixel::new(55.0, 10.0), 0.015, 0.005).unwrap();
    assert_eq!(cut.map(|c| c.span), Some((40, 69)));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// Random boxes: the test never panics, a cut it reports touches that border along its
    /// span, and the singulating push from a cut object starts past that border and ends inside
    /// the image.
    #[test]
    fn a_reported_cut_touches_its_border_and_the_pull_comes_in_from_past_it(
        side in 0u32..4,
        first in (20u32..120, 8u32..40, 8u32..40, 0.02f32..0.2),
        boxes in prop::collection::vec((0u32..190, 0u32..140, 4u32..60, 4u32..60, 0.02f32..0.2), 0..5),
    ) {
        // The first box runs off a border; the others lie anywhere (touching it or not).
        let (a, len, reach, z) = first;
        let cut_box = match side {
            0 => (a, 0, a + len, reach, z),
            1 => (a, 150 - reach, a + len, 150, z),
            2 => (0, a.min(100), reach, a.min(100) + len, z),
            _ => (200 - reach, a.min(100), 200, a.min(100) + len, z),
        };
        let mut bx = vec![cut_box];
        bx.extend(
            boxes
                .iter()
                .map(|&(u, v, w, h, z)| (u, v, (u + w).min(200), (v + h).min(150), z)),
        );
        let from = (
            0.5 * (cut_box.0 + cut_box.2) as f64,
            0.5 * (cut_box.1 + cut_box.3) as f64,
        );
        let f = frame(&bx);
        let at = Pixel::new(from.0, from.1);
        let Some(cut) = image_border_cut(&f, at, 0.015, 0.005).unwrap() else {
            return Ok(());
        };
        let (w, h) = (f.width(), f.height());
        let d = f.depth();
        let (lo, hi) = cut.span;
        prop_assert!(lo <= hi && cut.reach_px >= 1 && cut.pixels >= 3);
        let on_border = |t: u32| match cut.side {
            ImageSide::Top => d.at(t, 0) < 0.585,
            ImageSide::Bottom => d.at(t, h - 1) < 0.585,
            ImageSide::Left => d.at(0, t) < 0.585,
            ImageSide::Right => d.at(w - 1, t) < 0.585,
        };
        prop_assert!(on_border(lo) && on_border(hi));
        let plan = SingulatingPush::default().plan(&f, at).unwrap();
        let outside = plan.start.u < 0.0 || plan.start.v < 0.0
            || plan.start.u > (w - 1) as f64 || plan.start.v > (h - 1) as f64;
        prop_assert!(outside && !plan.safe, "{plan:?}");
        prop_assert!(plan.end.to_index(w, h).is_some(), "{plan:?}");
        prop_assert!(plan.length_m.is_finite() && plan.start_camera_m.z.is_finite());
    }
}
