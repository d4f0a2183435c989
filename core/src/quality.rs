//! Plausibility of a frame before anything is planned on it: enough valid depth, a depth range
//! and a metric pixel size a real camera can have, spatially coherent depth, and a support
//! surface that the frame actually shows.
//!
//! [`assess_frame`] measures these ([`FrameQuality`]) and returns either warnings (the frame is
//! usable but suspicious) or [`Error::Implausible`] (planning on it would give a confident answer
//! from garbage: random depth, ten valid pixels, a wrong depth scale or focal length).

use crate::error::{Error, Result};
use crate::frame::RgbdFrame;
use serde::{Deserialize, Serialize};

/// Thresholds of [`assess_frame`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlausibilityParams {
    /// Fewer valid-depth pixels than this in the workspace is an error.
    pub min_valid_pixels: usize,
    /// A smaller share of valid-depth workspace pixels is an error.
    pub min_valid_fraction: f64,
    /// A smaller share of valid-depth workspace pixels is a warning.
    pub warn_valid_fraction: f64,
    /// Median depth outside `[min, max]` metres is an error (no RGB-D camera sees it).
    pub depth_range_m: [f64; 2],
    /// The workspace's width in metres at the median depth (`width · z / fx`) outside
    /// `[min, max]` is an error: the focal length or the depth scale is wrong.
    pub footprint_range_m: [f64; 2],
    /// Median absolute depth step between horizontally adjacent valid pixels above this share of
    /// the median depth is an error (depth without spatial coherence: noise).
    pub max_step_fraction: f64,
    /// Height band of the support, metres: valid pixels within it show the support.
    pub support_band_m: f64,
    /// A smaller share of valid pixels on the support is an error.
    pub min_support_fraction: f64,
    /// A smaller share of valid pixels on the support is a warning.
    pub warn_support_fraction: f64,
    /// A support plane tilted more than this against the optical axis, degrees, is a warning:
    /// grasps are planned along the camera axis, which is then not top-down in the world.
    pub warn_tilt_deg: f64,
}

impl Default for PlausibilityParams {
    fn default() -> Self {
        PlausibilityParams {
            min_valid_pixels: 64,
            min_valid_fraction: 0.01,
            warn_valid_fraction: 0.2,
            depth_range_m: [0.05, 20.0],
            footprint_range_m: [0.02, 50.0],
            max_step_fraction: 0.01,
            support_band_m: 0.01,
            min_support_fraction: 0.05,
            warn_support_fraction: 0.15,
            warn_tilt_deg: 30.0,
        }
    }
}

/// A non-fatal finding about a frame or a decision.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Warning {
    /// Stable machine-readable code (`low_valid_depth`, `weak_support`, `no_workspace`, ...).
    pub code: String,
    /// What was found, for people.
    pub message: String,
}

impl Warning {
    /// A warning.
    pub fn new(code: &str, message: impl Into<String>) -> Self {
        Warning {
            code: code.to_owned(),
            message: message.into(),
        }
    }
}

/// What [`assess_frame`] measured.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameQuality {
    /// Valid-depth workspace pixels.
    pub valid_pixels: usize,
    /// Valid-depth share of the workspace pixels.
    pub valid_fraction: f64,
    /// Median valid depth, metres.
    pub median_depth_m: f64,
    /// Width of the image in metres at the median depth.
    pub footprint_m: f64,
    /// Median absolute depth step between horizontally adjacent valid pixels, metres.
    pub median_step_m: f64,
    /// Share of the valid pixels within the support band (for a plane background: the plane
    /// fit's inlier fraction over the whole workspace).
    pub support_fraction: f64,
    /// RMS height of the support pixels above the support, metres (the fit's residual).
    pub support_residual_m: f64,
    /// The RANSAC inlier fraction on the fit's sub-sample (plane background only).
    pub plane_inlier_fraction: Option<f64>,
    /// Angle between the support normal and the optical axis, degrees (plane background only).
    pub plane_tilt_deg: Option<f64>,
}

fn median(v: &mut [f32]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let m = v.len() / 2;
    v.select_nth_unstable_by(m, f32::total_cmp);
    v[m] as f64
}

