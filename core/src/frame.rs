//! RGB-D frames, their workspace and their background (support surface).

use crate::camera::CameraIntrinsics;
use crate::depth::DepthImage;
use crate::error::{Error, ParamError, Result};
use crate::geometry::{Mask, Workspace};
use image::RgbImage;
use nalgebra::{Matrix3, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::{Arc, OnceLock};

/// Parameters of the RANSAC support-plane fit used by [`Background::Plane`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlaneFitParams {
    /// RANSAC hypotheses.
    pub iterations: u32,
    /// Largest point-to-plane distance of an inlier, metres.
    pub inlier_threshold_m: f64,
    /// Valid pixels sub-sampled for the fit (the plane is then applied to every pixel).
    pub max_points: usize,
    /// Points (an even sub-sample of the fit's points) on which each hypothesis is scored; the
    /// least-squares refinement then uses all of them. Scoring 300 hypotheses on 20 000 points
    /// was the larger part of the support fit.
    pub score_points: usize,
    /// Seed of the random hypotheses.
    pub seed: u64,
}

impl Default for PlaneFitParams {
    fn default() -> Self {
        PlaneFitParams {
            iterations: 300,
            inlier_threshold_m: 0.01,
            max_points: 20_000,
            score_points: 5_000,
            seed: 0,
        }
    }
}

impl PlaneFitParams {
    /// Checks every field; the error names it.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        if self.iterations == 0 {
            return Err(ParamError::new("iterations", "must be at least 1, got 0"));
        }
        for (name, n) in [
            ("max_points", self.max_points),
            ("score_points", self.score_points),
        ] {
            if n < 3 {
                return Err(ParamError::new(
                    name,
                    format!("must be at least 3, got {n}"),
                ));
            }
        }
        ParamError::check_positive("inlier_threshold_m", self.inlier_threshold_m)
    }
}

/// A plane `normal · p = offset` in the camera frame (metres); `normal` is a unit vector pointing
/// toward the camera (negative z component).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    /// Unit normal, pointing toward the camera.
    pub normal: Vector3<f64>,
    /// Offset, metres (negative: the camera is on the normal's side).
    pub offset: f64,
    /// Fraction of the fitted points that are inliers.
    pub inlier_fraction: f64,
}

impl Plane {
    /// Signed distance of `p` from the plane, metres, positive on the camera's side.
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        self.normal.dot(&p.coords) - self.offset
    }

    /// Camera-z at which the viewing ray through (u, v) meets the plane, or NaN when it does not
    /// (ray parallel to or pointing away from the plane).
    pub fn depth_at(&self, k: &CameraIntrinsics, u: f64, v: f64) -> f64 {
        self.depth_along(&Vector3::new((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0))
    }

    /// Camera-z at which the ray `(x, y, 1)` meets the plane, NaN when it does not.
    #[inline]
    fn depth_along(&self, ray: &Vector3<f64>) -> f64 {
        let den = self.normal.dot(ray);
        if den.abs() < 1e-12 {
            return f64::NAN;
        }
        let t = self.offset / den;
        if t > 0.0 { t } else { f64::NAN }
    }
}

/// What the empty workspace looks like to the depth camera.
#[derive(Clone, Debug, PartialEq)]
pub enum Background {
    /// A depth capture of the empty workspace (same size as the frame). Clean it once with
    /// [`DepthImage::median_filtered`] if it is noisy.
    Image(DepthImage),
    /// A fronto-parallel support at this camera-z, metres.
    Constant(f32),
    /// A plane fitted robustly (RANSAC, seeded) to the frame's own depth: the dominant plane is
    /// taken for the table or bin floor.
    Plane(PlaneFitParams),
}

impl Default for Background {
    fn default() -> Self {
        Background::Plane(PlaneFitParams::default())
    }
}

/// The support surface of a frame: background depth for every pixel.
#[derive(Clone, Debug)]
pub struct Support {
    width: u32,
    depth: Vec<f32>,
    plane: Option<Plane>,
}

impl Support {
    /// Background depth at (u, v), metres; NaN when unknown.
    #[inline]
    pub fn depth_at(&self, u: u32, v: u32) -> f32 {
        self.depth
            .get((v as usize) * self.width as usize + u as usize)
            .copied()
            .unwrap_or(f32::NAN)
    }

