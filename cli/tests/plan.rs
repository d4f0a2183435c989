//! End-to-end tests of the `dispick` binary: `plan` and `clutter` on synthetic frames written to a
//! temporary folder and on every frame of `../shared/data/rgbd` (skipped when absent), and every
//! bad-input case (exit code 2, one line naming the file, nothing written).

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_dispick");

struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        let p = std::env::temp_dir().join(format!("dispick-cli-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
    fn path(&self, f: &str) -> PathBuf {
        self.0.join(f)
    }
    /// Names of the files in the folder (temporary files included).
    fn listing(&self) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(&self.0)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

const W: u32 = 160;
const H: u32 = 120;
const TABLE: f32 = 0.6;

/// Depth of a synthetic scene: a table at 0.6 m, two boxes and a few missing pixels.
fn scene_depth() -> Vec<f32> {
    let mut z = vec![TABLE; (W * H) as usize];
    for v in 0..H {
        for u in 0..W {
            let i = (v * W + u) as usize;
            if (40..80).contains(&v) && (60..80).contains(&u) {
                z[i] = 0.55;
            }
            if (30..50).contains(&v) && (110..140).contains(&u) {
                z[i] = 0.56;
            }
            if u < 3 && v < 3 {
                z[i] = 0.0;
            }
        }
    }
    z
}

fn scene_rgb() -> image::RgbImage {
    let z = scene_depth();
    image::RgbImage::from_fn(W, H, |u, v| {
        let d = z[(v * W + u) as usize];
        if d > 0.0 && d < 0.59 {
            image::Rgb([200, (u * 5 % 255) as u8, 40])
        } else {
            let c = if (u / 8 + v / 8) % 2 == 0 { 120 } else { 140 };
            image::Rgb([c, c, c + 20])
        }
    })
}

fn camera_json(w: u32, h: u32, extra: &str) -> String {
    format!(
        r#"{{"fx": 150.0, "fy": 150.0, "cx": {}, "cy": {}, "width": {w}, "height": {h}{extra}}}"#,
        (w as f64 - 1.0) / 2.0,
        (h as f64 - 1.0) / 2.0
    )
}

fn write_npy(path: &Path, w: u32, h: u32, z: Vec<f32>) {
    let a = ndarray::Array2::from_shape_vec((h as usize, w as usize), z).unwrap();
    ndarray_npy::write_npy(path, &a).unwrap();
}

fn write_depth_png_mm(path: &Path, z: &[f32]) {
    let raw: Vec<u16> = z.iter().map(|&d| (d * 1000.0).round() as u16).collect();
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(W, H, raw)
        .unwrap()
        .save(path)
        .unwrap();
}

/// A scene folder laid out like `../shared/data/rgbd/<scene>/`.
fn scene_dir(name: &str) -> TempDir {
    let t = TempDir::new(name);
    scene_rgb().save(t.path("color.png")).unwrap();
    write_npy(&t.path("depth.npy"), W, H, scene_depth());
    std::fs::write(t.path("camera.json"), camera_json(W, H, "")).unwrap();
    t
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn ok_json(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON document")
}

/// Checks the documented keys of a `plan` document and their consistency.
fn check_plan_doc(doc: &Value, width: u32, height: u32) {
    for k in [
        "decision",
        "reason",
        "grasp",
        "push",
        "clutter",
        "candidates",
        "timing_ms",
        "load_ms",
    ] {
        assert!(doc.get(k).is_some(), "missing key {k} in {doc}");
    }
    let decision = doc["decision"].as_str().unwrap();
    assert!(["grasp", "push", "done"].contains(&decision), "{decision}");
    for k in ["clutter", "grasp", "push", "total"] {
        let t = doc["timing_ms"][k].as_f64().unwrap();
        assert!(t >= 0.0 && t.is_finite(), "timing {k} = {t}");
    }
    let t = &doc["timing_ms"];
    assert!(t["total"].as_f64().unwrap() >= t["clutter"].as_f64().unwrap());
    assert!(doc["load_ms"].as_f64().unwrap() > 0.0);
    assert!(doc["clutter"]["global"].as_f64().unwrap() > 1.0);
    assert!(doc["clutter"]["local"].is_array());
    let in_frame = |p: &Value| {
        let (u, v) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
        (-0.5..width as f64).contains(&u) && (-0.5..height as f64).contains(&v)
    };
    let cands = doc["candidates"].as_array().unwrap();
    for c in cands {
        for k in [
            "center_px",
            "angle_rad",
            "opening_px",
            "opening_m",
            "depth_m",
            "gdi",
            "gdi_plus",
            "score",
            "point_camera_m",
        ] {
            assert!(c.get(k).is_some(), "candidate lacks {k}");
        }
        assert!(in_frame(&c["center_px"]));
        assert_eq!(c["point_camera_m"].as_array().unwrap().len(), 3);
    }
    match decision {
        "grasp" => {
            assert!(doc["push"].is_null());
            let g = &doc["grasp"];
            let i = doc["chosen"].as_u64().unwrap() as usize;
            assert_eq!(g, &cands[i]);
            assert!(g["opening_m"].as_f64().unwrap() > 0.0);
        }
        "push" => {
            assert!(doc["grasp"].is_null());
            let p = &doc["push"];
            for k in [
                "start_px",
                "end_px",
                "freest_px",
                "start_camera_m",
                "end_camera_m",
                "safe",
            ] {
                assert!(p.get(k).is_some(), "push lacks {k}");
            }
            assert!(in_frame(&p["start_px"]) && in_frame(&p["freest_px"]));
            assert!(p["safe"].is_boolean());
        }
        _ => assert!(doc["grasp"].is_null() && doc["push"].is_null()),
    }
}

/// Asserts exit code 2, one line on stderr naming `needle` (a file name) and nothing on stdout.
fn check_bad(out: &Output, needle: &str) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert!(out.stdout.is_empty(), "stdout on error: {:?}", out.stdout);
    let line = err.trim_end();
    assert!(
        !line.is_empty() && !line.contains('\n'),
        "not one line: {err:?}"
    );
    assert!(line.contains(needle), "{line:?} does not name {needle:?}");
    line.to_string()
}

#[test]
fn plan_on_a_scene_folder_prints_the_documented_json() {
    let t = scene_dir("dir");
    let doc = ok_json(&run(&["plan", s(&t.0), "--background", "0.6"]));
    check_plan_doc(&doc, W, H);
    assert!(!doc["candidates"].as_array().unwrap().is_empty());
    assert_eq!(doc["variant"], "disperse-grasp");
    assert_eq!(doc["frame"]["width"], W);
}

#[test]
fn explicit_files_write_json_and_overlay_of_the_frame_size() {
    let t = scene_dir("files");
    let (json, png) = (t.path("out.json"), t.path("out.png"));
    let out = run(&[
        "plan",
        "--color",
        s(&t.path("color.png")),
        "--depth",
        s(&t.path("depth.npy")),
        "--camera",
        s(&t.path("camera.json")),
        "--workspace",
        "5,5,155,115",
        "--seed",
        "3",
        "--json",
        s(&json),
        "--overlay",
        s(&png),
    ]);
    let doc = ok_json(&out);
    check_plan_doc(&doc, W, H);
    let written: Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(written, doc);
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (W, H));
    // The overlay is not the colour image: the heat map and the drawings changed it.
    assert_ne!(img.to_rgb8(), scene_rgb());
    assert!(!t.listing().iter().any(|f| f.ends_with(".tmp")));
}

#[test]
fn every_variant_and_a_depth_png_with_its_unit() {
    let t = scene_dir("variants");
    write_depth_png_mm(&t.path("depth.png"), &scene_depth());
    for v in [
        "baseline",
        "grasp-optim",
        "grasp-optim-adaptive",
        "disperse-grasp",
    ] {
        let doc = ok_json(&run(&[
            "plan",
            "--color",
            s(&t.path("color.png")),
            "--depth",
            s(&t.path("depth.png")),
            "--depth-scale",
            "0.001",
            "--camera",
            s(&t.path("camera.json")),
            "--background",
            "0.6",
            "--variant",
            v,
        ]));
        check_plan_doc(&doc, W, H);
        assert_eq!(doc["variant"], v);
        if v != "disperse-grasp" {
            assert_ne!(doc["decision"], "push", "{v} is grasp-only");
        }
    }
    // The same scene through the npy gives the same decision (depth is exact in millimetres).
    let a = ok_json(&run(&["plan", s(&t.0), "--background", "0.6"]));
    let b = ok_json(&run(&[
        "plan",
        "--color",
        s(&t.path("color.png")),
        "--depth",
        s(&t.path("depth.png")),
        "--depth-scale",
        "0.001",
        "--camera",
        s(&t.path("camera.json")),
        "--background",
        "0.6",
    ]));
    assert_eq!(a["decision"], b["decision"]);
    assert_eq!(
        a["candidates"].as_array().unwrap().len(),
        b["candidates"].as_array().unwrap().len()
    );
}

#[test]
fn background_file_and_config_overrides() {
    let t = scene_dir("config");
    write_npy(&t.path("empty.npy"), W, H, vec![TABLE; (W * H) as usize]);
    let base = ok_json(&run(&[
        "plan",
        s(&t.0),
        "--background",
        s(&t.path("empty.npy")),
    ]));
    check_plan_doc(&base, W, H);
    // An empty config is the variant itself.
    std::fs::write(t.path("empty.toml"), "").unwrap();
    let same = ok_json(&run(&[
        "plan",
        s(&t.0),
        "--background",
        s(&t.path("empty.npy")),
        "--config",
        s(&t.path("empty.toml")),
    ]));
    assert_eq!(same["candidates"], base["candidates"]);
    assert_eq!(same["decision"], base["decision"]);
    // A global-clutter threshold above any score makes the scene sparse: grasp the best.
    std::fs::write(
        t.path("params.toml"),
        "[policy]\nt_global = 100.0\n[gdi]\nhct_m = 0.01\ngripper = { max_opening_m = 0.12 }\n[push]\nmax_length_m = 0.2\n",
    )
    .unwrap();
    let doc = ok_json(&run(&[
        "plan",
        s(&t.0),
        "--background",
        "0.6",
        "--config",
        s(&t.path("params.toml")),
    ]));
    assert_eq!(doc["decision"], "grasp");
    assert_eq!(doc["reason"], "sparse_scene");
    assert!(doc["grasp"]["opening_m"].as_f64().unwrap() <= 0.12 + 1e-12);
    // Unknown keys, bad values and bad TOML name the file.
    for (body, needle) in [
        ("[policy]\nt_globl = 1.0\n", "t_globl"),
        ("[policy]\ntop_n = 0\n", "top_n"),
        ("[grasp]\nhct_m = 0.01\n", "[grasp]"),
        ("[gdi\n", "TOML"),
        ("[gdi]\nhct_m = \"high\"\n", "gdi"),
    ] {
        std::fs::write(t.path("bad.toml"), body).unwrap();
        let out = run(&["plan", s(&t.0), "--config", s(&t.path("bad.toml"))]);
        let line = check_bad(&out, "bad.toml");
        assert!(line.contains(needle), "{line:?} lacks {needle:?}");
    }
}

#[test]
fn bad_input_exits_2_naming_the_file_and_writes_nothing() {
    let t = scene_dir("bad");
    let (json, png) = (t.path("out.json"), t.path("out.png"));
    let color = t.path("color.png");
    let depth = t.path("depth.npy");
    let camera = t.path("camera.json");
    let plan = |c: &Path, d: &Path, k: &Path, extra: &[&str]| {
        let mut a = vec![
            "plan".to_string(),
            "--color".into(),
            s(c).into(),
            "--depth".into(),
            s(d).into(),
            "--camera".into(),
            s(k).into(),
            "--json".into(),
            s(&json).into(),
            "--overlay".into(),
            s(&png).into(),
        ];
        a.extend(extra.iter().map(|x| x.to_string()));
        Command::new(BIN).args(&a).output().unwrap()
    };
    let before = t.listing();
    // Missing files.
    check_bad(&plan(&t.path("nope.png"), &depth, &camera, &[]), "nope.png");
    check_bad(&plan(&color, &t.path("nope.npy"), &camera, &[]), "nope.npy");
    check_bad(
        &plan(&color, &depth, &t.path("nope.json"), &[]),
        "nope.json",
    );
    // Unreadable / malformed files.
    std::fs::write(t.path("garbage.png"), b"not a png at all").unwrap();
    std::fs::write(t.path("garbage.npy"), b"\x93NUMPY garbage").unwrap();
    check_bad(
        &plan(&t.path("garbage.png"), &depth, &camera, &[]),
        "garbage.png",
    );
    check_bad(
        &plan(&color, &t.path("garbage.npy"), &camera, &[]),
        "garbage.npy",
    );
    std::fs::write(t.path("depth.txt"), b"1 2 3").unwrap();
    check_bad(
        &plan(&color, &t.path("depth.txt"), &camera, &[]),
        "depth.txt",
    );
    // Mismatched sizes.
    write_npy(&t.path("small.npy"), 80, 60, vec![TABLE; 80 * 60]);
    let line = check_bad(
        &plan(&color, &t.path("small.npy"), &camera, &[]),
        "small.npy",
    );
    assert!(line.contains("80x60"), "{line}");
    image::RgbImage::new(100, 100)
        .save(t.path("square.png"))
        .unwrap();
    check_bad(
        &plan(&t.path("square.png"), &depth, &camera, &[]),
        "square.png",
    );
    check_bad(
        &plan(
            &color,
            &depth,
            &camera,
            &["--background", s(&t.path("small.npy"))],
        ),
        "small.npy",
    );
    // A depth PNG without a unit.
    write_depth_png_mm(&t.path("depth_mm.png"), &scene_depth());
    let line = check_bad(
        &plan(&color, &t.path("depth_mm.png"), &camera, &[]),
        "depth_mm.png",
    );
    assert!(line.contains("--depth-scale"), "{line}");
    // camera.json without fx / cy, or not JSON.
    for (name, body, needle) in [
        (
            "nofx.json",
            r#"{"fy": 150, "cx": 79.5, "cy": 59.5, "width": 160, "height": 120}"#,
            "fx",
        ),
        (
            "nocy.json",
            r#"{"fx": 150, "fy": 150, "cx": 79.5, "width": 160, "height": 120}"#,
            "cy",
        ),
        ("notjson.json", "fx = 150", "JSON"),
        (
            "badfx.json",
            r#"{"fx": -1, "fy": 150, "cx": 79.5, "cy": 59.5, "width": 160, "height": 120}"#,
            "fx",
        ),
    ] {
        std::fs::write(t.path(name), body).unwrap();
        let line = check_bad(&plan(&color, &depth, &t.path(name), &[]), name);
        assert!(line.contains(needle), "{line}");
    }
    // Bad option values.
    check_bad(
        &plan(&color, &depth, &camera, &["--workspace", "0,0,500,10"]),
        "--workspace",
    );
    check_bad(
        &plan(&color, &depth, &camera, &["--background=-3"]),
        "--background",
    );
    check_bad(
        &plan(&color, &depth, &camera, &["--depth-scale", "0"]),
        "--depth-scale",
    );
    // A folder without depth.
    let empty = TempDir::new("bad-empty");
    scene_rgb().save(empty.path("color.png")).unwrap();
    std::fs::write(empty.path("camera.json"), camera_json(W, H, "")).unwrap();
    check_bad(&run(&["plan", s(&empty.0)]), "depth.npy");
    check_bad(&run(&["plan", s(&t.path("no-such-dir"))]), "no-such-dir");
    // None of the failures wrote an output (or left a temporary file).
    let mut after = t.listing();
    after.retain(|f| !before.contains(f));
    let made: Vec<&String> = after
        .iter()
        .filter(|f| f.starts_with("out") || f.ends_with(".tmp"))
        .collect();
    assert!(made.is_empty(), "written on failure: {made:?}");
    // An unwritable output: exit 2 naming it, and the other output is not written either.
    let out = Command::new(BIN)
        .args([
            "plan",
            s(&t.0),
            "--json",
            s(&json),
            "--overlay",
            s(&t.path("missing-folder").join("o.png")),
        ])
        .output()
        .unwrap();
    check_bad(&out, "o.png");
    assert!(!json.exists());
}

#[test]
fn clutter_subcommand_writes_map_and_heat_png() {
    let t = TempDir::new("clutter");
    scene_rgb().save(t.path("c.png")).unwrap();
    let (npy, heat) = (t.path("map.npy"), t.path("heat.png"));
    let doc = ok_json(&run(&[
        "clutter",
        s(&t.path("c.png")),
        "--npy",
        s(&npy),
        "--png",
        s(&heat),
    ]));
    for k in ["global", "height", "width", "ms"] {
        assert!(doc.get(k).is_some(), "missing {k}");
    }
    assert_eq!(
        (doc["width"].as_u64(), doc["height"].as_u64()),
        (Some(W as u64), Some(H as u64))
    );
    let map: ndarray::Array2<f32> = ndarray_npy::read_npy(&npy).unwrap();
    assert_eq!(map.dim(), (H as usize, W as usize));
    let mean = map.iter().map(|&x| x as f64).sum::<f64>() / map.len() as f64;
    assert!((mean - doc["global"].as_f64().unwrap()).abs() < 1e-6);
    let img = image::open(&heat).unwrap();
    assert_eq!((img.width(), img.height()), (W, H));
    check_bad(&run(&["clutter", s(&t.path("none.png"))]), "none.png");
    image::RgbImage::new(4, 4).save(t.path("tiny.png")).unwrap();
    check_bad(&run(&["clutter", s(&t.path("tiny.png"))]), "tiny.png");
}

#[test]
fn every_shared_rgbd_frame() {
    let root = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/data/rgbd"
    ));
    if !root.is_dir() {
        eprintln!("skipping: ../shared absent");
        return;
    }
    let t = TempDir::new("shared");
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("camera.json").exists())
        .collect();
    dirs.sort();
    assert!(!dirs.is_empty());
    for d in &dirs {
        let cam: Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("camera.json")).unwrap()).unwrap();
        let (w, h) = (
            cam["width"].as_u64().unwrap() as u32,
            cam["height"].as_u64().unwrap() as u32,
        );
        let name = d.file_name().unwrap().to_string_lossy().into_owned();
        let png = t.path(&format!("{name}.png"));
        let doc = ok_json(&run(&["plan", s(d), "--overlay", s(&png)]));
        check_plan_doc(&doc, w, h);
        assert_ne!(doc["decision"], "done", "{name}: objects are in view");
        let img = image::open(&png).unwrap();
        assert_eq!((img.width(), img.height()), (w, h), "{name}");
    }
}

