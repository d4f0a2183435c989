//! # dispick-clutter
//!
//! The Feature Congestion (FC) visual-clutter map of Rosenholtz, Li and Nakano (J. Vision 2007),
//! exactly as the Python package **visual-clutter 1.0.7** (`Vlc.getClutter_FC`) computes it —
//! its quirks included: the scaled "Lab", the √2-gain pyramid, the ÷4 collapse and the
//! skimage-rotated diagonal kernels (spec: `../shared/spec/FCM.md`, implementation notes in
//! this crate's README).  It is the clutter map behind every grasp-or-push choice of dispick
//! (paper §III-A), and runs at camera rate: a 640×480 frame takes a few tens of milliseconds on
//! one core, where the reference takes 6–10 s.
//!
//! ```
//! use dispick_clutter::{FcParams, FcWorkspace, FeatureCongestion};
//! use dispick_core::RgbImage;
//!
//! let fc = FeatureCongestion::new(FcParams::default())?;
//! // A uniform image gives the floor value 1.2482832 everywhere.
//! let grey = RgbImage::from_pixel(64, 64, image::Rgb([128, 128, 128]));
//! let map = fc.clutter_map(&grey)?;
//! assert!((map.global() - 1.2482832).abs() < 1e-6);
//! assert!(map.components().is_some());
//!
//! // In a loop, reuse a workspace: no allocation per frame after the first.
//! let mut ws = FcWorkspace::new();
//! let scalar = fc.compute(&grey, &mut ws)?;
//! assert!((scalar - 1.2482832).abs() < 1e-6);
//! assert_eq!(ws.fc_map().len(), 64 * 64);
//! # Ok::<(), dispick_clutter::ClutterError>(())
//! ```
//!
//! Grey images: convert them to RGB with equal channels (`DynamicImage::to_rgb8`); the
//! reference's own greyscale path is broken (spec §10 item 8), so this is the only meaningful
//! reading.
//!
//! ## Features
//!
//! * `parallel` (off by default): rows and bands of rows run on the [rayon](https://docs.rs/rayon)
//!   pool. The output is bit-identical to the single-threaded build (each row is computed the
//!   same way); [`FeatureCongestion::with_parallel`] switches it off at run time.
//!
//! The kernels pick the widest instruction set of the CPU at run time (AVX-512, AVX2 + FMA or
//! scalar code); [`FeatureCongestion::with_simd`] with a [`SimdLevel`] forces a narrower one.
//!
//! Not for: the Subband Entropy clutter measure of the same package, displaying maps (the
//! `fcm` example writes a heat-map PNG), or the MATLAB original's variant (spec §10).

// Numeric kernels index several equal-length rows by one loop variable.
#![allow(clippy::needless_range_loop)]

mod error;
mod kernels;
mod lab;
mod op;
mod params;
mod pipeline;
mod simd;

pub use error::{ClutterError, Result};
pub use params::FcParams;
pub use simd::SimdLevel;

use dispick_core::{ClutterComponents, ClutterMap, ClutterModel, RgbImage};

/// Normaliser of the colour term (FC = colour/0.2088 + contrast/0.0660 + orientation/0.0269).
pub const COLOUR_NORM: f64 = 0.2088;
/// Normaliser of the contrast term.
pub const CONTRAST_NORM: f64 = 0.0660;
/// Normaliser of the orientation term.
pub const ORIENT_NORM: f64 = 0.0269;
/// FC value of a uniform image (with the default parameters), at every pixel.
pub const UNIFORM_FC: f64 = 1.2482831565;

/// The Feature Congestion clutter model (see the crate documentation).
pub struct FeatureCongestion {
    params: FcParams,
    simd: SimdLevel,
    /// Dispatcher of `simd` on the running CPU.
    arch: pulp::Arch,
    parallel: bool,
    /// Workspace reused by [`ClutterModel::clutter_map`] calls (skipped when busy).
    cache: std::sync::Mutex<FcWorkspace>,
}

impl Clone for FeatureCongestion {
    fn clone(&self) -> Self {
        FeatureCongestion {
            params: self.params,
            simd: self.simd,
            arch: self.arch,
            parallel: self.parallel,
            cache: std::sync::Mutex::new(FcWorkspace::new()),
        }
    }
}

impl std::fmt::Debug for FeatureCongestion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FeatureCongestion")
            .field("params", &self.params)
            .field("simd", &self.simd)
            .field("parallel", &self.parallel)
            .finish_non_exhaustive()
    }
}

/// Reusable buffers and per-size operators of [`FeatureCongestion`]: after the first frame of a
/// given size, [`FeatureCongestion::compute`] allocates nothing (with the `parallel` feature the
/// worker threads keep small per-task row buffers).
#[derive(Default)]
pub struct FcWorkspace {
    bufs: pipeline::Buffers,
    size: (u32, u32),
}