    /// Height of a surface at camera-z `depth_m` seen through pixel (u, v) above the support,
    /// metres (`background depth - depth`); NaN when either is unknown.
    #[inline]
    pub fn height_above(&self, u: u32, v: u32, depth_m: f32) -> f32 {
        self.depth_at(u, v) - depth_m
    }

    /// Row-major background depth, metres.
    pub fn depth(&self) -> &[f32] {
        &self.depth
    }

    /// The fitted plane, when the background is [`Background::Plane`].
    pub fn plane(&self) -> Option<&Plane> {
        self.plane.as_ref()
    }
}

/// One row of a frame's workspace: the columns `[lo, hi)` that may be inside it and, for a mask
/// workspace, the mask's row (the frame's width).
#[derive(Clone, Copy, Debug)]
pub(crate) struct WorkspaceRow<'a> {
    pub(crate) lo: u32,
    pub(crate) hi: u32,
    pub(crate) mask: Option<&'a [bool]>,
}

impl WorkspaceRow<'_> {
    const EMPTY: WorkspaceRow<'static> = WorkspaceRow {
        lo: 0,
        hi: 0,
        mask: None,
    };

    /// True when column `u` of the row is in the workspace.
    #[inline]
    pub(crate) fn contains(&self, u: u32) -> bool {
        u >= self.lo && u < self.hi && self.mask.is_none_or(|m| m[u as usize])
    }
}

/// One RGB-D observation: colour, depth, intrinsics, an optional workspace and a background model.
///
/// Colour, depth and the computed support are shared, not copied, by clones: a clone (e.g. the
/// frame restricted to a detected workspace) costs no frame-sized buffer. A frame never changes
/// them after construction.
#[derive(Clone, Debug)]
pub struct RgbdFrame {
    rgb: Arc<RgbImage>,
    depth: Arc<DepthImage>,
    intrinsics: CameraIntrinsics,
    workspace: Option<Workspace>,
    background: Background,
    support: OnceLock<Arc<Support>>,
}

impl RgbdFrame {
    /// A frame; colour, depth and intrinsics must all have the same size. The background defaults
    /// to a plane fit, the workspace to the whole image.
    pub fn new(rgb: RgbImage, depth: DepthImage, intrinsics: CameraIntrinsics) -> Result<Self> {
        intrinsics.validate().map_err(Error::InvalidIntrinsics)?;
        let (w, h) = rgb.dimensions();
        if w == 0 || h == 0 {
            return Err(Error::EmptyImage);
        }
        if (w, h) != (depth.width(), depth.height()) {
            return Err(Error::SizeMismatch(format!(
                "colour is {w}x{h} but depth is {}x{}",
                depth.width(),
                depth.height()
            )));
        }
        if (w, h) != (intrinsics.width, intrinsics.height) {
            return Err(Error::SizeMismatch(format!(
                "images are {w}x{h} but the intrinsics are for {}x{}",
                intrinsics.width, intrinsics.height
            )));
        }
        Ok(RgbdFrame {
            rgb: Arc::new(rgb),
            depth: Arc::new(depth),
            intrinsics,
            workspace: None,
            background: Background::default(),
            support: OnceLock::new(),
        })
    }

    /// Restricts the frame to a workspace (a mask must have the frame's size and be non-empty).
    pub fn with_workspace(mut self, workspace: Workspace) -> Result<Self> {
        if let Workspace::Mask(m) = &workspace
            && (m.width(), m.height()) != (self.width(), self.height())
        {
            return Err(Error::SizeMismatch(format!(
                "workspace mask is {}x{} but the frame is {}x{}",
                m.width(),
                m.height(),
                self.width(),
                self.height()
            )));
        }
        if workspace.pixel_count(self.width(), self.height()) == 0 {
            return Err(Error::EmptyScene(
                "the workspace holds no pixel of the frame".into(),
            ));
        }
        self.workspace = Some(workspace);
        self.support = OnceLock::new();
        Ok(self)
    }

    /// Detects the workspace ([`crate::detect_workspace`]: the support's visible extent, bin or
    /// tray walls, the interior with a wall margin) and restricts the frame to it. The support
    /// already computed for the detection is kept (no second plane fit).
    pub fn with_detected_workspace(
        mut self,
        params: &crate::detect::WorkspaceDetectParams,
    ) -> Result<(Self, crate::detect::DetectedWorkspace)> {
        let detected = crate::detect::detect_workspace(&self, params)?;
        let support = self.support.take();
        self = self.with_workspace(detected.workspace())?;
        if let Some(s) = support {
            self.support = OnceLock::from(s);
        }
        Ok((self, detected))
    }

