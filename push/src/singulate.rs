//! A push that singulates: the direction in which the target has the longest free corridor, a
//! start behind it where the closed fingers and the palm fit, and a length that moves it a few
//! centimetres into that corridor — not across the workspace.

use crate::planner::{PushError, fingers_clear, free_space_with};
use dispick_core::{Error, Pixel, PushPlan, PushPlanner, RgbdFrame};
use serde::{Deserialize, Serialize};

/// Parameters of [`SingulatingPush`], all metric.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SingulateParams {
    /// A pixel is free (bare support) when its depth is within this of the support, metres.
    pub free_tolerance_m: f64,
    /// Directions tried (evenly spaced over the full turn).
    pub directions: usize,
    /// How far the target is pushed once touched, metres (shortened to its free corridor).
    pub push_distance_m: f64,
    /// Half width of the corridor the target needs ahead of it, metres.
    pub corridor_half_width_m: f64,
    /// How far behind the target's back edge the fingers may go down, metres.
    pub max_behind_m: f64,
    /// How far ahead of the target the planner looks for its front edge, metres.
    pub max_extent_m: f64,
    /// Half size of the closed fingers' footprint (square), metres.
    pub finger_half_m: f64,
    /// Half length of the palm across the push direction, metres.
    pub palm_half_length_m: f64,
    /// Height of the palm's underside above the fingertips, metres (the finger length).
    pub palm_height_m: f64,
    /// Fingertip height above the support during the push, metres.
    pub push_height_m: f64,
    /// Pushes end at least this far inside the workspace, metres.
    pub workspace_margin_m: f64,
    /// The closed fingers may go down up to this far outside the workspace, and in its margin
    /// (metres; 0 = only inside the margin), where the camera sees bare support at the
    /// support's level and nothing but bare support lies between there and the margin's inside:
    /// an object lying across the workspace's edge is pushed back in from beyond it, and such a
    /// push may end wherever it brings the fingers closer to the workspace, not only inside the
    /// margin. A bin wall, or a floor below the support, is not bare support, so no start lies
    /// past either.
    pub outside_start_m: f64,
    /// Keep the free-space distance map in the plan (for pictures).
    pub keep_distance_map: bool,
    /// An object whose depth segment reaches the image border ([`crate::image_border_cut`]) is
    /// pulled into view instead: the closed fingers go down this far past the border, beyond
    /// the part the camera sees, and push straight in (metres; 0 = off, the target is pushed
    /// like any other). The start is not seen, so such a plan is never marked safe.
    pub border_pull_behind_m: f64,
    /// Where the pull ends: this far inside the image border (metres), so that the object's far
    /// side, which the fingers push, ends inside the view.
    pub border_pull_inside_m: f64,
    /// Largest depth step between neighbouring pixels of one object's segment for the
    /// border test (metres).
    pub border_step_m: f64,
}

fn default_border_pull_behind() -> f64 {
    0.10
}

fn default_border_pull_inside() -> f64 {
    0.06
}

fn default_outside_start() -> f64 {
    0.10
}

fn default_border_step() -> f64 {
    0.005
}

impl Default for SingulateParams {
    /// The simulator's gripper (closed fingers 2 x 0.01 m by 0.02 m, palm 0.17 m long,
    /// 0.05 m fingers); a 6 cm push with a 3 cm half-width corridor.
    fn default() -> Self {
        SingulateParams {
            free_tolerance_m: 0.015,
            directions: 16,
            push_distance_m: 0.06,
            corridor_half_width_m: 0.03,
            max_behind_m: 0.08,
            max_extent_m: 0.15,
            finger_half_m: 0.013,
            palm_half_length_m: 0.085,
            palm_height_m: 0.05,
            push_height_m: 0.02,
            workspace_margin_m: 0.03,
            outside_start_m: default_outside_start(),
            keep_distance_map: true,
            border_pull_behind_m: default_border_pull_behind(),
            border_pull_inside_m: default_border_pull_inside(),
            border_step_m: default_border_step(),
        }
    }
}

