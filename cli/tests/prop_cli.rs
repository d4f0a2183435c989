//! Property tests of the command line's untrusted inputs: `params.toml` (`--config`),
//! `trials.jsonl` (`merge`, `fit-k`, `--resume`), argument lists as the binary parses them, and
//! the option values checked after parsing. No input may panic, and no case may allocate in all
//! more than its documented bound (counted with `stats_alloc`): 64 MiB for building a picker from
//! a parameter file, 32 x the input length + 1 MiB for trials.jsonl, 4 MiB for an argument list.
//!
//! `cargo test` runs proptest's default 256 cases per property; `PROPTEST_CASES=10000` runs the
//! figure recorded in docs/RELIABILITY.md.

use clap::Parser;
use dispick::{Variant, core::PixelRect};
use dispick_cli::cli::{Cli, Command};
use dispick_cli::experiment::records::parse_trials;
use dispick_cli::experiment::runner::Shard;
use dispick_cli::limits;
use dispick_cli::plan::{build_picker_from_str, check_plan_outputs, parse_workspace};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};
use std::alloc::System;
use std::path::Path;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// Bytes allocated by `f` (every allocation and growth). The properties run one after the other
/// in one test, so no other test thread allocates meanwhile.
fn allocated_by<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let region = Region::new(GLOBAL);
    let r = f();
    let c = region.change();
    (c.bytes_allocated + c.bytes_reallocated.max(0) as usize, r)
}

fn runner() -> TestRunner {
    TestRunner::new(Config {
        failure_persistence: None,
        ..Config::default()
    })
}

fn toml_value() -> impl Strategy<Value = String> {
    prop_oneof![
        (-1e6f64..1e6).prop_map(|x| format!("{x:?}")),
        any::<i64>().prop_map(|x| x.to_string()),
        (0u64..100).prop_map(|x| x.to_string()),
        Just("-1".to_string()),
        Just("0".to_string()),
        Just("1_000_000_000".to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e308".to_string()),
        Just("true".to_string()),
        Just("\"three\"".to_string()),
        Just("[1, 2]".to_string()),
        Just("{ pixels = 18.0 }".to_string()),
        Just("{ metres = 0.02 }".to_string()),
        Just("{ fixed = 10 }".to_string()),
        Just("\"from_context\"".to_string()),
        Just("{ fixed = 1000000000 }".to_string()),
        Just("\"fixed6\"".to_string()),
        Just("{ max_opening_m = -1 }".to_string()),
        Just("{}".to_string()),
    ]
}

fn toml_key() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "hct_m",
        "lct",
        "gripper",
        "k_policy",
        "k_max",
        "kmeans_restarts",
        "kmeans_max_iterations",
        "kmeans_tolerance_px",
        "sample_fraction",
        "min_samples",
        "max_samples",
        "angle_mode",
        "center_depth_radius",
        "free_median_radius",
        "gdi_plus_cut",
        "t_global",
        "t_local",
        "top_n",
        "max_consecutive_failures",
        "disperse",
        "free_tolerance_m",
        "gap_depth_m",
        "max_length_m",
        "push_height_m",
        "keep_distance_map",
        "typo",
    ])
}

fn toml_doc() -> impl Strategy<Value = String> {
    let table = prop::sample::select(vec!["gdi", "policy", "push", "other", "gdi.gripper"]);
    let entries = prop::collection::vec((toml_key(), toml_value()), 0..5);
    (
        prop::collection::vec((table, entries), 0..4),
        "[\\[\\]= a-z\"]{0,3}",
    )
        .prop_map(|(tables, junk)| {
            let mut s = String::new();
            for (t, es) in tables {
                s.push_str(&format!("[{t}]\n"));
                for (k, v) in es {
                    s.push_str(&format!("{k} = {v}\n"));
                }
            }
            s.push_str(&junk);
            s
        })
}