    /// Sets the background model (an image must have the frame's size; a constant must be finite
    /// and positive).
    pub fn with_background(mut self, background: Background) -> Result<Self> {
        match &background {
            Background::Image(d) if (d.width(), d.height()) != (self.width(), self.height()) => {
                return Err(Error::SizeMismatch(format!(
                    "background depth is {}x{} but the frame is {}x{}",
                    d.width(),
                    d.height(),
                    self.width(),
                    self.height()
                )));
            }
            Background::Constant(z) if !z.is_finite() || *z <= 0.0 => {
                return Err(Error::InvalidDepth(format!(
                    "constant background {z} m must be finite and positive"
                )));
            }
            Background::Plane(p) => p.validate()?,
            _ => {}
        }
        self.background = background;
        self.support = OnceLock::new();
        Ok(self)
    }

    /// Colour image.
    pub fn rgb(&self) -> &RgbImage {
        &self.rgb
    }

    /// Depth image, metres.
    pub fn depth(&self) -> &DepthImage {
        &self.depth
    }

    /// Camera intrinsics.
    pub fn intrinsics(&self) -> &CameraIntrinsics {
        &self.intrinsics
    }

    /// Workspace, `None` = the whole image.
    pub fn workspace(&self) -> Option<&Workspace> {
        self.workspace.as_ref()
    }

    /// Background model.
    pub fn background(&self) -> &Background {
        &self.background
    }

    /// Width, pixels.
    pub fn width(&self) -> u32 {
        self.rgb.width()
    }

    /// Height, pixels.
    pub fn height(&self) -> u32 {
        self.rgb.height()
    }

    /// True when (u, v) is in the image and in the workspace.
    #[inline]
    pub fn in_workspace(&self, u: u32, v: u32) -> bool {
        u < self.width()
            && v < self.height()
            && self.workspace.as_ref().is_none_or(|w| w.contains(u, v))
    }

    /// Number of workspace pixels.
    pub fn workspace_pixel_count(&self) -> usize {
        match &self.workspace {
            None => self.width() as usize * self.height() as usize,
            Some(w) => w.pixel_count(self.width(), self.height()),
        }
    }

