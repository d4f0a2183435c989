//! A virtual top-down view of a frame whose camera looks at the support at a slant.
//!
//! The paper plans grasps along the camera axis, which is top-down in the world only when the
//! camera looks straight down at the table. For an oblique camera, [`TopDownView::render`]
//! re-projects the frame's point cloud into a virtual pinhole camera whose optical axis is the
//! support normal (looking down at the support from the real camera's distance): colour, depth
//! and intrinsics, with **missing depth wherever nothing projects** (occluded table behind
//! objects, depth discontinuities, outside the cloud) — unknown, never free space. In that view
//! camera-z is the distance along the normal, so "background depth − depth" is the height above
//! the support and a grasp along the virtual axis approaches along −normal: the unchanged
//! planners run on [`TopDownView::frame`] and [`TopDownView::map_grasp`] /
//! [`TopDownView::map_push`] bring the result back to the real camera.
//!
//! Rendering: every 2×2 block of valid pixels gives two triangles, rasterised with a z-buffer
//! into the virtual image (vertex colours interpolated); a triangle whose camera-z spread exceeds
//! [`TopDownParams::max_jump_m`] + [`TopDownParams::max_jump_rel`] · z spans a depth
//! discontinuity and is dropped. Only points within the height band above the support are drawn.
//! Each view pixel then takes the mean camera-z of its samples within
//! [`TopDownParams::surface_band_m`] of the nearest one, and a median filter over the valid
//! depth.
//!
//! Cost (single thread; measured figures in `docs/PERFORMANCE.md`): the vertices are kept as
//! `f32` view coordinates (12 bytes a real pixel); a vectorised pass per row picks the
//! triangles whose box holds a pixel centre (most are smaller than a view pixel and hold
//! none); the second pass (the mean) runs over the fragments recorded by the first instead of
//! rasterising again; the 5×5 median is a selection network run on several windows at once.

use crate::camera::CameraIntrinsics;
use crate::depth::DepthImage;
use crate::error::{Error, ParamError, Result};
use crate::frame::{Background, Plane, RgbdFrame};
use crate::geometry::{Mask, Pixel, Workspace, neighbours4};
use crate::types::{GraspCandidate, PushPlan};
use image::RgbImage;
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Parameters of [`TopDownView::render`] and of when to use it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TopDownParams {
    /// Use the view when the support normal is tilted more than this against the optical axis,
    /// degrees (the plausibility check warns `tilted_camera` from 30°).
    pub min_tilt_deg: f64,
    /// Longest side of the virtual image, pixels (the focal length is lowered to fit).
    pub max_side: u32,
    /// Absolute part of the depth-discontinuity threshold of a triangle, metres.
    pub max_jump_m: f64,
    /// Relative part (times the camera-z) of the depth-discontinuity threshold.
    pub max_jump_rel: f64,
    /// Points lower than this above the support are not drawn, metres (negative: below it).
    pub min_height_m: f64,
    /// Points higher than this above the support are not drawn, metres.
    pub max_height_m: f64,
    /// Distance of the virtual camera from the support, metres (at least the real camera's):
    /// far, so that the view is close to an orthographic height map (a point 20 cm above the
    /// support is drawn 7 % off its orthographic place at 3 m, 43 % at 0.66 m); the focal length
    /// keeps the real pixel size at the support.
    pub virtual_distance_m: f64,
    /// Samples of a view pixel within this of its nearest surface are averaged (depth noise
    /// would otherwise bias the z-buffer's nearest sample upward), metres.
    pub surface_band_m: f64,
    /// Radius of the median filter over the view's valid depth (missing depth stays missing),
    /// pixels; 0 turns it off. Far from an oblique camera one noisy real pixel covers several
    /// view pixels, and its noise would read as a small object.
    pub median_radius: u32,
    /// Raised specks (connected pixels more than 5 mm above the support, the object mask of the
    /// optimised variants) lower than this and
    /// smaller than [`TopDownParams::speck_max_area_m2`] are put back on the support, metres:
    /// far from an oblique camera the depth noise (≈ 1 cm at 1.3 m for a RealSense) forms
    /// smooth bumps that the view magnifies into "objects" with free space all around. Real
    /// objects that thin and small are lost with them; 0 turns it off.
    pub speck_max_height_m: f64,
    /// See [`TopDownParams::speck_max_height_m`], square metres.
    pub speck_max_area_m2: f64,
}

impl Default for TopDownParams {
    fn default() -> Self {
        TopDownParams {
            min_tilt_deg: 30.0,
            max_side: 1280,
            max_jump_m: 0.01,
            max_jump_rel: 0.02,
            min_height_m: -0.05,
            max_height_m: 0.6,
            virtual_distance_m: 3.0,
            surface_band_m: 0.006,
            median_radius: 2,
            speck_max_height_m: 0.012,
            speck_max_area_m2: 0.0025,
        }
    }
}

impl TopDownParams {
    /// Checks the parameters; the error names the field.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        if !(self.min_tilt_deg.is_finite() && (0.0..90.0).contains(&self.min_tilt_deg)) {
            return Err(ParamError::new(
                "min_tilt_deg",
                format!("must be in [0, 90), got {}", self.min_tilt_deg),
            ));
        }
        if self.max_side < 49 {
            return Err(ParamError::new(
                "max_side",
                format!("must be at least 49, got {}", self.max_side),
            ));
        }
        ParamError::check_non_negative("max_jump_m", self.max_jump_m)?;
        ParamError::check_non_negative("max_jump_rel", self.max_jump_rel)?;
        if !(self.min_height_m.is_finite()
            && self.max_height_m.is_finite()
            && self.min_height_m < self.max_height_m)
        {
            return Err(ParamError::new(
                "min_height_m",
                format!(
                    "need finite min_height_m < max_height_m, got {} and {}",
                    self.min_height_m, self.max_height_m
                ),
            ));
        }
        ParamError::check_positive("virtual_distance_m", self.virtual_distance_m)?;
        ParamError::check_non_negative("surface_band_m", self.surface_band_m)?;
        for (name, v) in [
            ("speck_max_height_m", self.speck_max_height_m),
            ("speck_max_area_m2", self.speck_max_area_m2),
        ] {
            if !v.is_finite() {
                return Err(ParamError::new(name, format!("must be finite, got {v}")));
            }
        }
        Ok(())
    }
}

/// The virtual camera of a [`TopDownView`], for traces and JSON.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TopDownInfo {
    /// Tilt of the support normal against the real optical axis, degrees.
    pub tilt_deg: f64,
    /// Distance of the virtual camera from the support, metres (the depth of the support in the
    /// view; [`TopDownParams::virtual_distance_m`] or the real camera's, the larger).
    pub distance_m: f64,
    /// Virtual image width, pixels.
    pub width: u32,
    /// Virtual image height, pixels.
    pub height: u32,
    /// Virtual intrinsics `[fx, fy, cx, cy]`.
    pub intrinsics: [f64; 4],
    /// Pose of the virtual camera in the real camera frame, row-major 4×4, metres.
    pub virtual_to_camera: [[f64; 4]; 4],
    /// Share of the virtual image with depth.
    pub valid_fraction: f64,
}

/// A grasp of the virtual view in the real camera frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TopDownGrasp {
    /// Grasp point in the real camera frame, metres.
    pub point_camera_m: Point3<f64>,
    /// Approach direction (unit, real camera frame): −normal of the support.
    pub approach_camera: Vector3<f64>,
    /// Closing axis (unit, real camera frame, parallel to the support).
    pub closing_axis_camera: Vector3<f64>,
    /// Gripper pose in the real camera frame, row-major 4×4: x = closing axis, z = approach,
    /// origin at the grasp point.
    pub pose_camera: [[f64; 4]; 4],
}

/// A frame re-rendered as seen by a camera looking along the support normal (module docs).
#[derive(Clone, Debug)]
pub struct TopDownView {
    frame: RgbdFrame,
    /// Virtual camera → real camera.
    to_camera: Isometry3<f64>,
    tilt_deg: f64,
    distance_m: f64,
    valid_fraction: f64,
}

/// Tilt of a support plane against the optical axis, degrees.
pub fn plane_tilt_deg(plane: &Plane) -> f64 {
    (-plane.normal.z).clamp(-1.0, 1.0).acos().to_degrees()
}

fn rows(m: &Isometry3<f64>) -> [[f64; 4]; 4] {
    let h = m.to_homogeneous();
    std::array::from_fn(|r| std::array::from_fn(|c| h[(r, c)]))
}

impl TopDownView {
    /// The view of `frame` along the normal of `plane` (the frame's support plane, camera
    /// frame). Only pixels of the frame's workspace (all pixels without one) within the height
    /// band are drawn; the view's workspace is where a drawn triangle came from workspace pixels
    /// only, its background the support plane (a constant depth), and its colour holes are
    /// filled from the nearest drawn pixel for the clutter side (depth stays missing).
    ///
    /// Errors: [`Error::InvalidParameter`] (parameters, a non-unit or non-finite plane normal, a
    /// plane the camera is not in front of), [`Error::EmptyScene`] when fewer than three valid
    /// points are in the band, or when the view would be smaller than 49 pixels a side.
    pub fn render(frame: &RgbdFrame, plane: &Plane, params: &TopDownParams) -> Result<Self> {
        Self::render_in_blocks(frame, plane, params, worker_count())
    }

