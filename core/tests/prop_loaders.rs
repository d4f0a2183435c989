//! Property tests of the loaders on hostile bytes: `.npy` depth, 16-bit PNG depth, colour images,
//! camera.json and its depth-unit fields. No input may panic, and no case may make a single
//! allocate in all more than the documented bound (counted with `stats_alloc`):
//!
//! - `.npy`: at most 8 x the input length + 64 KiB (the shape is checked against the length
//!   before the pixels are allocated);
//! - images: at most 16 bytes x [`MAX_IMAGE_PIXELS`] + 1 MiB in all, and never more than 16 bytes
//!   per pixel that the PNG's length can inflate to;
//! - camera.json: at most 64 x the input length + 64 KiB.
//!
//! `cargo test` runs proptest's default 256 cases per property; `PROPTEST_CASES=10000` runs the
//! figure recorded in docs/RELIABILITY.md.

use dispick_core::{CameraIntrinsics, DepthImage, DepthUnits, MAX_IMAGE_PIXELS, decode_rgb};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};
use std::alloc::System;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// Runs `f` and returns the bytes it allocated (the sum of every allocation and growth). The
/// properties run one after the other in one test, so no other test thread allocates meanwhile.
fn allocated_by<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let region = Region::new(GLOBAL);
    let r = f();
    let c = region.change();
    (c.bytes_allocated + c.bytes_reallocated.max(0) as usize, r)
}

/// Bytes any image case may allocate in all: 16 bytes per pixel of the largest accepted image.
const IMAGE_BOUND: usize = 16 * MAX_IMAGE_PIXELS as usize + (1 << 20);

/// proptest's configuration: `PROPTEST_CASES` (default 256) cases per property.
fn runner() -> TestRunner {
    TestRunner::new(Config {
        failure_persistence: None,
        ..Config::default()
    })
}

fn npy_file(major: u8, header: &str, body: &[u8]) -> Vec<u8> {
    let mut v = b"\x93NUMPY".to_vec();
    v.push(major);
    v.push(0);
    if major == 1 {
        v.extend_from_slice(&(header.len() as u16).to_le_bytes());
    } else {
        v.extend_from_slice(&(header.len() as u32).to_le_bytes());
    }
    v.extend_from_slice(header.as_bytes());
    v.extend_from_slice(body);
    v
}

/// Headers built from the grammar numpy writes, with hostile values mixed in.
fn npy_header() -> impl Strategy<Value = String> {
    let descr = prop_oneof![
        Just("'<f4'".to_string()),
        Just("'<f8'".to_string()),
        Just("'>f4'".to_string()),
        Just("'<u2'".to_string()),
        Just("'|b1'".to_string()),
        Just("'<i8'".to_string()),
        "'[<>=|]?[a-z][0-9]{0,2}'",
        Just("3".to_string()),
    ];
    let dim = prop_oneof![
        0u64..20,
        Just(100_000),
        Just(u32::MAX as u64),
        Just(u64::MAX),
        0u64..5000,
    ];
    let shape = prop::collection::vec(dim, 0..4).prop_map(|d| {
        let s: Vec<String> = d.iter().map(u64::to_string).collect();
        match s.len() {
            1 => format!("({},)", s[0]),
            _ => format!("({})", s.join(", ")),
        }
    });
    let fortran = prop_oneof![Just("False"), Just("True"), Just("0"), Just("'no'")];
    (descr, fortran, shape, any::<bool>(), "[ ,}{'a-z]{0,4}").prop_map(
        |(d, f, s, reorder, junk)| {
            if reorder {
                format!("{{'shape': {s}, 'fortran_order': {f}, 'descr': {d}}}{junk}")
            } else {
                format!("{{'descr': {d}, 'fortran_order': {f}, 'shape': {s}, }}{junk}")
            }
        },
    )
}

fn check_npy(bytes: &[u8], scale: Option<f64>) -> Result<(), TestCaseError> {
    let (big, r) = allocated_by(|| DepthImage::from_npy_bytes(bytes, scale, "prop.npy"));
    if let Ok(d) = r {
        prop_assert!((d.width() as u64) * (d.height() as u64) <= MAX_IMAGE_PIXELS);
        prop_assert!(
            d.data()
                .iter()
                .all(|x| x.is_nan() || (*x > 0.0 && x.is_finite()))
        );
    }
    let bound = 8 * bytes.len() + (1 << 16);
    prop_assert!(
        big <= bound,
        "{} input bytes allocated {big} bytes",
        bytes.len()
    );
    Ok(())
}