    /// Row `v` of the workspace, for per-row passes: the same pixels as
    /// [`RgbdFrame::in_workspace`].
    #[inline]
    pub(crate) fn workspace_row(&self, v: u32) -> WorkspaceRow<'_> {
        let (w, h) = (self.width(), self.height());
        if v >= h {
            return WorkspaceRow::EMPTY;
        }
        match &self.workspace {
            None => WorkspaceRow {
                lo: 0,
                hi: w,
                mask: None,
            },
            Some(Workspace::Rect(r)) if r.v0 <= v && v < r.v1 => WorkspaceRow {
                lo: r.u0.min(w),
                hi: r.u1.min(w),
                mask: None,
            },
            Some(Workspace::Rect(_)) => WorkspaceRow::EMPTY,
            Some(Workspace::Mask(m)) => {
                // The mask has the frame's size (checked by `with_workspace`).
                let s = v as usize * w as usize;
                WorkspaceRow {
                    lo: 0,
                    hi: w,
                    mask: Some(&m.data()[s..s + w as usize]),
                }
            }
        }
    }

    /// Valid-depth workspace pixels of row `v` (`row` is the depth row).
    #[inline]
    pub(crate) fn valid_in_row(&self, v: u32, row: &[f32]) -> usize {
        let r = self.workspace_row(v);
        let (lo, hi) = (r.lo as usize, r.hi as usize);
        if lo >= hi {
            return 0;
        }
        match r.mask {
            None => row[lo..hi].iter().filter(|z| !z.is_nan()).count(),
            Some(m) => row[lo..hi]
                .iter()
                .zip(&m[lo..hi])
                .filter(|&(z, &k)| k && !z.is_nan())
                .count(),
        }
    }

    /// The support surface, computed on first use and cached (the plane fit is seeded, so the
    /// result is deterministic).
    pub fn support(&self) -> Result<&Support> {
        if let Some(s) = self.support.get() {
            return Ok(s);
        }
        let s = Arc::new(self.compute_support()?);
        Ok(self.support.get_or_init(|| s))
    }

    fn compute_support(&self) -> Result<Support> {
        let (w, h) = (self.width(), self.height());
        match &self.background {
            Background::Image(d) => Ok(Support {
                width: w,
                depth: d.data().to_vec(),
                plane: None,
            }),
            Background::Constant(z) => Ok(Support {
                width: w,
                depth: vec![*z; w as usize * h as usize],
                plane: None,
            }),
            Background::Plane(p) => {
                let plane = self.fit_plane(p)?;
                // `Plane::depth_at` with the ray's coordinates computed once per column and row
                // (the same numbers).
                let depth = plane_depths(&plane, &self.intrinsics);
                Ok(Support {
                    width: w,
                    depth,
                    plane: Some(plane),
                })
            }
        }
    }

    /// Fits the dominant plane of the frame's valid depth inside the workspace (RANSAC followed by
    /// a least-squares refinement on the inliers).
    pub fn fit_plane(&self, params: &PlaneFitParams) -> Result<Plane> {
        params.validate()?;
        let k = &self.intrinsics;
        let w = self.width();
        let depth = self.depth.data();
        // Every `stride`-th valid workspace pixel in row-major order: counted first, then
        // picked on a second pass (no frame-sized list of the valid pixels).
        let wu = w as usize;
        let n_valid = depth
            .chunks_exact(wu)
            .enumerate()
            .map(|(v, row)| self.valid_in_row(v as u32, row))
            .sum::<usize>();
        if n_valid < 3 {
            return Err(Error::MissingDepth(format!(
                "only {n_valid} valid depth pixels in the workspace: cannot fit a support plane"
            )));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
        let stride = n_valid.div_ceil(params.max_points).max(1);
        let mut pts: Vec<Point3<f64>> = Vec::with_capacity(n_valid.div_ceil(stride));
        // Valid pixels to pass over before the next pick (the pick is every `stride`-th).
        let mut skip = 0usize;
        for (v, row) in depth.chunks_exact(wu).enumerate() {
            let r = self.workspace_row(v as u32);
            for u in r.lo..r.hi {
                let z = row[u as usize];
                if z.is_nan() || !r.contains(u) {
                    continue;
                }
                if skip == 0 {
                    // `k.deproject(u, v, z)`: a valid depth is finite and positive, so it is
                    // never an error.
                    let z = z as f64;
                    pts.push(Point3::new(
                        (u as f64 - k.cx) * z / k.fx,
                        (v as f64 - k.cy) * z / k.fy,
                        z,
                    ));
                    skip = stride;
                }
                skip -= 1;
            }
        }
        fit_plane_ransac(&pts, params, &mut rng)
    }

    /// Pixels that hold an object: valid depth, inside the workspace, and more than `min_height_m`
    /// above the support.
    pub fn object_mask(&self, min_height_m: f32) -> Result<Mask> {
        if !min_height_m.is_finite() {
            return Err(ParamError::new(
                "min_height_m",
                format!("object height threshold {min_height_m} m must be finite"),
            )
            .into());
        }
        let support = self.support()?;
        let (w, h) = (self.width(), self.height());
        let mut m = Mask::filled(w, h, false);
        let wu = w as usize;
        let rows = m
            .data_mut()
            .chunks_exact_mut(wu)
            .zip(self.depth.data().chunks_exact(wu))
            .zip(support.depth().chunks_exact(wu));
        for (v, ((out, d), s)) in rows.enumerate() {
            let r = self.workspace_row(v as u32);
            let (lo, hi) = (r.lo as usize, r.hi as usize);
            if lo >= hi {
                continue;
            }
            // `height_above` is the background depth minus the depth; a missing depth (NaN)
            // gives a NaN height, which is never above the threshold.
            let above = d[lo..hi]
                .iter()
                .zip(&s[lo..hi])
                .map(|(&d, &s)| s - d > min_height_m);
            match r.mask {
                None => out[lo..hi].iter_mut().zip(above).for_each(|(o, a)| *o = a),
                Some(m) => out[lo..hi]
                    .iter_mut()
                    .zip(above.zip(&m[lo..hi]))
                    .for_each(|(o, (a, &k))| *o = a && k),
            }
        }
        Ok(m)
    }

    /// Reads a frame from a folder holding `color.png` (or `color.jpg`), `depth.npy` or
    /// `depth.png`, and `camera.json` ([`crate::FrameFiles::in_dir`], then
    /// [`crate::FrameFiles::load`]). The depth unit follows the one rule of
    /// [`crate::DepthUnits`]: a float `.npy` is in metres unless camera.json gives `depth_scale`
    /// or `depth_units`; a 16-bit PNG (or a uint16 `.npy`) needs one of them.
    pub fn load_dir(dir: impl AsRef<Path>) -> Result<Self> {
        Self::load_dir_with_depth_scale(dir, None)
    }

    /// As [`RgbdFrame::load_dir`], with the depth scale (metres per stored unit) given explicitly;
    /// it overrides camera.json's `depth_scale` / `depth_units`, for `.npy` and `.png` alike (a
    /// scale that is not finite and positive is [`Error::InvalidParameter`]).
    /// Sizes are checked before anything large is decoded: the colour image's header against
    /// camera.json, the depth header against the file length and [`crate::MAX_IMAGE_PIXELS`].
    /// For files outside a folder layout, use [`crate::FrameFiles::new`].
    pub fn load_dir_with_depth_scale(
        dir: impl AsRef<Path>,
        depth_scale_m_per_unit: Option<f64>,
    ) -> Result<Self> {
        crate::files::FrameFiles::in_dir(dir)?.load(depth_scale_m_per_unit)
    }
}

