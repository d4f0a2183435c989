//! Objects the image border cuts, and the push that brings one into view.
//!
//! An object that lies partly past the image border is planned on from the part the camera
//! sees, so a grasp there closes on a sliver of it, far from its centre of mass (in the
//! simulator 60 % of such grasps failed, against 6 % elsewhere: docs/EXPERIMENTS.md). No push
//! that starts inside the image can help: the object's back is out of view. The pull here
//! lowers the closed fingers past the border, beyond the object, and pushes it back toward the
//! middle until its far side is inside the view. Where the fingers go down is not seen, so the
//! plan is never marked safe: the robot's guarded descent is what stops it on an unseen object.

use crate::planner::PushError;
use dispick_core::{Error, Pixel, RgbdFrame};
use std::collections::VecDeque;

/// A side of the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageSide {
    /// Row 0.
    Top,
    /// The last row.
    Bottom,
    /// Column 0.
    Left,
    /// The last column.
    Right,
}

impl ImageSide {
    /// Unit direction from this border into the image, pixels (u, v).
    pub fn inward(self) -> (f64, f64) {
        match self {
            ImageSide::Top => (0.0, 1.0),
            ImageSide::Bottom => (0.0, -1.0),
            ImageSide::Left => (1.0, 0.0),
            ImageSide::Right => (-1.0, 0.0),
        }
    }
}

/// The depth segment of an object that reaches an image border.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BorderCut {
    /// The border it reaches (the one it touches along the most pixels).
    pub side: ImageSide,
    /// First and last coordinate of its pixels on that border row or column (u for top and
    /// bottom, v for left and right).
    pub span: (u32, u32),
    /// How far it reaches into the image from that border, pixels.
    pub reach_px: u32,
    /// Its pixel count.
    pub pixels: usize,
}

/// Fewest segment pixels on the border for an object to count as cut (a pixel or two of a
/// rounded side that grazes the border is not a cut object).
const MIN_BORDER_PIXELS: usize = 3;

/// How far along the border, past either end of the object's run, bare support is looked for.
const SUPPORT_BESIDE_PX: u32 = 6;

/// The depth segment under `from` — 4-connected pixels more than `free_tolerance_m` above the
/// support whose depths differ by at most `step_m` from a neighbour's — and the image border it
/// reaches, if any (`None` when it reaches none, when no object pixel lies within 3 pixels of
/// `from`, or when the border shows no bare support within 6 pixels of either end of the
/// segment's run along it: a wall, not an object lying on the support). The whole image counts, not only the workspace: the border is where the camera's
/// view ends.
pub fn image_border_cut(
    frame: &RgbdFrame,
    from: Pixel,
    free_tolerance_m: f64,
    step_m: f64,
) -> Result<Option<BorderCut>, Error> {
    if !(free_tolerance_m.is_finite() && free_tolerance_m >= 0.0) {
        return Err(dispick_core::ParamError::new(
            "free_tolerance_m",
            format!("must be finite and non-negative, got {free_tolerance_m}"),
        )
        .into());
    }
    if !(step_m.is_finite() && step_m > 0.0) {
        return Err(dispick_core::ParamError::new(
            "step_m",
            format!("must be finite and positive, got {step_m}"),
        )
        .into());
    }
    let (w, h) = (frame.width(), frame.height());
    let Some((u0, v0)) = from.to_index(w, h) else {
        return Err(PushError::OriginOutside {
            u: from.u,
            v: from.v,
        }
        .into());
    };
    let support = frame.support()?;
    let depth = frame.depth();
    let tol = free_tolerance_m as f32;
    let is_object = |u: u32, v: u32| support.depth_at(u, v) - depth.at(u, v) > tol;
    // The seed: `from`, or the nearest object pixel within 3 pixels.
    let mut seed = None;
    'search: for r in 0..=3i64 {
        for dv in -r..=r {
            for du in -r..=r {
                if du.abs().max(dv.abs()) != r {
                    continue;
                }
                let (u, v) = (u0 as i64 + du, v0 as i64 + dv);
                if u >= 0 && v >= 0 && u < w as i64 && v < h as i64 && is_object(u as u32, v as u32)
                {
                    seed = Some((u as u32, v as u32));
                    break 'search;
                }
            }
        }
    }
    let Some(seed) = seed else {
        return Ok(None);
    };
    let idx = |u: u32, v: u32| (v as usize) * (w as usize) + u as usize;
    let mut seen = vec![false; (w as usize) * (h as usize)];
    let mut queue = VecDeque::new();
    seen[idx(seed.0, seed.1)] = true;
    queue.push_back(seed);
    let step = step_m as f32;
    // Per side: pixels on it, first and last coordinate along it; and the region's extent.
    let mut touch = [(0usize, u32::MAX, 0u32); 4];
    let (mut vmin, mut vmax, mut umin, mut umax) = (h, 0u32, w, 0u32);
    let mut pixels = 0usize;
    while let Some((u, v)) = queue.pop_front() {
        pixels += 1;
        (vmin, vmax, umin, umax) = (vmin.min(v), vmax.max(v), umin.min(u), umax.max(u));
        for (s, on, along) in [
            (0, v == 0, u),
            (1, v + 1 == h, u),
            (2, u == 0, v),
            (3, u + 1 == w, v),
        ] {
            if on {
                let t = &mut touch[s];
                *t = (t.0 + 1, t.1.min(along), t.2.max(along));
            }
        }
        let z = depth.at(u, v);
        let neighbours = [
            (u.wrapping_sub(1), v),
            (u + 1, v),
            (u, v.wrapping_sub(1)),
            (u, v + 1),
        ];
        for (nu, nv) in neighbours {
            if nu >= w || nv >= h || seen[idx(nu, nv)] {
                continue;
            }
            if is_object(nu, nv) && (depth.at(nu, nv) - z).abs() <= step {
                seen[idx(nu, nv)] = true;
                queue.push_back((nu, nv));
            }
        }
    }
    // The side touched along the most pixels (the first of equals).
    let s = (1..4).fold(0, |b, i| if touch[i].0 > touch[b].0 { i } else { b });
    let (count, lo, hi) = touch[s];
    if count < MIN_BORDER_PIXELS {
        return Ok(None);
    }
    // What runs off the image must lie on the support: bare support on the border beside the
    // run, at one end at least (a bin wall along the border has none, nor anything that fills
    // the border from corner to corner).
    let along_len = if s < 2 { w } else { h };
    let border_px = |t: u32| match s {
        0 => (t, 0),
        1 => (t, h - 1),
        2 => (0, t),
        _ => (w - 1, t),
    };
    let free = |t: u32| {
        let (u, v) = border_px(t);
        (support.depth_at(u, v) - depth.at(u, v)).abs() <= tol
    };
    let before = (lo.saturating_sub(SUPPORT_BESIDE_PX)..lo).any(free);
    let after = (hi + 1..(hi + 1 + SUPPORT_BESIDE_PX).min(along_len)).any(free);
    if !(before || after) {
        return Ok(None);
    }
    let (side, reach_px) = match s {
        0 => (ImageSide::Top, vmax + 1),
        1 => (ImageSide::Bottom, h - vmin),
        2 => (ImageSide::Left, umax + 1),
        _ => (ImageSide::Right, w - umin),
    };
    Ok(Some(BorderCut {
        side,
        span: (lo, hi),
        reach_px,
        pixels,
    }))
}
