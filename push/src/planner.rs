//! Free space, distance transform, freest point and the push itself.

use dispick_core::{DistanceMap, Error, Pixel, PixelRect, PushPlan, PushPlanner, RgbdFrame};
use image::GrayImage;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Errors of the push planner.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PushError {
    /// A parameter is out of range ([`PushParams::validate`],
    /// [`crate::SingulateParams::validate`]); names the field.
    #[error(transparent)]
    InvalidParameter(#[from] dispick_core::ParamError),
    /// The workspace has no free pixel to push toward.
    #[error("no free space in the workspace to push toward")]
    NoFreeSpace,
    /// The point to push from is not a finite pixel inside the workspace.
    #[error("push origin ({u}, {v}) is not inside the workspace")]
    OriginOutside {
        /// Column.
        u: f64,
        /// Row.
        v: f64,
    },
    /// Nowhere behind the point, inside the workspace, can the closed fingers come down to
    /// push height: a push from there would stop on the object and move nothing.
    #[error("no room behind ({u}, {v}) inside the workspace for the closed fingers")]
    NoRoomBehind {
        /// Column.
        u: f64,
        /// Row.
        v: f64,
    },
    /// The support depth is unknown where the push needs it.
    #[error("support depth unknown at pixel ({0}, {1})")]
    UnknownSupport(u32, u32),
}

impl From<PushError> for Error {
    /// The parameter error stays typed ([`Error::InvalidParameter`]); the planner's own failures
    /// are boxed as a component error.
    fn from(e: PushError) -> Self {
        match e {
            PushError::InvalidParameter(p) => Error::InvalidParameter(p),
            other => Error::component(other),
        }
    }
}

/// Parameters of [`FreestPointPush`], all metric.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PushParams {
    /// A pixel is free when its depth is within this distance of the support, metres.
    pub free_tolerance_m: f64,
    /// A gap behind the object must be this much deeper than the pushed point, metres.
    pub gap_depth_m: f64,
    /// Minimum length of the gap along the push line, metres (about a finger thickness).
    pub gap_min_run_m: f64,
    /// Where in the gap the fingers go down, as a fraction of its (capped) length.
    pub gap_fraction: f64,
    /// How far behind the pushed point the planner looks for a gap, metres.
    pub gap_search_m: f64,
    /// Longest push as a fraction of the workspace width.
    pub max_length_fraction: f64,
    /// Longest push, metres.
    pub max_length_m: f64,
    /// Extra push length beyond the freest point, metres (the push still stops at the cap).
    pub end_margin_m: f64,
    /// Fingertip height above the support during the push, metres.
    pub push_height_m: f64,
    /// Half size of the closed fingers' footprint (a square), metres. A gap pixel also needs
    /// every pixel of that square around it known and lower than the fingertips at push height
    /// (3 mm margin): the spec's 1-pixel line test alone let the fingers come down on a
    /// neighbour beside the line or on a lower object behind the target, so the guarded
    /// descent stopped and the push never ran (docs/EXPERIMENTS.md). 0 = the spec's test only.
    pub finger_half_m: f64,
    /// Keep the distance map in the plan (for pictures).
    pub keep_distance_map: bool,
}

impl Default for PushParams {
    fn default() -> Self {
        PushParams {
            free_tolerance_m: 0.015,
            gap_depth_m: 0.02,
            gap_min_run_m: 0.01,
            gap_fraction: 2.0 / 3.0,
            gap_search_m: 0.15,
            max_length_fraction: 0.6,
            max_length_m: 0.30,
            end_margin_m: 0.0,
            push_height_m: 0.02,
            finger_half_m: 0.013,
            keep_distance_map: true,
        }
    }
}

impl PushParams {
    /// Checks every field; the error names it.
    pub fn validate(&self) -> Result<(), dispick_core::ParamError> {
        use dispick_core::ParamError;
        for (n, x) in [
            ("free_tolerance_m", self.free_tolerance_m),
            ("gap_depth_m", self.gap_depth_m),
            ("gap_min_run_m", self.gap_min_run_m),
            ("gap_search_m", self.gap_search_m),
            ("max_length_fraction", self.max_length_fraction),
            ("max_length_m", self.max_length_m),
        ] {
            ParamError::check_positive(n, x)?;
        }
        for (n, x) in [
            ("end_margin_m", self.end_margin_m),
            ("push_height_m", self.push_height_m),
            ("finger_half_m", self.finger_half_m),
        ] {
            ParamError::check_non_negative(n, x)?;
        }
        if !(self.gap_fraction > 0.0 && self.gap_fraction <= 1.0) {
            return Err(ParamError::new(
                "gap_fraction",
                format!("must be in (0, 1], got {}", self.gap_fraction),
            ));
        }
        Ok(())
    }
}