    /// [`TopDownView::render`] with its raster and median passes in `blocks` blocks of rows
    /// (the same view for any count).
    fn render_in_blocks(
        frame: &RgbdFrame,
        plane: &Plane,
        params: &TopDownParams,
        blocks: usize,
    ) -> Result<Self> {
        params.validate()?;
        let n = plane.normal;
        if !(n.iter().all(|v| v.is_finite())
            && (n.norm() - 1.0).abs() < 1e-6
            && plane.offset.is_finite())
        {
            return Err(ParamError::new(
                "plane",
                format!("the support normal must be a finite unit vector, got {n:?}"),
            )
            .into());
        }
        let distance = -plane.offset;
        if distance <= 0.0 {
            return Err(ParamError::new(
                "plane",
                format!("the camera must be in front of the support (distance {distance} m)"),
            )
            .into());
        }
        let k = *frame.intrinsics();
        let (w, h) = (frame.width() as usize, frame.height() as usize);
        let depth = frame.depth().data();
        let ws = workspace_flags(frame);
        // The real-camera point of a pixel (`None` without depth or outside the height band)
        // and its height above the support. Computed twice (below and in the projection pass)
        // rather than stored: the same arithmetic, so the same numbers.
        let ray_x: Vec<f64> = (0..w).map(|u| (u as f64 - k.cx) / k.fx).collect();
        let ray_y: Vec<f64> = (0..h).map(|v| (v as f64 - k.cy) / k.fy).collect();
        let point = |u: usize, v: usize, z: f32| -> Option<(Point3<f64>, f64)> {
            let z = f64::from(z);
            if !z.is_finite() || z <= 0.0 {
                return None;
            }
            let p = Point3::new(ray_x[u] * z, ray_y[v] * z, z);
            let ht = plane.signed_distance(&p);
            if ht < params.min_height_m || ht > params.max_height_m {
                return None;
            }
            Some((p, ht))
        };
        // The workspace points in the band: their count, mean camera-z and mean foot on the
        // support.
        let (mut n_ok, mut z_sum) = (0usize, 0.0f64);
        let mut foot = Vector3::zeros();
        for v in 0..h {
            for u in 0..w {
                if !ws[v * w + u] {
                    continue;
                }
                if let Some((p, ht)) = point(u, v, depth[v * w + u]) {
                    n_ok += 1;
                    z_sum += p.z;
                    foot += p.coords - n * ht;
                }
            }
        }
        if n_ok < 3 {
            return Err(Error::EmptyScene(
                "fewer than three valid workspace points near the support".into(),
            ));
        }
        foot /= n_ok as f64;
        let z_mean = z_sum / n_ok as f64;
        // Virtual camera: z along −normal, x the real x axis projected onto the support.
        let zv = -n;
        let ex = Vector3::x();
        let mut xv = ex - zv * ex.dot(&zv);
        if xv.norm() < 1e-6 {
            xv = Vector3::y() - zv * zv.y;
        }
        let xv = xv.normalize();
        let yv = zv.cross(&xv);
        let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[xv, yv, zv]));
        let distance = distance.max(params.virtual_distance_m);
        let centre = foot + n * distance;
        let to_camera = Isometry3::from_parts(
            Translation3::from(centre),
            UnitQuaternion::from_rotation_matrix(&rot),
        );
        let to_virtual = to_camera.inverse();
        // Pixel size at the support = the real pixel size at the workspace's mean depth.
        let mut f = distance * k.mean_focal() / z_mean;
        // Every band point in front of the virtual camera: its projection without the
        // intrinsics (x/z, y/z, virtual camera coordinates) and its camera-z, as f32 (NaN for
        // the others); and the bounds of the workspace points' projections (f64).
        let (mut vx, mut vy, mut vz) = (
            vec![f32::NAN; w * h],
            vec![f32::NAN; w * h],
            vec![f32::NAN; w * h],
        );
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for v in 0..h {
            for u in 0..w {
                let i = v * w + u;
                let Some((p, _)) = point(u, v, depth[i]) else {
                    continue;
                };
                let p = to_virtual * p;
                if p.z.is_nan() || p.z <= 1e-6 {
                    continue;
                }
                let (a, b) = (p.x / p.z, p.y / p.z);
                (vx[i], vy[i], vz[i]) = (a as f32, b as f32, p.z as f32);
                if ws[i] {
                    x0 = x0.min(a);
                    x1 = x1.max(a);
                    y0 = y0.min(b);
                    y1 = y1.max(b);
                }
            }
        }
        if !(x1 > x0 && y1 > y0) {
            return Err(Error::EmptyScene(
                "the workspace has no extent in the view".into(),
            ));
        }
        let side = f * (x1 - x0).max(y1 - y0);
        if side > f64::from(params.max_side - 1) {
            f *= f64::from(params.max_side - 1) / side;
        }
        let vw = (f * (x1 - x0)).ceil() as u32 + 1;
        let vh = (f * (y1 - y0)).ceil() as u32 + 1;
        if vw < 49 || vh < 49 {
            return Err(Error::EmptyScene(format!(
                "the top-down view would be {vw}x{vh} pixels (at least 49 a side needed)"
            )));
        }
        let kv = CameraIntrinsics::new(f, f, -f * x0, -f * y0, vw, vh)?;
        let (vwu, vhu) = (vw as usize, vh as usize);
        // The vertices in virtual pixel coordinates, with their virtual camera-z.
        for x in &mut vx {
            *x = (kv.fx * f64::from(*x) + kv.cx) as f32;
        }
        for y in &mut vy {
            *y = (kv.fy * f64::from(*y) + kv.cy) as f32;
        }
        // Pass 0: nearest surface (z-buffer, colour, workspace), recording every covered pixel
        // (fragment), in blocks of real rows (side by side with the `parallel` feature; the
        // blocks' buffers merged as if drawn one after the other); pass 1 (over the fragments,
        // in drawing order): mean of the samples within `surface_band_m` of it.
        let row_blocks = row_pair_blocks(&vx, w, h, blocks);
        let draw = |rows: std::ops::Range<usize>| {
            let mut r = Raster {
                size: (vwu, vhu),
                depth,
                rgb: frame.rgb().as_raw(),
                ws: &ws,
                vx: &vx,
                vy: &vy,
                vz: &vz,
                jump: (params.max_jump_m, params.max_jump_rel),
                zbuf: vec![f32::NAN; vwu * vhu],
                col: vec![[0u8; 3]; vwu * vhu],
                inws: vec![false; vwu * vhu],
                frags: Vec::new(),
            };
            r.row_pairs(rows, w);
            r.into_drawn()
        };
        let parts = map_blocks(row_blocks, draw);
        let (mut zbuf, col, inws, frags) = merge_drawn(parts);
        drop((vx, vy, vz));
        let mut sum = vec![0f64; vwu * vhu];
        let mut cnt = vec![0u32; vwu * vhu];
        for &(i, z) in frags.iter().flatten() {
            let (i, z) = (i as usize, f64::from(z));
            if z <= f64::from(zbuf[i]) + params.surface_band_m {
                sum[i] += z;
                cnt[i] += 1;
            }
        }
        drop(frags);
        for ((z, &s), &c) in zbuf.iter_mut().zip(&sum).zip(&cnt) {
            if c > 0 {
                *z = (s / f64::from(c)) as f32;
            }
        }
        drop((sum, cnt));
        let valid = zbuf.iter().filter(|z| !z.is_nan()).count();
        if valid < 3 {
            return Err(Error::EmptyScene(
                "nothing was drawn in the top-down view".into(),
            ));
        }
        let mut zbuf = masked_median(&zbuf, vwu, vhu, params.median_radius as usize, blocks);
        let px_area = (distance / f).powi(2);
        flatten_specks(&mut zbuf, (vwu, vhu), distance as f32, params, px_area);
        let dimg = DepthImage::from_metres(vw, vh, zbuf)?;
        let mut col = col.into_flattened();
        fill_colour_holes(&mut col, dimg.data(), vwu, vhu);
        let img = RgbImage::from_raw(vw, vh, col)
            .ok_or_else(|| Error::SizeMismatch("top-down colour buffer".into()))?;
        let mask = Mask::new(vw, vh, inws)?;
        let vframe = RgbdFrame::new(img, dimg, kv)?
            .with_workspace(Workspace::Mask(mask))?
            .with_background(Background::Constant(distance as f32))?;
        Ok(TopDownView {
            frame: vframe,
            to_camera,
            tilt_deg: plane_tilt_deg(plane),
            distance_m: distance,
            valid_fraction: valid as f64 / (vwu * vhu) as f64,
        })
    }

    /// The virtual frame (plan on this).
    pub fn frame(&self) -> &RgbdFrame {
        &self.frame
    }

    /// Pose of the virtual camera in the real camera frame.
    pub fn virtual_to_camera(&self) -> &Isometry3<f64> {
        &self.to_camera
    }

    /// Approach direction of a grasp planned in the view, real camera frame (−support normal).
    pub fn approach_camera(&self) -> Vector3<f64> {
        self.to_camera.rotation * Vector3::z()
    }

    /// What the view is, for traces and JSON.
    pub fn info(&self) -> TopDownInfo {
        let k = self.frame.intrinsics();
        TopDownInfo {
            tilt_deg: self.tilt_deg,
            distance_m: self.distance_m,
            width: self.frame.width(),
            height: self.frame.height(),
            intrinsics: [k.fx, k.fy, k.cx, k.cy],
            virtual_to_camera: rows(&self.to_camera),
            valid_fraction: self.valid_fraction,
        }
    }

    /// The border of the view's image at the support, projected into the real image `real`
    /// (a closed polyline of 32 points; points that do not project are left out), for pictures.
    pub fn outline_in(&self, real: &CameraIntrinsics) -> Vec<Pixel> {
        let (w, h) = (
            f64::from(self.frame.width() - 1),
            f64::from(self.frame.height() - 1),
        );
        let corners = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)];
        let mut out = Vec::with_capacity(32);
        for i in 0..4 {
            let (a, b) = (corners[i], corners[(i + 1) % 4]);
            for j in 0..8 {
                let t = f64::from(j) / 8.0;
                let q = Pixel::new(a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
                if let Ok(p) = self.point_to_camera(q, self.distance_m)
                    && let Ok(r) = real.project(&p)
                {
                    out.push(r);
                }
            }
        }
        out
    }

    /// A point of the view (pixel and virtual camera-z) in the real camera frame.
    ///
    /// Errors: [`Error::InvalidParameter`] for a non-finite point or depth ≤ 0.
    pub fn point_to_camera(&self, p: Pixel, depth_m: f64) -> Result<Point3<f64>> {
        let q = self.frame.intrinsics().deproject(p.u, p.v, depth_m)?;
        Ok(self.to_camera * q)
    }

    /// A grasp planned on the view, expressed for the real camera: the candidate with its
    /// centre, depth, point, opening and plate width re-projected into the real image `real`
    /// (the frame the view was rendered from), and its 3D pose (approach along −normal, yaw
    /// about the normal). `angle_rad` becomes the camera-plane direction that projects onto
    /// the closing axis along the normal (so an executor that turns the camera-frame angle
    /// into a yaw about the vertical closes along the right axis); the exact axis is in the
    /// returned [`TopDownGrasp`].
    ///
    /// Errors: [`Error::InvalidParameter`] for a non-finite candidate or one behind the real
    /// camera; `real`'s own validation errors.
    pub fn map_grasp(
        &self,
        c: &GraspCandidate,
        real: &CameraIntrinsics,
    ) -> Result<(GraspCandidate, TopDownGrasp)> {
        real.validate().map_err(Error::InvalidIntrinsics)?;
        if !c.angle_rad.is_finite() || !c.opening_m.is_finite() {
            return Err(ParamError::new("c", "non-finite grasp candidate").into());
        }
        let p = self.point_to_camera(c.center, c.depth_m)?;
        let (s, co) = c.angle_rad.sin_cos();
        let axis = (self.to_camera.rotation * Vector3::new(co, s, 0.0)).normalize();
        let approach = self.approach_camera();
        let centre = real.project(&p)?;
        let half = 0.5 * c.opening_m.max(1e-3);
        let a = real.project(&(p - axis * half))?;
        let b = real.project(&(p + axis * half))?;
        let mut out = c.clone();
        out.center = centre;
        out.depth_m = p.z;
        out.point_camera_m = p;
        // The camera-plane direction (cos α, sin α, 0) whose projection onto the support along
        // the normal is the closing axis: what executors that turn a camera-frame angle into
        // a world yaw about the vertical (the simulator, dispick-robot's `grasp_pose`) need to
        // close along `axis`. It is ⊥ b = n × axis; (near-)degenerate when b is the optical
        // axis, then the image direction of the projected axis is used.
        let bn = plane_normal_of(&self.to_camera).cross(&axis);
        out.angle_rad = if bn.x.hypot(bn.y) > 1e-6 * bn.norm() {
            let mut al = (-bn.x).atan2(bn.y);
            if al.cos() * axis.x + al.sin() * axis.y < 0.0 {
                al += std::f64::consts::PI;
            }
            wrap_pi(al)
        } else {
            (b.v - a.v).atan2(b.u - a.u)
        };
        let opening_px = a.distance(&b);
        if c.opening_px > 0.0 {
            out.width_px = c.width_px * opening_px / c.opening_px;
        }
        out.opening_px = opening_px;
        let y = approach.cross(&axis);
        let pose = [
            [axis.x, y.x, approach.x, p.x],
            [axis.y, y.y, approach.y, p.y],
            [axis.z, y.z, approach.z, p.z],
            [0.0, 0.0, 0.0, 1.0],
        ];
        Ok((
            out,
            TopDownGrasp {
                point_camera_m: p,
                approach_camera: approach,
                closing_axis_camera: axis,
                pose_camera: pose,
            },
        ))
    }

    /// A push planned on the view, expressed for the real camera: pixels re-projected into the
    /// real image, camera points in the real camera frame (the picture-only distance map, which
    /// is in view pixels, is dropped).
    ///
    /// Errors: as [`TopDownView::map_grasp`].
    pub fn map_push(&self, p: &PushPlan, real: &CameraIntrinsics) -> Result<PushPlan> {
        real.validate().map_err(Error::InvalidIntrinsics)?;
        let s = self.to_camera * p.start_camera_m;
        let e = self.to_camera * p.end_camera_m;
        // The pixels without a camera point: on the support (virtual depth = distance).
        let on_support = |q: Pixel| -> Result<Pixel> {
            real.project(&self.point_to_camera(q, self.distance_m)?)
        };
        let mut out = p.clone();
        out.start = real.project(&s)?;
        out.end = real.project(&e)?;
        out.from = on_support(p.from)?;
        out.freest = on_support(p.freest)?;
        out.start_camera_m = s;
        out.end_camera_m = e;
        out.distance_map = None;
        Ok(out)
    }
}