/// [`Plane::depth_at`] of every pixel of the camera's image, row-major, as `f32`.
fn plane_depths(plane: &Plane, k: &CameraIntrinsics) -> Vec<f32> {
    let (w, h) = (k.width, k.height);
    // The dot product `normal · (rx, ry, 1)` is `(nx·rx + ny·ry) + nz·1` in that order; `nx·rx`
    // is kept per column, `ny·ry` per row, and `nz·1 = nz` exactly.
    let (nx, ny, nz) = (plane.normal.x, plane.normal.y, plane.normal.z);
    let off = plane.offset;
    let ax: Vec<f64> = (0..w).map(|u| nx * ((u as f64 - k.cx) / k.fx)).collect();
    let mut depth = Vec::with_capacity(w as usize * h as usize);
    for v in 0..h {
        let by = ny * ((v as f64 - k.cy) / k.fy);
        depth.extend(ax.iter().map(|&a| {
            let den = (a + by) + nz;
            let t = off / den;
            if den.abs() >= 1e-12 && t > 0.0 {
                t as f32
            } else {
                f64::NAN as f32
            }
        }));
    }
    depth
}

/// Score of the plane `n · p = off` on the points `[xs, ys, zs]`: inliers (`|distance| < thr`)
/// minus the points more than `behind` behind it. `None` as soon as the score is known not to
/// exceed `best` (the best score so far, the first best being kept): the points are scored in
/// blocks, and after each block the score so far plus the number of points left bounds it.
fn score_plane(
    [xs, ys, zs]: [&[f64]; 3],
    (n, off): (Vector3<f64>, f64),
    (thr, behind): (f64, f64),
    best: Option<i64>,
) -> Option<i64> {
    const BLOCK: usize = 256;
    let (nx, ny, nz) = (n.x, n.y, n.z);
    let mut score = 0i64;
    let mut left = xs.len() as i64;
    for ((bx, by), bz) in xs.chunks(BLOCK).zip(ys.chunks(BLOCK)).zip(zs.chunks(BLOCK)) {
        // Branch-free counts: a point behind the margin (3 thresholds) is never an inlier.
        let (mut inl, mut back) = (0u64, 0u64);
        for ((&x, &y), &z) in bx.iter().zip(by).zip(bz) {
            // `n.dot(p) - off`, the same operations in the same order as nalgebra's.
            let s = ((nx * x + ny * y) + nz * z) - off;
            inl += u64::from(s.abs() < thr);
            back += u64::from(s < -behind);
        }
        score += inl as i64 - back as i64;
        left -= bx.len() as i64;
        if best.is_some_and(|b| score + left <= b) {
            return None;
        }
    }
    Some(score)
}

