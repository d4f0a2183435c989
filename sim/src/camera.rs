//! The RGB-D camera: an exact analytic ray caster over the scene's primitives.
//!
//! One ray per pixel through the pixel coordinate `(u, v)` (the convention of
//! [`CameraIntrinsics::deproject`]: pixel `(u, v)` looks along `((u - cx)/fx, (v - cy)/fy, 1)`),
//! tested only against the primitives whose screen-space bounds contain the pixel. Depth is
//! camera-z in metres (NaN where nothing is hit), colour is the texture colour with Lambert
//! shading from a point light near the camera. Rows are rendered in parallel with rayon (feature
//! `parallel`, opt-in); every row is a pure function of the scene, so the output is
//! identical to the sequential one, including the seeded sensor noise.

use crate::error::{Result, SimError, check_non_negative, check_positive};
use crate::objects::PartShape;
use crate::raycast::{
    HullPlanes, LocalHit, ray_ball, ray_capsule, ray_cuboid, ray_cylinder, ray_hull,
};
use crate::scene::{ObjectId, Scene};
use crate::texture::{Texture, table_colour, to_u8};
use dispick_core::ParamError;
use dispick_core::{
    Background, CameraIntrinsics, DepthImage, PixelRect, RgbImage, RgbdFrame, Workspace,
};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Sensor noise of a structured-light camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct NoiseParams {
    /// Seed of the noise; frame `i` of a renderer uses `seed + i`.
    pub seed: u64,
    /// Depth noise standard deviation at zero distance (m).
    pub depth_sigma_m: f64,
    /// Quadratic growth of the depth noise: `sigma(z) = depth_sigma_m + depth_sigma_quad * z²`.
    pub depth_sigma_quad: f64,
    /// A pixel whose depth differs from a 4-neighbour by more than this (m) is on an edge ...
    pub edge_threshold_m: f64,
    /// ... and is dropped (NaN) with this probability.
    pub edge_dropout_prob: f64,
    /// Standard deviation of the colour noise (8-bit units).
    pub colour_sigma: f64,
}

impl Default for NoiseParams {
    fn default() -> Self {
        Self {
            seed: 0,
            depth_sigma_m: 0.0005,
            depth_sigma_quad: 0.002,
            edge_threshold_m: 0.01,
            edge_dropout_prob: 0.3,
            colour_sigma: 2.0,
        }
    }
}

impl NoiseParams {
    /// Check ranges.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        check_non_negative("noise.depth_sigma_m", self.depth_sigma_m)?;
        check_non_negative("noise.depth_sigma_quad", self.depth_sigma_quad)?;
        check_positive("noise.edge_threshold_m", self.edge_threshold_m)?;
        check_non_negative("noise.colour_sigma", self.colour_sigma)?;
        if !(0.0..=1.0).contains(&self.edge_dropout_prob) {
            return Err(ParamError::new(
                "noise.edge_dropout_prob",
                format!("must be in [0, 1], got {}", self.edge_dropout_prob),
            ));
        }
        Ok(())
    }
}

/// A pinhole RGB-D camera: intrinsics, pose (camera-to-world, OpenCV axes: x right, y down,
/// z forward), lighting and optional noise.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// Intrinsics (image size included).
    pub intrinsics: CameraIntrinsics,
    /// Camera-to-world pose.
    pub pose: Isometry3<f64>,
    /// Light position relative to the camera centre, in world axes (m).
    pub light_offset_m: [f64; 3],
    /// Ambient term of the shading (0..1).
    pub ambient: f64,
    /// Diffuse term of the shading (0..1).
    pub diffuse: f64,
    /// Optional sensor noise.
    pub noise: Option<NoiseParams>,
}

impl Default for Camera {
    /// A RealSense D435 at 640x480 (fx = fy = 615), top-down 0.7 m above the table centre: the
    /// height of the spec's 0.5–0.7 m range at which the image covers the whole 0.5 m
    /// workspace (docs/SIMULATION.md, "Camera").
    fn default() -> Self {
        Self::top_down(CameraIntrinsics::realsense_d435_640x480(), 0.7)
    }
}