/// The free-space analysis of a frame.
#[derive(Clone, Debug)]
pub struct FreeSpace {
    /// Workspace bounds the analysis covers.
    pub bounds: PixelRect,
    /// Distance of each frame pixel to the nearest obstacle or workspace boundary, pixels, row-major
    /// over the whole frame (0 on obstacles and outside the workspace); empty when not kept.
    pub distance: Vec<f32>,
    /// The freest point (first maximum in row-major order).
    pub freest: (u32, u32),
    /// Its distance to the nearest obstacle, pixels.
    pub clearance_px: f64,
    /// Number of free pixels.
    pub free_pixels: usize,
}

/// Free-space mask, exact Euclidean distance transform and freest point of a frame.
pub fn free_space(frame: &RgbdFrame, free_tolerance_m: f64) -> Result<FreeSpace, Error> {
    free_space_with(frame, free_tolerance_m, true)
}

/// As [`free_space`]; with `keep_distance = false` the per-pixel distance map is not built
/// (`FreeSpace::distance` is empty), which saves a square root per pixel and a frame-size buffer.
pub fn free_space_with(
    frame: &RgbdFrame,
    free_tolerance_m: f64,
    keep_distance: bool,
) -> Result<FreeSpace, Error> {
    let (w, h) = (frame.width(), frame.height());
    let bounds = frame
        .workspace()
        .map_or(Some(PixelRect::full(w, h)), |ws| ws.bounds(w, h))
        .ok_or(PushError::NoFreeSpace)?;
    let support = frame.support()?;
    let depth = frame.depth();
    // Obstacle image over the bounds plus a one-pixel obstacle frame: the workspace boundary.
    let (bw, bh) = (bounds.width() + 2, bounds.height() + 2);
    let mut obst = vec![255u8; bw as usize * bh as usize];
    let tol = free_tolerance_m as f32;
    let mut free_pixels = 0usize;
    let (dd, sd) = (depth.data(), support.depth());
    let whole = frame.workspace().is_none();
    for v in bounds.v0..bounds.v1 {
        let row = (v * w) as usize;
        let orow = ((v - bounds.v0 + 1) * bw) as usize + 1;
        for u in bounds.u0..bounds.u1 {
            let i = row + u as usize;
            // NaN (missing depth or unknown support) compares false: an obstacle.
            if (dd[i] - sd[i]).abs() <= tol && (whole || frame.in_workspace(u, v)) {
                obst[orow + (u - bounds.u0) as usize] = 0;
                free_pixels += 1;
            }
        }
    }
    if free_pixels == 0 {
        return Err(PushError::NoFreeSpace.into());
    }
    let obst = GrayImage::from_raw(bw, bh, obst).ok_or(PushError::NoFreeSpace)?;
    let sq = imageproc::distance_transform::euclidean_squared_distance_transform(&obst);
    let sq = sq.as_raw();
    let mut distance = if keep_distance {
        vec![0f32; w as usize * h as usize]
    } else {
        Vec::new()
    };
    let (mut best, mut best_d) = ((bounds.u0, bounds.v0), -1.0f64);
    for v in bounds.v0..bounds.v1 {
        let row = (v * w) as usize;
        let orow = ((v - bounds.v0 + 1) * bw) as usize + 1;
        for u in bounds.u0..bounds.u1 {
            let d2 = sq[orow + (u - bounds.u0) as usize];
            if d2 > best_d {
                best_d = d2;
                best = (u, v);
            }
            if keep_distance {
                distance[row + u as usize] = d2.sqrt() as f32;
            }
        }
    }
    Ok(FreeSpace {
        bounds,
        distance,
        freest: best,
        clearance_px: best_d.sqrt(),
        free_pixels,
    })
}

/// Whether the closed fingers' square of half size `half` pixels around (u, v), with sides
/// along `dir` and across it, lies in the image with every pixel known and less than
/// `tip_limit` metres above the support (below the fingertips at push height).
pub(crate) fn fingers_clear(
    frame: &RgbdFrame,
    support: &dispick_core::Support,
    (u, v): (f64, f64),
    dir: (f64, f64),
    half: i64,
    tip_limit: f32,
) -> bool {
    let depth = frame.depth();
    let perp = (-dir.1, dir.0);
    (-half..=half).all(|a| {
        (-half..=half).all(|b| {
            let (x, y) = (
                u + a as f64 * dir.0 + b as f64 * perp.0,
                v + a as f64 * dir.1 + b as f64 * perp.1,
            );
            Pixel::new(x, y)
                .to_index(frame.width(), frame.height())
                .is_some_and(|(iu, iv)| support.depth_at(iu, iv) - depth.at(iu, iv) < tip_limit)
        })
    })
}