impl std::fmt::Debug for FcWorkspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FcWorkspace")
            .field("size", &self.size)
            .finish_non_exhaustive()
    }
}

impl FcWorkspace {
    /// An empty workspace; buffers grow on the first frame.
    pub fn new() -> Self {
        Self::default()
    }

    /// Width and height of the last computed frame ((0, 0) before the first).
    pub fn size(&self) -> (u32, u32) {
        self.size
    }

    /// The FC map of the last frame, row-major.
    pub fn fc_map(&self) -> &[f32] {
        &self.bufs.fc
    }

    /// The collapsed colour clutter map of the last frame (un-normalised).
    pub fn colour_map(&self) -> &[f32] {
        &self.bufs.collapsed[0]
    }

    /// The collapsed contrast clutter map of the last frame (un-normalised).
    pub fn contrast_map(&self) -> &[f32] {
        &self.bufs.collapsed[1]
    }

    /// The collapsed orientation clutter map of the last frame (un-normalised).
    pub fn orientation_map(&self) -> &[f32] {
        &self.bufs.collapsed[2]
    }

    /// Per-level map of feature `feature` (0 colour, 1 contrast, 2 orientation) at pyramid
    /// `level`, with its width and height; `None` when out of range.
    pub fn level_map(&self, feature: usize, level: usize) -> Option<(&[f32], usize, usize)> {
        let plan = self.bufs.plan.as_ref()?;
        let lp = plan.levels.get(level)?;
        let m = self.bufs.levels.get(level)?.feat.get(feature)?;
        Some((m, lp.w, lp.h))
    }
}

impl FeatureCongestion {
    /// A model with validated parameters.
    pub fn new(params: FcParams) -> Result<Self> {
        params.validate()?;
        Ok(FeatureCongestion {
            params,
            simd: SimdLevel::Auto,
            arch: SimdLevel::Auto.arch(),
            parallel: cfg!(feature = "parallel"),
            cache: std::sync::Mutex::new(FcWorkspace::new()),
        })
    }

    /// With the `parallel` feature, whether rows run on the rayon pool (default `true`); the output
    /// is identical either way.  Without the feature this has no effect.
    pub fn with_parallel(mut self, parallel: bool) -> Self {
        self.parallel = parallel;
        self
    }

    /// Restricts the kernels to an instruction set (default [`SimdLevel::Auto`], the best the
    /// CPU has).  For testing or timing the fallback paths; every level gives the same map up to
    /// rounding.
    pub fn with_simd(mut self, level: SimdLevel) -> Self {
        self.simd = level;
        self.arch = level.arch();
        self
    }

    /// The instruction-set level set with [`with_simd`](Self::with_simd) (what was asked for:
    /// [`SimdLevel::Avx2Fma`] stays so on a CPU without AVX2, where it runs scalar code).
    pub fn simd(&self) -> SimdLevel {
        self.simd
    }

    /// The parameters.
    pub fn params(&self) -> &FcParams {
        &self.params
    }

    /// Checks the image size: non-empty and each side at least [`FcParams::min_side`].
    pub fn check_size(&self, width: u32, height: u32) -> Result<()> {
        if width == 0 || height == 0 {
            return Err(dispick_core::Error::EmptyImage.into());
        }
        let min = self.params.min_side();
        if width < min || height < min {
            return Err(dispick_core::Error::ImageTooSmall { width, height, min }.into());
        }
        Ok(())
    }

    /// Computes all maps of `rgb` into `ws` and returns the scalar
    /// `(mean FC^p)^(1/p)` (the plain mean with the default `p = 1`).
    pub fn compute(&self, rgb: &RgbImage, ws: &mut FcWorkspace) -> Result<f64> {
        self.compute_raw(rgb.as_raw(), rgb.width(), rgb.height(), ws)
    }

    /// As [`compute`](Self::compute), from interleaved 8-bit RGB (`3·width·height` bytes).
    pub fn compute_raw(
        &self,
        rgb: &[u8],
        width: u32,
        height: u32,
        ws: &mut FcWorkspace,
    ) -> Result<f64> {
        self.compute_into(rgb, width, height, ws, true)
    }

    /// [`compute_raw`](Self::compute_raw); with `keep_levels` false the level-0 feature maps are
    /// not kept (collapsed in place: three full-size maps fewer).
    fn compute_into(
        &self,
        rgb: &[u8],
        width: u32,
        height: u32,
        ws: &mut FcWorkspace,
        keep_levels: bool,
    ) -> Result<f64> {
        self.check_size(width, height)?;
        let (w, h) = (width as usize, height as usize);
        if rgb.len() != 3 * w * h {
            return Err(dispick_core::Error::SizeMismatch(format!(
                "{} bytes for a {width}x{height} RGB image",
                rgb.len()
            ))
            .into());
        }
        pipeline::compute(
            self.arch,
            self.parallel,
            &self.params,
            rgb,
            w,
            h,
            &mut ws.bufs,
            keep_levels,
        );
        ws.size = (width, height);
        Ok(self.scalar(&ws.bufs.fc))
    }