impl Camera {
    /// A camera looking straight down from `height_m` above the origin; image u grows with world
    /// x and v with world -y.
    pub fn top_down(intrinsics: CameraIntrinsics, height_m: f64) -> Self {
        Self::top_down_at(intrinsics, [0.0, 0.0], height_m)
    }

    /// A top-down camera above world point (x, y).
    pub fn top_down_at(intrinsics: CameraIntrinsics, xy: [f64; 2], height_m: f64) -> Self {
        let rot = Rotation3::from_matrix_unchecked(Matrix3::new(
            1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0,
        ));
        Self {
            intrinsics,
            pose: Isometry3::from_parts(
                Translation3::new(xy[0], xy[1], height_m),
                UnitQuaternion::from_rotation_matrix(&rot),
            ),
            light_offset_m: [0.05, 0.08, 0.1],
            ambient: 0.3,
            diffuse: 0.75,
            noise: None,
        }
    }

    /// The same camera at another resolution (intrinsics scaled).
    pub fn scaled(&self, width: u32, height: u32) -> Result<Self> {
        let k = &self.intrinsics;
        let intrinsics = k
            .scaled(
                width as f64 / k.width as f64,
                height as f64 / k.height as f64,
            )
            .map_err(SimError::Core)?;
        if intrinsics.width != width || intrinsics.height != height {
            return Err(ParamError::new(
                "width, height",
                format!(
                    "scaling {}x{} to {width}x{height} gives {}x{}",
                    k.width, k.height, intrinsics.width, intrinsics.height
                ),
            )
            .into());
        }
        Ok(Self {
            intrinsics,
            ..self.clone()
        })
    }

    /// Render one [`RgbdFrame`] of the scene (a fresh [`Renderer`]; keep a `Renderer` to reuse
    /// its cached background and to advance the noise seed per frame).
    pub fn render_frame(&self, scene: &Scene) -> Result<RgbdFrame> {
        Renderer::new(self.clone())?.render_frame(scene)
    }

    /// With sensor noise.
    pub fn with_noise(mut self, noise: NoiseParams) -> Self {
        self.noise = Some(noise);
        self
    }

    /// Check the camera.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        self.intrinsics
            .validate()
            .map_err(|e| e.within("camera.intrinsics"))?;
        let t = self.pose.translation.vector;
        if !(t.iter().all(|v| v.is_finite())
            && self.pose.rotation.coords.iter().all(|v| v.is_finite()))
        {
            return Err(ParamError::new("camera.pose", "must be finite"));
        }
        check_non_negative("camera.ambient", self.ambient)?;
        check_non_negative("camera.diffuse", self.diffuse)?;
        if !self.light_offset_m.iter().all(|v| v.is_finite()) {
            return Err(ParamError::new("camera.light_offset_m", "must be finite"));
        }
        if let Some(n) = &self.noise {
            n.validate()?;
        }
        Ok(())
    }

    /// A camera-frame point to world.
    pub fn camera_to_world(&self, p: &Point3<f64>) -> Point3<f64> {
        self.pose * p
    }

    /// A world point to the camera frame.
    pub fn world_to_camera(&self, p: &Point3<f64>) -> Point3<f64> {
        self.pose.inverse_transform_point(p)
    }

    /// A camera-frame direction to world.
    pub fn camera_dir_to_world(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.pose.rotation * v
    }

    /// The pixel rectangle covering the scene's workspace square (table-top plane), clipped.
    pub fn workspace_rect(&self, scene: &Scene) -> Result<PixelRect> {
        let w = scene.params().workspace_half_m;
        let k = &self.intrinsics;
        let (mut u0, mut v0, mut u1, mut v1) = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        for (x, y) in [(-w, -w), (w, -w), (-w, w), (w, w)] {
            let pc = self.world_to_camera(&Point3::new(x, y, 0.0));
            let px = k.project(&pc).map_err(SimError::Core)?;
            u0 = u0.min(px.u);
            u1 = u1.max(px.u);
            v0 = v0.min(px.v);
            v1 = v1.max(px.v);
        }
        let clip = |x: f64, hi: u32| x.clamp(0.0, hi as f64) as u32;
        let rect = PixelRect::new(
            clip(u0.ceil(), k.width),
            clip(v0.ceil(), k.height),
            clip(u1.floor() + 1.0, k.width),
            clip(v1.floor() + 1.0, k.height),
        )
        .map_err(SimError::Core)?;
        Ok(rect)
    }
}

