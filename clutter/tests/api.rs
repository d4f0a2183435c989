//! Behaviour of the public API: floor value, bad input, workspace reuse, the trait, the `parallel` feature.

mod common;

use dispick_clutter::{
    ClutterError, FcParams, FcWorkspace, FeatureCongestion, SimdLevel, UNIFORM_FC,
};
use dispick_core::{ClutterModel, Error, Pixel, RgbImage};
use proptest::prelude::*;

fn model() -> FeatureCongestion {
    FeatureCongestion::new(FcParams::default()).unwrap()
}

#[test]
fn uniform_images_give_the_floor_value_everywhere() {
    for (w, h, c) in [
        (49u32, 49u32, 128u8),
        (64, 50, 0),
        (57, 80, 255),
        (100, 60, 37),
    ] {
        let img = RgbImage::from_pixel(w, h, image::Rgb([c, c, c]));
        let map = model().clutter_map(&img).unwrap();
        for &v in map.data() {
            assert!(
                (f64::from(v) - 1.2482832).abs() < 5e-7,
                "{w}x{h} grey {c}: {v}"
            );
        }
        assert!((map.global() - UNIFORM_FC).abs() < 5e-7);
    }
    // A uniform colour (not grey) is at the floor too: no variation, no clutter.
    let img = RgbImage::from_pixel(60, 60, image::Rgb([200, 40, 90]));
    let map = model().clutter_map(&img).unwrap();
    assert!((map.global() - UNIFORM_FC).abs() < 5e-7, "{}", map.global());
}

#[test]
fn sides_below_49_pixels_are_typed_errors() {
    let fc = model();
    for (w, h) in [(48u32, 48u32), (48, 100), (100, 48), (10, 10)] {
        let img = RgbImage::new(w, h);
        match fc.clutter_map(&img) {
            Err(ClutterError::Core(Error::ImageTooSmall { width, height, min })) => {
                assert_eq!((width, height, min), (w, h, 49));
            }
            other => panic!("{w}x{h}: {other:?}"),
        }
    }
    assert!(fc.clutter_map(&RgbImage::new(49, 49)).is_ok());
    assert!(fc.clutter_map(&RgbImage::new(49, 200)).is_ok());
}

#[test]
fn empty_and_malformed_input_are_errors() {
    let fc = model();
    assert!(matches!(
        fc.clutter_map(&RgbImage::new(0, 0)),
        Err(ClutterError::Core(Error::EmptyImage))
    ));
    assert!(matches!(
        fc.clutter_map(&RgbImage::new(0, 64)),
        Err(ClutterError::Core(Error::EmptyImage))
    ));
    let mut ws = FcWorkspace::new();
    assert!(matches!(
        fc.compute_raw(&[0u8; 10], 64, 64, &mut ws),
        Err(ClutterError::Core(Error::SizeMismatch(_)))
    ));
    // Through the core trait the error is the core variant itself.
    let e = ClutterModel::clutter_map(&fc, &RgbImage::new(20, 64)).unwrap_err();
    assert!(matches!(e, Error::ImageTooSmall { min: 49, .. }));
}

#[test]
fn invalid_parameters_are_rejected() {
    for (field, p) in [
        (
            "numlevels",
            FcParams {
                numlevels: 0,
                ..FcParams::default()
            },
        ),
        (
            "color_pool_sigma",
            FcParams {
                color_pool_sigma: f64::NAN,
                ..FcParams::default()
            },
        ),
        (
            "contrast_pool_sigma",
            FcParams {
                contrast_pool_sigma: -1.0,
                ..FcParams::default()
            },
        ),
        (
            "p",
            FcParams {
                p: 0.0,
                ..FcParams::default()
            },
        ),
    ] {
        let e = FeatureCongestion::new(p).unwrap_err();
        assert!(
            matches!(&e, ClutterError::InvalidParameter(p) if p.name == field),
            "{field}: {e}"
        );
        assert!(e.to_string().contains(&format!("`{field}`")), "{e}");
        // Through the core envelope the parameter error stays typed.
        let core: Error = e.into();
        assert!(matches!(&core, Error::InvalidParameter(p) if p.name == field));
    }
    // A deeper pyramid needs a bigger image.
    let p = FcParams {
        numlevels: 4,
        ..FcParams::default()
    };
    assert_eq!(p.min_side(), 97);
}

