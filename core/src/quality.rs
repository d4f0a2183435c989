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

/// The key of `x` whose unsigned order is [`f32::total_cmp`]'s order (equal keys, equal bits).
#[inline]
pub(crate) fn total_order_key(x: f32) -> u32 {
    let b = x.to_bits();
    b ^ ((((b as i32) >> 31) as u32) >> 1) ^ 0x8000_0000
}

/// The inverse of [`total_order_key`].
#[inline]
pub(crate) fn from_total_order_key(k: u32) -> f32 {
    let t = k ^ 0x8000_0000;
    f32::from_bits(t ^ ((((t as i32) >> 31) as u32) >> 1))
}

/// The `k`-th smallest of `keys` (0-based; the element `select_nth_unstable(k)` puts at `k`),
/// by a radix selection on the bits in which the keys differ, at most 11 at a time from the
/// highest; `keys` is consumed as scratch. `None` when `k >= keys.len()`.
pub(crate) fn select_nth_key(keys: &mut Vec<u32>, mut k: usize) -> Option<u32> {
    if k >= keys.len() {
        return None;
    }
    let (lo, hi) = keys
        .iter()
        .fold((u32::MAX, 0u32), |(a, b), &q| (a.min(q), b.max(q)));
    // Every key shares the bits above the lowest `top` with `lo`.
    let mut top = 32 - (lo ^ hi).leading_zeros();
    let mut prefix = if top == 32 { 0 } else { lo >> top << top };
    while top > 0 {
        let bits = top.min(11);
        let shift = top - bits;
        let mask = (1u32 << bits) - 1;
        let bucket = |q: u32| ((q >> shift) & mask & 0x7ff) as usize;
        // Four histograms, so that runs of equal keys do not chain on one counter.
        let mut hist = [[0u32; 2048]; 4];
        let mut quads = keys.chunks_exact(4);
        for q in &mut quads {
            hist[0][bucket(q[0])] += 1;
            hist[1][bucket(q[1])] += 1;
            hist[2][bucket(q[2])] += 1;
            hist[3][bucket(q[3])] += 1;
        }
        for &q in quads.remainder() {
            hist[0][bucket(q)] += 1;
        }
        let mut b = 0usize;
        let count = loop {
            let c = (hist[0][b] + hist[1][b] + hist[2][b] + hist[3][b]) as usize;
            if k < c {
                break c;
            }
            k -= c;
            b += 1;
        };
        prefix |= (b as u32) << shift;
        if shift > 0 && count < keys.len() {
            // Keep the keys of bucket b (branch-free compaction).
            let mut j = 0;
            for i in 0..keys.len() {
                let q = keys[i];
                keys[j] = q;
                j += usize::from(bucket(q) == b);
            }
            keys.truncate(j);
        }
        top = shift;
    }
    Some(prefix)
}

