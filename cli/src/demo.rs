//! `dispick demo`: one simulated heap cleared by Disperse+Grasp, with a picture per step.

use dispick::core::Decision;
use dispick::{Picker, Variant};
use dispick_eval::{HeapLabels, HeapSetup, Protocol, metrics, removed, run_heap};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

/// Arguments of `dispick demo`.
#[derive(clap::Args, Debug, Clone)]
pub struct DemoArgs {
    /// Seed of the heap and of every decision.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of objects in the heap, or a folder to draw them from (URDF files, or OBJ files
    /// with an objects.toml; 12 of them unless `--objects-per-heap` says otherwise).
    #[arg(long, default_value = "12")]
    pub objects: String,
    /// Objects in the heap, `A..B` inclusive (drawn from the seed), instead of a count.
    #[arg(long, value_parser = crate::limits::parse_objects_per_heap)]
    pub objects_per_heap: Option<(usize, usize)>,
    /// Folder for the per-step pictures.
    #[arg(long, default_value = "dispick-demo")]
    pub out: PathBuf,
    /// Policy variant (default: the improved Disperse+Grasp; `disperse-grasp` is the paper's).
    #[arg(long, default_value = "disperse-grasp-plus")]
    pub variant: String,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Simulator settings (TOML with optional `scene`, `pile`, `gripper` and `camera` tables;
    /// see `dispick experiment --help`).
    #[arg(long)]
    pub sim_config: Option<PathBuf>,
}

/// Runs the demo; returns the JSON summary.
pub fn run(a: &DemoArgs) -> Result<serde_json::Value, String> {
    let variant = Variant::from_name(&a.variant).ok_or_else(|| {
        let names: Vec<&str> = Variant::ALL.iter().map(|v| v.name()).collect();
        format!(
            "--variant {:?}: expected one of {}",
            a.variant,
            names.join(", ")
        )
    })?;
    let (count, library) = match a.objects.trim().parse::<usize>() {
        Ok(n) if n == 0 || n > 30 => return Err(format!("--objects {n}: expected 1..=30")),
        Ok(n) => (n, None),
        Err(_) => (
            12,
            Some(crate::limits::load_objects(std::path::Path::new(
                &a.objects,
            ))?),
        ),
    };
    let range = a.objects_per_heap.unwrap_or((count, count));
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
    let mut picker = Picker::variant(variant, a.seed).map_err(|e| e.to_string())?;
    let mut setup = HeapSetup {
        protocol: Protocol::Paper,
        objects: Some(range),
        resolution: (640, 480),
        ..HeapSetup::default()
    };
    if let Some(l) = library {
        setup.library = l;
    }
    if let Some(p) = &a.sim_config {
        setup.sim = crate::limits::load_sim_config(p)?.0;
    }
    let labels = HeapLabels {
        experiment: "demo".into(),
        config: variant.name().into(),
        base_seed: a.seed,
        heap: 0,
    };
    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new((3 * range.1) as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} actions {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut picture_error: Option<String> = None;
    let t0 = std::time::Instant::now();
    let records = run_heap(&mut picker, &setup, &labels, |s| {
        let r = s.record;
        let (frame_w, frame_h) = (s.frame.width() as f64, s.frame.height() as f64);
        let what = match s.decision {
            Decision::Grasp(g) => format!(
                "grasp at ({:.0}, {:.0}) {:.0} deg, GDI {:.0} GDI+ {:.0} -> {}",
                g.center.u,
                g.center.v,
                g.angle_rad.to_degrees(),
                g.gdi,
                g.gdi_plus,
                if r.multi_pick {
                    format!("MULTI-PICK of {}", r.lifted)
                } else if r.success {
                    "picked".into()
                } else {
                    "failed".into()
                }
            ),
            Decision::Push(p) => format!(
                "push ({:.0}, {:.0}) -> ({:.0}, {:.0}), {:.2} m{} -> {}",
                p.start.u,
                p.start.v,
                p.end.u,
                p.end.v,
                p.length_m,
                if p.safe {
                    ""
                } else if p.start.u < 0.0
                    || p.start.v < 0.0
                    || p.start.u >= frame_w
                    || p.start.v >= frame_h
                {
                    " (from past the image border)"
                } else {
                    " (no gap found)"
                },
                if r.success {
                    "moved objects"
                } else {
                    "nothing moved"
                }
            ),
            Decision::Done => "done: workspace empty".into(),
        };
        let reason = s
            .trace
            .map_or_else(|| "-".to_string(), |t| format!("{:?}", t.reason));
        let line = format!(
            "step {:>2}: {:>2} objects, clutter {:.2}, {reason}: {what} ({:.0} ms planning)",
            r.action_index + 1,
            r.objects_before,
            r.global_clutter.unwrap_or(f64::NAN),
            r.planning_ms
        );
        bar.suspend(|| eprintln!("{line}"));
        bar.inc(1);
        let pic = match s.trace {
            Some(trace) => crate::overlay::render(s.frame, s.decision, trace, 5),
            None => s.frame.rgb().clone(),
        };
        let path = a.out.join(format!("step_{:02}.png", r.action_index + 1));
        if let Err(e) = pic.save(&path) {
            picture_error.get_or_insert(format!("{}: {e}", path.display()));
        }
        let scene = a
            .out
            .join(format!("step_{:02}_scene.png", r.action_index + 1));
        if let Err(e) = s.frame.rgb().save(&scene) {
            picture_error.get_or_insert(format!("{}: {e}", scene.display()));
        }
    })
    .map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    if let Some(e) = picture_error {
        return Err(e);
    }
    let m = metrics(&records);
    let cleared = removed(&records);
    let n0 = records.first().map_or(0, |r| r.heap_objects);
    let summary = serde_json::json!({
        "variant": variant.name(),
        "seed": a.seed,
        "objects": n0,
        "removed": cleared,
        "actions": records.len(),
        "grasp_attempts": m.attempts,
        "pushes": m.pushes,
        "gs": m.gs.value,
        "mpc": m.mpc.value,
        "gs_wm": m.gs_wm.value,
        "mpph": m.mpph,
        "lost": m.lost,
        "mean_planning_ms": m.mean_planning_ms,
        "wall_s": t0.elapsed().as_secs_f64(),
        "pictures": a.out.display().to_string(),
    });
    Ok(summary)
}
