//! A user-written grasp planner plugged into the dispick `Picker`.
//!
//! "Grasp the highest point across the image rows": a few lines against the `GraspPlanner`
//! trait, used with the default clutter model, k estimator and push planner.
//!
//! `cargo run -p dispick --example custom_planner [FRAME_DIR]` (a folder with color.png,
//! depth.npy and camera.json; a synthetic scene when omitted).

use dispick::Picker;
use dispick::core::*;

/// Grasps the highest valid depth pixel inside the workspace, closing along the image u axis.
struct HighestPoint {
    opening_m: f64,
}

impl GraspPlanner for HighestPoint {
    fn plan(&self, frame: &RgbdFrame, _ctx: &PlanContext) -> Result<Vec<GraspCandidate>> {
        let d = frame.depth();
        let support = frame.support()?;
        let mut best: Option<(u32, u32, f32)> = None;
        for v in 0..d.height() {
            for u in 0..d.width() {
                let Some(z) = d.get(u, v) else { continue };
                let above = support.height_above(u, v, z) > 0.01;
                if above && frame.in_workspace(u, v) && best.is_none_or(|b| z < b.2) {
                    best = Some((u, v, z));
                }
            }
        }
        let Some((u, v, z)) = best else {
            return Ok(Vec::new());
        };
        let centre = Pixel::new(u as f64, v as f64);
        let grasp = GraspCandidate::new(
            frame.intrinsics(),
            centre,
            0.0,
            self.opening_m,
            0.02,
            z as f64,
        )?;
        Ok(vec![grasp.with_score(-(z as f64))])
    }
}

fn synthetic() -> Result<RgbdFrame> {
    let (w, h) = (320u32, 240u32);
    let k = CameraIntrinsics::realsense_d435_640x480().scaled(0.5, 0.5)?;
    let mut z = vec![0.6f32; (w * h) as usize];
    for (u0, v0, s, top) in [(60u32, 50u32, 40u32, 0.55f32), (180, 120, 50, 0.52)] {
        for v in v0..v0 + s {
            for u in u0..u0 + s {
                z[(v * w + u) as usize] = top;
            }
        }
    }
    let rgb = RgbImage::from_fn(w, h, |u, v| {
        image::Rgb([(u % 256) as u8, (v % 256) as u8, 128])
    });
    RgbdFrame::new(rgb, DepthImage::from_metres(w, h, z)?, k)?
        .with_background(Background::Constant(0.6))
}

fn main() -> std::result::Result<(), Box<dyn std::error::Error>> {
    let frame = match std::env::args().nth(1) {
        Some(dir) => RgbdFrame::load_dir(dir)?,
        None => synthetic()?,
    };
    let mut picker = Picker::builder()
        .grasp_planner(HighestPoint { opening_m: 0.10 })
        .seed(1)
        .build()?;
    let (decision, trace) = picker.decide_traced(&frame)?;
    println!(
        "decision: {} ({:?}); global clutter {:.3}; {} candidate(s); {:.1} ms",
        decision.kind(),
        trace.reason,
        trace.global_clutter.unwrap_or(f64::NAN),
        trace.candidates.len(),
        trace.timing.total_ms
    );
    if let Decision::Grasp(g) = &decision {
        println!(
            "grasp at ({:.0}, {:.0}), depth {:.3} m",
            g.center.u, g.center.v, g.depth_m
        );
    }
    Ok(())
}
