//! Bins, trays and garbage frames end to end: the detected workspace on synthetic bins and on the
//! shared PhoXi bin frames (every grasp centre on an object), pushes that never end in a wall,
//! holes that are never free space, and frames no camera would give rejected with a typed error.

use dispick::core::*;
use dispick::{Picker, PolicyParams, Variant};
use std::path::{Path, PathBuf};

const W: u32 = 200;
const H: u32 = 160;
const FLOOR: f32 = 0.70;

fn rgb(w: u32, h: u32) -> RgbImage {
    RgbImage::from_fn(w, h, |u, v| {
        image::Rgb([
            (u * 7 % 251) as u8,
            (v * 5 % 241) as u8,
            ((u + v) % 200) as u8,
        ])
    })
}

/// A top-down view of a bin: floor at 0.70 m, walls 8 cm high and 10 px thick from `wall0` px
/// in, the outside (`outside`: camera-z) beyond; boxes `(u0, v0, u1, v1, height)` on the floor.
fn bin_frame(
    outside: f32,
    boxes: &[(u32, u32, u32, u32, f32)],
    holes: &[(u32, u32, u32, u32)],
) -> RgbdFrame {
    let k = CameraIntrinsics::new(180.0, 180.0, 99.5, 79.5, W, H).unwrap();
    let wall0 = 15u32;
    let mut z = vec![FLOOR; (W * H) as usize];
    for v in 0..H {
        for u in 0..W {
            let d = u.min(v).min(W - 1 - u).min(H - 1 - v);
            let i = (v * W + u) as usize;
            if d < wall0 {
                z[i] = outside;
            } else if d < wall0 + 10 {
                z[i] = FLOOR - 0.08;
            }
            for &(u0, v0, u1, v1, hgt) in boxes {
                if (u0..u1).contains(&u) && (v0..v1).contains(&v) {
                    z[i] = FLOOR - hgt;
                }
            }
            for &(u0, v0, u1, v1) in holes {
                if (u0..u1).contains(&u) && (v0..v1).contains(&v) {
                    z[i] = f32::NAN;
                }
            }
        }
    }
    RgbdFrame::new(rgb(W, H), DepthImage::from_metres(W, H, z).unwrap(), k).unwrap()
}

fn wall_or_outside(u: u32, v: u32) -> bool {
    u.min(v).min(W - 1 - u).min(H - 1 - v) < 25
}

#[test]
fn synthetic_bin_is_a_bin_and_its_interior_keeps_off_the_walls() {
    // The outside higher than the floor (a bin sunk into a bench) or unseen (NaN, as on the
    // PhoXi frames). A table visible around the bin and lower than its floor is taken for the
    // support by the plane fit: see docs/ARCHITECTURE.md.
    for outside in [0.62f32, f32::NAN] {
        let f = bin_frame(outside, &[(60, 60, 90, 80, 0.05)], &[]);
        let d = Workspace::detect(&f).unwrap();
        assert_eq!(d.kind, WorkspaceKind::Bin, "outside at {outside} m");
        assert!(d.wall_fraction > 0.9, "{}", d.wall_fraction);
        // 2 cm at 0.7 m with fx = 180 is 5.1 px.
        assert!(
            (d.margin_px - 180.0 * 0.02 / 0.7).abs() < 0.2,
            "{}",
            d.margin_px
        );
        for v in 0..H {
            for u in 0..W {
                if d.mask.get(u, v) {
                    assert!(
                        !wall_or_outside(u, v),
                        "interior pixel ({u}, {v}) on a wall"
                    );
                    let dist = u.min(v).min(W - 1 - u).min(H - 1 - v) - 25;
                    assert!(
                        dist as f64 + 1.5 >= d.margin_px,
                        "({u}, {v}) within the margin"
                    );
                }
            }
        }
        // The floor between the margin and the box is inside.
        assert!(d.mask.get(40, 40) && d.mask.get(100, 100) && d.mask.get(75, 70));
        assert!(d.interior_pixels > 13_000, "{}", d.interior_pixels);
    }
}

#[test]
fn open_table_is_a_table_without_margin() {
    let k = CameraIntrinsics::new(180.0, 180.0, 99.5, 79.5, W, H).unwrap();
    let mut z = vec![FLOOR; (W * H) as usize];
    for v in 60..90 {
        for u in 70..110 {
            z[(v * W + u) as usize] = FLOOR - 0.04;
        }
    }
    let f = RgbdFrame::new(rgb(W, H), DepthImage::from_metres(W, H, z).unwrap(), k).unwrap();
    let d = Workspace::detect(&f).unwrap();
    assert_eq!(d.kind, WorkspaceKind::Table);
    assert_eq!(d.wall_fraction, 0.0);
    assert_eq!(d.interior_pixels, (W * H) as usize);
}

/// A picker that pushes whenever it can (the clutter threshold at zero).
fn pushing_picker() -> Picker {
    Picker::builder()
        .policy(PolicyParams {
            t_global: 0.0,
            t_local: 0.0,
            ..PolicyParams::default()
        })
        .auto_workspace(Some(WorkspaceDetectParams::default()))
        .seed(3)
        .build()
        .unwrap()
}

