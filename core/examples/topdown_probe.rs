//! The virtual top-down view of frames, for inspection.
//!
//! `cargo run --release -p dispick-core --example topdown_probe -- OUT_DIR DIR...`
//!
//! For each frame folder: fits the support plane, renders the view along its normal
//! ([`dispick_core::TopDownView`]) with the detected workspace, prints one JSON line (tilt, view
//! size, valid share, time) and writes `OUT_DIR/NAME_view.png` (colour) and
//! `OUT_DIR/NAME_height.png` (height above the support, 0–2 cm grey; missing depth red).

use dispick_core::{RgbdFrame, TopDownParams, TopDownView, WorkspaceDetectParams};
use std::path::PathBuf;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().ok_or("usage: topdown_probe OUT_DIR DIR...")?);
    std::fs::create_dir_all(&out)?;
    for dir in args {
        let dir = PathBuf::from(dir);
        let name = dir
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let frame = RgbdFrame::load_dir(&dir)?;
        let (frame, _) = frame.with_detected_workspace(&WorkspaceDetectParams::default())?;
        let plane = *frame.support()?.plane().ok_or("no plane support")?;
        let t0 = Instant::now();
        let view = TopDownView::render(&frame, &plane, &TopDownParams::default())?;
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let vf = view.frame();
        vf.rgb().save(out.join(format!("{name}_view.png")))?;
        let sup = vf.support()?;
        let (w, h) = (vf.width(), vf.height());
        let img = image::RgbImage::from_fn(w, h, |u, v| {
            let z = vf.depth().at(u, v);
            if z.is_nan() {
                image::Rgb([200, 0, 0])
            } else {
                let g = ((sup.depth_at(u, v) - z) / 0.02 * 255.0).clamp(0.0, 255.0) as u8;
                image::Rgb([g, g, g])
            }
        });
        img.save(out.join(format!("{name}_height.png")))?;
        println!(
            "{}",
            serde_json::json!({"frame": name, "info": view.info(), "render_ms": ms})
        );
    }
    Ok(())
}
