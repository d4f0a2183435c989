//! Frame construction, plane fitting and loading of the shared real frames.

use dispick_core::*;
use proptest::prelude::*;
use rand::SeedableRng;
use std::path::PathBuf;

fn shared_rgbd() -> Option<PathBuf> {
    let p = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/data/rgbd"
    ));
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!("skipping: ../shared/data/rgbd absent");
        None
    }
}

fn small_frame(w: u32, h: u32, z: Vec<f32>) -> Result<RgbdFrame> {
    let k = CameraIntrinsics::new(
        100.0,
        100.0,
        (w as f64 - 1.0) / 2.0,
        (h as f64 - 1.0) / 2.0,
        w,
        h,
    )?;
    RgbdFrame::new(RgbImage::new(w, h), DepthImage::from_metres(w, h, z)?, k)
}

#[test]
fn sizes_must_agree() {
    let k = CameraIntrinsics::new(100.0, 100.0, 15.5, 11.5, 32, 24).unwrap();
    let d = DepthImage::constant(32, 24, 0.5).unwrap();
    assert!(matches!(
        RgbdFrame::new(RgbImage::new(31, 24), d.clone(), k),
        Err(Error::SizeMismatch(_))
    ));
    let k2 = CameraIntrinsics::new(100.0, 100.0, 15.5, 11.5, 32, 25).unwrap();
    assert!(matches!(
        RgbdFrame::new(RgbImage::new(32, 24), d.clone(), k2),
        Err(Error::SizeMismatch(_))
    ));
    let f = RgbdFrame::new(RgbImage::new(32, 24), d, k).unwrap();
    assert!(matches!(
        f.clone()
            .with_background(Background::Image(DepthImage::constant(8, 8, 0.5).unwrap())),
        Err(Error::SizeMismatch(_))
    ));
    assert!(
        f.clone()
            .with_background(Background::Constant(-1.0))
            .is_err()
    );
    assert!(
        f.clone()
            .with_workspace(Workspace::Mask(Mask::filled(32, 24, false)))
            .is_err()
    );
    assert!(
        f.with_workspace(Workspace::Mask(Mask::filled(3, 3, true)))
            .is_err()
    );
}

#[test]
fn negative_and_infinite_depth_are_errors_zero_is_missing() {
    assert!(matches!(
        DepthImage::from_metres(2, 1, vec![0.5, -0.1]),
        Err(Error::InvalidDepth(_))
    ));
    assert!(DepthImage::from_metres(2, 1, vec![f32::INFINITY, 0.1]).is_err());
    let d = DepthImage::from_metres(3, 1, vec![0.0, f32::NAN, 0.7]).unwrap();
    assert_eq!(d.get(0, 0), None);
    assert_eq!(d.get(1, 0), None);
    assert_eq!(d.get(2, 0), Some(0.7));
    let s = d.stats().unwrap();
    assert_eq!((s.valid, s.missing), (1, 2));
    assert!(DepthImage::from_metres(0, 3, vec![]).is_err());
    assert!(DepthImage::from_metres(2, 2, vec![1.0; 3]).is_err());
}