/// Median (the upper middle, `v[len / 2]` in [`f32::total_cmp`] order) of the values with these
/// [`total_order_key`] keys; NaN when there is none.
fn median(keys: &mut Vec<u32>) -> f64 {
    let m = keys.len() / 2;
    select_nth_key(keys, m).map_or(f64::NAN, |k| from_total_order_key(k) as f64)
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
    // Sub-sample rows for the statistics: at most ~200 rows. The sampled depths and steps are
    // kept as their total-order keys (for the radix medians).
    let row_step = (h / 200).max(1);
    let sampled_px = h.div_ceil(row_step) as usize * w as usize;
    // Written branch-free: every candidate is stored at the next free place, which advances
    // only when the candidate counts.
    let mut vals: Vec<u32> = vec![0; sampled_px];
    let mut steps: Vec<u32> = vec![0; sampled_px];
    let (mut n_vals, mut n_steps) = (0usize, 0usize);
    let mut valid = 0usize;
    for (v, row) in d.chunks_exact(w as usize).enumerate() {
        let v = v as u32;
        if !v.is_multiple_of(row_step) {
            valid += frame.valid_in_row(v, row);
            continue;
        }
        let r = frame.workspace_row(v);
        let (lo, hi) = (r.lo as usize, r.hi as usize);
        if lo >= hi {
            continue;
        }
        let before = n_vals;
        // A pixel counts when its depth is valid and it is in the workspace; a step is between
        // two horizontally adjacent pixels that both count.
        let mut prev: Option<f32> = None;
        for u in lo..hi {
            let z = row[u];
            let ok = !z.is_nan() && r.mask.is_none_or(|m| m[u]);
            vals[n_vals] = total_order_key(z);
            n_vals += usize::from(ok);
            if let Some(p) = prev {
                steps[n_steps] = total_order_key((z - p).abs());
                n_steps += usize::from(ok);
            }
            prev = ok.then_some(z);
        }
        valid += n_vals - before;
    }
    vals.truncate(n_vals);
    steps.truncate(n_steps);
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
        let r = frame.workspace_row(v);
        let i0 = (v * w) as usize;
        for u in r.lo as usize..r.hi as usize {
            let (z, s) = (d[i0 + u], sd[i0 + u]);
            if z.is_nan() || r.mask.is_some_and(|m| !m[u]) {
                continue;
            }
            known += 1;
            let hgt = s - z;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CameraIntrinsics, DepthImage, Mask, PixelRect, RgbImage, Workspace};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn radix_selection_matches_select_nth_unstable() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let specials = [
            0.0f32,
            -0.0,
            f32::NAN,
            -f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MIN_POSITIVE,
            1e-40,
            -1e-40,
            0.7,
        ];
        for n in [1usize, 2, 3, 5, 8, 100, 1001, 20_000] {
            for kind in 0..4 {
                let v: Vec<f32> = (0..n)
                    .map(|i| match kind {
                        0 => rng.gen_range(0.3..1.5),
                        1 => rng.gen_range(-2.0..2.0),
                        // Quantised depths: long runs of equal values.
                        2 => (rng.gen_range(650..660) as f32) * 1e-3,
                        _ => specials[i % specials.len()] * if i % 3 == 0 { 1.0 } else { 2.0 },
                    })
                    .collect();
                for k in [0, n / 3, n / 2, n - 1] {
                    let mut sorted = v.clone();
                    sorted.select_nth_unstable_by(k, f32::total_cmp);
                    let mut keys: Vec<u32> = v.iter().map(|&x| total_order_key(x)).collect();
                    let got = from_total_order_key(select_nth_key(&mut keys, k).unwrap());
                    assert_eq!(
                        got.to_bits(),
                        sorted[k].to_bits(),
                        "n {n} kind {kind} k {k}"
                    );
                }
                let mut keys: Vec<u32> = v.iter().map(|&x| total_order_key(x)).collect();
                assert_eq!(select_nth_key(&mut keys, n), None);
            }
        }
        for x in specials {
            assert_eq!(
                from_total_order_key(total_order_key(x)).to_bits(),
                x.to_bits()
            );
        }
    }

    /// The measurements as they were made before the per-row passes (the reference).
    fn reference(frame: &RgbdFrame, params: &PlausibilityParams) -> [f64; 7] {
        let (w, h) = (frame.width(), frame.height());
        let d = frame.depth().data();
        let row_step = (h / 200).max(1);
        let (mut vals, mut steps, mut valid) = (Vec::new(), Vec::new(), 0usize);
        for v in 0..h {
            let mut prev: Option<f32> = None;
            for u in 0..w {
                let z = d[(v * w + u) as usize];
                if z.is_nan() || !frame.in_workspace(u, v) {
                    prev = None;
                    continue;
                }
                valid += 1;
                if v % row_step == 0 {
                    vals.push(z);
                    if let Some(p) = prev {
                        steps.push((z - p).abs());
                    }
                }
                prev = Some(z);
            }
        }
        let median = |v: &mut Vec<f32>| {
            if v.is_empty() {
                return f64::NAN;
            }
            let m = v.len() / 2;
            v.select_nth_unstable_by(m, f32::total_cmp);
            v[m] as f64
        };
        let sd = frame.support().unwrap().depth();
        let (mut on, mut sq, mut known) = (0usize, 0f64, 0usize);
        for v in (0..h).step_by(row_step as usize) {
            for u in 0..w {
                let i = (v * w + u) as usize;
                if d[i].is_nan() || !frame.in_workspace(u, v) {
                    continue;
                }
                known += 1;
                let hgt = sd[i] - d[i];
                if hgt.abs() <= params.support_band_m as f32 {
                    on += 1;
                    sq += (hgt as f64) * (hgt as f64);
                }
            }
        }
        [
            valid as f64,
            median(&mut vals),
            median(&mut steps),
            on as f64 / known.max(1) as f64,
            if on > 0 {
                (sq / on as f64).sqrt()
            } else {
                f64::NAN
            },
            vals.len() as f64,
            steps.len() as f64,
        ]
    }

    #[test]
    fn measurements_match_the_reference_on_every_workspace_kind() {
        let (w, h) = (203u32, 417u32);
        let k = CameraIntrinsics::new(500.0, 500.0, 100.0, 200.0, w, h).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let z: Vec<f32> = (0..w * h)
            .map(|i| {
                let (u, v) = (i % w, i / w);
                if rng.gen_range(0.0..1.0) < 0.1 {
                    0.0
                } else if (u / 17 + v / 13) % 4 == 0 {
                    0.62 + (u % 5) as f32 * 1e-3
                } else {
                    0.7 + 1e-4 * v as f32 + rng.gen_range(-0.002f32..0.002)
                }
            })
            .collect();
        let f = RgbdFrame::new(
            RgbImage::new(w, h),
            DepthImage::from_metres(w, h, z).unwrap(),
            k,
        )
        .unwrap();
        let mask = Mask::new(w, h, (0..w * h).map(|i| (i / 3 + i / w) % 5 != 0).collect()).unwrap();
        let params = PlausibilityParams::default();
        for fr in [
            f.clone(),
            f.clone()
                .with_workspace(Workspace::Rect(PixelRect::new(3, 1, 150, 500).unwrap()))
                .unwrap(),
            f.with_workspace(Workspace::Mask(mask)).unwrap(),
        ] {
            let [valid, median_depth, median_step, support, residual, ..] = reference(&fr, &params);
            let (q, _) = assess_frame(&fr, &params).unwrap();
            assert_eq!(q.valid_pixels as f64, valid);
            assert_eq!(q.median_depth_m.to_bits(), median_depth.to_bits());
            assert_eq!(q.median_step_m.to_bits(), median_step.to_bits());
            assert_eq!(q.support_fraction.to_bits(), support.to_bits());
            assert_eq!(q.support_residual_m.to_bits(), residual.to_bits());
        }
    }
}