/// The paper's push-to-move planner: from a cluttered point toward the freest point.
#[derive(Clone, Debug, Default)]
pub struct FreestPointPush {
    params: PushParams,
}

impl FreestPointPush {
    /// A planner with checked parameters.
    pub fn new(params: PushParams) -> Result<Self, Error> {
        params.validate()?;
        Ok(FreestPointPush { params })
    }

    /// The parameters.
    pub fn params(&self) -> &PushParams {
        &self.params
    }
}

impl PushPlanner for FreestPointPush {
    fn plan(&self, frame: &RgbdFrame, from: Pixel) -> Result<PushPlan, Error> {
        let p = &self.params;
        let outside = PushError::OriginOutside {
            u: from.u,
            v: from.v,
        };
        let (su, sv) =
            from.to_index(frame.width(), frame.height())
                .ok_or(PushError::OriginOutside {
                    u: from.u,
                    v: from.v,
                })?;
        if !frame.in_workspace(su, sv) {
            return Err(outside.into());
        }
        let fs = free_space_with(frame, p.free_tolerance_m, p.keep_distance_map)?;
        let k = frame.intrinsics();
        let support = frame.support()?;
        let depth = frame.depth();
        let bg_s = support.depth_at(su, sv);
        if bg_s.is_nan() {
            return Err(PushError::UnknownSupport(su, sv).into());
        }
        let to_px = |m: f64| k.metres_to_pixels(m, bg_s as f64);
        // Depth at the origin: robust median of valid depth, else the support (nothing there).
        let z_s = depth.median_around(su, sv, 1).unwrap_or(bg_s) as f64;
        let freest = Pixel::new(fs.freest.0 as f64, fs.freest.1 as f64);
        let mut dir = (from.u - freest.u, from.v - freest.v);
        let n = dir.0.hypot(dir.1);
        if n < 1e-9 {
            // Pushing from the freest point itself: any direction is as good; push along +u.
            dir = (-1.0, 0.0);
        } else {
            dir = (dir.0 / n, dir.1 / n);
        }
        // Walk backward (away from E) looking for a run deep enough for the closed fingers.
        let min_run = to_px(p.gap_min_run_m).round().max(2.0) as usize;
        let search = to_px(p.gap_search_m).ceil().max(1.0) as usize;
        let mut run_start: Option<usize> = None;
        let mut run_len = 0usize;
        let mut found: Option<(usize, usize)> = None;
        // The lowest surface behind the point where the closed fingers can come down (with
        // `finger_half_m > 0`; any surface with the spec's line test): the unsafe fallback.
        let (mut deepest_t, mut deepest_z) = (0usize, f64::NEG_INFINITY);
        let mut last_inside = 0usize;
        // The closed fingers' square around (u, v), across and along the push line: every
        // pixel known and below the fingertips at push height.
        let half = to_px(p.finger_half_m).ceil() as i64;
        let tip_limit = (p.push_height_m - 0.003) as f32;
        let fingers_fit = |u: f64, v: f64| {
            half <= 0 || fingers_clear(frame, support, (u, v), dir, half, tip_limit)
        };
        for t in 1..=search {
            let (u, v) = (from.u + dir.0 * t as f64, from.v + dir.1 * t as f64);
            let Some((iu, iv)) = Pixel::new(u, v).to_index(frame.width(), frame.height()) else {
                break;
            };
            if !frame.in_workspace(iu, iv) {
                break;
            }
            last_inside = t;
            let d = depth.at(iu, iv) as f64;
            // The fingers' square is tested only where it decides something (lazily, once).
            let mut fit_cache = None;
            let mut fit = || *fit_cache.get_or_insert_with(|| fingers_fit(u, v));
            if d.is_finite() && d > deepest_z && fit() {
                deepest_z = d;
                deepest_t = t;
            }
            if d.is_finite() && d >= z_s + p.gap_depth_m && fit() {
                let s = *run_start.get_or_insert(t);
                run_len = t - s + 1;
                if run_len >= 2 * min_run {
                    break;
                }
            } else {
                if run_len >= min_run {
                    break;
                }
                run_start = None;
                run_len = 0;
            }
        }
        if let Some(s) = run_start
            && run_len >= min_run
        {
            found = Some((s, run_len));
        }
        let (start_t, safe) = match found {
            Some((s, len)) => (s as f64 + p.gap_fraction * (len as f64 - 1.0), true),
            // Fallback: the lowest surface seen behind the point where the fingers fit.
            None if deepest_t > 0 => (deepest_t as f64, false),
            // Nowhere behind the point inside the workspace (an object cut by the image edge,
            // a wall of objects up to the boundary) can the closed fingers come down: the
            // guarded descent would stop on the object and the push move nothing, every time
            // the unchanged scene is planned again. Refuse instead.
            None if half > 0 => {
                return Err(PushError::NoRoomBehind {
                    u: from.u,
                    v: from.v,
                }
                .into());
            }
            None => (last_inside.min(1) as f64, false),
        };
        let start = Pixel::new(from.u + dir.0 * start_t, from.v + dir.1 * start_t);
        // End: toward E, capped.
        let bounds = fs.bounds;
        let ws_width_m = k.pixels_to_metres(bounds.width() as f64, bg_s as f64);
        let cap_m = (p.max_length_fraction * ws_width_m).min(p.max_length_m);
        let cap_px = to_px(cap_m);
        let (ex, ey) = (freest.u - start.u, freest.v - start.v);
        let to_e = ex.hypot(ey);
        let (eu, ev) = if to_e > 1e-9 {
            (ex / to_e, ey / to_e)
        } else {
            (-dir.0, -dir.1)
        };
        let mut len = (to_e + to_px(p.end_margin_m)).min(cap_px);
        // Clamp inside the workspace: shorten until the end pixel is in it.
        let inside = |l: f64| {
            Pixel::new(start.u + eu * l, start.v + ev * l)
                .to_index(frame.width(), frame.height())
                .is_some_and(|(u, v)| frame.in_workspace(u, v))
        };
        while len > 0.0 && !inside(len) {
            len = (len - 1.0).max(0.0);
        }
        let mut end = Pixel::new(start.u + eu * len, start.v + ev * len);
        let height_point = |px: &Pixel| -> Result<dispick_core::Point3<f64>, Error> {
            let (iu, iv) = px
                .to_index(frame.width(), frame.height())
                .ok_or(PushError::OriginOutside { u: px.u, v: px.v })?;
            let bg = support.depth_at(iu, iv);
            let bg = if bg.is_nan() { bg_s } else { bg };
            k.deproject(px.u, px.v, bg as f64 - p.push_height_m)
        };
        let start_camera_m = height_point(&start)?;
        let mut end_camera_m = height_point(&end)?;
        // The cap is metric: on a tilted camera the pixel cap (taken at the origin's support
        // depth) can map to a longer push; shorten until the 3-D length fits.
        for _ in 0..8 {
            let l = (end_camera_m - start_camera_m).norm();
            if l <= cap_m * (1.0 + 1e-9) || len <= 0.0 {
                break;
            }
            len *= cap_m / l;
            end = Pixel::new(start.u + eu * len, start.v + ev * len);
            end_camera_m = height_point(&end)?;
        }
        assemble(
            frame,
            (from, start, end),
            (start_camera_m, end_camera_m),
            p.push_height_m,
            safe,
            fs,
            p.keep_distance_map,
        )
    }
}

/// A push plan from its points, with the freest point and (when `keep_distance_map`) the
/// distance map of `fs`.
pub(crate) fn assemble(
    frame: &RgbdFrame,
    (from, start, end): (Pixel, Pixel, Pixel),
    (start_camera_m, end_camera_m): (dispick_core::Point3<f64>, dispick_core::Point3<f64>),
    push_height_m: f64,
    safe: bool,
    fs: FreeSpace,
    keep_distance_map: bool,
) -> Result<PushPlan, Error> {
    Ok(PushPlan {
        from,
        start,
        end,
        freest: Pixel::new(fs.freest.0 as f64, fs.freest.1 as f64),
        start_camera_m,
        end_camera_m,
        push_height_m,
        length_m: (end_camera_m - start_camera_m).norm(),
        safe,
        freest_clearance_px: fs.clearance_px,
        distance_map: keep_distance_map
            .then(|| DistanceMap::new(frame.width(), frame.height(), fs.distance))
            .transpose()?
            .map(Arc::new),
    })
}