#[test]
fn grey_images_are_read_as_rgb_with_equal_channels() {
    let grey =
        image::GrayImage::from_fn(64, 64, |u, v| image::Luma([((u * 3 + v * 5) % 256) as u8]));
    let rgb = image::DynamicImage::ImageLuma8(grey.clone()).to_rgb8();
    let a = model().clutter_map(&rgb).unwrap();
    let same = RgbImage::from_fn(64, 64, |u, v| {
        let g = grey.get_pixel(u, v)[0];
        image::Rgb([g, g, g])
    });
    let b = model().clutter_map(&same).unwrap();
    assert_eq!(a.data(), b.data());
}

#[test]
fn workspace_reuse_and_trait_give_the_same_maps() {
    let fc = model();
    let mut ws = FcWorkspace::new();
    let imgs = common::all();
    let fresh: Vec<Vec<f32>> = imgs
        .iter()
        .map(|(_, i)| {
            fc.clutter_map_with(i, &mut FcWorkspace::new())
                .unwrap()
                .data()
                .to_vec()
        })
        .collect();
    // Alternate sizes through one workspace, twice.
    for _ in 0..2 {
        for ((_, img), want) in imgs.iter().zip(&fresh) {
            let map = fc.clutter_map_with(img, &mut ws).unwrap();
            assert_eq!(map.data(), &want[..]);
            let via_trait = ClutterModel::clutter_map(&fc, img).unwrap();
            assert_eq!(via_trait.data(), &want[..]);
        }
    }
    let (name, img) = &imgs[0];
    let map = fc.clutter_map(img).unwrap();
    let c = map.components().expect("components");
    for i in 0..map.data().len() {
        let sum = f64::from(c.colour[i]) / dispick_clutter::COLOUR_NORM
            + f64::from(c.contrast[i]) / dispick_clutter::CONTRAST_NORM
            + f64::from(c.orientation[i]) / dispick_clutter::ORIENT_NORM;
        assert!(
            (sum - f64::from(map.data()[i])).abs() < 1e-5 * sum,
            "{name} pixel {i}"
        );
    }
    // Local queries answer from the summed-area table.
    let d = map.local_disc(Pixel::new(20.0, 20.0), 6.0).unwrap();
    assert!(d > UNIFORM_FC);
}

#[test]
fn clutter_map_with_moves_the_maps_compute_keeps() {
    // `clutter_map_with` collapses level 0 in place, frees the Lab buffers as it goes and moves
    // its maps out of the workspace; `compute` keeps every map. Same numbers, alternating on one
    // workspace (each reallocates what the other released).
    let fc = model();
    let mut ws = FcWorkspace::new();
    for _ in 0..2 {
        for (name, img) in common::all() {
            let map = fc.clutter_map_with(&img, &mut ws).unwrap();
            assert!(
                ws.fc_map().is_empty() && ws.colour_map().is_empty(),
                "{name}"
            );
            fc.compute(&img, &mut ws).unwrap();
            assert_eq!(map.data(), ws.fc_map(), "{name}");
            let c = map.components().unwrap();
            assert_eq!(c.colour, ws.colour_map(), "{name}");
            assert_eq!(c.contrast, ws.contrast_map(), "{name}");
            assert_eq!(c.orientation, ws.orientation_map(), "{name}");
            assert!(ws.level_map(0, 0).is_some_and(|(m, _, _)| !m.is_empty()));
        }
    }
}

