//! Regression tests of hostile inputs to the loaders: forged sizes, misleading npy files, and the
//! one depth-scale rule. A forged size must fail before anything is allocated, and every depth
//! file goes through the one rule (stored value x scale = metres): a missing, invalid or
//! contradictory scale is an error, not a guess (docs/RELIABILITY.md).

use dispick_core::{DepthImage, DepthUnits, Error, RgbImage, RgbdFrame};
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dispick-hostile-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn npy(header: &str, body: &[u8]) -> Vec<u8> {
    let mut v = b"\x93NUMPY\x01\x00".to_vec();
    v.extend_from_slice(&(header.len() as u16).to_le_bytes());
    v.extend_from_slice(header.as_bytes());
    v.extend_from_slice(body);
    v
}

fn f4_header(shape: &str) -> String {
    format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape}, }}")
}

/// CRC-32 of PNG chunks (ISO 3309), to forge headers that decoders accept.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A PNG of `w` x `h` pixels per its (valid, CRC-correct) header, with a 1x1 image's data.
fn forged_png(w: u32, h: u32) -> Vec<u8> {
    let mut png = Vec::new();
    RgbImage::new(1, 1)
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    png[16..20].copy_from_slice(&w.to_be_bytes());
    png[20..24].copy_from_slice(&h.to_be_bytes());
    let crc = crc32(&png[12..29]);
    png[29..33].copy_from_slice(&crc.to_be_bytes());
    png
}

fn write_scene(dir: &Path, camera: &str) {
    std::fs::write(dir.join("camera.json"), camera).unwrap();
    RgbImage::new(16, 12).save(dir.join("color.png")).unwrap();
}

const CAMERA: &str = r#"{"fx": 50, "fy": 50, "cx": 7.5, "cy": 5.5, "width": 16, "height": 12}"#;