/// RANSAC plane fit of 3-D points (metres) with a least-squares refinement on the inliers.
///
/// Each hypothesis scores its inliers minus the points lying more than three inlier thresholds
/// behind it (farther from the camera): the support is the plane things stand on, so a large box
/// top with the table visible around it loses to the table.
pub fn fit_plane_ransac(
    pts: &[Point3<f64>],
    params: &PlaneFitParams,
    rng: &mut impl Rng,
) -> Result<Plane> {
    params.validate()?;
    if pts.len() < 3 {
        return Err(Error::MissingDepth(format!(
            "{} points are too few for a plane",
            pts.len()
        )));
    }
    let thr = params.inlier_threshold_m;
    let behind_margin = 3.0 * thr;
    let score_stride = pts.len().div_ceil(params.score_points).max(1);
    // The scored points, contiguous and by coordinate (picked once, not on every hypothesis).
    let (mut xs, mut ys, mut zs) = (Vec::new(), Vec::new(), Vec::new());
    for p in pts.iter().step_by(score_stride) {
        xs.push(p.x);
        ys.push(p.y);
        zs.push(p.z);
    }
    let mut best: Option<(i64, Vector3<f64>, f64)> = None;
    for _ in 0..params.iterations {
        let Some((n, off)) = hypothesis(pts, &mut *rng) else {
            continue;
        };
        // A support has objects on top of it, not under it: points well behind a hypothesis
        // count against it (this keeps the top of a large box from passing for the table).
        // Scored in blocks; a hypothesis stops as soon as it cannot beat the best one any more
        // (each remaining point adds at most 1), which leaves the winner unchanged.
        let Some(score) = score_plane(
            [&xs, &ys, &zs],
            (n, off),
            (thr, behind_margin),
            best.map(|(c0, _, _)| c0),
        ) else {
            continue;
        };
        if best.is_none_or(|(c0, _, _)| score > c0) {
            best = Some((score, n, off));
        }
    }
    let (_, n, off) = best.ok_or_else(|| {
        Error::EmptyScene("every RANSAC sample was degenerate (collinear points)".into())
    })?;
    Ok(refine_plane(pts, n, off, thr))
}

/// A RANSAC hypothesis: the plane through three random points of `pts`, its normal oriented
/// toward the camera so that "behind" (farther than the plane) is negative; `None` when the
/// three are collinear.
fn hypothesis(pts: &[Point3<f64>], rng: &mut impl Rng) -> Option<(Vector3<f64>, f64)> {
    let a = pts[rng.gen_range(0..pts.len())];
    let b = pts[rng.gen_range(0..pts.len())];
    let c = pts[rng.gen_range(0..pts.len())];
    let n = (b - a).cross(&(c - a));
    let norm = n.norm();
    if norm < 1e-12 {
        return None;
    }
    let n = n / norm;
    let off = n.dot(&a.coords);
    Some(if off > 0.0 { (-n, -off) } else { (n, off) })
}