/// Measures the plausibility of `frame` inside its workspace (see the module docs).
///
/// Errors: [`Error::Implausible`] with the finding, or the support's own error.
pub fn assess_frame(
    frame: &RgbdFrame,
    params: &PlausibilityParams,
) -> Result<(FrameQuality, Vec<Warning>)> {
    let (w, h) = (frame.width(), frame.height());
    let d = frame.depth().data();
    let n_ws = frame.workspace_pixel_count().max(1);
    // Sub-sample rows for the statistics: at most ~200 rows.
    let row_step = (h / 200).max(1);
    let mut vals: Vec<f32> = Vec::new();
    let mut steps: Vec<f32> = Vec::new();
    let mut valid = 0usize;
    for v in 0..h {
        let sampled = v % row_step == 0;
        let mut prev: Option<f32> = None;
        for u in 0..w {
            let z = d[(v * w + u) as usize];
            if z.is_nan() || !frame.in_workspace(u, v) {
                prev = None;
                continue;
            }
            valid += 1;
            if sampled {
                vals.push(z);
                if let Some(p) = prev {
                    steps.push((z - p).abs());
                }
            }
            prev = Some(z);
        }
    }
    let valid_fraction = valid as f64 / n_ws as f64;
    if valid < params.min_valid_pixels || valid_fraction < params.min_valid_fraction {
        return Err(Error::Implausible(format!(
            "only {valid} pixels ({:.2} %) of the workspace have depth: nothing to plan on",
            100.0 * valid_fraction
        )));
    }
    let median_depth = median(&mut vals);
    let [zmin, zmax] = params.depth_range_m;
    if !(median_depth >= zmin && median_depth <= zmax) {
        return Err(Error::Implausible(format!(
            "median depth {median_depth:.3e} m is outside [{zmin}, {zmax}] m: is the depth scale \
             right (metres per unit)?"
        )));
    }
    let k = frame.intrinsics();
    let footprint = w as f64 * median_depth / k.fx;
    let [fmin, fmax] = params.footprint_range_m;
    if !(footprint >= fmin && footprint <= fmax) {
        return Err(Error::Implausible(format!(
            "the image would be {footprint:.3e} m wide at the median depth {median_depth:.3} m \
             (fx = {:.3e} px): the focal length or the depth scale is wrong",
            k.fx
        )));
    }
    let median_step = median(&mut steps);
    if median_step.is_finite() && median_step > params.max_step_fraction * median_depth {
        return Err(Error::Implausible(format!(
            "adjacent depth pixels differ by {:.1} mm in the median ({:.1} % of the depth): the \
             depth is noise, not a surface",
            1e3 * median_step,
            100.0 * median_step / median_depth
        )));
    }
    let mut warnings = Vec::new();
    if valid_fraction < params.warn_valid_fraction {
        warnings.push(Warning::new(
            "low_valid_depth",
            format!(
                "only {:.1} % of the workspace has depth",
                100.0 * valid_fraction
            ),
        ));
    }
    let support = frame.support()?;
    let sd = support.depth();
    let band = params.support_band_m as f32;
    let (mut on, mut sq, mut known) = (0usize, 0f64, 0usize);
    for v in (0..h).step_by(row_step as usize) {
        for u in 0..w {
            let i = (v * w + u) as usize;
            if d[i].is_nan() || !frame.in_workspace(u, v) {
                continue;
            }
            known += 1;
            let hgt = sd[i] - d[i];
            if hgt.abs() <= band {
                on += 1;
                sq += (hgt as f64) * (hgt as f64);
            }
        }
    }
    let support_fraction = on as f64 / known.max(1) as f64;
    let support_residual = if on > 0 {
        (sq / on as f64).sqrt()
    } else {
        f64::NAN
    };
    let plane = support.plane();
    let quality = FrameQuality {
        valid_pixels: valid,
        valid_fraction,
        median_depth_m: median_depth,
        footprint_m: footprint,
        median_step_m: median_step,
        support_fraction,
        support_residual_m: support_residual,
        plane_inlier_fraction: plane.map(|p| p.inlier_fraction),
        plane_tilt_deg: plane.map(|p| (-p.normal.z).clamp(-1.0, 1.0).acos().to_degrees()),
    };
    if support_fraction < params.min_support_fraction {
        return Err(Error::Implausible(format!(
            "only {:.1} % of the valid pixels lie on the support: no plausible table or bin \
             floor in the frame",
            100.0 * support_fraction
        )));
    }
    if support_fraction < params.warn_support_fraction {
        warnings.push(Warning::new(
            "weak_support",
            format!(
                "only {:.1} % of the valid pixels lie on the support (residual {:.1} mm)",
                100.0 * support_fraction,
                1e3 * support_residual
            ),
        ));
    }
    if let Some(t) = quality.plane_tilt_deg
        && t > params.warn_tilt_deg
    {
        warnings.push(Warning::new(
            "tilted_camera",
            format!(
                "the support is tilted {t:.0} degrees against the optical axis: grasps are \
                 planned along the camera axis, not top-down in the world"
            ),
        ));
    }
    Ok((quality, warnings))
}