/// (accepted, refused) counts of a property, printed so that a run shows both sides were hit.
type Tally = std::cell::Cell<(usize, usize)>;

fn bump(t: &Tally, ok: bool) {
    let (a, r) = t.get();
    t.set(if ok { (a + 1, r) } else { (a, r + 1) });
}

fn toml_config() -> (usize, usize) {
    let tally = Tally::default();
    let strategy = (toml_doc(), prop::sample::select(Variant::ALL.to_vec()));
    runner()
        .run(&strategy, |(text, variant)| {
            let (big, r) =
                allocated_by(|| build_picker_from_str(variant, 1, &text, Path::new("params.toml")));
            bump(&tally, r.is_ok());
            match r {
                Ok(p) => {
                    let pp = p.params();
                    prop_assert!(pp.t_global >= 0.0 && pp.t_global.is_finite());
                    prop_assert!(pp.t_local >= 0.0 && pp.t_local.is_finite());
                    prop_assert!(pp.top_n >= 1 && pp.top_n <= limits::MAX_POLICY_COUNT);
                }
                Err(e) => {
                    let m = e.one_line();
                    prop_assert!(m.starts_with("params.toml:"), "{m}");
                    prop_assert!(!m.contains('\n'));
                }
            }
            prop_assert!(big <= 64 << 20, "{big} bytes for {text:?}");
            Ok(())
        })
        .unwrap();
    tally.get()
}

/// A record as `dispick experiment` writes it, from a few varying fields.
fn record(config: &str, heap: u64, index: usize, actions: usize, extra: bool) -> String {
    let mut v = serde_json::json!({
        "experiment": "table", "config": config, "protocol": "paper", "base_seed": 11,
        "heap": heap, "heap_seed": 99, "heap_objects": 5, "heap_actions": actions,
        "action_index": index, "action": if index + 1 == actions { "done" } else { "grasp" },
        "reason": "sparse_scene", "objects_before": 5, "success": true, "multi_pick": false,
        "lifted": 1, "lost": 0, "global_clutter": 2.0, "local_clutter": null,
        "area_fraction": 0.1, "k": 5, "planning_ms": 12.5, "robot_s": 4.0, "sim_s": 1.0
    });
    if extra {
        v["added_by_a_later_version"] = serde_json::json!({"any": [1, 2]});
    }
    v.to_string()
}

#[derive(Clone, Debug)]
enum Line {
    Record {
        config: &'static str,
        heap: u64,
        index: usize,
        actions: usize,
        extra: bool,
    },
    Garbage(String),
    Empty,
}

fn line() -> impl Strategy<Value = Line> {
    prop_oneof![
        8 => (
            prop::sample::select(vec!["baseline", "disperse-grasp"]),
            0u64..4,
            0usize..4,
            1usize..4,
            any::<bool>()
        )
            .prop_map(|(config, heap, index, actions, extra)| Line::Record {
                config,
                heap,
                index,
                actions,
                extra
            }),
        1 => "[^\n]{0,40}".prop_map(Line::Garbage),
        1 => Just(Line::Empty),
    ]
}

