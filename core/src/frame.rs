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
                let k = &self.intrinsics;
                // `Plane::depth_at` with the ray's coordinates computed once per column and row
                // (the same numbers).
                let ray_x: Vec<f64> = (0..w).map(|u| (u as f64 - k.cx) / k.fx).collect();
                let mut depth = Vec::with_capacity(w as usize * h as usize);
                for v in 0..h {
                    let ry = (v as f64 - k.cy) / k.fy;
                    depth.extend(
                        ray_x
                            .iter()
                            .map(|&rx| plane.depth_along(&Vector3::new(rx, ry, 1.0)) as f32),
                    );
                }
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
        let (w, h) = (self.width(), self.height());
        let depth = self.depth.data();
        // Every `stride`-th valid workspace pixel in row-major order: counted first, then
        // picked on a second pass (no frame-sized list of the valid pixels).
        let valid =
            |u: u32, v: u32| self.in_workspace(u, v) && !depth[(v * w + u) as usize].is_nan();
        let n_valid = (0..h)
            .map(|v| (0..w).filter(|&u| valid(u, v)).count())
            .sum::<usize>();
        if n_valid < 3 {
            return Err(Error::MissingDepth(format!(
                "only {n_valid} valid depth pixels in the workspace: cannot fit a support plane"
            )));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
        let stride = n_valid.div_ceil(params.max_points).max(1);
        let mut pts: Vec<Point3<f64>> = Vec::with_capacity(n_valid.div_ceil(stride));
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
        let data = m.data_mut();
        for v in 0..h {
            for u in 0..w {
                let d = self.depth.at(u, v);
                if !d.is_nan()
                    && self.in_workspace(u, v)
                    && support.height_above(u, v, d) > min_height_m
                {
                    data[(v * w + u) as usize] = true;
                }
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
    // The scored points, contiguous (picked once, not on every hypothesis).
    let scored: Vec<Point3<f64>> = pts.iter().step_by(score_stride).copied().collect();
    let mut best: Option<(i64, Vector3<f64>, f64)> = None;
    for _ in 0..params.iterations {
        let a = pts[rng.gen_range(0..pts.len())];
        let b = pts[rng.gen_range(0..pts.len())];
        let c = pts[rng.gen_range(0..pts.len())];
        let n = (b - a).cross(&(c - a));
        let norm = n.norm();
        if norm < 1e-12 {
            continue;
        }
        let n = n / norm;
        let off = n.dot(&a.coords);
        // Orient toward the camera so that "behind" (farther than the plane) is negative.
        let (n, off) = if off > 0.0 { (-n, -off) } else { (n, off) };
        // Branch-free counts: a point behind the margin (3 thresholds) is never an inlier.
        let (mut inl, mut behind) = (0usize, 0usize);
        for p in &scored {
            let s = n.dot(&p.coords) - off;
            inl += usize::from(s.abs() < thr);
            behind += usize::from(s < -behind_margin);
        }
        // A support has objects on top of it, not under it: points well behind a hypothesis
        // count against it (this keeps the top of a large box from passing for the table).
        let score = inl as i64 - behind as i64;
        if best.is_none_or(|(c0, _, _)| score > c0) {
            best = Some((score, n, off));
        }
    }
    let (_, mut n, mut off) = best.ok_or_else(|| {
        Error::EmptyScene("every RANSAC sample was degenerate (collinear points)".into())
    })?;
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
    Ok(Plane {
        normal: n,
        offset: off,
        inlier_fraction: inliers as f64 / pts.len() as f64,
    })
}