#[test]
fn npy_claiming_a_huge_shape_is_an_error_not_an_allocation() {
    let d = tmp("huge");
    let p = d.join("depth.npy");
    std::fs::write(&p, npy(&f4_header("(100000, 100000)"), &[0; 64])).unwrap();
    let t = std::time::Instant::now();
    let e = DepthImage::load_npy(&p).unwrap_err().to_string();
    assert!(t.elapsed().as_secs_f64() < 1.0);
    assert!(
        e.contains("depth.npy") && e.contains("100000x100000"),
        "{e}"
    );
    // Under the caps but larger than the file: truncated, named with both sizes.
    std::fs::write(&p, npy(&f4_header("(2000, 2000)"), &[0; 64])).unwrap();
    let e = DepthImage::load_npy(&p).unwrap_err().to_string();
    assert!(
        e.contains("needs 16000000 data bytes, the file has 64"),
        "{e}"
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn npy_errors_say_what_is_wrong() {
    let d = tmp("npy");
    let p = d.join("depth.npy");
    let cases: Vec<(Vec<u8>, &str)> = vec![
        (npy(&f4_header("(3, 4)"), &[0; 40]), "truncated"),
        (npy(&f4_header("(3, 4, 1)"), &[0; 48]), "3-D"),
        (npy(&f4_header("(12,)"), &[0; 48]), "1-D"),
        (npy(&f4_header("(3, 4)"), &[0; 52]), "trailing bytes"),
        (
            npy(
                "{'descr': '<i4', 'fortran_order': False, 'shape': (3, 4), }",
                &[0; 48],
            ),
            "not a depth type",
        ),
    ];
    for (bytes, want) in cases {
        std::fs::write(&p, bytes).unwrap();
        let e = DepthImage::load_npy(&p).unwrap_err().to_string();
        assert!(e.contains(want), "{e:?} lacks {want:?}");
        assert!(!e.contains("incorrect descriptor"), "{e}");
        assert!(e.starts_with(&p.display().to_string()), "{e}");
    }
    // A float64 file still loads.
    let body: Vec<u8> = (0..12)
        .flat_map(|i| (0.5 + i as f64).to_le_bytes())
        .collect();
    std::fs::write(
        &p,
        npy(
            "{'descr': '<f8', 'fortran_order': False, 'shape': (3, 4), }",
            &body,
        ),
    )
    .unwrap();
    let z = DepthImage::load_npy(&p).unwrap();
    assert_eq!((z.width(), z.height(), z.at(1, 0)), (4, 3, 1.5));
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn colour_size_is_checked_before_decoding() {
    let d = tmp("colour");
    write_scene(&d, CAMERA);
    DepthImage::constant(16, 12, 0.5)
        .unwrap()
        .save_npy(d.join("depth.npy"))
        .unwrap();
    // A 60-byte PNG claiming 10000x10000: refused on its header, not decoded.
    std::fs::write(d.join("color.png"), forged_png(10_000, 10_000)).unwrap();
    let e = RgbdFrame::load_dir(&d).unwrap_err().to_string();
    assert!(e.contains("color.png") && e.contains("10000x10000"), "{e}");
    // Under the caps, the size is compared with camera.json before decoding.
    std::fs::write(d.join("color.png"), forged_png(640, 480)).unwrap();
    let e = RgbdFrame::load_dir(&d).unwrap_err().to_string();
    assert!(e.contains("640x480 but the camera is 16x12"), "{e}");
    // Without a camera to compare with, a PNG far too short for the size it claims is refused
    // before its 4000x4000 buffer is allocated.
    std::fs::write(d.join("color.png"), forged_png(4000, 4000)).unwrap();
    let e = dispick_core::load_rgb(d.join("color.png"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("cannot hold 4000x4000"), "{e}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn camera_json_sizes_are_capped() {
    let e = dispick_core::CameraIntrinsics::from_json_str(
        r#"{"fx": 50, "fy": 50, "cx": 7.5, "cy": 5.5, "width": 100000, "height": 100000}"#,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("100000x100000"), "{e}");
}

#[test]
fn one_depth_scale_rule_for_npy_and_png() {
    let d = tmp("scale");
    // Millimetres in a float .npy, with depth_scale in camera.json: the scale applies.
    let mm = DepthImage::constant(16, 12, 500.0).unwrap();
    mm.save_npy(d.join("depth.npy")).unwrap();
    write_scene(
        &d,
        r#"{"fx": 50, "fy": 50, "cx": 7.5, "cy": 5.5, "width": 16, "height": 12,
            "depth_scale": 0.001}"#,
    );
    let f = RgbdFrame::load_dir(&d).unwrap();
    assert!((f.depth().at(2, 2) - 0.5).abs() < 1e-6);
    // depth_units = "mm" is the same rule.
    write_scene(
        &d,
        r#"{"fx": 50, "fy": 50, "cx": 7.5, "cy": 5.5, "width": 16, "height": 12,
            "depth_units": "mm"}"#,
    );
    let f = RgbdFrame::load_dir(&d).unwrap();
    assert!((f.depth().at(2, 2) - 0.5).abs() < 1e-6);
    // The explicit scale overrides camera.json.
    let f = RgbdFrame::load_dir_with_depth_scale(&d, Some(0.0001)).unwrap();
    assert!((f.depth().at(2, 2) - 0.05).abs() < 1e-6);
    // 0, negative and NaN are rejected wherever they come from, for .npy too.
    for bad in ["0", "-0.001", "1e400"] {
        write_scene(
            &d,
            &format!(
                r#"{{"fx": 50, "fy": 50, "cx": 7.5, "cy": 5.5, "width": 16, "height": 12,
                    "depth_scale": {bad}}}"#
            ),
        );
        let e = RgbdFrame::load_dir_with_depth_scale(&d, Some(0.001))
            .unwrap_err()
            .to_string();
        assert!(e.contains("camera.json"), "{bad}: {e}");
    }
    write_scene(&d, CAMERA);
    for bad in [0.0, f64::NAN, -1.0, f64::INFINITY] {
        let e = RgbdFrame::load_dir_with_depth_scale(&d, Some(bad)).unwrap_err();
        assert!(
            matches!(&e, Error::InvalidParameter(p) if p.name == "depth_scale"),
            "{bad}: {e}"
        );
    }
    // Contradicting fields are an error.
    let e = DepthUnits::from_json_str(r#"{"depth_units": "m", "depth_scale": 0.001}"#, "c.json")
        .unwrap_err()
        .to_string();
    assert!(e.contains("contradicts"), "{e}");
    let e = DepthUnits::from_json_str(r#"{"depth_units": "furlong"}"#, "c.json")
        .unwrap_err()
        .to_string();
    assert!(e.contains("furlong"), "{e}");
    // A PNG needs a unit; the same scale gives the same metres as the .npy.
    std::fs::remove_file(d.join("depth.npy")).unwrap();
    DepthImage::constant(16, 12, 0.5)
        .unwrap()
        .save_png_u16(d.join("depth.png"), 0.001)
        .unwrap();
    assert!(RgbdFrame::load_dir(&d).is_err());
    let f = RgbdFrame::load_dir_with_depth_scale(&d, Some(0.001)).unwrap();
    assert!((f.depth().at(2, 2) - 0.5).abs() < 1e-6);
    std::fs::remove_dir_all(&d).ok();
}

/// A bad parameter is a typed error naming the field, and the camera's intrinsics keep their own
/// variant.
#[test]
fn parameter_errors_name_the_field() {
    let p = dispick_core::WorkspaceDetectParams {
        wall_margin_m: -0.1,
        ..Default::default()
    };
    let e = p.validate().unwrap_err();
    assert_eq!(e.name, "wall_margin_m");
    assert!(
        e.to_string()
            .starts_with("invalid parameter `wall_margin_m`: "),
        "{e}"
    );
    let e = dispick_core::CameraIntrinsics::new(-1.0, 600.0, 320.0, 240.0, 640, 480).unwrap_err();
    assert!(
        matches!(&e, Error::InvalidIntrinsics(p) if p.name == "fx"),
        "{e}"
    );
}
