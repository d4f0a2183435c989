//! Tilted cameras: on the shared M2T2 frame (the table seen at ≈ 62°) the picker plans on the
//! virtual top-down view along the support normal and returns a grasp on an object that
//! approaches along −normal; top-down frames keep the paper's camera-axis planning.

use dispick::core::*;
use dispick::{Picker, Variant};
use std::path::{Path, PathBuf};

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

fn near_mask(m: &Mask, p: Pixel, max: i64) -> bool {
    let (u, v) = (p.u.round() as i64, p.v.round() as i64);
    (-max..=max).any(|dv| {
        (-max..=max).any(|du| {
            let (x, y) = (u + du, v + dv);
            x >= 0 && y >= 0 && m.get(x as u32, y as u32)
        })
    })
}

#[test]
fn tilted_shared_frame_is_planned_top_down_along_the_normal() {
    let Some(root) = shared() else { return };
    let dir = root.join("m2t2_realsense_00");
    if !dir.join("mask.png").exists() {
        eprintln!("skipping: {} absent", dir.display());
        return;
    }
    let frame = RgbdFrame::load_dir(&dir).unwrap();
    let objects = Mask::load_png(dir.join("mask.png")).unwrap();
    let plane = *frame.support().unwrap().plane().unwrap();
    let mut picker = Picker::variant(Variant::DisperseGrasp, 0).unwrap();
    picker.set_auto_workspace(Some(WorkspaceDetectParams::default()));
    let (decision, trace) = picker.decide_traced(&frame).unwrap();
    let td = trace.topdown.as_ref().expect("planned on a top-down view");
    assert!(
        (td.view.tilt_deg - 62.0).abs() < 4.0,
        "tilt {}",
        td.view.tilt_deg
    );
    assert!(td.view.valid_fraction > 0.3, "{:?}", td.view);
    let Decision::Grasp(c) = &decision else {
        panic!(
            "expected a grasp on the M2T2 table, got {}",
            decision.kind()
        )
    };
    let pose = td.grasp.as_ref().expect("grasp pose");
    // Approach along −normal (top-down in the world), closing axis parallel to the table.
    assert!((pose.approach_camera + plane.normal).norm() < 1e-6);
    assert!(pose.closing_axis_camera.dot(&plane.normal).abs() < 1e-6);
    // The grasp point is on an object: above the table, seen by the real pixel, on the mask.
    let h = plane.signed_distance(&c.point_camera_m);
    assert!(h > 0.005 && h < 0.3, "grasp {h} m above the table");
    assert!(
        near_mask(&objects, c.center, 3),
        "centre {:?} off the objects",
        c.center
    );
    let z = frame
        .depth()
        .median_around(c.center.u.round() as u32, c.center.v.round() as u32, 2)
        .expect("depth at the grasp centre");
    assert!(
        (f64::from(z) - c.depth_m).abs() < 0.02,
        "grasp depth {} vs the frame's {z}",
        c.depth_m
    );
    // Every ranked candidate is mapped back into the real image.
    for c in &trace.candidates {
        assert!(c.center.u >= -0.5 && c.center.u < f64::from(frame.width()));
        assert!(c.center.v >= -0.5 && c.center.v < f64::from(frame.height()));
    }
    assert_eq!(td.outline_px.len(), 32);

    // Off: the paper's camera-axis planning, no view in the trace.
    picker.set_topdown_view(None);
    let (_, trace) = picker.decide_traced(&frame).unwrap();
    assert!(trace.topdown.is_none());
}

#[test]
fn the_view_is_used_exactly_on_the_frames_warned_tilted() {
    let Some(root) = shared() else { return };
    let mut names: Vec<PathBuf> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("camera.json").exists())
        .collect();
    names.sort();
    let (mut flat, mut tilted) = (0, 0);
    for dir in names {
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let frame = RgbdFrame::load_dir(&dir).unwrap();
        let mut picker = Picker::variant(Variant::DisperseGrasp, 0).unwrap();
        picker.set_auto_workspace(Some(WorkspaceDetectParams::default()));
        let (_, trace) = picker.decide_traced(&frame).unwrap();
        let tilt = trace.quality.and_then(|q| q.plane_tilt_deg).unwrap();
        let warned = trace.warnings.iter().any(|w| w.code == "tilted_camera");
        assert_eq!(warned, tilt > 30.0, "{name}");
        assert_eq!(trace.topdown.is_some(), warned, "{name}: tilt {tilt:.1}");
        if warned {
            tilted += 1;
        } else {
            flat += 1;
        }
    }
    // The PhoXi and Primesense frames look down; M2T2 (62°) and some UOIS tables do not.
    assert!(flat >= 3 && tilted >= 1, "{flat} top-down, {tilted} tilted");
}
