//! `dispick clutter`: the Feature Congestion clutter map of a colour image.

use crate::errors::{CliError, CliResult};
use crate::output;
use dispick::clutter::{FcParams, FeatureCongestion};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `dispick clutter`.
#[derive(clap::Args, Debug, Clone)]
#[command(
    about = "Feature Congestion clutter of a colour image, as JSON (global score, size, time)"
)]
pub struct ClutterArgs {
    /// Colour image (PNG or JPEG, at most 4096x4096 pixels).
    #[arg(value_name = "IMAGE.png")]
    pub image: PathBuf,
    /// Write the per-pixel map as a float32 (height, width) .npy.
    #[arg(long, value_name = "OUT.npy")]
    pub npy: Option<PathBuf>,
    /// Write the map as a heat-map PNG (2nd–98th percentile colour scale).
    #[arg(long, value_name = "HEAT.png")]
    pub png: Option<PathBuf>,
}

/// The document `dispick clutter` prints.
#[derive(Clone, Debug, Serialize)]
pub struct ClutterDocument {
    /// Global clutter score (mean of the map).
    pub global: f64,
    /// Image height, pixels.
    pub height: u32,
    /// Image width, pixels.
    pub width: u32,
    /// Time of the map alone (no file I/O), milliseconds.
    pub ms: f64,
    /// Smallest value of the map.
    pub min: f32,
    /// Largest value of the map.
    pub max: f32,
}

/// Runs `dispick clutter`: computes the map, writes the requested files (all or none) and returns
/// the document.
pub fn run(args: &ClutterArgs) -> CliResult<ClutterDocument> {
    let path = &args.image;
    let mut outputs: Vec<(&str, &std::path::Path)> = Vec::new();
    if let Some(p) = &args.npy {
        outputs.push(("--npy", p));
    }
    if let Some(p) = &args.png {
        outputs.push(("--png", p));
    }
    output::check_outputs(&outputs, &[path.as_path()])?;
    // The image size is checked against dispick-core's caps from the header, before decoding.
    let rgb = dispick::core::load_rgb(path).map_err(|e| CliError::from_core(path, e))?;
    let fc = FeatureCongestion::new(FcParams::default())
        .map_err(|e| CliError::option("clutter parameters", e))?;
    let t = Instant::now();
    let map = fc.clutter_map(&rgb).map_err(|e| CliError::file(path, e))?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let (w, h) = (map.width(), map.height());
    let mut files = Vec::new();
    if let Some(p) = &args.npy {
        let arr = ndarray::Array2::from_shape_vec((h as usize, w as usize), map.data().to_vec())
            .map_err(|e| CliError::file(p, e))?;
        let mut bytes = Vec::new();
        ndarray_npy::WriteNpyExt::write_npy(&arr, &mut bytes)
            .map_err(|e| CliError::file(p, format!("cannot encode .npy: {e}")))?;
        files.push((p.clone(), bytes));
    }
    if let Some(p) = &args.png {
        let img = crate::overlay::heat_image(w, h, map.data());
        files.push((p.clone(), output::png_bytes(&img, p)?));
    }
    output::write_all_or_nothing(&files)?;
    let (lo, hi) = map
        .data()
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    Ok(ClutterDocument {
        global: map.global(),
        height: h,
        width: w,
        ms,
        min: lo,
        max: hi,
    })
}