/// A valid 16-bit grey PNG of `w` x `h`.
fn png16(w: u32, h: u32, seed: u16) -> Vec<u8> {
    let img = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(w, h, |u, v| {
        image::Luma([seed.wrapping_mul(31).wrapping_add((u * 7 + v * 13) as u16)])
    });
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
        .unwrap();
    out
}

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

fn check_png(bytes: &[u8]) -> Result<(), TestCaseError> {
    let (big, d) = allocated_by(|| {
        let d = DepthImage::from_png_bytes(bytes, 0.001, "prop.png");
        let _ = decode_rgb(bytes, "prop.png");
        d
    });
    if let Ok(d) = d {
        prop_assert!((d.width() as u64) * (d.height() as u64) <= MAX_IMAGE_PIXELS);
    }
    // The pixels a PNG's length can inflate to (8 per bit), at 16 bytes each.
    let inflate_bound = 16 * 8 * (1100 * bytes.len() + (1 << 16)) + (1 << 20);
    prop_assert!(
        big <= IMAGE_BOUND.min(inflate_bound),
        "{} PNG bytes allocated {big} bytes",
        bytes.len()
    );
    Ok(())
}

fn json_number() -> impl Strategy<Value = String> {
    prop_oneof![
        (-1e4f64..1e4).prop_map(|x| format!("{x}")),
        Just("0".into()),
        Just("-0".into()),
        Just("1e308".into()),
        Just("1e400".into()),
        Just("-1e-300".into()),
        Just("4294967296".into()),
        Just("18446744073709551616".into()),
        Just("100000".into()),
        (0u32..5000).prop_map(|x| x.to_string()),
        Just("\"640\"".into()),
        Just("null".into()),
        Just("[1]".into()),
        Just("{}".into()),
        Just("true".into()),
    ]
}

fn camera_json() -> impl Strategy<Value = String> {
    let key = prop_oneof![
        Just("fx"),
        Just("fy"),
        Just("cx"),
        Just("cy"),
        Just("width"),
        Just("height"),
        Just("depth_scale"),
        Just("depth_units"),
        Just("other"),
    ];
    let units = prop_oneof![
        Just("\"m\"".to_string()),
        Just("\"mm\"".to_string()),
        Just("\"cm\"".to_string()),
        Just("\"furlong\"".to_string()),
        Just("\"\"".to_string()),
    ];
    let entry = (key, json_number(), units).prop_map(|(k, n, u)| {
        if k == "depth_units" {
            format!("\"{k}\": {u}")
        } else {
            format!("\"{k}\": {n}")
        }
    });
    (prop::collection::vec(entry, 0..10), "[ ,}\\]]{0,2}")
        .prop_map(|(e, junk)| format!("{{{}}}{junk}", e.join(", ")))
}

fn npy_from_the_grammar() {
    let strategy = (
        prop_oneof![Just(1u8), Just(2u8), Just(3u8), any::<u8>()],
        npy_header(),
        prop_oneof![0usize..200, Just(1200), Just(1201), Just(9600)],
        any::<u8>(),
        prop_oneof![
            Just(None),
            Just(Some(0.001)),
            Just(Some(0.0)),
            Just(Some(f64::NAN)),
            Just(Some(1e300))
        ],
    );
    runner()
        .run(&strategy, |(major, header, body_len, fill, scale)| {
            let body = vec![fill; body_len];
            check_npy(&npy_file(major, &header, &body), scale)
        })
        .unwrap();
}

fn npy_mutations_of_a_valid_file() {
    let strategy = (
        (1u32..12, 1u32..12),
        prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..6),
        any::<prop::sample::Index>(),
        any::<bool>(),
        prop::collection::vec(any::<u8>(), 0..16),
    );
    let path = std::env::temp_dir().join(format!("dispick-prop-{}.npy", std::process::id()));
    runner()
        .run(&strategy, |((w, h), flips, cut, truncate, extra)| {
            let d = DepthImage::constant(w, h, 0.75).unwrap();
            d.save_npy(&path).unwrap();
            let mut bytes = std::fs::read(&path).unwrap();
            // The valid file itself loads back.
            prop_assert_eq!(
                DepthImage::from_npy_bytes(&bytes, None, "v.npy").unwrap(),
                d
            );
            for (i, b) in flips {
                let i = i.index(bytes.len());
                bytes[i] = b;
            }
            if truncate {
                bytes.truncate(cut.index(bytes.len() + 1));
            }
            bytes.extend_from_slice(&extra);
            check_npy(&bytes, None)
        })
        .unwrap();
    std::fs::remove_file(&path).ok();
}