/// The support normal (toward the camera) of a view, in the real camera frame.
fn plane_normal_of(to_camera: &Isometry3<f64>) -> Vector3<f64> {
    -(to_camera.rotation * Vector3::z())
}

/// `a` wrapped into (−π, π].
fn wrap_pi(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = a.rem_euclid(t);
    if r > std::f64::consts::PI { r - t } else { r }
}

/// [`crate::holes::fill_colour_holes`] in place on the view's colour (RGB row-major, `w`×`h`,
/// holes where `depth` is NaN): the same breadth-first order, so the same result, without the
/// copy, the image accessors and the deque.
fn fill_colour_holes(rgb: &mut [u8], depth: &[f32], w: usize, h: usize) {
    let mut done: Vec<bool> = depth.iter().map(|z| !z.is_nan()).collect();
    let mut queue: Vec<u32> = Vec::with_capacity(w * h);
    queue.extend((0..w * h).filter(|&i| done[i]).map(|i| i as u32));
    let mut head = 0;
    while let Some(&i) = queue.get(head) {
        head += 1;
        let i = i as usize;
        let (u, v) = (i % w, i / w);
        let c = [rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2]];
        for (ok, j) in [
            (u > 0, i.wrapping_sub(1)),
            (u + 1 < w, i + 1),
            (v > 0, i.wrapping_sub(w)),
            (v + 1 < h, i + w),
        ] {
            if ok && !done[j] {
                done[j] = true;
                rgb[3 * j..3 * j + 3].copy_from_slice(&c);
                queue.push(j as u32);
            }
        }
    }
}