#[test]
fn pushes_in_a_bin_never_end_in_a_wall() {
    // A heap in one corner of the bin, 7 cm from the walls (room behind it for the closed
    // fingers: a heap against the wall cannot be pushed from behind and is grasped instead).
    let boxes = [
        (45, 45, 75, 70, 0.05),
        (70, 50, 95, 75, 0.04),
        (45, 70, 70, 90, 0.06),
    ];
    let f = bin_frame(0.62, &boxes, &[]);
    let mut picker = pushing_picker();
    let (decision, trace) = picker.decide_traced(&f).unwrap();
    let d = trace.workspace.as_ref().expect("workspace detected");
    assert_eq!(d.kind, WorkspaceKind::Bin);
    let Decision::Push(p) = decision else {
        panic!("expected a push, got {decision:?}");
    };
    for q in [p.start, p.end, p.freest] {
        let (u, v) = q.to_index(W, H).unwrap();
        assert!(d.mask.get(u, v), "{q:?} outside the interior");
        assert!(!wall_or_outside(u, v), "{q:?} on a wall");
    }
}

#[test]
fn depth_holes_are_never_free_space_for_a_push() {
    // A large hole in the free part of the bin: without it the freest point would lie there.
    let hole = (110, 70, 170, 130);
    let f = bin_frame(0.62, &[(45, 45, 75, 75, 0.05)], &[hole]);
    let mut picker = pushing_picker();
    let (decision, trace) = picker.decide_traced(&f).unwrap();
    let Decision::Push(p) = decision else {
        panic!("expected a push, got {decision:?}");
    };
    let inside_hole = |q: Pixel| {
        (hole.0 as f64..hole.2 as f64).contains(&q.u)
            && (hole.1 as f64..hole.3 as f64).contains(&q.v)
    };
    assert!(
        !inside_hole(p.freest),
        "freest point {:?} in the hole",
        p.freest
    );
    assert!(!inside_hole(p.end), "push end {:?} in the hole", p.end);
    for c in &trace.candidates {
        assert!(
            !inside_hole(c.center),
            "grasp centre {:?} in the hole",
            c.center
        );
    }
    let fs = dispick::push::free_space(&f, 0.015).unwrap();
    for v in hole.1..hole.3 {
        for u in hole.0..hole.2 {
            assert_eq!(
                fs.distance[(v * W + u) as usize],
                0.0,
                "hole pixel ({u}, {v}) free"
            );
        }
    }
}

fn shared() -> Option<PathBuf> {
    let root = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/data/rgbd"
    ));
    if root.is_dir() {
        Some(root.to_path_buf())
    } else {
        eprintln!("skipping: ../shared/data/rgbd is absent (a user's clone has no shared/)");
        None
    }
}

/// Distance (pixels) from (u, v) to the nearest pixel of `m`, up to `max`.
fn near_mask(m: &Mask, u: f64, v: f64, max: i64) -> bool {
    let (u, v) = (u.round() as i64, v.round() as i64);
    (-max..=max).any(|dv| {
        (-max..=max).any(|du| {
            let (x, y) = (u + du, v + dv);
            x >= 0 && y >= 0 && m.get(x as u32, y as u32)
        })
    })
}

#[test]
fn shared_masked_frames_grasp_objects_with_the_detected_workspace() {
    let Some(root) = shared() else { return };
    let mut checked = 0;
    let mut names: Vec<PathBuf> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("mask.png").exists() && p.join("camera.json").exists())
        .collect();
    names.sort();
    for dir in names {
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let frame = RgbdFrame::load_dir(&dir).unwrap();
        let objects = Mask::load_png(dir.join("mask.png")).unwrap();
        let mut picker = Picker::variant(Variant::DisperseGrasp, 0).unwrap();
        picker.set_auto_workspace(Some(WorkspaceDetectParams::default()));
        let (decision, trace) = picker.decide_traced(&frame).unwrap();
        let d = trace.workspace.as_ref().expect("workspace detected");
        if name.contains("phoxi") {
            assert_eq!(d.kind, WorkspaceKind::Bin, "{name}");
        }
        // The M2T2 frame looks at the table at a steep slant (62 degrees): said, not fatal.
        let tilted = trace.quality.and_then(|q| q.plane_tilt_deg).unwrap_or(0.0) > 30.0;
        assert_eq!(name.contains("m2t2"), tilted, "{name}");
        let codes: Vec<&str> = trace.warnings.iter().map(|w| w.code.as_str()).collect();
        let expected: &[&str] = if tilted { &["tilted_camera"] } else { &[] };
        assert_eq!(codes, expected, "{name}: {:?}", trace.warnings);
        let q = trace.quality.expect("quality measured");
        assert!(
            q.support_fraction > 0.2 && q.support_residual_m < 0.006,
            "{name}: {q:?}"
        );
        let centre = match &decision {
            Decision::Grasp(c) => c.center,
            Decision::Push(p) => p.from,
            Decision::Done => panic!("{name}: objects are in view"),
        };
        assert!(
            near_mask(&objects, centre.u, centre.v, 2),
            "{name}: chosen centre {centre:?} is not on an object"
        );
        for c in trace.candidates.iter().take(picker.params().top_n) {
            assert!(
                near_mask(&objects, c.center.u, c.center.v, 2),
                "{name}: candidate centre {:?} is not on an object",
                c.center
            );
        }
        checked += 1;
    }
    assert!(checked >= 7, "only {checked} masked frames");
}