/// `--workspace auto` is the default and reported; `none` and a rectangle stay available.
#[test]
fn workspace_modes_are_reported() {
    let t = scene_dir("wsmodes");
    let doc = ok_json(&run(&["plan", s(&t.0)]));
    assert_eq!(doc["workspace"]["mode"], "auto", "{}", doc["workspace"]);
    assert_eq!(doc["workspace"]["detected"]["kind"], "table");
    assert!(doc["quality"]["support_fraction"].as_f64().unwrap() > 0.5);
    assert!(doc["quality"]["support_residual_m"].as_f64().unwrap() < 1e-3);
    assert!(doc["warnings"].as_array().unwrap().is_empty());
    let doc = ok_json(&run(&["plan", s(&t.0), "--workspace", "none"]));
    assert_eq!(doc["workspace"]["mode"], "none");
    assert_eq!(doc["workspace"]["pixels"], W * H);
    let doc = ok_json(&run(&["plan", s(&t.0), "--workspace", "10,10,150,110"]));
    assert_eq!(doc["workspace"]["mode"], "rect");
    assert_eq!(
        doc["workspace"]["bounds_px"],
        serde_json::json!([10, 10, 150, 110])
    );
    let out = run(&["plan", s(&t.0), "--workspace", "atuo"]);
    assert_eq!(out.status.code(), Some(2));
}