/// Puts raised specks back on the support (see [`TopDownParams::speck_max_height_m`]).
fn flatten_specks(
    z: &mut [f32],
    (w, h): (usize, usize),
    support: f32,
    p: &TopDownParams,
    px_area: f64,
) {
    if p.speck_max_height_m <= 0.0 {
        return;
    }
    let raised = |v: f32| !v.is_nan() && support - v > 0.005;
    let mut seen = vec![false; w * h];
    let mut comp = Vec::new();
    let mut stack = Vec::new();
    for s in 0..w * h {
        if seen[s] || !raised(z[s]) {
            continue;
        }
        comp.clear();
        stack.push(s);
        seen[s] = true;
        let mut top = 0f32;
        while let Some(i) = stack.pop() {
            comp.push(i);
            top = top.max(support - z[i]);
            for j in neighbours4(i, w, h) {
                if !seen[j] && raised(z[j]) {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        if f64::from(top) < p.speck_max_height_m
            && comp.len() as f64 * px_area < p.speck_max_area_m2
        {
            for &i in &comp {
                z[i] = support;
            }
        }
    }
}

/// Median of the valid values in each `(2r+1)²` window, at valid pixels only (NaN stays NaN):
/// element `(n − 1) / 2` of the `n` sorted valid values ([`crate::depth::median_in_place`]).
/// For `r = 2` the windows without a zero go through a selection network
/// ([`median25_rows`] for those of 25 valid values, [`median25_holes`] for the others), with
/// the same values: the median is an element of the window, and without NaN and ±0 `<`
/// orders like [`f32::total_cmp`]. The rest sorts its valid values.
fn masked_median(z: &[f32], w: usize, h: usize, r: usize, blocks: usize) -> Vec<f32> {
    if r == 0 {
        return z.to_vec();
    }
    let mut out = z.to_vec();
    // The pixels done by a network.
    let mut done = vec![false; w * h];
    // Output rows are independent: blocks of rows side by side with the `parallel` feature.
    for_row_blocks((w, h), blocks, &mut out, &mut done, |rows, out, done| {
        if r == 2 {
            median25_rows(z, (w, h), rows.clone(), out, done);
            median25_holes(z, (w, h), rows.clone(), out, done);
        }
        sorted_medians(z, (w, h), r, rows, out, done);
    });
    out
}

/// Calls `f(rows, out_rows, done_rows)` on up to `blocks` blocks of whole rows of the
/// `w`×`h` images `out` and `done` (each block's slices start at row `rows.start`), side by
/// side with the `parallel` feature.
fn for_row_blocks(
    (w, h): (usize, usize),
    blocks: usize,
    out: &mut [f32],
    done: &mut [bool],
    f: impl Fn(std::ops::Range<usize>, &mut [f32], &mut [bool]) + Sync,
) {
    let rows_per = h.div_ceil(blocks.clamp(1, h.max(1))).max(1);
    let n = (rows_per * w).max(1);
    let block = |(b, (o, d)): (usize, (&mut [f32], &mut [bool]))| {
        let y0 = b * rows_per;
        f(y0..(y0 + rows_per).min(h), o, d)
    };
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        if rows_per < h {
            out.par_chunks_mut(n)
                .zip(done.par_chunks_mut(n))
                .enumerate()
                .for_each(block);
            return;
        }
    }
    out.chunks_mut(n)
        .zip(done.chunks_mut(n))
        .enumerate()
        .for_each(block);
}

/// Threads to split the render's passes over: rayon's with the `parallel` feature, else 1.
fn worker_count() -> usize {
    #[cfg(feature = "parallel")]
    {
        rayon::current_num_threads().clamp(1, 8)
    }
    #[cfg(not(feature = "parallel"))]
    {
        1
    }
}

/// [`masked_median`] by sorting each window's valid values, at the valid pixels not `done`
/// of rows `rows` (`out` and `done` hold those rows).
fn sorted_medians(
    z: &[f32],
    (w, h): (usize, usize),
    r: usize,
    rows: std::ops::Range<usize>,
    out: &mut [f32],
    done: &[bool],
) {
    let o = rows.start * w;
    let mut vals = Vec::with_capacity((2 * r + 1) * (2 * r + 1));
    for y in rows {
        for x in 0..w {
            if done[y * w + x - o] || z[y * w + x].is_nan() {
                continue;
            }
            vals.clear();
            for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
                for xx in x.saturating_sub(r)..(x + r + 1).min(w) {
                    let v = z[yy * w + xx];
                    if !v.is_nan() {
                        vals.push(v);
                    }
                }
            }
            if let Some(m) = crate::depth::median_in_place(&mut vals) {
                out[y * w + x - o] = m;
            }
        }
    }
}

/// Lanes of the 5×5 median: this many horizontally adjacent output pixels at once.
const MEDIAN_LANES: usize = 4;

/// One wire of the median network: a value per lane.
type Lanes = [f32; MEDIAN_LANES];

/// Compare-exchange of two wires, lane by lane: the smaller value to `v[a]` (`minps`/`maxps`
/// once vectorised; a swap or not, so the values stay those of the window).
#[inline(always)]
fn cmp_swap<const N: usize>(v: &mut [Lanes; N], a: usize, b: usize) {
    let (x, y) = (v[a], v[b]);
    for k in 0..MEDIAN_LANES {
        v[a][k] = if y[k] < x[k] { y[k] } else { x[k] };
        v[b][k] = if y[k] < x[k] { x[k] } else { y[k] };
    }
}

/// The network sorting 5 values (9 comparators).
const SORT5: [(usize, usize); 9] = [
    (0, 1),
    (3, 4),
    (2, 4),
    (2, 3),
    (0, 3),
    (0, 2),
    (1, 4),
    (1, 3),
    (1, 2),
];

/// Defines [`MEDIAN25`] and [`median25`] from one list of comparators.
macro_rules! median25_network {
    ($(($a:literal, $b:literal)),* $(,)?) => {
        /// Comparators selecting the median (wire 12) of 25 values whose 5 columns are sorted:
        /// wire `5 r + c` holds the `r`-th smallest value of column `c`. Generated (the test
        /// `median_network_is_the_generated_one` rebuilds it) from Batcher's odd–even merge
        /// sort of 32 wires restricted to 25 (the 7 others are +∞ pads: their comparators are
        /// no-ops), keeping the comparators that reach wire 12, dropping those that never swap
        /// on column-sorted input, then dropping one at a time (last first) each comparator
        /// without which wire 12 is still the median of every column-sorted 0–1 input (the
        /// 0–1 principle holds for selection under a constraint kept by monotone maps).
        #[cfg_attr(not(test), allow(dead_code))] // Read by the tests.
        const MEDIAN25: &[(usize, usize)] = &[$(($a, $b)),*];

        /// Applies [`MEDIAN25`] to 25 wires.
        #[inline(always)]
        fn median25(v: &mut [Lanes; 25]) {
            $(cmp_swap(v, $a, $b);)*
        }
    };
}

median25_network!(
    (0, 1),
    (2, 3),
    (4, 5),
    (6, 7),
    (8, 9),
    (10, 11),
    (12, 13),
    (14, 15),
    (16, 17),
    (18, 19),
    (20, 21),
    (22, 23),
    (0, 2),
    (1, 3),
    (4, 6),
    (5, 7),
    (8, 10),
    (9, 11),
    (12, 14),
    (13, 15),
    (16, 18),
    (17, 19),
    (20, 22),
    (21, 23),
    (1, 2),
    (5, 6),
    (9, 10),
    (13, 14),
    (17, 18),
    (21, 22),
    (2, 6),
    (3, 7),
    (9, 13),
    (10, 14),
    (11, 15),
    (16, 20),
    (17, 21),
    (2, 4),
    (3, 5),
    (10, 12),
    (11, 13),
    (18, 20),
    (19, 21),
    (3, 4),
    (5, 6),
    (9, 10),
    (11, 12),
    (13, 14),
    (17, 18),
    (4, 12),
    (5, 13),
    (6, 14),
    (4, 8),
    (5, 9),
    (6, 10),
    (7, 11),
    (20, 24),
    (6, 8),
    (7, 9),
    (10, 12),
    (11, 13),
    (18, 20),
    (7, 8),
    (9, 10),
    (11, 12),
    (17, 18),
    (19, 20),
    (8, 16),
    (9, 17),
    (10, 18),
    (11, 19),
    (12, 16),
    (13, 17),
    (10, 12),
    (11, 13),
    (11, 12),
);

/// The 5×5 medians of [`masked_median`] whose windows hold 25 valid non-zero values, written
/// to `out` and flagged in `done`: per row, the 5 values of every column are sorted once
/// ([`SORT5`], shared by the 5 windows holding the column), then [`MEDIAN25`] runs on
/// [`MEDIAN_LANES`] adjacent windows at once. Rows `rows` only (`out` and `done` hold those
/// rows).
fn median25_rows(
    z: &[f32],
    (w, h): (usize, usize),
    rows: std::ops::Range<usize>,
    out: &mut [f32],
    done: &mut [bool],
) {
    const L: usize = MEDIAN_LANES;
    if w < L + 4 || h < 5 {
        return;
    }
    let o = rows.start * w;
    let ok = |v: f32| !v.is_nan() && v != 0.0;
    // Sorted columns of the current rows, and which columns hold 5 valid values.
    let mut cols = vec![0f32; 5 * w];
    let mut col_ok = vec![false; w];
    for y in rows.start.max(2)..rows.end.min(h - 2) {
        let rows: [&[f32]; 5] = std::array::from_fn(|k| &z[(y + k - 2) * w..(y + k - 1) * w]);
        let mut x = 0;
        while x < w {
            // The last chunk is moved left to end at w − 1.
            let g = x.min(w - L);
            let mut c: [Lanes; 5] =
                std::array::from_fn(|k| rows[k][g..g + L].try_into().expect("L lanes"));
            for (k, b) in col_ok[g..g + L].iter_mut().enumerate() {
                *b = c.iter().all(|l| ok(l[k]));
            }
            for &(a, b) in &SORT5 {
                cmp_swap(&mut c, a, b);
            }
            for (k, l) in c.iter().enumerate() {
                cols[k * w + g..k * w + g + L].copy_from_slice(l);
            }
            x += L;
        }
        let mut x0 = 2;
        while x0 < w - 2 {
            // The last group is moved left to end at w − 3 (some lanes are done twice).
            let g = x0.min(w - 2 - L);
            let lane_ok: [bool; L] =
                std::array::from_fn(|k| col_ok[g + k - 2..=g + k + 2].iter().all(|&b| b));
            if lane_ok.iter().any(|&b| b) {
                let mut v: [Lanes; 25] = std::array::from_fn(|i| {
                    let (r, c) = (i / 5, i % 5);
                    let s = r * w + g + c - 2;
                    cols[s..s + L].try_into().expect("L lanes")
                });
                median25(&mut v);
                for k in (0..L).filter(|&k| lane_ok[k]) {
                    out[y * w + g + k - o] = v[12][k];
                    done[y * w + g + k - o] = true;
                }
            }
            x0 += L;
        }
    }
}

/// The 5×5 medians of [`masked_median`] left by [`median25_rows`] (windows with holes or
/// across the border) whose windows hold no zero, written to `out` and flagged in `done`:
/// the `n` valid values of a window are padded with `12 − (n − 1) / 2` copies of −∞ and
/// +∞ for the rest, so that element 12 of the 25 is element `(n − 1) / 2` of the valid ones;
/// [`MEDIAN_LANES`] windows at once, each column sorted with [`SORT5`], then [`MEDIAN25`].
/// Rows `rows` only (`out` and `done` hold those rows).
fn median25_holes(
    z: &[f32],
    (w, h): (usize, usize),
    rows: std::ops::Range<usize>,
    out: &mut [f32],
    done: &mut [bool],
) {
    const L: usize = MEDIAN_LANES;
    let o = rows.start * w;
    let mut v = [[0f32; L]; 25];
    let mut batch = [0usize; L];
    let mut n_batch = 0;
    let flush = |v: &mut [Lanes; 25], batch: &[usize], out: &mut [f32], done: &mut [bool]| {
        for c in 0..5 {
            for &(a, b) in &SORT5 {
                cmp_swap(v, 5 * a + c, 5 * b + c);
            }
        }
        median25(v);
        for (k, &i) in batch.iter().enumerate() {
            out[i - o] = v[12][k];
            done[i - o] = true;
        }
    };
    for i in rows.start * w..rows.end * w {
        if done[i - o] || z[i].is_nan() {
            continue;
        }
        let (x, y) = (i % w, i / w);
        let mut win = [f32::NAN; 25];
        if (2..h.saturating_sub(2)).contains(&y) && (2..w.saturating_sub(2)).contains(&x) {
            for (r, row) in win.chunks_exact_mut(5).enumerate() {
                let s = (y + r - 2) * w + x - 2;
                row.copy_from_slice(&z[s..s + 5]);
            }
        } else {
            for (r, yy) in (y as isize - 2..=y as isize + 2).enumerate() {
                for (c, xx) in (x as isize - 2..=x as isize + 2).enumerate() {
                    if (0..h as isize).contains(&yy) && (0..w as isize).contains(&xx) {
                        win[5 * r + c] = z[yy as usize * w + xx as usize];
                    }
                }
            }
        }
        // −0 and +0 are equal for `<`, not for `total_cmp`: left to the sort.
        if win.contains(&0.0) {
            continue;
        }
        let n = win.iter().filter(|q| !q.is_nan()).count();
        let low = 12 - (n - 1) / 2;
        let mut missing = 0;
        for (s, &q) in win.iter().enumerate() {
            let hole = q.is_nan();
            v[s][n_batch] = if !hole {
                q
            } else if missing < low {
                f32::NEG_INFINITY
            } else {
                f32::INFINITY
            };
            missing += usize::from(hole);
        }
        batch[n_batch] = i;
        n_batch += 1;
        if n_batch == L {
            flush(&mut v, &batch, out, done);
            n_batch = 0;
        }
    }
    if n_batch > 0 {
        flush(&mut v, &batch[..n_batch], out, done);
    }
}

/// Per real pixel, whether it is in the frame's workspace (row-major; all `true` without one).
fn workspace_flags(frame: &RgbdFrame) -> std::borrow::Cow<'_, [bool]> {
    let (w, h) = (frame.width(), frame.height());
    match frame.workspace() {
        Some(Workspace::Mask(m)) => std::borrow::Cow::Borrowed(m.data()),
        _ => std::borrow::Cow::Owned(
            (0..h)
                .flat_map(|v| (0..w).map(move |u| (u, v)))
                .map(|(u, v)| frame.in_workspace(u, v))
                .collect(),
        ),
    }
}

/// `⌈x⌉` for `0 ≤ x < 2³²` without a libm call (the default x86-64 target has no `roundsd`).
#[inline]
fn ceil_u(x: f64) -> usize {
    let t = x as u32;
    t as usize + usize::from(f64::from(t) < x)
}

/// The z-buffer pass of [`TopDownView::render`]: the real frame's data, the view's buffers
/// and the fragments drawn.
struct Raster<'a> {
    /// View width and height, pixels.
    size: (usize, usize),
    /// Real camera-z per real pixel (the depth-discontinuity test).
    depth: &'a [f32],
    /// Real colour, RGB row-major.
    rgb: &'a [u8],
    /// Real workspace flag per pixel.
    ws: &'a [bool],
    /// Per real pixel, its point's virtual pixel coordinates and camera-z (NaN when not drawn).
    vx: &'a [f32],
    /// See `vx`.
    vy: &'a [f32],
    /// See `vx`.
    vz: &'a [f32],
    /// [`TopDownParams::max_jump_m`], [`TopDownParams::max_jump_rel`].
    jump: (f64, f64),
    zbuf: Vec<f32>,
    col: Vec<[u8; 3]>,
    inws: Vec<bool>,
    /// Every covered pixel of every triangle (view pixel index, camera-z), in drawing order.
    frags: Vec<(u32, f32)>,
}