impl SingulateParams {
    /// Checks every field; the error names it.
    pub fn validate(&self) -> Result<(), dispick_core::ParamError> {
        use dispick_core::ParamError;
        for (n, x) in [
            ("free_tolerance_m", self.free_tolerance_m),
            ("push_distance_m", self.push_distance_m),
            ("corridor_half_width_m", self.corridor_half_width_m),
            ("max_behind_m", self.max_behind_m),
            ("max_extent_m", self.max_extent_m),
            ("finger_half_m", self.finger_half_m),
            ("border_step_m", self.border_step_m),
        ] {
            if !(x.is_finite() && x > 0.0 && x < 2.0) {
                return Err(ParamError::new(
                    n,
                    format!("must be finite, positive and below 2 m, got {x}"),
                ));
            }
        }
        for (n, x) in [
            ("palm_half_length_m", self.palm_half_length_m),
            ("palm_height_m", self.palm_height_m),
            ("push_height_m", self.push_height_m),
            ("workspace_margin_m", self.workspace_margin_m),
            ("outside_start_m", self.outside_start_m),
            ("border_pull_behind_m", self.border_pull_behind_m),
            ("border_pull_inside_m", self.border_pull_inside_m),
        ] {
            if !(x.is_finite() && (0.0..2.0).contains(&x)) {
                return Err(ParamError::new(
                    n,
                    format!("must be finite, non-negative and below 2 m, got {x}"),
                ));
            }
        }
        if !(4..=360).contains(&self.directions) {
            return Err(ParamError::new(
                "directions",
                format!("must be in 4..=360, got {}", self.directions),
            ));
        }
        Ok(())
    }
}

/// Singulating push-to-move: for each of `directions` directions, the target's back and front
/// edges along it (where the bare support starts), the free corridor ahead of the front edge
/// (the distance-transform value along the path stays above the corridor half width), and a
/// start behind the back edge where the closed fingers reach push height and the palm clears
/// everything. The direction with the longest corridor (up to the push distance) and a safe
/// start wins; the push ends `push_distance` (or the corridor) past the back edge, inside the
/// workspace margin. Falls back to the longest corridor without a safe start, marked unsafe.
#[derive(Clone, Debug, Default)]
pub struct SingulatingPush {
    params: SingulateParams,
}

impl SingulatingPush {
    /// A planner with checked parameters.
    pub fn new(params: SingulateParams) -> Result<Self, Error> {
        params.validate()?;
        Ok(SingulatingPush { params })
    }

    /// The parameters.
    pub fn params(&self) -> &SingulateParams {
        &self.params
    }

    /// The pull of an object the image border cuts: the closed fingers go down
    /// `border_pull_behind_m` past the border, level with the middle of the object's run along
    /// it, and push straight into the image until `border_pull_inside_m` inside the border (or
    /// the workspace margin, whichever is farther in). Depth past the border is the support
    /// plane's, extended (the nearest border pixel's support without a plane).
    fn pull_into_view(
        &self,
        frame: &RgbdFrame,
        from: Pixel,
        cut: &crate::BorderCut,
    ) -> Result<PushPlan, Error> {
        let p = &self.params;
        let (w, h) = (frame.width(), frame.height());
        let k = frame.intrinsics();
        let support = frame.support()?;
        let (su, sv) = from.to_index(w, h).ok_or(PushError::OriginOutside {
            u: from.u,
            v: from.v,
        })?;
        let bg_s = support.depth_at(su, sv);
        if bg_s.is_nan() {
            return Err(PushError::UnknownSupport(su, sv).into());
        }
        let to_px = |m: f64| k.metres_to_pixels(m, bg_s as f64);
        let fs = free_space_with(frame, p.free_tolerance_m, p.keep_distance_map)?;
        let (nu, nv) = cut.side.inward();
        let along = 0.5 * (cut.span.0 as f64 + cut.span.1 as f64);
        let (bu, bv) = match cut.side {
            crate::ImageSide::Top => (along, 0.0),
            crate::ImageSide::Bottom => (along, (h - 1) as f64),
            crate::ImageSide::Left => (0.0, along),
            crate::ImageSide::Right => ((w - 1) as f64, along),
        };
        let behind = to_px(p.border_pull_behind_m);
        let start = Pixel::new(bu - nu * behind, bv - nv * behind);
        let margin = to_px(p.workspace_margin_m);
        let b = fs.bounds;
        let inside = |q: &Pixel| {
            q.u >= b.u0 as f64 + margin
                && q.v >= b.v0 as f64 + margin
                && q.u < b.u1 as f64 - margin
                && q.v < b.v1 as f64 - margin
                && q.to_index(w, h)
                    .is_some_and(|(iu, iv)| frame.in_workspace(iu, iv))
        };
        // From the wanted end inward, to the first point inside the workspace's margin (at
        // most to the middle of the image).
        let first = to_px(p.border_pull_inside_m);
        let deepest = 0.5 * if nu != 0.0 { w as f64 } else { h as f64 };
        let mut t = first;
        let end = loop {
            let q = Pixel::new(bu + nu * t, bv + nv * t);
            if inside(&q) {
                break q;
            }
            t += 1.0;
            if t > deepest {
                return Err(PushError::NoRoomBehind {
                    u: from.u,
                    v: from.v,
                }
                .into());
            }
        };
        let plane = support.plane();
        let support_at = |q: &Pixel| -> f64 {
            if let Some((iu, iv)) = q.to_index(w, h) {
                let d = support.depth_at(iu, iv);
                if d.is_finite() {
                    return d as f64;
                }
            }
            if let Some(d) = plane.map(|pl| pl.depth_at(k, q.u, q.v))
                && d.is_finite()
                && d > 0.0
            {
                return d;
            }
            let (cu, cv) = (
                q.u.clamp(0.0, (w - 1) as f64) as u32,
                q.v.clamp(0.0, (h - 1) as f64) as u32,
            );
            let d = support.depth_at(cu, cv);
            if d.is_finite() { d as f64 } else { bg_s as f64 }
        };
        let start_camera_m = k.deproject(start.u, start.v, support_at(&start) - p.push_height_m)?;
        let end_camera_m = k.deproject(end.u, end.v, support_at(&end) - p.push_height_m)?;
        crate::planner::assemble(
            frame,
            (from, start, end),
            (start_camera_m, end_camera_m),
            p.push_height_m,
            false,
            fs,
            p.keep_distance_map,
        )
    }
}