fn trials_jsonl() -> (usize, usize) {
    let tally = Tally::default();
    let strategy = (
        prop::collection::vec(line(), 0..24),
        any::<prop::sample::Index>(),
        any::<bool>(),
    );
    runner()
        .run(&strategy, |(lines, cut, torn)| {
            let mut text = String::new();
            for l in &lines {
                match l {
                    Line::Record {
                        config,
                        heap,
                        index,
                        actions,
                        extra,
                    } => text.push_str(&record(config, *heap, *index, *actions, *extra)),
                    Line::Garbage(g) => text.push_str(g),
                    Line::Empty => {}
                }
                text.push('\n');
            }
            if torn && !text.is_empty() {
                // A kill in the middle of the last write.
                text.pop();
                let keep = text.rfind('\n').map_or(0, |i| i + 1);
                let cut = keep + cut.index(text.len() - keep + 1);
                text.truncate(text.floor_char_boundary(cut));
            }
            let (big, r) =
                allocated_by(|| parse_trials(text.as_bytes(), Path::new("trials.jsonl")));
            let torn_tail = !text.is_empty() && !text.ends_with('\n');
            let count = text.lines().count();
            let garbage_inside = text.lines().enumerate().any(|(i, l)| {
                let last_torn = torn_tail && i + 1 == count;
                !l.trim().is_empty()
                    && !last_torn
                    && serde_json::from_str::<dispick_cli::experiment::records::TrialRecord>(l)
                        .is_err()
            });
            bump(&tally, r.is_ok());
            match r {
                Ok((heaps, report)) => {
                    prop_assert!(!garbage_inside, "garbage accepted: {text:?}");
                    for rs in heaps.values() {
                        prop_assert_eq!(rs.len(), rs[0].heap_actions);
                        for (i, r) in rs.iter().enumerate() {
                            prop_assert_eq!(r.action_index, i);
                        }
                    }
                    prop_assert!(report.records <= lines.len());
                }
                Err(e) => {
                    prop_assert!(garbage_inside, "{e} on {text:?}");
                    prop_assert!(e.to_string().starts_with("trials.jsonl:"), "{e}");
                }
            }
            prop_assert!(big <= 32 * text.len() + (1 << 20), "{big} bytes");
            Ok(())
        })
        .unwrap();
    tally.get()
}

fn token() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "plan",
            "clutter",
            "demo",
            "experiment",
            "merge",
            "fit-k",
            "table",
            "vgn",
            "k-ablation",
            "--threads",
            "--resolution",
            "--shard",
            "--trials",
            "--seed",
            "--out",
            "--json",
            "--overlay",
            "--depth-scale",
            "--background",
            "--workspace",
            "--variant",
            "--config",
            "--color",
            "--depth",
            "--camera",
            "--only",
            "--quiet",
            "--resume",
            "--objects",
            "--npy",
            "--png",
            "--k-max",
            "--help",
            "--version",
            "-h",
            "--",
            "plane",
            "0",
            "-1",
            "2",
            "640x480",
            "100000x100000",
            "0x0",
            "1/2",
            "2/2",
            "0/0",
            "nan",
            "inf",
            "1e309",
            "0.001",
            "-0.0",
            "1,2,3,4",
            "0,0,99999,99999",
            "baseline",
            "disperse-grasp",
            "x.json",
            "/dev/null",
            "",
            " ",
            "=",
            "--threads=0",
            "--seed=-5",
            "--trials=18446744073709551616",
        ])
        .prop_map(str::to_string),
        "[ -~]{0,12}",
    ]
}

/// Checks of a parsed command that need no file: the option validators it will call.
fn validate(cmd: &Command) -> Result<(), TestCaseError> {
    match cmd {
        Command::Experiment(a) => {
            if let Ok((w, h)) = limits::parse_resolution(&a.resolution) {
                prop_assert!((w as u64) * (h as u64) <= dispick::core::MAX_IMAGE_PIXELS);
            }
            prop_assert!(a.threads >= 1 && a.threads <= limits::MAX_THREADS);
            if let Some(s) = &a.shard
                && let Ok(sh) = Shard::parse(s)
            {
                prop_assert!(sh.index < sh.count);
            }
        }
        Command::Plan(a) => {
            // `auto` and `none` are keywords; anything else must parse as a rectangle or be an
            // error, never a panic.
            if !["auto", "none"].contains(&a.workspace.trim()) {
                let _ = parse_workspace(&a.workspace, 640, 480);
            }
            let _ = check_plan_outputs(a);
        }
        _ => {}
    }
    Ok(())
}