#[test]
fn parallel_and_sequential_outputs_are_identical() {
    // Without the `parallel` feature both run the same sequential code; with it, this is the
    // identity check of the parallel path.
    let seq = model().with_parallel(false);
    let par = model().with_parallel(true);
    for (name, img) in common::all() {
        let a = seq.clutter_map(&img).unwrap();
        let b = par.clutter_map(&img).unwrap();
        assert_eq!(a.data(), b.data(), "{name}");
        let (ca, cb) = (a.components().unwrap(), b.components().unwrap());
        assert_eq!(ca.colour, cb.colour, "{name}");
        assert_eq!(ca.orientation, cb.orientation, "{name}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn any_image_gives_a_finite_map_at_or_above_the_floor(
        w in 49u32..72,
        h in 49u32..72,
        seed in any::<u64>(),
        levels in 0u64..4,
    ) {
        let mut r = common::Rng(seed | 1);
        // Mix of flat patches and noise, with `levels` controlling the grey quantisation.
        let q = 1u64 << (levels * 2);
        let img = RgbImage::from_fn(w, h, |u, v| {
            if (u / 16 + v / 16) % 2 == 0 {
                image::Rgb([(r.below(256) / q * q) as u8, (r.below(256) / q * q) as u8, (r.below(256) / q * q) as u8])
            } else {
                image::Rgb([90, 90, 90])
            }
        });
        let map = model().clutter_map(&img).unwrap();
        prop_assert_eq!(map.data().len(), (w * h) as usize);
        for &v in map.data() {
            prop_assert!(v.is_finite());
            prop_assert!(f64::from(v) >= UNIFORM_FC - 1e-3);
        }
    }

    #[test]
    fn tiny_or_empty_images_never_panic(w in 0u32..60, h in 0u32..60) {
        let r = model().clutter_map(&RgbImage::new(w, h));
        if w == 0 || h == 0 {
            prop_assert!(matches!(r, Err(ClutterError::Core(Error::EmptyImage))));
        } else if w < 49 || h < 49 {
            let is_too_small = matches!(r, Err(ClutterError::Core(Error::ImageTooSmall { .. })));
            prop_assert!(is_too_small);
        } else {
            prop_assert!(r.is_ok());
        }
    }
}

#[test]
fn every_pyramid_depth_works_at_its_minimum_size() {
    for levels in 1..=6 {
        let p = FcParams {
            numlevels: levels,
            ..FcParams::default()
        };
        let fc = FeatureCongestion::new(p).unwrap();
        let m = p.min_side();
        let mut r = common::Rng(levels as u64 + 7);
        let im = RgbImage::from_fn(m, m + 3, |_, _| {
            image::Rgb([r.below(256) as u8, r.below(256) as u8, r.below(256) as u8])
        });
        let map = fc.clutter_map(&im).unwrap();
        assert!(
            map.data().iter().all(|v| v.is_finite() && *v > 0.0),
            "levels {levels}"
        );
        let small = RgbImage::new(m - 1, m + 3);
        assert!(matches!(
            fc.clutter_map(&small),
            Err(ClutterError::Core(Error::ImageTooSmall { .. }))
        ));
    }
}

#[test]
fn one_workspace_serves_models_with_different_parameters() {
    let img = common::discs();
    let a = model();
    let b = FeatureCongestion::new(FcParams {
        color_pool_sigma: 2.0,
        ..FcParams::default()
    })
    .unwrap();
    let mut ws = FcWorkspace::new();
    let sa = a.compute(&img, &mut ws).unwrap();
    let sb = b.compute(&img, &mut ws).unwrap();
    assert_eq!(sb, b.compute(&img, &mut FcWorkspace::new()).unwrap());
    assert_eq!(sa, a.compute(&img, &mut ws).unwrap());
    assert_ne!(sa, sb);
}

#[test]
fn scalar_avx2_and_best_instruction_sets_agree() {
    for (name, img) in common::all() {
        let best = model().clutter_map(&img).unwrap();
        for level in [SimdLevel::Scalar, SimdLevel::Avx2Fma] {
            let other = model().with_simd(level).clutter_map(&img).unwrap();
            for (a, b) in best.data().iter().zip(other.data()) {
                assert!(
                    (a - b).abs() <= 1e-5 * a.abs().max(1.0),
                    "{name} level {level:?}: {a} vs {b}"
                );
            }
        }
    }
}