/// One direction's geometry, pixels along the direction from the origin.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    dir: (f64, f64),
    back: f64,
    front: f64,
    start: Option<f64>,
    travel: f64,
}

impl PushPlanner for SingulatingPush {
    fn plan(&self, frame: &RgbdFrame, from: Pixel) -> Result<PushPlan, Error> {
        let p = &self.params;
        let (w, h) = (frame.width(), frame.height());
        let outside = || PushError::OriginOutside {
            u: from.u,
            v: from.v,
        };
        let (su, sv) = from.to_index(w, h).ok_or_else(outside)?;
        if !frame.in_workspace(su, sv) {
            return Err(outside().into());
        }
        if p.border_pull_behind_m > 0.0
            && let Some(cut) =
                crate::image_border_cut(frame, from, p.free_tolerance_m, p.border_step_m)?
        {
            return self.pull_into_view(frame, from, &cut);
        }
        // The distance map is needed for the corridors.
        let fs = free_space_with(frame, p.free_tolerance_m, true)?;
        let support = frame.support()?;
        let depth = frame.depth();
        let k = frame.intrinsics();
        let bg_s = support.depth_at(su, sv);
        if bg_s.is_nan() {
            return Err(PushError::UnknownSupport(su, sv).into());
        }
        let to_px = |m: f64| k.metres_to_pixels(m, bg_s as f64);
        let ws_margin = to_px(p.workspace_margin_m);
        let bounds = fs.bounds;
        // Height above the support (NaN: unknown) and "inside the workspace with the margin".
        let height = |u: f64, v: f64| -> f32 {
            match Pixel::new(u, v).to_index(w, h) {
                Some((iu, iv)) => support.depth_at(iu, iv) - depth.at(iu, iv),
                None => f32::NAN,
            }
        };
        let inside = |u: f64, v: f64| {
            u >= bounds.u0 as f64 + ws_margin
                && v >= bounds.v0 as f64 + ws_margin
                && u < bounds.u1 as f64 - ws_margin
                && v < bounds.v1 as f64 - ws_margin
                && Pixel::new(u, v)
                    .to_index(w, h)
                    .is_some_and(|(iu, iv)| frame.in_workspace(iu, iv))
        };
        let free_at = |u: f64, v: f64| height(u, v).abs() <= p.free_tolerance_m as f32;
        // Outside the workspace but within `outside_start_m` of it, on bare support the camera
        // sees.
        let out_px = to_px(p.outside_start_m);
        let near_outside = |u: f64, v: f64| {
            out_px > 0.0
                && u >= bounds.u0 as f64 - out_px
                && v >= bounds.v0 as f64 - out_px
                && u < bounds.u1 as f64 + out_px
                && v < bounds.v1 as f64 + out_px
                && free_at(u, v)
        };
        let edt = |u: f64, v: f64| -> f64 {
            Pixel::new(u, v)
                .to_index(w, h)
                .map_or(0.0, |(iu, iv)| fs.distance[(iv * w + iu) as usize] as f64)
        };
        let finger = to_px(p.finger_half_m).max(1.0);
        let palm = to_px(p.palm_half_length_m);
        let corridor = to_px(p.corridor_half_width_m).max(1.0);
        let push_px = to_px(p.push_distance_m);
        let behind_px = to_px(p.max_behind_m).ceil() as i64;
        let extent_px = to_px(p.max_extent_m).ceil() as i64;
        let tip_limit = (p.push_height_m - 0.003) as f32;
        let palm_limit = (p.push_height_m + p.palm_height_m - 0.005) as f32;
        // The closed fingers at (u, v) reach push height, and the palm across `dir` clears.
        let start_fits = |u: f64, v: f64, dir: (f64, f64)| -> bool {
            if !(inside(u, v) || near_outside(u, v)) {
                return false;
            }
            let perp = (-dir.1, dir.0);
            if !fingers_clear(frame, support, (u, v), dir, finger.ceil() as i64, tip_limit) {
                return false;
            }
            let l = palm.ceil() as i64;
            for b in -l..=l {
                for a in [-1i64, 0, 1] {
                    let hh = height(
                        u + a as f64 * dir.0 + b as f64 * perp.0,
                        v + a as f64 * dir.1 + b as f64 * perp.1,
                    );
                    // Unknown depth under the palm is not held against it (it is above the
                    // fingers' own footprint, which must be known).
                    if hh >= palm_limit {
                        return false;
                    }
                }
            }
            true
        };

        let mut options = Vec::with_capacity(p.directions);
        for d in 0..p.directions {
            let th = d as f64 * std::f64::consts::TAU / p.directions as f64;
            let dir = (th.cos(), th.sin());
            let at = |t: f64| (from.u + t * dir.0, from.v + t * dir.1);
            // Back edge: the first free pixel behind the origin.
            let Some(back) = (1..=extent_px).map(|t| t as f64).find(|&t| {
                let (u, v) = at(-t);
                free_at(u, v)
            }) else {
                continue;
            };
            // Start: the first place behind the back edge where the fingers fit. Outside the
            // workspace, the way in from there to the back edge must be bare support as well
            // (below the fingertips, depth known): no wall or unseen step is swept through.
            let way_in_clear = |t: f64| {
                (back.ceil() as i64..t.floor() as i64).all(|s| {
                    let (u, v) = at(-(s as f64));
                    inside(u, v) || height(u, v) < tip_limit
                })
            };
            let start = (0..=behind_px)
                .map(|t| back + finger + t as f64)
                .find(|&t| {
                    let (u, v) = at(-t);
                    start_fits(u, v, dir) && (inside(u, v) || way_in_clear(t))
                });
            // Front edge, then the free corridor ahead of it.
            let Some(front) = (1..=extent_px).map(|t| t as f64).find(|&t| {
                let (u, v) = at(t);
                free_at(u, v)
            }) else {
                continue;
            };
            // The fallback start (no safe one) must still be a place the robot can reach.
            if start.is_none() {
                let (u, v) = at(-(back + finger));
                if !inside(u, v) {
                    continue;
                }
            }
            let mut travel = 0.0;
            let t0 = front + corridor;
            while travel < push_px {
                let (u, v) = at(t0 + travel + 1.0);
                if !inside(u, v) || edt(u, v) < corridor {
                    break;
                }
                travel += 1.0;
            }
            options.push(Candidate {
                dir,
                back,
                front,
                start,
                travel,
            });
        }
        // The target runs on past the workspace's edge (object pixels all the way from the
        // origin to beyond it): it goes back in, within 30 degrees of that edge's inward
        // normal, when such a direction has a start outside.
        if out_px > 0.0
            && let Some(n) = [(-1.0, 0.0), (1.0, 0.0), (0.0, -1.0), (0.0, 1.0)]
                .into_iter()
                .find(|&(du, dv): &(f64, f64)| {
                    (1..=extent_px)
                        .map(|t| (from.u + t as f64 * du, from.v + t as f64 * dv))
                        .take_while(|&(u, v)| !free_at(u, v))
                        .any(|(u, v)| {
                            u < bounds.u0 as f64
                                || v < bounds.v0 as f64
                                || u >= bounds.u1 as f64
                                || v >= bounds.v1 as f64
                        })
                })
        {
            let back_in = |c: &Candidate| {
                c.start.is_some_and(|t| {
                    let (u, v) = (from.u - t * c.dir.0, from.v - t * c.dir.1);
                    !inside(u, v)
                }) && -(c.dir.0 * n.0 + c.dir.1 * n.1) >= 0.866
            };
            if options.iter().any(back_in) {
                options.retain(back_in);
            }
        }
        // Best: a safe start, then the longest corridor (capped at the push distance), then the
        // nearest front edge (nothing touching the target ahead: the target leaves its
        // neighbours instead of pushing them along), then the shortest way behind it; ties keep
        // the first direction.
        let best = options.iter().copied().reduce(|a, b| {
            let key = |c: &Candidate| (c.start.is_some(), c.travel.min(push_px));
            let (ka, kb) = (key(&a), key(&b));
            let better = (kb.0 && !ka.0)
                || (kb.0 == ka.0 && kb.1 > ka.1 + 0.5)
                || (kb.0 == ka.0
                    && (kb.1 - ka.1).abs() <= 0.5
                    && (b.front + b.back) < (a.front + a.back) - 0.5);
            if better { b } else { a }
        });
        let Some(best) = best else {
            // No direction has both edges of the target in reach: the paper's push toward the
            // freest point, with the same height and free-space tolerance.
            return crate::FreestPointPush::new(crate::PushParams {
                free_tolerance_m: p.free_tolerance_m,
                push_height_m: p.push_height_m,
                keep_distance_map: p.keep_distance_map,
                ..Default::default()
            })?
            .plan(frame, from);
        };
        let safe = best.start.is_some() && best.travel >= 1.0;
        let start_t = best.start.unwrap_or(best.back + finger);
        let push_len = start_t - best.back + finger + best.travel.min(push_px).max(to_px(0.01));
        let start = Pixel::new(from.u - start_t * best.dir.0, from.v - start_t * best.dir.1);
        let mut len = push_len;
        let end_at = |l: f64| Pixel::new(start.u + l * best.dir.0, start.v + l * best.dir.1);
        // A push back in from outside the workspace ends wherever it brings the fingers closer
        // to the workspace (the margin's job, keeping the target off the edge, is done: the
        // target lies ahead of the fingers, farther in).
        let gap = |p: Pixel| {
            let du = (bounds.u0 as f64 - p.u)
                .max(p.u - bounds.u1 as f64)
                .max(0.0);
            let dv = (bounds.v0 as f64 - p.v)
                .max(p.v - bounds.v1 as f64)
                .max(0.0);
            du.hypot(dv)
        };
        let from_outside = !start
            .to_index(w, h)
            .is_some_and(|(iu, iv)| frame.in_workspace(iu, iv));
        let ends_well = |e: Pixel| {
            inside(e.u, e.v)
                || (from_outside && e.to_index(w, h).is_some() && gap(e) < gap(start) - 0.5)
        };
        while len > 0.0 && !ends_well(end_at(len)) {
            len -= 1.0;
        }
        let end = end_at(len.max(0.0));
        let height_point = |px: &Pixel| -> Result<dispick_core::Point3<f64>, Error> {
            let (iu, iv) = px
                .to_index(w, h)
                .ok_or(PushError::OriginOutside { u: px.u, v: px.v })?;
            let bg = support.depth_at(iu, iv);
            let bg = if bg.is_nan() { bg_s } else { bg };
            k.deproject(px.u, px.v, bg as f64 - p.push_height_m)
        };
        let start_camera_m = height_point(&start)?;
        let end_camera_m = height_point(&end)?;
        crate::planner::assemble(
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

#[cfg(test)]
mod tests {
    use super::*;
    use dispick_core::{Background, CameraIntrinsics, DepthImage, RgbImage};

    /// A pixel rectangle u0, v0, u1, v1 (exclusive ends).
    type Rect = (u32, u32, u32, u32);

    /// A 0.6 m top-down view (1 px ≈ 2 mm) with blocks of the given tops (camera depth) at the
    /// given pixel rectangles, on the table at 0.6 m.
    fn height_field(blocks: &[(Rect, f32)]) -> RgbdFrame {
        let (w, h) = (300u32, 300u32);
        let k = CameraIntrinsics::new(300.0, 300.0, 149.5, 149.5, w, h).unwrap();
        let mut z = vec![0.6f32; (w * h) as usize];
        for &((u0, v0, u1, v1), top) in blocks {
            for v in v0..v1 {
                for u in u0..u1 {
                    z[(v * w + u) as usize] = top;
                }
            }
        }
        RgbdFrame::new(
            RgbImage::new(w, h),
            DepthImage::from_metres(w, h, z).unwrap(),
            k,
        )
        .unwrap()
        .with_background(Background::Constant(0.6))
        .unwrap()
    }

    /// [`height_field`] with boxes 4 cm high at the given pixel squares.
    fn scene(boxes: &[(u32, u32, u32, u32)]) -> RgbdFrame {
        let b: Vec<_> = boxes.iter().map(|&r| (r, 0.56)).collect();
        height_field(&b)
    }

    #[test]
    fn pushes_the_target_away_from_its_neighbours_a_short_way() {
        // Target at the centre, neighbours touching it on the left, above and below: the only
        // free corridor is to the right (+u).
        let f = scene(&[
            (140, 140, 160, 160),
            (115, 140, 140, 160),
            (140, 115, 160, 140),
            (140, 160, 160, 185),
        ]);
        let plan = SingulatingPush::default()
            .plan(&f, Pixel::new(150.0, 150.0))
            .unwrap();
        let (du, dv) = (plan.end.u - plan.start.u, plan.end.v - plan.start.v);
        let show = format!("{:?} -> {:?}, safe {}", plan.start, plan.end, plan.safe);
        // Toward the free side (+u), within 45 degrees.
        assert!(du > 0.0 && du > dv.abs(), "{show}");
        // The fingers go down behind the target, on bare table.
        assert!(plan.safe && plan.start.u < 140.0, "{show}");
        // A short push: about the push distance plus the gap behind, not across the table.
        assert!(plan.length_m < 0.15, "{}", plan.length_m);
        assert!(plan.end.u > 150.0, "{show}");
    }

    #[test]
    fn bad_parameters_and_origins_are_errors() {
        let bad = SingulateParams {
            directions: 2,
            ..Default::default()
        };
        assert!(SingulatingPush::new(bad).is_err());
        let nan = SingulateParams {
            push_distance_m: f64::NAN,
            ..Default::default()
        };
        assert!(SingulatingPush::new(nan).is_err());
        let f = scene(&[(140, 140, 160, 160)]);
        assert!(
            SingulatingPush::default()
                .plan(&f, Pixel::new(-5.0, 10.0))
                .is_err()
        );
    }

    /// The 0.6 m view with a workspace inset 10 pixels from the image border.
    fn inset(f: RgbdFrame) -> RgbdFrame {
        let ws =
            dispick_core::Workspace::Rect(dispick_core::PixelRect::new(10, 10, 290, 290).unwrap());
        f.with_workspace(ws).unwrap()
    }

    /// `scene` with a workspace rectangle and, optionally, a wall 10 cm high just outside it.
    fn scene_in_workspace(
        boxes: &[(u32, u32, u32, u32)],
        ws: dispick_core::PixelRect,
        wall: Option<(u32, u32, u32, u32)>,
    ) -> RgbdFrame {
        let mut b: Vec<_> = wall.into_iter().map(|r| (r, 0.5)).collect();
        b.extend(boxes.iter().map(|&r| (r, 0.56)));
        height_field(&b)
            .with_workspace(dispick_core::Workspace::Rect(ws))
            .unwrap()
    }

    #[test]
    fn an_object_across_the_workspace_edge_is_pushed_back_in_from_beyond_it() {
        // Workspace u in [100, 250); a box u 85..115 (mostly outside, 4 cm high), the only
        // object. From the pixels the workspace holds of it, the push starts on the bare table
        // outside the workspace and ends inside it.
        let ws = dispick_core::PixelRect::new(100, 50, 250, 250).unwrap();
        let f = scene_in_workspace(&[(85, 140, 115, 160)], ws, None);
        let plan = SingulatingPush::default()
            .plan(&f, Pixel::new(108.0, 150.0))
            .unwrap();
        let show = format!("{:?} -> {:?}, safe {}", plan.start, plan.end, plan.safe);
        assert!(plan.safe && plan.start.u < 85.0, "{show}");
        assert!(
            plan.end.u >= 100.0 && plan.end.u > plan.start.u + 30.0,
            "{show}"
        );
        // Only inside the workspace: no safe push (the target cannot be driven in from inside).
        let inside_only = SingulatingPush::new(SingulateParams {
            outside_start_m: 0.0,
            ..Default::default()
        })
        .unwrap()
        .plan(&f, Pixel::new(108.0, 150.0))
        .unwrap();
        assert!(
            !inside_only.safe || inside_only.start.u >= 100.0,
            "{inside_only:?}"
        );
        // A wall along the workspace's edge (a bin): no start past it.
        let walled = scene_in_workspace(&[(85, 140, 115, 160)], ws, Some((70, 50, 80, 250)));
        let plan = SingulatingPush::default()
            .plan(&walled, Pixel::new(108.0, 150.0))
            .unwrap();
        assert!(plan.start.u >= 80.0, "{:?} -> {:?}", plan.start, plan.end);
    }

    #[test]
    fn an_object_the_image_border_cuts_is_pulled_into_view() {
        // A box running off the top of the image (rows 0..25), a neighbour clear of the border.
        let f = inset(scene(&[(120, 0, 180, 25), (200, 150, 230, 180)]));
        let plan = SingulatingPush::default()
            .plan(&f, Pixel::new(150.0, 15.0))
            .unwrap();
        let show = format!("{:?} -> {:?}", plan.start, plan.end);
        // Down past the border (0.10 m ≈ 50 px at 0.6 m), level with the box's middle.
        assert!((plan.start.u - 149.5).abs() < 1.0, "{show}");
        assert!(plan.start.v < -40.0, "{show}");
        // Straight in, ending 6 cm (≈ 30 px) inside the border, inside the workspace.
        assert!((plan.end.u - plan.start.u).abs() < 1e-9, "{show}");
        assert!(plan.end.v > 25.0 && plan.end.v < 45.0, "{show}");
        assert!(!plan.safe, "the start is not seen: {show}");
        // The camera points sit on the support plane's extension, at push height.
        assert!(
            (plan.start_camera_m.z - 0.58).abs() < 1e-6,
            "{:?}",
            plan.start_camera_m
        );
        assert!(plan.start_camera_m.y < -0.09, "{:?}", plan.start_camera_m);
        assert!((plan.length_m - (plan.end_camera_m - plan.start_camera_m).norm()).abs() < 1e-12);
        // The neighbour, clear of the border, gets the ordinary singulating push.
        let other = SingulatingPush::default()
            .plan(&f, Pixel::new(215.0, 165.0))
            .unwrap();
        assert!(other.start.v >= 0.0 && other.end.v >= 0.0, "{other:?}");
        // Off, the box at the border is pushed like any other (never from outside the image).
        let off = SingulatingPush::new(SingulateParams {
            border_pull_behind_m: 0.0,
            ..Default::default()
        })
        .unwrap();
        if let Ok(p) = off.plan(&f, Pixel::new(150.0, 15.0)) {
            assert!(p.start.v >= 0.0, "{p:?}");
        }
    }

    #[test]
    fn each_border_pulls_inward() {
        let f = inset(scene(&[
            (0, 130, 20, 170),
            (280, 60, 300, 90),
            (100, 285, 130, 300),
        ]));
        let s = SingulatingPush::default();
        let left = s.plan(&f, Pixel::new(15.0, 150.0)).unwrap();
        assert!(left.start.u < 0.0 && left.end.u > 20.0, "{left:?}");
        assert!((left.start.v - 149.5).abs() < 1.0, "{left:?}");
        let right = s.plan(&f, Pixel::new(285.0, 75.0)).unwrap();
        assert!(right.start.u > 299.0 && right.end.u < 280.0, "{right:?}");
        let bottom = s.plan(&f, Pixel::new(115.0, 287.0)).unwrap();
        assert!(bottom.start.v > 299.0 && bottom.end.v < 285.0, "{bottom:?}");
    }
}