fn npy_random_bytes() {
    let strategy = (any::<bool>(), prop::collection::vec(any::<u8>(), 0..300));
    runner()
        .run(&strategy, |(prefix, bytes)| {
            let mut v = if prefix {
                b"\x93NUMPY".to_vec()
            } else {
                Vec::new()
            };
            v.extend_from_slice(&bytes);
            check_npy(&v, None)
        })
        .unwrap();
}

fn png_mutations_of_a_valid_file() {
    let strategy = (
        (1u32..24, 1u32..24),
        any::<u16>(),
        prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..6),
        any::<prop::sample::Index>(),
        any::<bool>(),
    );
    runner()
        .run(&strategy, |((w, h), seed, flips, cut, truncate)| {
            let mut bytes = png16(w, h, seed);
            let d = DepthImage::from_png_bytes(&bytes, 0.001, "v.png");
            prop_assert!(d.is_ok(), "{:?}", d.err());
            for (i, b) in flips {
                let i = i.index(bytes.len());
                bytes[i] = b;
            }
            if truncate {
                bytes.truncate(cut.index(bytes.len() + 1));
            }
            check_png(&bytes)
        })
        .unwrap();
}

fn png_with_forged_dimensions() {
    let side = || {
        prop_oneof![
            1u32..5000,
            Just(0u32),
            Just(u32::MAX),
            Just(100_000u32),
            Just(16_384u32)
        ]
    };
    let strategy = (
        side(),
        side(),
        prop_oneof![Just(1u8), Just(8u8), Just(16u8), any::<u8>()],
        prop_oneof![Just(0u8), Just(2u8), Just(6u8), any::<u8>()],
    );
    runner()
        .run(&strategy, |(w, h, depth_bits, colour)| {
            let mut png = png16(2, 2, 1);
            png[16..20].copy_from_slice(&w.to_be_bytes());
            png[20..24].copy_from_slice(&h.to_be_bytes());
            png[24] = depth_bits;
            png[25] = colour;
            let crc = crc32(&png[12..29]);
            png[29..33].copy_from_slice(&crc.to_be_bytes());
            check_png(&png)?;
            prop_assert!(
                DepthImage::from_png_bytes(&png, 0.001, "f.png").is_err()
                    || (w, h, depth_bits, colour) == (2, 2, 16, 0)
            );
            Ok(())
        })
        .unwrap();
}

fn camera_json_and_depth_units() {
    runner()
        .run(&camera_json(), |text| {
            let (big, (k, u)) = allocated_by(|| {
                (
                    CameraIntrinsics::from_json_str(&text),
                    DepthUnits::from_json_str(&text, "camera.json"),
                )
            });
            if let Ok(k) = k {
                // Whatever was accepted satisfies the documented invariants.
                prop_assert!(k.validate().is_ok());
                prop_assert!((k.width as u64) * (k.height as u64) <= MAX_IMAGE_PIXELS);
                prop_assert!(k.fx > 0.0 && k.fx.is_finite());
            }
            if let Ok(u) = u {
                for s in [u.depth_scale, u.units_factor].into_iter().flatten() {
                    prop_assert!(s.is_finite() && s > 0.0);
                }
            }
            prop_assert!(
                big <= 64 * text.len() + (1 << 16),
                "{big} bytes for {text:?}"
            );
            Ok(())
        })
        .unwrap();
}

/// Every property, one after the other (so that the allocation counts are this thread's alone).
#[test]
fn loaders_survive_hostile_bytes() {
    let t = std::time::Instant::now();
    let cases = Config::default().cases;
    npy_from_the_grammar();
    npy_mutations_of_a_valid_file();
    npy_random_bytes();
    png_mutations_of_a_valid_file();
    png_with_forged_dimensions();
    camera_json_and_depth_units();
    println!(
        "loaders: 6 properties x {cases} cases = {} cases in {:.1} s",
        6 * cases,
        t.elapsed().as_secs_f64()
    );
}