/// A tilted plane with 40 % outliers: the RANSAC fit recovers the normal within 0.5 degrees.
#[test]
fn plane_fit_recovers_tilted_normal_with_outliers() {
    let (w, h) = (160u32, 120u32);
    let k = CameraIntrinsics::new(150.0, 150.0, 79.5, 59.5, w, h).unwrap();
    // Plane through (0, 0, 0.7) with a normal tilted 20 degrees about x and 10 about y.
    let n = Vector3::new(10f64.to_radians().sin(), 20f64.to_radians().sin(), -1.0).normalize();
    let p0 = Point3::new(0.0, 0.0, 0.7);
    let plane = Plane {
        normal: n,
        offset: n.dot(&p0.coords),
        inlier_fraction: 1.0,
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    use rand::Rng;
    let mut z = Vec::new();
    for v in 0..h {
        for u in 0..w {
            let d = plane.depth_at(&k, u as f64, v as f64);
            if rng.gen_bool(0.4) {
                z.push(rng.gen_range(0.3..0.65) as f32);
            } else {
                z.push((d + rng.gen_range(-0.001..0.001)) as f32);
            }
        }
    }
    let frame = RgbdFrame::new(
        RgbImage::new(w, h),
        DepthImage::from_metres(w, h, z).unwrap(),
        k,
    )
    .unwrap();
    let fit = frame.fit_plane(&PlaneFitParams::default()).unwrap();
    let angle = fit.normal.dot(&n).clamp(-1.0, 1.0).acos().to_degrees();
    assert!(angle < 0.5, "normal off by {angle} degrees");
    assert!(fit.normal.z < 0.0, "normal must point toward the camera");
    assert!(
        (fit.inlier_fraction - 0.6).abs() < 0.05,
        "{}",
        fit.inlier_fraction
    );
    // The support built from it predicts the plane depth.
    let s = frame.support().unwrap();
    let d = plane.depth_at(&k, 10.0, 100.0) as f32;
    assert!((s.depth_at(10, 100) - d).abs() < 2e-3);
    // Every support pixel is exactly the fitted plane's `depth_at`.
    for v in 0..h {
        for u in 0..w {
            let want = fit.depth_at(&k, u as f64, v as f64) as f32;
            assert_eq!(s.depth_at(u, v).to_bits(), want.to_bits(), "({u}, {v})");
        }
    }
    // The fit on a subsample (every 7th valid pixel) is the fit of exactly those points.
    let params = PlaneFitParams {
        max_points: (w as usize * h as usize).div_ceil(7),
        ..PlaneFitParams::default()
    };
    let sub: Vec<Point3<f64>> = (0..h)
        .flat_map(|v| (0..w).map(move |u| (u, v)))
        .filter(|&(u, v)| frame.depth().get(u, v).is_some())
        .step_by(7)
        .map(|(u, v)| {
            k.deproject(u as f64, v as f64, frame.depth().at(u, v) as f64)
                .unwrap()
        })
        .collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(params.seed);
    assert_eq!(
        frame.fit_plane(&params).unwrap(),
        fit_plane_ransac(&sub, &params, &mut rng).unwrap()
    );
}

#[test]
fn object_mask_and_workspace() {
    let (w, h) = (40u32, 30u32);
    let mut z = vec![0.8f32; (w * h) as usize];
    for v in 5..10 {
        for u in 5..10 {
            z[(v * w + u) as usize] = 0.75;
        }
    }
    for v in 20..25 {
        for u in 30..35 {
            z[(v * w + u) as usize] = 0.7;
        }
    }
    let f = small_frame(w, h, z).unwrap();
    let m = f.object_mask(0.02).unwrap();
    assert_eq!(m.count(), 50, "plane fit background");
    let f = f
        .with_background(Background::Constant(0.8))
        .unwrap()
        .with_workspace(Workspace::Rect(PixelRect::new(0, 0, 20, 30).unwrap()))
        .unwrap();
    assert_eq!(f.object_mask(0.02).unwrap().count(), 25);
    assert_eq!(f.object_mask(0.06).unwrap().count(), 0);
    assert_eq!(f.workspace_pixel_count(), 600);
}

#[test]
fn all_missing_depth_cannot_fit_a_plane() {
    let f = small_frame(8, 8, vec![0.0; 64]).unwrap();
    assert!(matches!(f.support(), Err(Error::MissingDepth(_))));
}

#[test]
fn load_dir_errors_name_the_file() {
    let dir = std::env::temp_dir().join(format!("dispick-core-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("camera.json"),
        r#"{"fx": 50, "fy": 50, "cx": 7.5, "cy": 5.5, "width": 16, "height": 12}"#,
    )
    .unwrap();
    let e = RgbdFrame::load_dir(&dir).unwrap_err();
    assert!(e.to_string().contains("color"), "{e}");
    RgbImage::new(16, 12).save(dir.join("color.png")).unwrap();
    let depth = DepthImage::constant(16, 12, 0.5).unwrap();
    depth.save_png_u16(dir.join("depth.png"), 0.001).unwrap();
    let e = RgbdFrame::load_dir(&dir).unwrap_err();
    assert!(
        e.to_string().contains("depth_scale"),
        "a PNG without a unit: {e}"
    );
    let f = RgbdFrame::load_dir_with_depth_scale(&dir, Some(0.001)).unwrap();
    assert!((f.depth().at(3, 3) - 0.5).abs() < 1e-6);
    depth.save_npy(dir.join("depth.npy")).unwrap();
    let f = RgbdFrame::load_dir(&dir).unwrap();
    assert_eq!(f.depth().at(3, 3), 0.5);
    std::fs::write(dir.join("depth.npy"), b"\x93NUMPY truncated").unwrap();
    let e = RgbdFrame::load_dir(&dir).unwrap_err();
    assert!(e.to_string().contains("depth.npy"), "{e}");
    std::fs::write(dir.join("color.png"), b"not a png").unwrap();
    let e = RgbdFrame::load_dir(&dir).unwrap_err();
    assert!(e.to_string().contains("color.png"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn grey_png_loads_as_three_equal_channels() {
    let dir = std::env::temp_dir().join(format!("dispick-core-grey-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("g.png");
    image::GrayImage::from_fn(5, 4, |u, v| image::Luma([(u * 40 + v) as u8]))
        .save(&p)
        .unwrap();
    let rgb = load_rgb(&p).unwrap();
    let px = rgb.get_pixel(3, 2);
    assert_eq!(px.0, [122, 122, 122]);
    std::fs::remove_dir_all(&dir).ok();
}

/// Every shared frame loads, and its fitted support plane is the table or bin floor: it agrees
/// with the extrinsics of camera.json (world up) within 3 degrees where they are given, and covers
/// at least 30 % of the valid pixels that mask.png does not mark as objects (all valid pixels when
/// there is no mask). The share is taken over the non-object pixels, not over all valid pixels:
/// the PhoXi bin frames are so full that their correctly fitted floor covers only 24-31 % of all
/// valid pixels (see docs/ARCHITECTURE.md).
#[test]
fn every_shared_frame_loads_and_has_a_support_plane() {
    let Some(root) = shared_rgbd() else { return };
    let mut n = 0;
    let params = PlaneFitParams::default();
    for entry in std::fs::read_dir(&root).unwrap() {
        let dir = entry.unwrap().path();
        if !dir.join("camera.json").exists() {
            continue;
        }
        let f = RgbdFrame::load_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
        assert!(
            f.depth().stats().is_some(),
            "{}: no valid depth",
            dir.display()
        );
        let plane = f.fit_plane(&params).unwrap();
        let mask = Mask::load_png(dir.join("mask.png")).ok();
        let k = f.intrinsics();
        let (mut inl, mut total) = (0usize, 0usize);
        for v in 0..f.height() {
            for u in 0..f.width() {
                if mask.as_ref().is_some_and(|m| m.get(u, v)) {
                    continue;
                }
                if let Some(z) = f.depth().get(u, v) {
                    total += 1;
                    let p = k.deproject(u as f64, v as f64, z as f64).unwrap();
                    if plane.signed_distance(&p).abs() < params.inlier_threshold_m {
                        inl += 1;
                    }
                }
            }
        }
        let cover = inl as f64 / total as f64;
        assert!(
            cover >= 0.3,
            "{}: plane covers {:.1} %",
            dir.display(),
            cover * 100.0
        );
        let cam: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("camera.json")).unwrap())
                .unwrap();
        if let Some(row) = cam["extrinsics"]["T_world_from_camera"][2].as_array() {
            // Third row of R = world z in camera coordinates (its sign differs between datasets:
            // compare axes).
            let up = Vector3::new(
                row[0].as_f64().unwrap(),
                row[1].as_f64().unwrap(),
                row[2].as_f64().unwrap(),
            );
            let angle = up
                .normalize()
                .dot(&plane.normal)
                .abs()
                .min(1.0)
                .acos()
                .to_degrees();
            assert!(
                angle < 3.0,
                "{}: plane normal {angle:.2} deg off world up",
                dir.display()
            );
        }
        n += 1;
    }
    assert!(n >= 11, "found {n} frames");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn deproject_project_identity(
        u in 0.0f64..640.0, v in 0.0f64..480.0, z in 0.05f64..5.0,
        fx in 100.0f64..2000.0, fy in 100.0f64..2000.0,
    ) {
        let k = CameraIntrinsics::new(fx, fy, 320.0, 240.0, 640, 480).unwrap();
        let p = k.deproject(u, v, z).unwrap();
        let q = k.project(&p).unwrap();
        prop_assert!((q.u - u).abs() < 1e-8 && (q.v - v).abs() < 1e-8);
    }

    #[test]
    fn bad_intrinsics_are_errors_not_panics(
        fx in prop::num::f64::ANY, fy in prop::num::f64::ANY,
        cx in prop::num::f64::ANY, cy in prop::num::f64::ANY,
        w in 0u32..64, h in 0u32..64,
    ) {
        if let Ok(k) = CameraIntrinsics::new(fx, fy, cx, cy, w, h) {
            prop_assert!(k.fx > 0.0 && k.fy > 0.0 && k.fx.is_finite() && w > 0 && h > 0);
            prop_assert!(k.cx >= -0.5 && k.cx <= w as f64);
        }
    }

    #[test]
    fn random_depth_patterns_never_panic(
        w in 1u32..24, h in 1u32..24,
        pattern in prop::collection::vec(prop_oneof![
            Just(0.0f32), Just(f32::NAN), Just(f32::INFINITY), Just(-1.0f32), 0.2f32..2.0
        ], 1..600),
    ) {
        let n = (w * h) as usize;
        let z: Vec<f32> = (0..n).map(|i| pattern[i % pattern.len()]).collect();
        let ok = z.iter().all(|d| d.is_nan() || (d.is_finite() && *d >= 0.0));
        match small_frame(w, h, z) {
            Ok(f) => {
                prop_assert!(ok);
                // Support and masks either work or give a typed error.
                let _ = f.object_mask(0.01);
                let _ = f.depth().stats();
            }
            Err(e) => prop_assert!(!ok || matches!(e, Error::InvalidIntrinsics(_)), "{e}"),
        }
    }
}
