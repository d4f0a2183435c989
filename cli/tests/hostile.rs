//! Regression tests of the `dispick` binary against a careless or hostile user: outputs that are
//! links, devices, inputs or named twice; merges of mismatched, repeated or corrupted shards;
//! sizes that would allocate gigabytes; option values out of range. Bad input must end in a
//! one-line error and exit code 2, never in a replaced input, link or device, or in an allocation
//! the caps should have refused (docs/RELIABILITY.md, "Findings and their fixes").

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_dispick");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dispick-hostile-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run dispick")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Exit code 2 with a one-line message containing `needle`.
fn bad(out: &Output, needle: &str) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert!(err.contains(needle), "{err:?} lacks {needle:?}");
    err
}

const W: u32 = 96;
const H: u32 = 72;

/// A small scene folder: a table at 0.6 m with a box.
fn scene(name: &str) -> PathBuf {
    let d = tmp(name);
    std::fs::write(
        d.join("camera.json"),
        format!(r#"{{"fx": 90, "fy": 90, "cx": 47.5, "cy": 35.5, "width": {W}, "height": {H}}}"#),
    )
    .unwrap();
    image::RgbImage::from_fn(W, H, |u, v| image::Rgb([(u * 2) as u8, (v * 3) as u8, 80]))
        .save(d.join("color.png"))
        .unwrap();
    let mut z = vec![0.6f32; (W * H) as usize];
    for v in 25..45 {
        for u in 35..60 {
            z[(v * W + u) as usize] = 0.55;
        }
    }
    dispick::core::DepthImage::from_metres(W, H, z)
        .unwrap()
        .save_npy(d.join("depth.npy"))
        .unwrap();
    d
}

#[test]
fn outputs_follow_links_and_never_replace_inputs_or_devices() {
    let d = scene("out");
    let real = d.join("real.json");
    std::fs::write(&real, "old").unwrap();
    let link = d.join("link.json");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let out = run(&["plan", s(&d), "--json", s(&link)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        std::fs::read_to_string(&real)
            .unwrap()
            .contains("\"decision\"")
    );
    // A device stays a device.
    let out = run(&["plan", s(&d), "--json", "/dev/null"]);
    assert!(out.status.success());
    assert!(!std::fs::metadata("/dev/null").unwrap().is_file());
    if Path::new("/dev/full").exists() {
        let out = run(&["plan", s(&d), "--json", "/dev/full"]);
        bad(&out, "/dev/full: cannot write");
        assert!(!std::fs::metadata("/dev/full").unwrap().is_file());
    }
    // The same file twice, or an input, is refused before anything is written.
    let x = d.join("x.png");
    let out = run(&["plan", s(&d), "--json", s(&x), "--overlay", s(&x)]);
    bad(&out, "--overlay");
    assert!(!x.exists());
    let camera = d.join("camera.json");
    let before = std::fs::read(&camera).unwrap();
    let out = run(&["plan", s(&d), "--json", s(&camera)]);
    bad(&out, "refusing to overwrite an input");
    assert_eq!(std::fs::read(&camera).unwrap(), before);
    let out = run(&[
        "clutter",
        s(&d.join("color.png")),
        "--png",
        s(&d.join("color.png")),
    ]);
    bad(&out, "refusing to overwrite an input");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn outputs_into_a_fifo_are_written_not_replaced() {
    let d = scene("fifo");
    let fifo = d.join("out.fifo");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("skipped: no mkfifo");
        return;
    }
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    let out = run(&["plan", s(&d), "--json", s(&fifo)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got = reader.join().unwrap();
    assert!(got.contains("\"decision\""), "{got}");
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn sizes_from_untrusted_input_are_capped() {
    let d = scene("sizes");
    // A depth.npy claiming 100000x100000 with a 64-byte body.
    let header = "{'descr': '<f4', 'fortran_order': False, 'shape': (100000, 100000), }";
    let mut npy = b"\x93NUMPY\x01\x00".to_vec();
    npy.extend_from_slice(&(header.len() as u16).to_le_bytes());
    npy.extend_from_slice(header.as_bytes());
    npy.extend_from_slice(&[0; 64]);
    std::fs::write(d.join("depth.npy"), npy).unwrap();
    let out = run(&["plan", s(&d)]);
    bad(&out, "depth.npy");
    // experiment --resolution 100000x100000 is refused before a camera is built.
    let out = run(&[
        "experiment",
        "vgn",
        "--resolution",
        "100000x100000",
        "--out",
        s(&d.join("exp")),
    ]);
    bad(&out, "at most");
    // clutter on an image over the pixel cap: refused from its header.
    let big = d.join("big.png");
    image::GrayImage::new(5000, 5000).save(&big).unwrap();
    let out = run(&["clutter", s(&big)]);
    bad(&out, "5000x5000");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn one_depth_scale_rule_and_option_values() {
    let d = scene("scale");
    for v in ["0", "nan", "-1", "inf"] {
        let out = run(&["plan", s(&d), &format!("--depth-scale={v}")]);
        bad(&out, "--depth-scale");
    }
    let cam = std::fs::read_to_string(d.join("camera.json")).unwrap();
    std::fs::write(
        d.join("camera.json"),
        cam.replace('}', r#", "depth_scale": 0}"#),
    )
    .unwrap();
    let out = run(&["plan", s(&d)]);
    bad(&out, "camera.json");
    std::fs::write(d.join("camera.json"), &cam).unwrap();
    let out = run(&["plan", s(&d), "--background", "plnae"]);
    bad(
        &out,
        "neither `plane`, a distance in metres, nor an existing depth file",
    );
    let cfg = d.join("params.toml");
    std::fs::write(&cfg, "[policy]\nt_global = -1.0\n").unwrap();
    let out = run(&["plan", s(&d), "--config", s(&cfg)]);
    bad(&out, "policy.t_global");
    std::fs::write(&cfg, "[gdi]\nkmeans_max_iterations = 1000000000\n").unwrap();
    let out = run(&["plan", s(&d), "--config", s(&cfg)]);
    bad(&out, "gdi.kmeans_max_iterations");
    let out = run(&["experiment", "vgn", "--threads", "0"]);
    bad(&out, "threads");
    std::fs::remove_dir_all(&d).ok();
}

const ARGS: [&str; 9] = [
    "experiment",
    "vgn",
    "--trials",
    "1",
    "--only",
    "disperse-grasp/seed0",
    "--resolution",
    "96x72",
    "--quiet",
];

#[test]
fn merge_checks_its_shards() {
    let root = tmp("merge");
    for i in 0..2 {
        let out = Command::new(BIN)
            .args(ARGS)
            .args([
                "--seed",
                "11",
                "--shard",
                &format!("{i}/2"),
                "--out",
                s(&root),
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let s0 = root.join("shard-0-of-2");
    let s1 = root.join("shard-1-of-2");
    assert!(s0.join("manifest.json").exists());
    let trials0 = std::fs::read(s0.join("trials.jsonl")).unwrap();
    let merged = root.join("merged");
    let ok = run(&["merge", "vgn", s(&s0), s(&s1), "--out", s(&merged)]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&ok.stdout).unwrap();
    assert_eq!(doc["inputs"][0]["skipped"]["torn_last_line"], false);
    // Merging again into the earlier merge output is allowed.
    let again = run(&["merge", "vgn", s(&s0), s(&s1), "--out", s(&merged)]);
    assert!(again.status.success());
    // --out equal to an input: refused, the shard untouched.
    bad(
        &run(&["merge", "vgn", s(&s0), s(&s1), "--out", s(&s0)]),
        "refusing to overwrite an input",
    );
    assert_eq!(std::fs::read(s0.join("trials.jsonl")).unwrap(), trials0);
    // Another run's folder that is not an input is not overwritten either.
    bad(
        &run(&["merge", "vgn", s(&s0), "--out", s(&s1)]),
        "holds a run of its own",
    );
    // Wrong experiment, wrong seed, a repeated or a missing shard.
    bad(
        &run(&[
            "merge",
            "table",
            s(&s0),
            s(&s1),
            "--out",
            s(&root.join("t")),
        ]),
        "not `table`",
    );
    bad(
        &run(&[
            "merge",
            "vgn",
            "--seed",
            "12",
            s(&s0),
            s(&s1),
            "--out",
            s(&root.join("t")),
        ]),
        "--seed 11, not 12",
    );
    bad(
        &run(&["merge", "vgn", s(&s0), s(&s0), "--out", s(&root.join("t"))]),
        "given twice",
    );
    bad(
        &run(&["merge", "vgn", s(&s0), "--out", s(&root.join("t"))]),
        "shard 1/2 not given",
    );
    // --out onto an existing file.
    let file = root.join("file");
    std::fs::write(&file, "x").unwrap();
    bad(
        &run(&["merge", "vgn", s(&s0), s(&s1), "--out", s(&file)]),
        "exists and is not a folder",
    );
    // fit-k never writes its model over the trials it reads.
    let t0 = s0.join("trials.jsonl");
    bad(
        &run(&["fit-k", s(&t0), "--out", s(&t0)]),
        "refusing to overwrite an input",
    );
    assert_eq!(std::fs::read(&t0).unwrap(), trials0);
    // Garbage in the middle of a shard's file is an error naming the line; a torn last line is
    // reported and dropped.
    let text = String::from_utf8(trials0.clone()).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines.insert(1, "{\"not\": \"a record\"}");
    std::fs::write(s0.join("trials.jsonl"), lines.join("\n") + "\n").unwrap();
    bad(
        &run(&["merge", "vgn", s(&s0), s(&s1), "--out", s(&merged)]),
        "trials.jsonl:2: not a trial record",
    );
    std::fs::write(
        s0.join("trials.jsonl"),
        format!("{text}{{\"experiment\": \"vg"),
    )
    .unwrap();
    let ok = run(&["merge", "vgn", s(&s0), s(&s1), "--out", s(&merged)]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&ok.stdout).unwrap();
    assert_eq!(doc["inputs"][0]["skipped"]["torn_last_line"], true);
    // --resume with another seed is refused.
    bad(
        &Command::new(BIN)
            .args(ARGS)
            .args([
                "--seed",
                "12",
                "--shard",
                "0/2",
                "--resume",
                "--out",
                s(&root),
            ])
            .output()
            .unwrap(),
        "--resume of a different run",
    );
    std::fs::remove_dir_all(&root).ok();
}