#[derive(Clone, Copy)]
enum PrimShape<'a> {
    Cuboid([f64; 3]),
    Ball(f64),
    Cylinder(f64, f64),
    Capsule(f64, f64),
    Hull(&'a HullPlanes),
}

struct Prim<'a> {
    shape: PrimShape<'a>,
    /// Ray origin (camera centre) in local coordinates.
    origin: Point3<f64>,
    /// Camera-to-local rotation.
    to_local: Matrix3<f64>,
    /// Local-to-camera rotation.
    to_cam: UnitQuaternion<f64>,
    colour: [u8; 3],
    texture: &'a Texture,
    salt: u64,
    label: u32,
    table: bool,
    bounds: [i64; 4],
    /// Smallest camera-z of the part's bounding box: no hit can be nearer.
    zmin: f64,
}

impl Prim<'_> {
    /// Hit test with the ray direction already in local coordinates.
    fn hit_local(&self, d: &Vector3<f64>) -> Option<LocalHit> {
        let d = *d;
        let o = &self.origin;
        let t_min = 1e-9;
        match self.shape {
            PrimShape::Cuboid(h) => ray_cuboid(o, &d, &h, t_min),
            PrimShape::Ball(r) => ray_ball(o, &d, r, t_min),
            PrimShape::Cylinder(r, hh) => ray_cylinder(o, &d, r, hh, t_min),
            PrimShape::Capsule(r, hh) => ray_capsule(o, &d, r, hh, t_min),
            PrimShape::Hull(p) => ray_hull(o, &d, p, t_min),
        }
    }
}

/// Label value of pixels that see no object (table, walls or nothing).
pub const NO_OBJECT: u32 = u32::MAX;

/// The raw output of a render.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOutput {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// Colour, row-major RGB.
    pub rgb: RgbImage,
    /// Depth (camera-z, m; NaN = missing), row-major.
    pub depth: Vec<f32>,
    /// Object id seen by each pixel ([`NO_OBJECT`] for the table, walls or nothing).
    pub labels: Vec<u32>,
}

static PLAIN: Texture = Texture::Plain;

/// A camera with reusable buffers and a cached empty-table depth image.
#[derive(Debug, Clone)]
pub struct Renderer {
    camera: Camera,
    background: Option<(u64, DepthImage)>,
    frame_index: u64,
}

fn local_corners(lo: [f64; 3], hi: [f64; 3]) -> [Point3<f64>; 8] {
    std::array::from_fn(|c| {
        Point3::new(
            if c & 1 == 0 { lo[0] } else { hi[0] },
            if c & 2 == 0 { lo[1] } else { hi[1] },
            if c & 4 == 0 { lo[2] } else { hi[2] },
        )
    })
}