/// The RANSAC winner `n · p = off` refined (two rounds of least squares on the inliers within
/// `thr`, re-selected each round), oriented toward the camera, with its inlier fraction.
fn refine_plane(pts: &[Point3<f64>], mut n: Vector3<f64>, mut off: f64, thr: f64) -> Plane {
    // Two refinement rounds: least squares on the inliers, re-select inliers.
    for _ in 0..2 {
        let inl: Vec<&Point3<f64>> = pts
            .iter()
            .filter(|p| (n.dot(&p.coords) - off).abs() < thr)
            .collect();
        if inl.len() < 3 {
            break;
        }
        let mean = inl.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / inl.len() as f64;
        let mut cov = Matrix3::zeros();
        for p in &inl {
            let d = p.coords - mean;
            cov += d * d.transpose();
        }
        let eig = cov.symmetric_eigen();
        let mut i_min = 0;
        for i in 1..3 {
            if eig.eigenvalues[i] < eig.eigenvalues[i_min] {
                i_min = i;
            }
        }
        n = eig.eigenvectors.column(i_min).into_owned().normalize();
        off = n.dot(&mean);
    }
    // Orient the normal toward the camera (origin): the camera lies at signed distance -offset.
    if off > 0.0 {
        n = -n;
        off = -off;
    }
    let inliers = pts
        .iter()
        .filter(|p| (n.dot(&p.coords) - off).abs() < thr)
        .count();
    Plane {
        normal: n,
        offset: off,
        inlier_fraction: inliers as f64 / pts.len() as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::PixelRect;

    /// The fit as it was before the per-row passes and the pruned scoring (the reference).
    fn reference_fit(frame: &RgbdFrame, params: &PlaneFitParams) -> Result<Plane> {
        let k = frame.intrinsics();
        let (w, h) = (frame.width(), frame.height());
        let depth = frame.depth().data();
        let valid =
            |u: u32, v: u32| frame.in_workspace(u, v) && !depth[(v * w + u) as usize].is_nan();
        let n_valid = (0..h)
            .map(|v| (0..w).filter(|&u| valid(u, v)).count())
            .sum::<usize>();
        if n_valid < 3 {
            return Err(Error::MissingDepth("too few".into()));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
        let stride = n_valid.div_ceil(params.max_points).max(1);
        let mut pts = Vec::new();
        let mut j = 0usize;
        for v in 0..h {
            for u in 0..w {
                if !valid(u, v) {
                    continue;
                }
                if j.is_multiple_of(stride)
                    && let Ok(p) =
                        k.deproject(u as f64, v as f64, depth[(v * w + u) as usize] as f64)
                {
                    pts.push(p);
                }
                j += 1;
            }
        }
        reference_ransac(&pts, params, &mut rng)
    }

    fn reference_ransac(
        pts: &[Point3<f64>],
        params: &PlaneFitParams,
        rng: &mut impl Rng,
    ) -> Result<Plane> {
        let thr = params.inlier_threshold_m;
        let behind_margin = 3.0 * thr;
        let score_stride = pts.len().div_ceil(params.score_points).max(1);
        let scored: Vec<Point3<f64>> = pts.iter().step_by(score_stride).copied().collect();
        let mut best: Option<(i64, Vector3<f64>, f64)> = None;
        for _ in 0..params.iterations {
            let Some((n, off)) = hypothesis(pts, &mut *rng) else {
                continue;
            };
            let (mut inl, mut behind) = (0usize, 0usize);
            for p in &scored {
                let s = n.dot(&p.coords) - off;
                inl += usize::from(s.abs() < thr);
                behind += usize::from(s < -behind_margin);
            }
            let score = inl as i64 - behind as i64;
            if best.is_none_or(|(c0, _, _)| score > c0) {
                best = Some((score, n, off));
            }
        }
        let (_, n, off) = best.ok_or_else(|| Error::EmptyScene("degenerate".into()))?;
        Ok(refine_plane(pts, n, off, thr))
    }

    /// A tilted table with boxes of several heights, noise and holes.
    fn scene(w: u32, h: u32, seed: u64) -> RgbdFrame {
        let k = CameraIntrinsics::new(
            520.0,
            515.0,
            w as f64 / 2.0 - 3.5,
            h as f64 / 2.0 + 2.0,
            w,
            h,
        )
        .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let plane = Plane {
            normal: Vector3::new(0.1, -0.25, -1.0).normalize(),
            offset: -0.7,
            inlier_fraction: 1.0,
        };
        let mut z = Vec::with_capacity((w * h) as usize);
        for v in 0..h {
            for u in 0..w {
                let t = plane.depth_at(&k, u as f64, v as f64);
                let boxed = (u / 23 + v / 19) % 5 == 0;
                let lift = if boxed {
                    0.02 + 0.05 * ((u / 23) % 3) as f64
                } else {
                    0.0
                };
                let noise = rng.gen_range(-0.003..0.003);
                let hole = rng.gen_range(0.0..1.0) < 0.05;
                z.push(if hole { 0.0 } else { (t - lift + noise) as f32 });
            }
        }
        let depth = crate::DepthImage::from_metres(w, h, z).unwrap();
        RgbdFrame::new(RgbImage::new(w, h), depth, k).unwrap()
    }

    #[test]
    fn fit_matches_the_reference_on_every_workspace_kind() {
        for (w, h, seed) in [(160, 120, 1), (97, 61, 2), (240, 130, 3)] {
            let f = scene(w, h, seed);
            let mask = Mask::new(
                w,
                h,
                (0..w * h)
                    .map(|i| (i % w + i / w) % 7 != 0 && i % w > 5)
                    .collect(),
            )
            .unwrap();
            let frames = [
                f.clone(),
                f.clone()
                    .with_workspace(Workspace::Rect(
                        PixelRect::new(7, 3, w - 11, h - 2).unwrap(),
                    ))
                    .unwrap(),
                f.clone()
                    .with_workspace(Workspace::Rect(
                        PixelRect::new(9, 5, w + 40, h + 9).unwrap(),
                    ))
                    .unwrap(),
                f.with_workspace(Workspace::Mask(mask)).unwrap(),
            ];
            for fr in &frames {
                for params in [
                    PlaneFitParams::default(),
                    PlaneFitParams {
                        max_points: 900,
                        score_points: 100,
                        iterations: 120,
                        seed: 9,
                        ..Default::default()
                    },
                    PlaneFitParams {
                        max_points: 3,
                        score_points: 3,
                        iterations: 7,
                        ..Default::default()
                    },
                ] {
                    let got = fr.fit_plane(&params).unwrap();
                    let want = reference_fit(fr, &params).unwrap();
                    assert_eq!(got, want, "{w}x{h} seed {seed}, {params:?}");
                }
            }
        }
    }

    #[test]
    fn ransac_with_pruning_matches_the_exhaustive_scoring() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for n in [3usize, 4, 50, 257, 2000] {
            let pts: Vec<Point3<f64>> = (0..n)
                .map(|i| {
                    let (x, y) = (rng.gen_range(-0.3..0.3), rng.gen_range(-0.2..0.2));
                    let z = if i % 3 == 0 {
                        rng.gen_range(0.4..0.9)
                    } else {
                        0.8 + 0.1 * x - 0.05 * y + rng.gen_range(-0.004..0.004)
                    };
                    Point3::new(x, y, z)
                })
                .collect();
            for seed in 0..4 {
                let params = PlaneFitParams {
                    iterations: 200,
                    score_points: (1 + n / 2).max(3),
                    seed,
                    ..Default::default()
                };
                let got = fit_plane_ransac(&pts, &params, &mut ChaCha8Rng::seed_from_u64(seed));
                let want = reference_ransac(&pts, &params, &mut ChaCha8Rng::seed_from_u64(seed));
                assert_eq!(got.ok(), want.ok(), "n {n} seed {seed}");
            }
        }
    }

    #[test]
    fn plane_depths_match_depth_at_bit_for_bit() {
        let k = CameraIntrinsics::new(300.0, 310.0, 40.5, 29.0, 81, 57).unwrap();
        let planes = [
            (Vector3::new(0.0, 0.0, -1.0), -0.8),
            (Vector3::new(0.3, -0.2, -0.9), -0.6),
            // Tilted so that some rays miss the plane (NaN) or meet it behind the camera.
            (Vector3::new(0.99, 0.0, -0.12), -0.1),
            (Vector3::new(-0.2, 0.97, 0.1), -0.3),
        ];
        for (n, offset) in planes {
            let plane = Plane {
                normal: n.normalize(),
                offset,
                inlier_fraction: 1.0,
            };
            let got = plane_depths(&plane, &k);
            for v in 0..k.height {
                for u in 0..k.width {
                    let want = plane.depth_at(&k, u as f64, v as f64) as f32;
                    let g = got[(v * k.width + u) as usize];
                    assert!(
                        g.to_bits() == want.to_bits() || (g.is_nan() && want.is_nan()),
                        "({u}, {v}): {g} vs {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn object_mask_matches_the_per_pixel_definition() {
        let f = scene(90, 70, 4);
        let mask = Mask::new(90, 70, (0..90 * 70).map(|i| i % 11 != 0).collect()).unwrap();
        for fr in [
            f.clone(),
            f.clone()
                .with_workspace(Workspace::Rect(PixelRect::new(4, 6, 80, 200).unwrap()))
                .unwrap(),
            f.with_workspace(Workspace::Mask(mask)).unwrap(),
        ] {
            let s = fr.support().unwrap();
            let m = fr.object_mask(0.01).unwrap();
            for v in 0..70 {
                for u in 0..90 {
                    let d = fr.depth().at(u, v);
                    let want =
                        !d.is_nan() && fr.in_workspace(u, v) && s.height_above(u, v, d) > 0.01;
                    assert_eq!(m.get(u, v), want, "({u}, {v})");
                }
            }
        }
    }
}