/// An argument list: a subcommand with its positional arguments, then option pairs (a fifth of
/// them with a token in place of the option name), sometimes a stray token.
fn argv() -> impl Strategy<Value = Vec<String>> {
    let sub = prop::sample::select(vec![
        vec!["plan", "scene"],
        vec![
            "plan", "--color", "c.png", "--depth", "d.npy", "--camera", "c.json",
        ],
        vec!["clutter", "img.png"],
        vec!["experiment", "vgn"],
        vec!["experiment", "table"],
        vec!["merge", "vgn", "a", "b", "--out", "m"],
        vec!["fit-k", "trials.jsonl"],
        vec!["demo"],
    ]);
    let option = prop::sample::select(vec![
        "--threads",
        "--resolution",
        "--shard",
        "--trials",
        "--seed",
        "--out",
        "--json",
        "--overlay",
        "--depth-scale",
        "--background",
        "--workspace",
        "--variant",
        "--config",
        "--only",
        "--objects",
        "--npy",
        "--png",
        "--k-max",
        "--overlay-candidates",
    ]);
    let pair = (prop::bool::weighted(0.8), option, token()).prop_map(|(named, o, v)| {
        if named {
            vec![o.to_string(), v]
        } else {
            vec![v]
        }
    });
    (sub, prop::collection::vec(pair, 0..4)).prop_map(|(sub, pairs)| {
        let mut v: Vec<String> = sub.into_iter().map(str::to_string).collect();
        v.extend(pairs.into_iter().flatten());
        v
    })
}

fn argument_lists() -> (usize, usize) {
    let tally = Tally::default();
    let strategy = prop_oneof![argv(), prop::collection::vec(token(), 0..8)];
    runner()
        .run(&strategy, |args| {
            let argv = std::iter::once("dispick".to_string()).chain(args);
            let (big, r) = allocated_by(|| Cli::try_parse_from(argv));
            bump(&tally, r.is_ok());
            if let Ok(cli) = r {
                validate(&cli.command)?;
            }
            prop_assert!(big <= 4 << 20, "{big} bytes");
            Ok(())
        })
        .unwrap();
    tally.get()
}

fn option_values() {
    let strategy = ("[ -~]{0,16}", "[0-9x, /-]{0,12}");
    runner()
        .run(&strategy, |(any_text, digits)| {
            for s in [&any_text, &digits] {
                if let Ok((w, h)) = limits::parse_resolution(s) {
                    prop_assert!(w >= 64 && h >= 48);
                    prop_assert!((w as u64) * (h as u64) <= dispick::core::MAX_IMAGE_PIXELS);
                }
                if let Ok(n) = limits::parse_threads(s) {
                    prop_assert!((1..=limits::MAX_THREADS).contains(&n));
                }
                if let Ok(sh) = Shard::parse(s) {
                    prop_assert!(sh.index < sh.count);
                }
                if let Ok(r) = parse_workspace(s, 64, 48) {
                    prop_assert!(r.u1 <= 64 && r.v1 <= 48);
                    prop_assert_eq!(PixelRect::new(r.u0, r.v0, r.u1, r.v1).ok(), Some(r));
                }
            }
            Ok(())
        })
        .unwrap();
}

/// Every property, one after the other (so that the allocation counts are this thread's alone).
#[test]
fn command_line_inputs_survive_hostile_values() {
    let t = std::time::Instant::now();
    let cases = Config::default().cases;
    let toml = toml_config();
    let trials = trials_jsonl();
    let argv = argument_lists();
    option_values();
    println!(
        "command line: 4 properties x {cases} cases = {} cases in {:.1} s; (accepted, refused): \
         params.toml {toml:?}, trials.jsonl {trials:?}, argument lists {argv:?}",
        4 * cases,
        t.elapsed().as_secs_f64()
    );
    for (name, (a, r)) in [
        ("params.toml", toml),
        ("trials.jsonl", trials),
        ("argument lists", argv),
    ] {
        assert!(
            a > 0 && r > 0,
            "{name}: the generator hit only one side ({a}, {r})"
        );
    }
}