impl Renderer {
    /// A renderer for this camera.
    pub fn new(camera: Camera) -> Result<Self> {
        camera.validate()?;
        Ok(Self {
            camera,
            background: None,
            frame_index: 0,
        })
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    fn screen_bounds(
        &self,
        cam_from_local: &Isometry3<f64>,
        lo: [f64; 3],
        hi: [f64; 3],
    ) -> Option<([i64; 4], f64)> {
        let k = &self.camera.intrinsics;
        let (w, h) = (k.width as i64, k.height as i64);
        let mut b = [i64::MAX, i64::MAX, i64::MIN, i64::MIN];
        let mut all_behind = true;
        let mut zmin = f64::INFINITY;
        for c in local_corners(lo, hi) {
            let p = cam_from_local * c;
            zmin = zmin.min(p.z);
            if p.z <= 1e-6 {
                // A corner at or behind the camera plane: no finite projection; test everywhere.
                return Some(([0, 0, w - 1, h - 1], f64::NEG_INFINITY));
            }
            all_behind = false;
            let u = k.fx * p.x / p.z + k.cx;
            let v = k.fy * p.y / p.z + k.cy;
            b[0] = b[0].min(u.floor() as i64 - 1);
            b[1] = b[1].min(v.floor() as i64 - 1);
            b[2] = b[2].max(u.ceil() as i64 + 1);
            b[3] = b[3].max(v.ceil() as i64 + 1);
        }
        if all_behind {
            return None;
        }
        let b = [b[0].max(0), b[1].max(0), b[2].min(w - 1), b[3].min(h - 1)];
        (b[0] <= b[2] && b[1] <= b[3]).then_some((b, zmin))
    }

    fn collect<'a>(&self, scene: &'a Scene, with_objects: bool) -> Vec<Prim<'a>> {
        let cam_inv = self.camera.pose.inverse();
        let mut prims = Vec::new();
        for (i, s) in scene.statics().iter().enumerate() {
            if !s.visible {
                continue;
            }
            let cam_from_local = cam_inv * s.pose;
            let h = s.half_extents;
            let Some((bounds, zmin)) =
                self.screen_bounds(&cam_from_local, [-h[0], -h[1], -h[2]], h)
            else {
                continue;
            };
            let inv = cam_from_local.inverse();
            prims.push(Prim {
                shape: PrimShape::Cuboid(h),
                origin: Point3::from(inv.translation.vector),
                to_local: inv.rotation.to_rotation_matrix().into_inner(),
                to_cam: cam_from_local.rotation,
                colour: s.colour,
                texture: &PLAIN,
                salt: 1000 + i as u64,
                label: NO_OBJECT,
                table: s.kind == crate::scene::StaticKind::Table,
                bounds,
                zmin,
            });
        }
        if !with_objects {
            prims.sort_by(|a, b| a.zmin.total_cmp(&b.zmin));
            return prims;
        }
        for o in scene.objects() {
            let body = scene.body_pose(o.body);
            for (pi, part) in o.spec.parts.iter().enumerate() {
                let cam_from_local = cam_inv * body * part.pose;
                let (lo, hi) = part.shape.local_aabb();
                let Some((bounds, zmin)) = self.screen_bounds(&cam_from_local, lo, hi) else {
                    continue;
                };
                let shape = match &part.shape {
                    PartShape::Cuboid { half_extents } => PrimShape::Cuboid(*half_extents),
                    PartShape::Ball { radius } => PrimShape::Ball(*radius),
                    PartShape::Cylinder {
                        radius,
                        half_height,
                    } => PrimShape::Cylinder(*radius, *half_height),
                    PartShape::Capsule {
                        radius,
                        half_height,
                    } => PrimShape::Capsule(*radius, *half_height),
                    PartShape::ConvexHull { .. } => {
                        match o.hulls.get(pi).and_then(|h| h.as_deref()) {
                            Some(h) => PrimShape::Hull(h),
                            None => continue,
                        }
                    }
                };
                let inv = cam_from_local.inverse();
                prims.push(Prim {
                    shape,
                    origin: Point3::from(inv.translation.vector),
                    to_local: inv.rotation.to_rotation_matrix().into_inner(),
                    to_cam: cam_from_local.rotation,
                    colour: part.colour.unwrap_or(o.spec.colour),
                    texture: part.texture.as_ref().unwrap_or(&o.spec.texture),
                    salt: (o.id.0 as u64) << 8 | pi as u64,
                    label: o.id.0,
                    table: false,
                    bounds,
                    zmin,
                });
            }
        }
        // Nearest first, so that a pixel's search stops at the first part that cannot beat
        // the best hit.
        prims.sort_by(|a, b| a.zmin.total_cmp(&b.zmin));
        prims
    }

    fn render_row(
        &self,
        prims: &[Prim<'_>],
        v: u32,
        rgb: &mut [u8],
        depth: &mut [f32],
        labels: &mut [u32],
        shade: bool,
    ) {
        let k = &self.camera.intrinsics;
        let vi = v as i64;
        let y = (v as f64 - k.cy) / k.fy;
        // Local ray direction of pixel (u, v) = base + x(u) * c0 with x(u) = (u - cx) / fx.
        let row: Vec<(&Prim<'_>, Vector3<f64>, Vector3<f64>)> = prims
            .iter()
            .filter(|p| p.bounds[1] <= vi && vi <= p.bounds[3])
            .map(|p| {
                let m = &p.to_local;
                let base = m.column(1) * y + m.column(2);
                (p, base.into_owned(), m.column(0).into_owned())
            })
            .collect();
        let light_world =
            self.camera.pose.translation.vector + Vector3::from(self.camera.light_offset_m);
        let light_cam = self
            .camera
            .pose
            .inverse_transform_point(&Point3::from(light_world));
        for u in 0..k.width {
            let ui = u as i64;
            let x = (u as f64 - k.cx) / k.fx;
            let dir = Vector3::new(x, y, 1.0);
            let mut best: Option<(LocalHit, &Prim<'_>)> = None;
            for (p, base, c0) in &row {
                if best.as_ref().is_some_and(|(b, _)| p.zmin >= b.t) {
                    break;
                }
                if ui < p.bounds[0] || ui > p.bounds[2] {
                    continue;
                }
                if let Some(h) = p.hit_local(&(base + c0 * x))
                    && best.as_ref().is_none_or(|(b, _)| h.t < b.t)
                {
                    best = Some((h, p));
                }
            }
            let i = u as usize;
            match best {
                None => {
                    depth[i] = f32::NAN;
                    labels[i] = NO_OBJECT;
                    if shade {
                        rgb[3 * i..3 * i + 3].copy_from_slice(&[0, 0, 0]);
                    }
                }
                Some((h, p)) => {
                    depth[i] = h.t as f32;
                    labels[i] = p.label;
                    if shade {
                        let base = if p.table {
                            table_colour(p.colour, h.st[0], h.st[1])
                        } else {
                            p.texture.colour_at(
                                p.colour,
                                h.st[0],
                                h.st[1],
                                p.salt << 8 | h.face as u64,
                            )
                        };
                        let n = p.to_cam * h.normal;
                        let pt = dir * h.t;
                        let l = (light_cam.coords - pt).normalize();
                        let lam = n.dot(&l).max(0.0);
                        let f = self.camera.ambient + self.camera.diffuse * lam;
                        for c in 0..3 {
                            rgb[3 * i + c] = to_u8(base[c] as f64 * f);
                        }
                    }
                }
            }
        }
    }

    fn render_prims(&self, prims: &[Prim<'_>], shade: bool) -> RenderOutput {
        let k = &self.camera.intrinsics;
        let (w, h) = (k.width as usize, k.height as usize);
        let mut rgb = vec![0u8; 3 * w * h];
        let mut depth = vec![0f32; w * h];
        let mut labels = vec![0u32; w * h];
        #[cfg(feature = "parallel")]
        {
            use rayon::prelude::*;
            rgb.par_chunks_mut(3 * w)
                .zip(depth.par_chunks_mut(w))
                .zip(labels.par_chunks_mut(w))
                .enumerate()
                .for_each(|(v, ((c, d), l))| self.render_row(prims, v as u32, c, d, l, shade));
        }
        #[cfg(not(feature = "parallel"))]
        for (v, ((c, d), l)) in rgb
            .chunks_mut(3 * w)
            .zip(depth.chunks_mut(w))
            .zip(labels.chunks_mut(w))
            .enumerate()
        {
            self.render_row(prims, v as u32, c, d, l, shade);
        }
        let rgb = RgbImage::from_raw(k.width, k.height, rgb)
            .unwrap_or_else(|| RgbImage::new(k.width, k.height));
        RenderOutput {
            width: k.width,
            height: k.height,
            rgb,
            depth,
            labels,
        }
    }

    /// Render the scene without noise (exact depth).
    pub fn render_exact(&self, scene: &Scene) -> RenderOutput {
        let prims = self.collect(scene, true);
        self.render_prims(&prims, true)
    }

    /// Depth of the empty scene (table and bin walls, no objects, no noise), cached.
    pub fn background_depth(&mut self, scene: &Scene) -> Result<DepthImage> {
        let rev = scene.statics_revision();
        if let Some((r, d)) = &self.background
            && *r == rev
        {
            return Ok(d.clone());
        }
        let prims = self.collect(scene, false);
        let out = self.render_prims(&prims, false);
        let k = &self.camera.intrinsics;
        let d = DepthImage::from_metres(k.width, k.height, out.depth).map_err(SimError::Core)?;
        self.background = Some((rev, d.clone()));
        Ok(d)
    }

    /// Render the scene, with the camera's noise if any (frame `i` of this renderer uses noise
    /// seed `seed + i`).
    pub fn render(&mut self, scene: &Scene) -> RenderOutput {
        let mut out = self.render_exact(scene);
        if let Some(noise) = self.camera.noise.clone() {
            let seed = noise.seed.wrapping_add(self.frame_index);
            apply_noise(&mut out, &noise, seed);
        }
        self.frame_index += 1;
        out
    }

    /// Render an [`RgbdFrame`]: colour, depth, the workspace rectangle and the empty-table depth
    /// as `Background::Image`.
    pub fn render_frame(&mut self, scene: &Scene) -> Result<RgbdFrame> {
        self.render_frame_labelled(scene).map(|(f, _)| f)
    }

    /// [`Renderer::render_frame`] plus the label image (object id per pixel, row-major,
    /// [`NO_OBJECT`] elsewhere): ground truth for evaluation, never for a planner.
    pub fn render_frame_labelled(&mut self, scene: &Scene) -> Result<(RgbdFrame, Vec<u32>)> {
        let bg = self.background_depth(scene)?;
        let out = self.render(scene);
        let labels = out.labels;
        let k = self.camera.intrinsics;
        let depth =
            DepthImage::from_metres(k.width, k.height, out.depth).map_err(SimError::Core)?;
        let frame = RgbdFrame::new(out.rgb, depth, k)?;
        let frame = match self.camera.workspace_rect(scene) {
            Ok(r) if r.width() > 0 && r.height() > 0 => frame.with_workspace(Workspace::Rect(r))?,
            _ => frame,
        };
        Ok((frame.with_background(Background::Image(bg))?, labels))
    }

    /// Ids of the objects visible in a render, with their pixel counts, in id order.
    pub fn visible_objects(out: &RenderOutput) -> Vec<(ObjectId, usize)> {
        let mut m = std::collections::BTreeMap::new();
        for &l in &out.labels {
            if l != NO_OBJECT {
                *m.entry(l).or_insert(0usize) += 1;
            }
        }
        m.into_iter().map(|(k, v)| (ObjectId(k), v)).collect()
    }
}

fn row_rng(seed: u64, row: usize) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(
        seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (row as u64).wrapping_mul(0xD1B5_4A32_D192_ED03),
    )
}

fn apply_noise(out: &mut RenderOutput, noise: &NoiseParams, seed: u64) {
    let (w, h) = (out.width as usize, out.height as usize);
    let clean = out.depth.clone();
    let noise_row = |v: usize, d: &mut [f32], c: &mut [u8]| {
        let mut rng = row_rng(seed, v);
        for u in 0..w {
            let z = clean[v * w + u];
            let gd: f64 = rng.sample(StandardNormal);
            let drop: f64 = rng.r#gen();
            let gc: [f64; 3] = [
                rng.sample(StandardNormal),
                rng.sample(StandardNormal),
                rng.sample(StandardNormal),
            ];
            if z.is_finite() {
                let mut edge = false;
                for (du, dv) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                    let (uu, vv) = (u as i64 + du, v as i64 + dv);
                    if uu < 0 || vv < 0 || uu >= w as i64 || vv >= h as i64 {
                        continue;
                    }
                    let zn = clean[vv as usize * w + uu as usize];
                    if !zn.is_finite() || (zn - z).abs() as f64 > noise.edge_threshold_m {
                        edge = true;
                    }
                }
                if edge && drop < noise.edge_dropout_prob {
                    d[u] = f32::NAN;
                } else {
                    let zf = z as f64;
                    let sigma = noise.depth_sigma_m + noise.depth_sigma_quad * zf * zf;
                    d[u] = (zf + sigma * gd).max(1e-4) as f32;
                }
            }
            for k in 0..3 {
                let x = c[3 * u + k] as f64 + noise.colour_sigma * gc[k];
                c[3 * u + k] = to_u8(x);
            }
        }
    };
    let rgb: &mut [u8] = &mut out.rgb;
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        out.depth
            .par_chunks_mut(w)
            .zip(rgb.par_chunks_mut(3 * w))
            .enumerate()
            .for_each(|(v, (d, c))| noise_row(v, d, c));
    }
    #[cfg(not(feature = "parallel"))]
    for (v, (d, c)) in out
        .depth
        .chunks_mut(w)
        .zip(rgb.chunks_mut(3 * w))
        .enumerate()
    {
        noise_row(v, d, c);
    }
}