/// What a [`Raster`] drew: z-buffer, colour, workspace flag per view pixel, and its fragments
/// in drawing order.
type Drawn = (Vec<f32>, Vec<[u8; 3]>, Vec<bool>, Vec<(u32, f32)>);

/// [`Drawn`] of several blocks merged: the fragments kept per block, in block order.
type Merged = (Vec<f32>, Vec<[u8; 3]>, Vec<bool>, Vec<Vec<(u32, f32)>>);

/// Splits the real row pairs `0..h − 1` (pair `v`: rows `v`, `v + 1`) into at most `n`
/// consecutive blocks holding about as many drawn vertices (`vx` not NaN) each.
fn row_pair_blocks(vx: &[f32], w: usize, h: usize, n: usize) -> Vec<std::ops::Range<usize>> {
    let pairs = h.saturating_sub(1);
    if n <= 1 || pairs < 2 * n {
        return std::iter::once(0..pairs).collect();
    }
    let counts: Vec<usize> = (0..pairs)
        .map(|v| {
            vx[v * w..(v + 1) * w]
                .iter()
                .filter(|x| !x.is_nan())
                .count()
        })
        .collect();
    let total: usize = counts.iter().sum();
    let mut blocks = Vec::with_capacity(n);
    let (mut start, mut acc) = (0, 0);
    for (v, &c) in counts.iter().enumerate() {
        acc += c;
        if blocks.len() + 1 < n && acc * n >= total * (blocks.len() + 1) {
            blocks.push(start..v + 1);
            start = v + 1;
        }
    }
    blocks.push(start..pairs);
    blocks.retain(|b| !b.is_empty());
    blocks
}

/// `f` on every block, in order (side by side with the `parallel` feature).
fn map_blocks<T: Send>(
    blocks: Vec<std::ops::Range<usize>>,
    f: impl Fn(std::ops::Range<usize>) -> T + Sync + Send,
) -> Vec<T> {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        if blocks.len() > 1 {
            return blocks.into_par_iter().map(f).collect();
        }
    }
    blocks.into_iter().map(f).collect()
}

/// The blocks' drawings as one drawing of all their triangles in block order: a later block's
/// nearest surface replaces an earlier one's only when strictly nearer (a tie keeps the first
/// drawn, as [`Raster::draw`] does); the fragments stay per block, in order.
fn merge_drawn(parts: Vec<Drawn>) -> Merged {
    let mut parts = parts.into_iter();
    let (mut zbuf, mut col, mut inws, first) = parts.next().expect("at least one block");
    let mut frags = vec![first];
    for (z, c, ws, f) in parts {
        for i in 0..zbuf.len() {
            let (zi, zb) = (z[i], zbuf[i]);
            if !zi.is_nan() && (zb.is_nan() || zi < zb) {
                zbuf[i] = zi;
                col[i] = c[i];
                inws[i] = ws[i];
            }
        }
        frags.push(f);
    }
    (zbuf, col, inws, frags)
}

impl Raster<'_> {
    /// Draws the triangles of the real row pairs `rows` (of a `w`-wide frame): per pair of
    /// rows, which triangles hold a pixel centre in their box (a loop the compiler vectorises),
    /// their list, then those triangles.
    fn row_pairs(&mut self, rows: std::ops::Range<usize>, w: usize) {
        if w < 2 {
            return;
        }
        let mut keep = vec![0u8; 2 * w];
        let mut list = vec![0u32; 2 * w];
        let (last_x, last_y) = ((self.size.0 - 1) as f32, (self.size.1 - 1) as f32);
        let (vx, vy) = (self.vx, self.vy);
        for v in rows {
            let (xt, xb) = (&vx[v * w..(v + 1) * w], &vx[(v + 1) * w..(v + 2) * w]);
            let (yt, yb) = (&vy[v * w..(v + 1) * w], &vy[(v + 1) * w..(v + 2) * w]);
            for (u, k) in keep[..2 * (w - 1)].chunks_exact_mut(2).enumerate() {
                k[0] = u8::from(
                    has_centre(xt[u], xt[u + 1], xb[u], last_x)
                        & has_centre(yt[u], yt[u + 1], yb[u], last_y),
                );
                k[1] = u8::from(
                    has_centre(xt[u + 1], xb[u + 1], xb[u], last_x)
                        & has_centre(yt[u + 1], yb[u + 1], yb[u], last_y),
                );
            }
            let mut n = 0;
            for (j, &k) in keep[..2 * (w - 1)].iter().enumerate() {
                list[n] = j as u32;
                n += usize::from(k);
            }
            for &j in &list[..n] {
                // Triangle (u, u + 1, u + w) of the block at u for even j, else
                // (u + 1, u + w + 1, u + w).
                let (i, odd) = (v * w + j as usize / 2, j as usize % 2);
                self.triangle([i + odd, i + 1 + odd * w, i + w]);
            }
        }
    }

    /// The buffers drawn.
    fn into_drawn(self) -> Drawn {
        (self.zbuf, self.col, self.inws, self.frags)
    }

    /// Rasterises the triangle of real pixels `t` (its vertices from `vx`, `vy`, `vz`; not
    /// drawn when one is NaN) into the z-buffer (nearest wins) with its vertex colours and
    /// workspace flag (all three vertices in the workspace), recording its fragments. A pixel
    /// centre is covered when its barycentric coordinates are all ≥ [`EPS`]; a triangle
    /// spanning a depth discontinuity is skipped. The coordinates are computed in `f64` from
    /// the `f32` vertices: against `f64` vertices, a centre within float rounding of an edge
    /// may flip between covered and not.
    #[inline(always)]
    fn triangle(&mut self, t: [usize; 3]) {
        let a = [self.vx[t[0]], self.vy[t[0]], self.vz[t[0]]];
        let b = [self.vx[t[1]], self.vy[t[1]], self.vz[t[1]]];
        let c = [self.vx[t[2]], self.vy[t[2]], self.vz[t[2]]];
        if a[0].is_nan() | b[0].is_nan() | c[0].is_nan() {
            return;
        }
        // The box of pixel centres; most triangles are smaller than a pixel and hold none.
        let (w, h) = self.size;
        let Some((lo_x, hi_x)) = centre_range(a[0], b[0], c[0], w) else {
            return;
        };
        let Some((lo_y, hi_y)) = centre_range(a[1], b[1], c[1], h) else {
            return;
        };
        let [z0, z1, z2] = t.map(|i| f64::from(self.depth[i]));
        let (lo, hi) = (min3(z0, z1, z2), max3(z0, z1, z2));
        if hi - lo > self.jump.0 + self.jump.1 * lo {
            return;
        }
        let (x0, y0, x1, y1, x2, y2) = (
            f64::from(a[0]),
            f64::from(a[1]),
            f64::from(b[0]),
            f64::from(b[1]),
            f64::from(c[0]),
            f64::from(c[1]),
        );
        let area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0);
        if area.abs() < 1e-12 {
            return;
        }
        // Barycentric coordinates at the first pixel centre of the box and their steps along
        // x and y (affine in the pixel position; w2 = 1 − w0 − w1).
        let inv = 1.0 / area;
        let (px, py) = (lo_x as f64, lo_y as f64);
        let b0 = ((x1 - px) * (y2 - py) - (x2 - px) * (y1 - py)) * inv;
        let b1 = ((x2 - px) * (y0 - py) - (x0 - px) * (y2 - py)) * inv;
        let (dx0, dy0) = ((y1 - y2) * inv, (x2 - x1) * inv);
        let (dx1, dy1) = ((y2 - y0) * inv, (x0 - x2) * inv);
        let tri = Tri {
            t,
            z: [f64::from(a[2]), f64::from(b[2]), f64::from(c[2])],
            ws: self.ws[t[0]] & self.ws[t[1]] & self.ws[t[2]],
        };
        let (n_x, n_y) = (hi_x - lo_x, hi_y - lo_y);
        if n_x <= 1 && n_y <= 1 {
            // Up to 2×2 centres (most triangles): the coverage of all four without branches,
            // then the covered ones.
            let mut ws = [[0f64; 2]; 4];
            let mut mask = 0u32;
            for (k, wk) in ws.iter_mut().enumerate() {
                let (fx, fy) = ((k & 1) as f64, (k >> 1) as f64);
                let r0 = b0 + fy * dy0;
                let r1 = b1 + fy * dy1;
                let (w0, w1) = (r0 + fx * dx0, r1 + fx * dx1);
                let w2 = 1.0 - w0 - w1;
                let inside = (k & 1 <= n_x) & (k >> 1 <= n_y);
                let out = (w0 < EPS) | (w1 < EPS) | (w2 < EPS);
                *wk = [w0, w1];
                mask |= u32::from(inside & !out) << k;
            }
            while mask != 0 {
                let k = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let i = (lo_y + (k >> 1)) * w + lo_x + (k & 1);
                self.draw(&tri, i, ws[k][0], ws[k][1]);
            }
            return;
        }
        // Larger boxes (often slivers: surfaces seen at a grazing angle) test, per row or per
        // column (the fewer), only the span where all three coordinates are ≥ EPS (widened by
        // 1e-6 px for rounding: the test in `sample` decides).
        let dx = [dx0, dx1, -(dx0 + dx1)];
        let dy = [dy0, dy1, -(dy0 + dy1)];
        let at = |fx: usize, fy: usize| {
            let (fx, fy) = (fx as f64, fy as f64);
            ((b0 + fy * dy0) + fx * dx0, (b1 + fy * dy1) + fx * dx1)
        };
        if n_x >= n_y && !dx.contains(&0.0) {
            let inv = dx.map(|d| 1.0 / d);
            for fy in 0..=n_y {
                let (r0, r1) = at(0, fy);
                if let Some((a, b)) = span([r0, r1, 1.0 - r0 - r1], dx, inv, n_x) {
                    for fx in a..=b {
                        let (w0, w1) = at(fx, fy);
                        self.sample(&tri, (lo_y + fy) * w + lo_x + fx, w0, w1);
                    }
                }
            }
        } else if n_y > n_x && !dy.contains(&0.0) {
            let inv = dy.map(|d| 1.0 / d);
            for fx in 0..=n_x {
                let (r0, r1) = at(fx, 0);
                if let Some((a, b)) = span([r0, r1, 1.0 - r0 - r1], dy, inv, n_y) {
                    for fy in a..=b {
                        let (w0, w1) = at(fx, fy);
                        self.sample(&tri, (lo_y + fy) * w + lo_x + fx, w0, w1);
                    }
                }
            }
        } else {
            // An edge exactly parallel to the scan direction: every centre of the box.
            for fy in 0..=n_y {
                for fx in 0..=n_x {
                    let (w0, w1) = at(fx, fy);
                    self.sample(&tri, (lo_y + fy) * w + lo_x + fx, w0, w1);
                }
            }
        }
    }

    /// Draws view pixel `i` of `tri` when its barycentric coordinates `(w0, w1, 1 − w0 − w1)`
    /// are all ≥ [`EPS`].
    #[inline(always)]
    fn sample(&mut self, tri: &Tri, i: usize, w0: f64, w1: f64) {
        let w2 = 1.0 - w0 - w1;
        if (w0 < EPS) | (w1 < EPS) | (w2 < EPS) {
            return;
        }
        self.draw(tri, i, w0, w1);
    }

    /// Draws view pixel `i` of `tri`, covered with barycentric coordinates
    /// `(w0, w1, 1 − w0 − w1)`.
    #[inline(always)]
    fn draw(&mut self, tri: &Tri, i: usize, w0: f64, w1: f64) {
        let w2 = 1.0 - w0 - w1;
        let z = w0 * tri.z[0] + w1 * tri.z[1] + w2 * tri.z[2];
        self.frags.push((i as u32, z as f32));
        let zb = self.zbuf[i];
        if zb.is_nan() || (z as f32) < zb {
            self.zbuf[i] = z as f32;
            let [i0, i1, i2] = tri.t.map(|j| 3 * j);
            let rgb = &self.rgb;
            let mix = |ch: usize| {
                round_u8(
                    w0 * f64::from(rgb[i0 + ch])
                        + w1 * f64::from(rgb[i1 + ch])
                        + w2 * f64::from(rgb[i2 + ch]),
                )
            };
            self.col[i] = [mix(0), mix(1), mix(2)];
            self.inws[i] = tri.ws;
        }
    }
}