fn frame_from(z: Vec<f32>, fx: f64) -> RgbdFrame {
    let k = CameraIntrinsics::new(fx, fx, 99.5, 79.5, W, H).unwrap();
    RgbdFrame::new(rgb(W, H), DepthImage::from_metres(W, H, z).unwrap(), k).unwrap()
}

#[test]
fn garbage_frames_are_rejected_never_answered_confidently() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let n = (W * H) as usize;
    let random: Vec<f32> = (0..n).map(|_| rng.gen_range(0.3f32..1.5)).collect();
    let narrow: Vec<f32> = (0..n).map(|_| rng.gen_range(0.55f32..0.65)).collect();
    let mut ten = vec![f32::NAN; n];
    for (i, z) in ten.iter_mut().enumerate().take(10) {
        *z = 0.6 + i as f32 * 1e-3;
    }
    let table = bin_frame(0.75, &[(60, 60, 90, 80, 0.05)], &[])
        .depth()
        .data()
        .to_vec();
    let cases: Vec<(&str, RgbdFrame)> = vec![
        ("uniform random depth", frame_from(random, 180.0)),
        ("random depth in a 10 cm band", frame_from(narrow, 180.0)),
        ("10 valid pixels", frame_from(ten, 180.0)),
        ("depth 1e30 everywhere", frame_from(vec![1e30; n], 180.0)),
        ("fx = 1e-300", frame_from(table.clone(), 1e-300)),
        (
            "depth in millimetres read as metres",
            frame_from(table.iter().map(|z| z * 1000.0).collect(), 180.0),
        ),
    ];
    for (what, f) in cases {
        for v in Variant::ALL {
            let mut p = Picker::variant(v, 0).unwrap();
            p.set_auto_workspace(Some(WorkspaceDetectParams::default()));
            match p.decide_traced(&f) {
                Err(Error::Implausible(m)) => assert!(!m.is_empty()),
                Err(e) => panic!("{what}, {v}: expected Implausible, got {e}"),
                Ok((d, t)) => panic!(
                    "{what}, {v}: answered {} with warnings {:?}",
                    d.kind(),
                    t.warnings
                ),
            }
        }
    }
    // A sparse but real frame (one pixel in seven has depth) passes, with a warning.
    let mut sparse = bin_frame(0.75, &[(60, 60, 90, 80, 0.05)], &[])
        .depth()
        .data()
        .to_vec();
    for (i, z) in sparse.iter_mut().enumerate() {
        if i % 7 != 0 {
            *z = f32::NAN;
        }
    }
    let f = frame_from(sparse, 180.0);
    let mut p = Picker::variant(Variant::DisperseGrasp, 0).unwrap();
    let (_, t) = p.decide_traced(&f).unwrap();
    assert!(
        t.warnings.iter().any(|w| w.code == "low_valid_depth"),
        "{:?}",
        t.warnings
    );
}

#[test]
fn colour_hole_filling_removes_the_clutter_of_black_hole_patches() {
    // A grey table with one box; a black patch where the sensor gave no depth.
    let (w, h) = (W, H);
    let k = CameraIntrinsics::new(180.0, 180.0, 99.5, 79.5, w, h).unwrap();
    let hole = |u: u32, v: u32| (120..160).contains(&u) && (60..100).contains(&v);
    let mut z = vec![FLOOR; (w * h) as usize];
    for v in 0..h {
        for u in 0..w {
            if (40..70).contains(&u) && (50..90).contains(&v) {
                z[(v * w + u) as usize] = FLOOR - 0.05;
            }
            if hole(u, v) {
                z[(v * w + u) as usize] = f32::NAN;
            }
        }
    }
    let rgb = RgbImage::from_fn(w, h, |u, v| {
        if hole(u, v) {
            image::Rgb([0, 0, 0])
        } else if (40..70).contains(&u) && (50..90).contains(&v) {
            image::Rgb([200, 60, 40])
        } else {
            image::Rgb([128, 128, 136])
        }
    });
    let f = RgbdFrame::new(rgb, DepthImage::from_metres(w, h, z).unwrap(), k).unwrap();
    let local = |fill: bool| {
        let mut p = Picker::variant(Variant::DisperseGrasp, 0).unwrap();
        p.set_fill_colour_holes(fill);
        let (_, t) = p.decide_traced(&f).unwrap();
        let m = t.clutter_map.unwrap();
        m.local_disc(Pixel::new(140.0, 80.0), 25.0).unwrap()
    };
    let (raw, filled) = (local(false), local(true));
    assert!(
        filled < 0.5 * raw,
        "hole clutter {raw} -> {filled} after filling"
    );
}