    /// The scalar of a map: `(mean v^p)^(1/p)`.
    pub fn scalar(&self, map: &[f32]) -> f64 {
        if map.is_empty() {
            return 0.0;
        }
        let p = self.params.p;
        let n = map.len() as f64;
        if p == 1.0 {
            map.iter().map(|&v| f64::from(v)).sum::<f64>() / n
        } else {
            (map.iter().map(|&v| f64::from(v).powf(p)).sum::<f64>() / n).powf(1.0 / p)
        }
    }

    /// The FC map of `rgb` with its colour / contrast / orientation components, using `ws`.
    ///
    /// The maps are moved out of `ws`, not copied (a copy costs as much as the next frame's
    /// allocation, and doubled the memory held): afterwards the workspace's
    /// [`fc_map`](FcWorkspace::fc_map), collapsed maps and level-0 maps are empty (use
    /// [`compute`](Self::compute) to keep them there); its other buffers are reused.
    pub fn clutter_map_with(&self, rgb: &RgbImage, ws: &mut FcWorkspace) -> Result<ClutterMap> {
        self.compute_into(rgb.as_raw(), rgb.width(), rgb.height(), ws, false)?;
        let fc = std::mem::take(&mut ws.bufs.fc);
        let [colour, contrast, orientation] = std::mem::take(&mut ws.bufs.collapsed);
        let map = ClutterMap::new(rgb.width(), rgb.height(), fc)?;
        Ok(map.with_components(ClutterComponents {
            colour,
            contrast,
            orientation,
        })?)
    }

    /// Builds (or finds) the per-size set-up of `width` x `height` images now, so that the first
    /// frame of that size costs no more than the following ones: call it at start-up with the
    /// camera's resolution. The set-up is shared by every model of the process.
    pub fn prepare(&self, width: u32, height: u32) -> Result<()> {
        self.check_size(width, height)?;
        let plan = pipeline::shared_plan(&self.params, width as usize, height as usize);
        if let Ok(mut ws) = self.cache.lock() {
            ws.bufs.plan = Some(plan);
        }
        Ok(())
    }

    /// The FC map of `rgb`.  Reuses a workspace held by the model (a fresh one when another
    /// thread holds it); [`clutter_map_with`](Self::clutter_map_with) takes your own.
    pub fn clutter_map(&self, rgb: &RgbImage) -> Result<ClutterMap> {
        match self.cache.try_lock() {
            Ok(mut ws) => self.clutter_map_with(rgb, &mut ws),
            Err(_) => self.clutter_map_with(rgb, &mut FcWorkspace::new()),
        }
    }
}

impl ClutterModel for FeatureCongestion {
    fn clutter_map(&self, rgb: &RgbImage) -> dispick_core::Result<ClutterMap> {
        Ok(FeatureCongestion::clutter_map(self, rgb)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_side_is_49_for_the_defaults() {
        assert_eq!(FcParams::default().min_side(), 49);
    }

    #[test]
    fn one_d_kernels_match_the_reference_taps() {
        // Values from ../shared/reference/fcm/kernels.json (repr precision).
        let g = pipeline::gauss(6, 3.0, 0.0);
        assert!((g[6] - 0.13702281648422548).abs() < 1e-16, "{}", g[6]);
        let pk = pipeline::gauss(4, 1.75, 0.0);
        assert!((pk.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert_eq!(pipeline::py_round(2.5), 2);
        assert_eq!(pipeline::py_round(3.5), 4);
    }

    #[test]
    fn separable_factors_rebuild_the_diagonal_kernels() {
        let n = 13;
        let mut r = [[0.0f64; 13]; 13];
        let mut l = [[0.0f64; 13]; 13];
        for (u, v) in kernels::RE_U.iter().zip(&kernels::RE_V) {
            for y in 0..n {
                for x in 0..n {
                    r[y][x] += u[y] * v[x];
                    l[y][x] += u[y] * v[x];
                }
            }
        }
        for (u, v) in kernels::RO_U.iter().zip(&kernels::RO_V) {
            for y in 0..n {
                for x in 0..n {
                    r[y][x] += u[y] * v[x];
                    l[y][x] -= u[y] * v[x];
                }
            }
        }
        use kernels::derived;
        let (kr, kl, kh, kv) = (derived::r(), derived::l(), derived::h(), derived::v());
        for y in 0..n {
            for x in 0..n {
                assert!((r[y][x] - kr[y][x]).abs() < 1e-15);
                assert!((l[y][x] - kl[y][x]).abs() < 1e-15);
                let hv = kernels::H_Y[y] * kernels::H_X[x];
                assert!((hv - kh[y][x]).abs() < 1e-15);
                assert_eq!(kv[y][x], kh[x][y]);
            }
        }
    }
}