/// Lower bound of the barycentric coordinates of a covered pixel centre (a centre on an edge
/// shared by two triangles is drawn by both).
const EPS: f64 = -1e-9;

/// What [`Raster::draw`] needs of a triangle: its real pixels, vertex camera-z, workspace.
struct Tri {
    t: [usize; 3],
    z: [f64; 3],
    ws: bool,
}

/// The pixel centres `lo..=hi` (`0..n`) between the smallest and the largest of three
/// coordinates, `None` when there are none.
#[inline(always)]
fn centre_range(a: f32, b: f32, c: f32, n: usize) -> Option<(usize, usize)> {
    let (lo, hi) = (min3(a, b, c), max3(a, b, c));
    let last = (n - 1) as f32;
    if !(hi >= 0.0 && lo <= last) {
        return None;
    }
    let (lo, hi) = (ceil_u(f64::from(lo.max(0.0))), hi.min(last) as usize);
    (lo <= hi).then_some((lo, hi))
}

/// Whether some pixel centre `0..=last` lies between the smallest and the largest of three
/// coordinates (false when one is NaN); branch-free, for vectorising. The same as
/// [`centre_range`] being `Some`.
#[inline(always)]
fn has_centre(a: f32, b: f32, c: f32, last: f32) -> bool {
    let lo = min3(a, b, c);
    let lo = if lo < 0.0 { 0.0 } else { lo };
    let hi = max3(a, b, c);
    let hi = if last < hi { last } else { hi };
    // ⌊hi⌋ for 0 ≤ hi < 2²³: rounded to an integer by the addition, then one less if above.
    const M: f32 = 8_388_608.0;
    let r = (hi + M) - M;
    let fl = if r > hi { r - 1.0 } else { r };
    !a.is_nan() & !b.is_nan() & !c.is_nan() & (lo <= hi) & (fl >= lo)
}

/// The steps `a..=b` (of `0..=n`) along a line where the three barycentric coordinates
/// `r_k + t · d_k` (`d_k ≠ 0`, `inv_k = 1 / d_k`) can all be ≥ [`EPS`], widened by 1e-6;
/// `None` when there are none.
#[inline(always)]
fn span(r: [f64; 3], d: [f64; 3], inv: [f64; 3], n: usize) -> Option<(usize, usize)> {
    let (mut lo, mut hi) = (0.0f64, n as f64);
    for k in 0..3 {
        // r_k + t · d_k ≥ EPS bounds t from below when d_k > 0, else from above.
        let bound = (EPS - r[k]) * inv[k];
        let (l, u) = if d[k] > 0.0 {
            (bound, f64::INFINITY)
        } else {
            (f64::NEG_INFINITY, bound)
        };
        lo = if l > lo { l } else { lo };
        hi = if u < hi { u } else { hi };
    }
    // (Never NaN: a NaN bound, 0 · ∞, leaves lo and hi as they were.)
    let (lo, hi) = (lo - 1e-6, hi + 1e-6);
    if lo > hi {
        return None;
    }
    Some((ceil_u(lo.max(0.0)), hi.min(n as f64) as usize))
}

/// The smallest of three values (no NaN handling).
#[inline(always)]
fn min3<T: PartialOrd>(a: T, b: T, c: T) -> T {
    let m = if b < a { b } else { a };
    if c < m { c } else { m }
}

/// The largest of three values (no NaN handling).
#[inline(always)]
fn max3<T: PartialOrd>(a: T, b: T, c: T) -> T {
    let m = if a < b { b } else { a };
    if m < c { c } else { m }
}

