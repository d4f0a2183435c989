//! The experiment runner end to end: shards run as separate processes and merged equal the
//! single run; a killed run resumed loses and duplicates no trial; the demo writes its pictures.

use std::path::{Path, PathBuf};
use std::process::Command;

fn dispick() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dispick"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dispick-exp-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run_ok(cmd: &mut Command) -> serde_json::Value {
    let out = cmd.output().expect("run dispick");
    assert!(
        out.status.success(),
        "{:?} failed: {}",
        cmd,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

/// The deterministic content of a trials.jsonl (wall-clock planning time zeroed), sorted.
fn canonical(path: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut v: Vec<serde_json::Value> = text
        .lines()
        .map(|l| {
            let mut j: serde_json::Value = serde_json::from_str(l).unwrap();
            j["planning_ms"] = 0.into();
            j
        })
        .collect();
    v.sort_by_key(|j| {
        (
            j["config"].to_string(),
            j["heap"].as_u64(),
            j["action_index"].as_u64(),
        )
    });
    v
}

const ARGS: [&str; 8] = [
    "experiment",
    "vgn",
    "--trials",
    "2",
    "--only",
    "disperse-grasp/seed0",
    "--resolution",
    "160x120",
];

#[test]
fn three_shards_merged_equal_the_single_run() {
    let single = tmp("single");
    run_ok(
        dispick()
            .args(ARGS)
            .arg("--quiet")
            .arg("--out")
            .arg(&single),
    );
    let shards = tmp("shards");
    let children: Vec<_> = (0..3)
        .map(|i| {
            dispick()
                .args(ARGS)
                .args([
                    "--quiet",
                    "--threads",
                    "1",
                    "--shard",
                    &format!("{i}/3"),
                    "--out",
                ])
                .arg(&shards)
                .spawn()
                .unwrap()
        })
        .collect();
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    let merged = tmp("merged");
    let dirs: Vec<PathBuf> = (0..3)
        .map(|i| shards.join(format!("shard-{i}-of-3")))
        .collect();
    run_ok(
        dispick()
            .args(["merge", "vgn", "--trials", "2", "--out"])
            .arg(&merged)
            .args(&dirs),
    );
    // The single run may have simulated extra heaps past the cut; compare the cut runs.
    run_ok(
        dispick()
            .args(["merge", "vgn", "--trials", "2", "--out"])
            .arg(single.join("cut"))
            .arg(&single),
    );
    let a = canonical(&single.join("cut/trials.jsonl"));
    let b = canonical(&merged.join("trials.jsonl"));
    assert!(!a.is_empty());
    assert_eq!(a, b);
    let sa: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(single.join("cut/summary.json")).unwrap())
            .unwrap();
    let sb: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(merged.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(
        sa["configs"][0]["metrics"]["gs"],
        sb["configs"][0]["metrics"]["gs"]
    );
    assert!(merged.join("vgn.png").exists() && merged.join("results.md").exists());
    for d in [single, shards, merged] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn resume_after_a_torn_write_loses_and_duplicates_nothing() {
    let full = tmp("full");
    run_ok(dispick().args(ARGS).arg("--quiet").arg("--out").arg(&full));
    let want = canonical(&full.join("trials.jsonl"));
    // Simulate a kill in the middle of appending: keep the first heap and half a line.
    let text = std::fs::read_to_string(full.join("trials.jsonl")).unwrap();
    let first_heap = text
        .lines()
        .take_while(|l| l.contains("\"heap\":0,"))
        .map(|l| format!("{l}\n"))
        .collect::<String>();
    let torn = tmp("torn");
    std::fs::create_dir_all(&torn).unwrap();
    let next = text.lines().nth(first_heap.lines().count()).unwrap_or("");
    std::fs::write(
        torn.join("trials.jsonl"),
        format!("{first_heap}{}", &next[..next.len() / 2]),
    )
    .unwrap();
    // Without --resume the folder is refused.
    let out = dispick()
        .args(ARGS)
        .arg("--quiet")
        .arg("--out")
        .arg(&torn)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    run_ok(
        dispick()
            .args(ARGS)
            .args(["--quiet", "--resume", "--out"])
            .arg(&torn),
    );
    // Every trial of the uninterrupted run is there exactly once (the resumed run may have
    // simulated one more heap in its last batch of two).
    let got = canonical(&torn.join("trials.jsonl"));
    let key = |j: &serde_json::Value| (j["heap"].as_u64(), j["action_index"].as_u64());
    let mut keys: Vec<_> = got.iter().map(key).collect();
    keys.dedup();
    assert_eq!(keys.len(), got.len(), "duplicated trials");
    for w in &want {
        assert!(got.contains(w), "lost trial {w}");
    }
    for d in [full, torn] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn demo_clears_a_small_heap_and_writes_pictures() {
    let out = tmp("demo");
    let v = run_ok(
        dispick()
            .args(["demo", "--seed", "3", "--objects", "3", "--quiet", "--out"])
            .arg(&out),
    );
    assert!(v["actions"].as_u64().unwrap() >= 1);
    assert!(out.join("step_01.png").exists() && out.join("step_01_scene.png").exists());
    let bad = dispick().args(["demo", "--objects", "0"]).output().unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn a_sim_config_sets_the_cell_and_is_checked() {
    let dir = tmp("simcfg");
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let empty = write("empty.toml", "");
    let weak = write("weak.toml", "[gripper]\ngrip_force_n = 2.0\n");
    let run = |cfg: Option<&Path>, out: &str| {
        let out = dir.join(out);
        let mut c = dispick();
        c.args(ARGS).arg("--out").arg(&out).arg("--quiet");
        if let Some(p) = cfg {
            c.arg("--sim-config").arg(p);
        }
        run_ok(&mut c);
        out
    };
    // An empty file is the default cell: the same trials.
    let a = run(None, "default");
    let b = run(Some(&empty), "empty");
    assert_eq!(
        canonical(&a.join("trials.jsonl")),
        canonical(&b.join("trials.jsonl"))
    );
    // A 2 N grip is a different cell: recorded in the manifest, and the run differs.
    let c = run(Some(&weak), "weak");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(c.join("manifest.json")).unwrap()).unwrap();
    assert!(
        manifest["sim_config"]
            .as_str()
            .is_some_and(|t| t.contains("grip_force_n"))
    );
    assert_ne!(
        canonical(&a.join("trials.jsonl")),
        canonical(&c.join("trials.jsonl"))
    );
    // A typo and a value the simulator refuses are errors that name the setting.
    for (text, needle) in [
        ("[gripper]\ngrip_forse_n = 20.0\n", "gripper.grip_forse_n"),
        ("[gripper]\ngrip_force_n = -1.0\n", "grip_force_n"),
        ("[gripper\n", "sim-config"),
    ] {
        let bad = write("bad.toml", text);
        let out = dispick()
            .args(ARGS)
            .arg("--out")
            .arg(dir.join("bad"))
            .arg("--sim-config")
            .arg(&bad)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{text:?} accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{text:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
