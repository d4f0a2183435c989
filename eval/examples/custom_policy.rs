//! A user-written policy scored on the paper's protocol (heaps of 10–20 objects, until empty,
//! 10 failures in a row or 3 x N actions), with the paper's metrics and 95 % Wilson intervals.
//!
//! `cargo run --release -p dispick-eval --example custom_policy [ATTEMPTS]` (default 20).

use dispick::core::*;
use dispick_eval::{Config, HeapSetup, Shard};

/// Grasps the highest point above the support, closing along the image u axis, 8 cm open.
struct HighestPoint;

impl Policy for HighestPoint {
    fn decide(&mut self, frame: &RgbdFrame) -> Result<Decision> {
        let (d, support) = (frame.depth(), frame.support()?);
        let mut best: Option<(u32, u32, f32)> = None;
        for (u, v) in (0..d.height()).flat_map(|v| (0..d.width()).map(move |u| (u, v))) {
            let Some(z) = d.get(u, v) else { continue };
            if support.height_above(u, v, z) > 0.01 && frame.in_workspace(u, v) {
                best = best.filter(|b| b.2 <= z).or(Some((u, v, z)));
            }
        }
        let Some((u, v, z)) = best else {
            return Ok(Decision::Done);
        };
        let (centre, z) = (Pixel::new(u as f64, v as f64), z as f64);
        let grasp = GraspCandidate::new(frame.intrinsics(), centre, 0.0, 0.08, 0.02, z)?;
        Ok(Decision::Grasp(grasp.with_score(-z)))
    }

    fn report(&mut self, _outcome: &Outcome) {}
}

fn main() -> std::result::Result<(), Box<dyn std::error::Error>> {
    let attempts = std::env::args().nth(1).map_or(Ok(20), |a| a.parse())?;
    let config = Config::new(
        "highest-point",
        |_seed| Ok(HighestPoint),
        HeapSetup::default(),
        attempts,
        0,
    );
    let out = std::env::temp_dir().join(format!("dispick-custom-policy-{}", std::process::id()));
    dispick_eval::run(
        "custom",
        std::slice::from_ref(&config),
        Shard::ALL,
        &out,
        false,
        2,
        |_, _, _| {},
    )?;
    let heaps = dispick_eval::runner::merge_dirs(std::slice::from_ref(&out))?;
    let summary = dispick_eval::summarise_configs("custom", &[config], &heaps, "custom_policy")?;
    let m = &summary.configs[0].metrics;
    println!(
        "{} attempts on {} heaps: GS {:.1} % [{:.1}, {:.1}], MPC {:.1} %, GS_wm {:.1} %",
        m.attempts,
        summary.configs[0].heaps,
        100.0 * m.gs.value,
        100.0 * m.gs.lo,
        100.0 * m.gs.hi,
        100.0 * m.mpc.value,
        100.0 * m.gs_wm.value
    );
    std::fs::remove_dir_all(&out)?;
    Ok(())
}