/// `x.round().clamp(0.0, 255.0) as u8` without a libm call.
#[inline]
fn round_u8(x: f64) -> u8 {
    let x = if x > 0.0 { x } else { 0.0 };
    let x = if x < 255.0 { x } else { 255.0 };
    let t = x as u32;
    let r = t + u32::from(x - f64::from(t) >= 0.5);
    r.min(255) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera 0.8 m from a table tilted `tilt` degrees about the camera x axis, with a
    /// 6 × 6 × 4 cm box on it at the table point hit by the optical axis.
    fn tilted_scene(tilt_deg: f64) -> (RgbdFrame, Plane) {
        let (w, h) = (160u32, 120u32);
        let k = CameraIntrinsics::new(150.0, 150.0, 79.5, 59.5, w, h).unwrap();
        let t = tilt_deg.to_radians();
        // Normal toward the camera; the optical axis meets the table at z = 0.8.
        let n = Vector3::new(0.0, t.sin(), -t.cos());
        let hit = Point3::new(0.0, 0.0, 0.8);
        let offset = n.dot(&hit.coords);
        // In-plane axes of the table.
        let ax = Vector3::x();
        let ay = n.cross(&ax);
        let mut depth = vec![f32::NAN; (w * h) as usize];
        let mut rgb = RgbImage::new(w, h);
        for v in 0..h {
            for u in 0..w {
                let ray = Vector3::new(
                    (f64::from(u) - k.cx) / k.fx,
                    (f64::from(v) - k.cy) / k.fy,
                    1.0,
                );
                // Table.
                let mut best = offset / n.dot(&ray);
                let mut colour = [90u8, 90, 90];
                // Box top (plane n·p = offset + 0.04 within the square) — the sides are
                // ignored; enough for the tests.
                let tt = (offset + 0.04) / n.dot(&ray);
                let q = ray * tt - hit.coords;
                if q.dot(&ax).abs() < 0.03 && q.dot(&ay).abs() < 0.03 && tt < best {
                    best = tt;
                    colour = [200, 40, 40];
                }
                if best > 0.0 {
                    depth[(v * w + u) as usize] = best as f32;
                    rgb.put_pixel(u, v, image::Rgb(colour));
                }
            }
        }
        let frame = RgbdFrame::new(rgb, DepthImage::from_metres(w, h, depth).unwrap(), k).unwrap();
        let plane = Plane {
            normal: n,
            offset,
            inlier_fraction: 1.0,
        };
        (frame, plane)
    }

    #[test]
    fn the_view_is_the_same_in_any_number_of_row_blocks() {
        // Depth noise and holes, so that triangles overlap and tie across block borders.
        let (frame, plane) = tilted_scene(55.0);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let depth: Vec<f32> = frame
            .depth()
            .data()
            .iter()
            .map(|&z| match rng.gen_range(0..40) {
                0 => f32::NAN,
                1 => z - 0.02,
                _ => z + 0.002 * (rng.r#gen::<f32>() - 0.5),
            })
            .collect();
        let (w, h) = (frame.width(), frame.height());
        let noisy = RgbdFrame::new(
            frame.rgb().clone(),
            DepthImage::from_metres(w, h, depth).unwrap(),
            *frame.intrinsics(),
        )
        .unwrap();
        let p = TopDownParams::default();
        let one = TopDownView::render_in_blocks(&noisy, &plane, &p, 1).unwrap();
        let bits = |v: &TopDownView| -> Vec<u32> {
            v.frame()
                .depth()
                .data()
                .iter()
                .map(|z| z.to_bits())
                .collect()
        };
        for blocks in [2, 3, 8] {
            let many = TopDownView::render_in_blocks(&noisy, &plane, &p, blocks).unwrap();
            assert_eq!(bits(&one), bits(&many), "{blocks} blocks");
            assert_eq!(one.frame().rgb(), many.frame().rgb(), "{blocks} blocks");
            assert_eq!(one.frame().workspace(), many.frame().workspace());
            assert_eq!(one.frame().intrinsics(), many.frame().intrinsics());
        }
        // The blocks cover every row pair once, in order, and share the drawn vertices.
        let vx: Vec<f32> = (0..(w * h) as usize)
            .map(|i| if i % 7 == 0 { f32::NAN } else { 1.0 })
            .collect();
        for n in [1, 2, 3, 5] {
            let b = row_pair_blocks(&vx, w as usize, h as usize, n);
            assert!(b.len() <= n && !b.is_empty());
            assert_eq!(b[0].start, 0);
            assert_eq!(b.last().unwrap().end, h as usize - 1);
            assert!(b.windows(2).all(|p| p[0].end == p[1].start));
        }
    }

    #[test]
    fn merged_blocks_are_the_drawing_in_one_go() {
        // Overlapping triangles with few distinct depths (ties) and distinct vertex colours,
        // drawn in one raster and in consecutive groups merged.
        let (vw, vh) = (20usize, 16usize);
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let n = 60;
        let pts: Vec<[f32; 3]> = (0..3 * n)
            .map(|_| {
                [
                    rng.gen_range(-2.0..22.0f32),
                    rng.gen_range(-2.0..18.0f32),
                    3.0 + 0.001 * rng.gen_range(0..3) as f32,
                ]
            })
            .collect();
        let depth = vec![1.0f32; 3 * n];
        let rgb: Vec<u8> = (0..9 * n).map(|_| rng.r#gen()).collect();
        let ws: Vec<bool> = (0..3 * n).map(|_| rng.gen_bool(0.7)).collect();
        let (vx, vy, vz): (Vec<f32>, Vec<f32>, Vec<f32>) = (
            pts.iter().map(|p| p[0]).collect(),
            pts.iter().map(|p| p[1]).collect(),
            pts.iter().map(|p| p[2]).collect(),
        );
        let draw = |tris: std::ops::Range<usize>| {
            let mut r = Raster {
                size: (vw, vh),
                depth: &depth,
                rgb: &rgb,
                ws: &ws,
                vx: &vx,
                vy: &vy,
                vz: &vz,
                jump: (0.01, 0.02),
                zbuf: vec![f32::NAN; vw * vh],
                col: vec![[0; 3]; vw * vh],
                inws: vec![false; vw * vh],
                frags: Vec::new(),
            };
            for t in tris {
                r.triangle([3 * t, 3 * t + 1, 3 * t + 2]);
            }
            r.into_drawn()
        };
        let (z1, c1, w1, f1) = draw(0..n);
        assert!(f1.len() > 300, "{}", f1.len());
        for cuts in [vec![0, 30, n], vec![0, 10, 25, 50, n], vec![0, 1, n - 1, n]] {
            let parts = cuts.windows(2).map(|c| draw(c[0]..c[1])).collect();
            let (z, c, w, f) = merge_drawn(parts);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&z), bits(&z1), "{cuts:?}");
            assert_eq!(c, c1, "{cuts:?}");
            assert_eq!(w, w1, "{cuts:?}");
            assert_eq!(f.concat(), f1, "{cuts:?}");
        }
    }

    #[test]
    fn the_view_looks_along_the_normal_and_keeps_heights() {
        let (frame, plane) = tilted_scene(50.0);
        let view = TopDownView::render(&frame, &plane, &TopDownParams::default()).unwrap();
        let a = view.approach_camera();
        assert!((a + plane.normal).norm() < 1e-9, "{a:?}");
        let vf = view.frame();
        let sup = vf.support().unwrap();
        // The box top is 4 cm above the support in the view, wherever it is drawn.
        let d = vf.depth().data();
        let (mut top, mut table) = (0usize, 0usize);
        for (i, &z) in d.iter().enumerate() {
            if z.is_nan() {
                continue;
            }
            let ht = sup.depth()[i] - z;
            if (ht - 0.04).abs() < 2e-3 {
                top += 1;
                assert_eq!(vf.rgb().as_raw()[3 * i], 200);
            } else {
                assert!(ht.abs() < 2e-3, "height {ht}");
                table += 1;
            }
        }
        assert!(top > 50 && table > 1000, "top {top} table {table}");
        // The box top is square in the view (it is foreshortened in the real image).
        let (mut u0, mut u1, mut v0, mut v1) = (u32::MAX, 0, u32::MAX, 0);
        for (i, &z) in d.iter().enumerate() {
            if !z.is_nan() && sup.depth()[i] - z > 0.03 {
                let (u, v) = (i as u32 % vf.width(), i as u32 / vf.width());
                (u0, u1, v0, v1) = (u0.min(u), u1.max(u), v0.min(v), v1.max(v));
            }
        }
        let (bw, bh) = (f64::from(u1 - u0 + 1), f64::from(v1 - v0 + 1));
        // The real image's box top, for comparison (foreshortened along v by the tilt).
        let rgb = frame.rgb();
        let (mut r0, mut r1, mut s0, mut s1) = (u32::MAX, 0, u32::MAX, 0);
        for (u, v, p) in rgb.enumerate_pixels() {
            if p.0[0] == 200 {
                (r0, r1, s0, s1) = (r0.min(u), r1.max(u), s0.min(v), s1.max(v));
            }
        }
        let real_aspect = f64::from(s1 - s0 + 1) / f64::from(r1 - r0 + 1);
        // One pixel of discretisation at the silhouette edge (dropped triangles) on ≈ 10 px.
        assert!((bh / bw - 1.0).abs() < 0.25, "{bw} x {bh}");
        assert!(
            real_aspect < 0.75 && bh / bw > real_aspect + 0.05,
            "{real_aspect}"
        );
    }

    #[test]
    fn occluded_table_is_missing_not_free() {
        let (frame, plane) = tilted_scene(55.0);
        let view = TopDownView::render(&frame, &plane, &TopDownParams::default()).unwrap();
        let vf = view.frame();
        // Behind the box (seen from the camera) the table is hidden: there must be missing
        // depth in the view next to the box top, inside the bounds of the drawn table.
        let d = vf.depth().data();
        let missing_inside = (0..d.len())
            .filter(|&i| {
                let (u, v) = (i as u32 % vf.width(), i as u32 / vf.width());
                d[i].is_nan() && u > 5 && v > 5 && u + 5 < vf.width() && v + 5 < vf.height()
            })
            .count();
        assert!(missing_inside > 20, "{missing_inside}");
        assert!(view.info().valid_fraction < 1.0);
        // The view's border lands around the real image's table.
        let outline = view.outline_in(frame.intrinsics());
        assert_eq!(outline.len(), 32);
        assert!(outline.iter().all(|p| p.is_finite()));
    }

    #[test]
    fn grasps_map_back_onto_the_real_point_and_axis() {
        let (frame, plane) = tilted_scene(60.0);
        let view = TopDownView::render(&frame, &plane, &TopDownParams::default()).unwrap();
        let vf = view.frame();
        // The box top centre in the view.
        let sup = vf.support().unwrap();
        let d = vf.depth().data();
        let (mut su, mut sv, mut n) = (0.0, 0.0, 0.0);
        for (i, &z) in d.iter().enumerate() {
            if !z.is_nan() && sup.depth()[i] - z > 0.03 {
                su += f64::from(i as u32 % vf.width());
                sv += f64::from(i as u32 / vf.width());
                n += 1.0;
            }
        }
        let c = Pixel::new(su / n, sv / n);
        let z = f64::from(vf.depth().at(c.u.round() as u32, c.v.round() as u32));
        let cand = GraspCandidate {
            center: c,
            angle_rad: 0.3,
            opening_px: 40.0,
            opening_m: 0.08,
            width_px: 10.0,
            depth_m: z,
            gdi: 100.0,
            gdi_plus: 50.0,
            score: 150.0,
            point_camera_m: vf.intrinsics().deproject(c.u, c.v, z).unwrap(),
            cluster: 0,
            grasp_depth_m: None,
            second_object_share: None,
            fits_sides: None,
        };
        let (real, pose) = view.map_grasp(&cand, frame.intrinsics()).unwrap();
        // Back on the box top centre (4 cm above the table, on the optical axis).
        let ht = plane.signed_distance(&real.point_camera_m);
        assert!((ht - 0.04).abs() < 3e-3, "height {ht}");
        assert!(
            real.point_camera_m.x.abs() < 5e-3,
            "{:?}",
            real.point_camera_m
        );
        assert!((real.center.u - 79.5).abs() < 2.0, "{:?}", real.center);
        // The real pixel sees the grasp point.
        let zr = frame
            .depth()
            .at(real.center.u.round() as u32, real.center.v.round() as u32);
        assert!((f64::from(zr) - real.depth_m).abs() < 5e-3);
        // Approach along −normal, closing axis in the support plane.
        assert!((pose.approach_camera + plane.normal).norm() < 1e-9);
        assert!(pose.closing_axis_camera.dot(&plane.normal).abs() < 1e-9);
        assert!((pose.closing_axis_camera.norm() - 1.0).abs() < 1e-9);
        // The camera-plane direction of angle_rad projects onto the closing axis.
        let v = Vector3::new(real.angle_rad.cos(), real.angle_rad.sin(), 0.0);
        let proj = (v - plane.normal * v.dot(&plane.normal)).normalize();
        assert!(proj.dot(&pose.closing_axis_camera) > 1.0 - 1e-9, "{proj:?}");
    }

    #[test]
    fn bad_input_is_a_typed_error() {
        let (frame, plane) = tilted_scene(45.0);
        let mut p = plane;
        p.normal = Vector3::new(f64::NAN, 0.0, -1.0);
        assert!(matches!(
            TopDownView::render(&frame, &p, &TopDownParams::default()),
            Err(Error::InvalidParameter(_))
        ));
        let mut p = plane;
        p.offset = 0.5;
        assert!(TopDownView::render(&frame, &p, &TopDownParams::default()).is_err());
        let params = TopDownParams {
            max_side: 10,
            ..Default::default()
        };
        assert!(TopDownView::render(&frame, &plane, &params).is_err());
        // Everything far above the band: nothing to draw.
        let params = TopDownParams {
            min_height_m: 1.0,
            max_height_m: 2.0,
            ..Default::default()
        };
        assert!(matches!(
            TopDownView::render(&frame, &plane, &params),
            Err(Error::EmptyScene(_))
        ));
    }

    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The median filter as it was: sort the valid values of every window.
    fn masked_median_by_sorting(z: &[f32], w: usize, h: usize, r: usize) -> Vec<f32> {
        let mut out = z.to_vec();
        sorted_medians(z, (w, h), r, 0..h, &mut out, &vec![false; w * h]);
        out
    }

    #[test]
    fn the_median_networks_give_the_sorted_median() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for case in 0..60 {
            let (w, h) = (rng.gen_range(1..40usize), rng.gen_range(1..30usize));
            let holes = [0.0, 0.02, 0.2, 0.6][case % 4];
            // Few distinct values (ties), the odd zero of either sign and infinity.
            let z: Vec<f32> = (0..w * h)
                .map(|_| {
                    let t: f64 = rng.r#gen();
                    if t < holes {
                        f32::NAN
                    } else if t < holes + 0.003 {
                        [0.0, -0.0, f32::INFINITY][rng.gen_range(0..3)]
                    } else {
                        1.0 + 0.01 * rng.gen_range(0..40) as f32
                    }
                })
                .collect();
            for r in [0, 1, 2, 3] {
                let b = masked_median_by_sorting(&z, w, h, r);
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                // In one block of rows and split into blocks (the `parallel` passes).
                for blocks in [1, 2, 3, 7] {
                    let a = masked_median(&z, w, h, r, blocks);
                    assert_eq!(
                        bits(&a),
                        bits(&b),
                        "{w}x{h}, holes {holes}, r {r}, {blocks}"
                    );
                }
            }
        }
    }

    /// Bit-parallel 0–1 inputs of 25 wires whose 5 columns are sorted (wire 5 r + c: row r of
    /// column c), every combination of the number of ones per column (6⁵), and wire 12's
    /// expected value (1 when at least 13 of the 25 are 1).
    fn column_sorted_inputs() -> (Vec<Vec<u64>>, Vec<u64>) {
        let n = 6usize.pow(5);
        let words = n.div_ceil(64);
        let mut wires = vec![vec![0u64; words]; 25];
        let mut median = vec![0u64; words];
        for bit in 0..n {
            let ones: [usize; 5] = std::array::from_fn(|c| bit / 6usize.pow(c as u32) % 6);
            for (c, &o) in ones.iter().enumerate() {
                for r in 5 - o..5 {
                    wires[5 * r + c][bit / 64] |= 1 << (bit % 64);
                }
            }
            if ones.iter().sum::<usize>() >= 13 {
                median[bit / 64] |= 1 << (bit % 64);
            }
        }
        (wires, median)
    }

    fn run_01(net: &[(usize, usize)], wires: &[Vec<u64>]) -> Vec<Vec<u64>> {
        let mut v = wires.to_vec();
        for &(a, b) in net {
            for k in 0..v[a].len() {
                let (x, y) = (v[a][k], v[b][k]);
                (v[a][k], v[b][k]) = (x & y, x | y);
            }
        }
        v
    }

    /// The comparators of `net` that wire 12 depends on.
    fn cone_of_12(net: &[(usize, usize)]) -> Vec<(usize, usize)> {
        let mut need = [false; 25];
        need[12] = true;
        let mut keep = Vec::new();
        for &(a, b) in net.iter().rev() {
            if need[a] || need[b] {
                keep.push((a, b));
                (need[a], need[b]) = (true, true);
            }
        }
        keep.reverse();
        keep
    }

    /// `net` without the comparators that never swap on `wires`.
    fn swapping(net: &[(usize, usize)], wires: &[Vec<u64>]) -> Vec<(usize, usize)> {
        let mut v = wires.to_vec();
        let mut keep = Vec::new();
        for &(a, b) in net {
            if v[a].iter().zip(&v[b]).any(|(x, y)| x & !y != 0) {
                keep.push((a, b));
            }
            for k in 0..v[a].len() {
                let (x, y) = (v[a][k], v[b][k]);
                (v[a][k], v[b][k]) = (x & y, x | y);
            }
        }
        keep
    }

    #[test]
    fn median_network_is_the_generated_one() {
        // Batcher's odd–even merge sort of 32 wires (Knuth, TAOCP 5.3.4, algorithm M).
        let mut batcher = Vec::new();
        let n = 32;
        let mut p = 1;
        while p < n {
            let mut k = p;
            while k >= 1 {
                for j in (k % p..n - k).step_by(2 * k) {
                    for i in 0..k.min(n - j - k) {
                        if (i + j) / (2 * p) == (i + j + k) / (2 * p) {
                            batcher.push((i + j, i + j + k));
                        }
                    }
                }
                k /= 2;
            }
            p *= 2;
        }
        assert_eq!(batcher.len(), 191);
        let net: Vec<_> = batcher.into_iter().filter(|&(_, b)| b < 25).collect();
        let (wires, median) = column_sorted_inputs();
        let selects = |net: &[(usize, usize)]| run_01(net, &wires)[12] == median;
        let mut cur = cone_of_12(&swapping(&cone_of_12(&net), &wires));
        assert!(selects(&cur));
        'shrink: loop {
            for i in (0..cur.len()).rev() {
                let mut t = cur.clone();
                t.remove(i);
                if selects(&t) {
                    cur = cone_of_12(&swapping(&t, &wires));
                    continue 'shrink;
                }
            }
            break;
        }
        assert_eq!(cur, MEDIAN25);
        assert!(selects(MEDIAN25));
        // SORT5 sorts every 0–1 input.
        for m in 0..32u32 {
            let mut v: [u32; 5] = std::array::from_fn(|i| (m >> i) & 1);
            for &(a, b) in &SORT5 {
                if v[a] > v[b] {
                    v.swap(a, b);
                }
            }
            assert!(v.is_sorted(), "{m:05b}");
        }
    }

    #[test]
    fn colour_holes_are_filled_like_the_shared_fill() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..20 {
            let (w, h) = (rng.gen_range(1..30u32), rng.gen_range(1..20u32));
            let n = (w * h) as usize;
            let hole = rng.gen_range(0.0..1.0);
            let z: Vec<f32> = (0..n)
                .map(|_| if rng.gen_bool(hole) { f32::NAN } else { 0.7 })
                .collect();
            let raw: Vec<u8> = (0..3 * n).map(|_| rng.r#gen()).collect();
            let rgb = RgbImage::from_raw(w, h, raw.clone()).unwrap();
            let depth = DepthImage::from_metres(w, h, z.clone()).unwrap();
            let (want, _) = crate::holes::fill_colour_holes(&rgb, &depth).unwrap();
            let mut got = raw;
            fill_colour_holes(&mut got, &z, w as usize, h as usize);
            assert_eq!(got, want.into_raw());
        }
    }

    #[test]
    fn triangles_cover_the_centres_of_the_per_pixel_test() {
        // Triangles of every shape (slivers, edges parallel to an axis, boxes off the view)
        // against the test of every centre with the barycentric coordinates as they were
        // computed before (by division), up to centres within rounding of an edge.
        let (vw, vh) = (24usize, 18usize);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut covered = 0;
        for case in 0..4000 {
            let size = [0.6, 1.5, 4.0, 12.0][case % 4];
            let (cx, cy) = (rng.gen_range(-3.0..27.0f32), rng.gen_range(-3.0..21.0f32));
            let mut p: [[f32; 3]; 3] = std::array::from_fn(|_| {
                [
                    cx + size * rng.gen_range(-1.0..1.0f32),
                    cy + size * rng.gen_range(-1.0..1.0f32),
                    rng.gen_range(2.9..3.1f32),
                ]
            });
            match case % 7 {
                0 => p[1][1] = p[0][1],
                1 => p[2][0] = p[1][0],
                2 => p[2] = [p[0][0].round(), p[0][1].round() + 2.0, p[2][2]],
                _ => {}
            }
            let (depth, rgb, ws) = ([1.0f32; 3], [9u8; 9], [true; 3]);
            let mut r = Raster {
                size: (vw, vh),
                depth: &depth,
                rgb: &rgb,
                ws: &ws,
                vx: &p.map(|q| q[0]),
                vy: &p.map(|q| q[1]),
                vz: &p.map(|q| q[2]),
                jump: (0.01, 0.02),
                zbuf: vec![f32::NAN; vw * vh],
                col: vec![[0; 3]; vw * vh],
                inws: vec![false; vw * vh],
                frags: Vec::new(),
            };
            r.triangle([0, 1, 2]);
            let mut got: Vec<(u32, f32)> = r.frags.clone();
            got.sort_by_key(|f| f.0);
            let v = p.map(|q| q.map(f64::from));
            let area = (v[1][0] - v[0][0]) * (v[2][1] - v[0][1])
                - (v[2][0] - v[0][0]) * (v[1][1] - v[0][1]);
            let mut want = Vec::new();
            let mut near_edge = Vec::new();
            if area.abs() >= 1e-12 {
                for y in 0..vh {
                    for x in 0..vw {
                        let (px, py) = (x as f64, y as f64);
                        let w0 = ((v[1][0] - px) * (v[2][1] - py)
                            - (v[2][0] - px) * (v[1][1] - py))
                            / area;
                        let w1 = ((v[2][0] - px) * (v[0][1] - py)
                            - (v[0][0] - px) * (v[2][1] - py))
                            / area;
                        let w2 = 1.0 - w0 - w1;
                        let m = w0.min(w1).min(w2);
                        if (m - EPS).abs() < 1e-12 {
                            near_edge.push((y * vw + x) as u32);
                        }
                        if m >= EPS {
                            let z = w0 * v[0][2] + w1 * v[1][2] + w2 * v[2][2];
                            want.push(((y * vw + x) as u32, z as f32));
                        }
                    }
                }
            }
            covered += want.len();
            let strip = |f: &[(u32, f32)]| -> Vec<u32> {
                f.iter()
                    .map(|q| q.0)
                    .filter(|i| !near_edge.contains(i))
                    .collect()
            };
            assert_eq!(strip(&got), strip(&want), "case {case}: {p:?}");
            for (g, q) in got.iter().zip(&want) {
                if g.0 == q.0 {
                    assert!((g.1 - q.1).abs() < 1e-5, "case {case}: {g:?} {q:?}");
                }
            }
            // The pixels drawn are the covered ones, with an interpolated colour.
            for &(i, z) in &got {
                assert_eq!(r.zbuf[i as usize], z);
                assert_eq!(r.col[i as usize], [9; 3]);
                assert!(r.inws[i as usize]);
            }
        }
        assert!(covered > 20_000, "{covered}");
    }

    #[test]
    fn the_vectorised_box_test_agrees_with_the_box() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let pick = |rng: &mut ChaCha8Rng| -> f32 {
            match rng.gen_range(0..6) {
                0 => f32::NAN,
                1 => rng.gen_range(-3..25) as f32,
                2 => rng.gen_range(-3..25) as f32 + 0.5,
                _ => rng.gen_range(-3.0..25.0),
            }
        };
        for _ in 0..100_000 {
            let (a, b, c) = (pick(&mut rng), pick(&mut rng), pick(&mut rng));
            let n = rng.gen_range(1..23usize);
            let want =
                !(a.is_nan() || b.is_nan() || c.is_nan()) && centre_range(a, b, c, n).is_some();
            assert_eq!(has_centre(a, b, c, (n - 1) as f32), want, "{a} {b} {c} {n}");
        }
    }

    #[test]
    fn colours_round_like_round() {
        for x in [
            -1.0, -0.4, 0.0, 0.49, 0.5, 0.51, 1.5, 2.5, 127.49999, 254.5, 255.0, 256.0,
        ] {
            assert_eq!(round_u8(x), x.round().clamp(0.0, 255.0) as u8, "{x}");
        }
        assert_eq!(round_u8(f64::NAN), 0);
    }
}