/// Random depth is refused as bad input (exit 2), never answered.
#[test]
fn random_depth_is_an_implausible_frame() {
    let t = scene_dir("random");
    let mut x = 12345u64;
    let z: Vec<f32> = (0..W * H)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            0.3 + (x >> 40) as f32 / (1u64 << 24) as f32
        })
        .collect();
    write_npy(&t.path("depth.npy"), W, H, z);
    let out = run(&["plan", s(&t.0)]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("implausible"));
    assert!(out.stdout.is_empty());
}

/// `--hand-eye` adds the robot object: a camera 0.6 m above the table in front of a UR10.
#[test]
fn hand_eye_gives_reachable_ur10_joints() {
    let t = scene_dir("handeye");
    let he = t.path("he.json");
    std::fs::write(
        &he,
        r#"{"camera_to_base": [[1,0,0,0.8],[0,-1,0,0],[0,0,-1,0.6],[0,0,0,1]]}"#,
    )
    .unwrap();
    let doc = ok_json(&run(&[
        "plan",
        s(&t.0),
        "--hand-eye",
        s(&he),
        "--robot",
        "ur10",
    ]));
    let r = &doc["robot"];
    assert_eq!(r["model"], "ur10");
    assert_eq!(r["reachable"], true, "{r}");
    assert_eq!(r["joints"].as_array().unwrap().len(), 6);
    assert!(r["motion_s"].as_f64().unwrap() > 0.0);
    let m = r["tcp_base"].as_array().unwrap();
    assert_eq!(m.len(), 4);
    // The TCP is at or just below the table top (z = 0), pointing down.
    let z = m[2][3].as_f64().unwrap();
    assert!((-0.03..0.05).contains(&z), "{z}");
    assert!((m[2][2].as_f64().unwrap() + 1.0).abs() < 1e-6);
    // Joints given explicitly; eye-in-hand needs them; a bad file names itself.
    let doc = ok_json(&run(&[
        "plan",
        s(&t.0),
        "--hand-eye",
        s(&he),
        "--joints",
        "3.1,-1.5,1.5,-1.6,-1.57,0",
    ]));
    assert_eq!(doc["robot"]["reachable"], true);
    std::fs::write(
        &he,
        r#"{"camera_to_flange": [[1,0,0,0],[0,1,0,0.08],[0,0,1,0.05],[0,0,0,1]]}"#,
    )
    .unwrap();
    let out = run(&["plan", s(&t.0), "--hand-eye", s(&he)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--joints"));
    std::fs::write(
        &he,
        r#"{"camera_to_base": [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}"#,
    )
    .unwrap();
    let out = run(&["plan", s(&t.0), "--hand-eye", s(&he)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("he.json"));
    let out = run(&["plan", s(&t.0), "--hand-eye", s(&he), "--joints", "1,2,3"]);
    assert_eq!(out.status.code(), Some(2));
}

/// Garbage that used to give "done: empty" or a confident grasp: a focal length of 1e-300, depth
/// of 1e30 m everywhere, ten valid pixels. Each exits 2 and prints no decision.
#[test]
fn garbage_frames_exit_2_without_a_decision() {
    let cases: Vec<(&str, String, Vec<f32>)> = vec![
        (
            "fx",
            r#"{"fx": 1e-300, "fy": 1e-300, "cx": 79.5, "cy": 59.5, "width": 160, "height": 120}"#
                .into(),
            scene_depth(),
        ),
        ("far", camera_json(W, H, ""), vec![1e30; (W * H) as usize]),
        ("ten", camera_json(W, H, ""), {
            let mut z = vec![0.0f32; (W * H) as usize];
            for (i, v) in z.iter_mut().enumerate().take(10) {
                *v = 0.6 + i as f32 * 1e-3;
            }
            z
        }),
    ];
    for (name, cam, z) in cases {
        let t = scene_dir(&format!("garbage-{name}"));
        std::fs::write(t.path("camera.json"), cam).unwrap();
        write_npy(&t.path("depth.npy"), W, H, z);
        let out = run(&["plan", s(&t.0)]);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{name}: {}",
            String::from_utf8_lossy(&out.stdout)
        );
        assert!(out.stdout.is_empty(), "{name}");
    }
}
