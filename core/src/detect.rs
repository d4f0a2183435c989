//! Automatic workspace: the visible extent of the support, the walls of a bin or tray rising
//! around it, and the interior kept a wall margin away from them.
//!
//! The support (the frame's [`crate::Background`], by default the RANSAC plane) is seen where the
//! depth lies within a band of it. Those pixels are pooled into square cells, tiny isolated
//! patches are dropped, and the convex hull of the remaining floor is the candidate region. A
//! ring just outside each hull edge is then inspected: when most of its valid pixels rise above
//! the support by more than a wall height, that edge is walled (a bin or tray rim). The interior
//! is the hull shrunk by the wall margin along the walled edges (open edges, such as a table
//! running out of the picture, are not shrunk).
//!
//! Limits: the bin's floor must be visible between the objects (a completely covered floor
//! gives a hull of the visible floor only); a bin standing on a table whose surface lies within
//! the floor band (1 cm by default) of the bin floor is taken for the table.

use crate::error::{Error, ParamError, Result};
use crate::frame::RgbdFrame;
use crate::geometry::{Mask, PixelRect, Workspace, neighbours4};
use crate::quality::{from_total_order_key, select_nth_key, total_order_key};
use serde::{Deserialize, Serialize};

/// Parameters of [`detect_workspace`], metric.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct WorkspaceDetectParams {
    /// A pixel shows the support when its height above it is within this band, metres.
    pub floor_band_m: f64,
    /// A ring pixel is a wall when it rises more than this above the support, metres.
    pub wall_height_m: f64,
    /// Width of the ring inspected outside each hull edge, metres (at the support's depth).
    pub ring_m: f64,
    /// Share of a ring's valid pixels that must be wall for the edge to count as walled.
    pub wall_fraction: f64,
    /// Distance kept from a walled edge, metres (at the support's depth).
    pub wall_margin_m: f64,
    /// Floor patches smaller than this share of the largest one are dropped (noise on walls).
    pub min_patch_fraction: f64,
    /// Leave out raised regions (above `wall_height_m`) inside the region that reach the image
    /// border, with the wall margin around them: robot parts, a wall or a partly seen object at
    /// the edge of an open table.
    pub exclude_border_blobs: bool,
}

impl Default for WorkspaceDetectParams {
    fn default() -> Self {
        WorkspaceDetectParams {
            floor_band_m: 0.01,
            wall_height_m: 0.02,
            ring_m: 0.03,
            wall_fraction: 0.5,
            wall_margin_m: 0.02,
            min_patch_fraction: 0.02,
            exclude_border_blobs: true,
        }
    }
}

impl WorkspaceDetectParams {
    /// Checks every field; the error names it.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        for (n, x) in [
            ("floor_band_m", self.floor_band_m),
            ("wall_height_m", self.wall_height_m),
            ("ring_m", self.ring_m),
        ] {
            ParamError::check_positive(n, x)?;
        }
        ParamError::check_non_negative("wall_margin_m", self.wall_margin_m)?;
        for (n, x) in [
            ("wall_fraction", self.wall_fraction),
            ("min_patch_fraction", self.min_patch_fraction),
        ] {
            if !(0.0..=1.0).contains(&x) {
                return Err(ParamError::new(n, format!("must be in [0, 1], got {x}")));
            }
        }
        Ok(())
    }
}

/// What the detected region is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WorkspaceKind {
    /// Walls rise along at least half of the floor's outline: a bin or a tray.
    Bin,
    /// An open support (a table); walls, if any, along less than half of the outline.
    Table,
}

/// The result of [`detect_workspace`].
#[derive(Clone, Debug, Serialize)]
pub struct DetectedWorkspace {
    /// Bin (walled) or table (open).
    pub kind: WorkspaceKind,
    /// Convex hull of the visible floor, pixel coordinates (u, v), in order.
    pub floor_hull: Vec<[f64; 2]>,
    /// For each hull edge `i` (from vertex `i` to vertex `i + 1`), whether a wall rises along it.
    pub walled_edges: Vec<bool>,
    /// Share of the hull's perimeter that is walled (0..=1).
    pub wall_fraction: f64,
    /// Wall margin applied along the walled edges, pixels.
    pub margin_px: f64,
    /// Median support depth over the floor, metres (the pixel scale of the margins).
    pub floor_depth_m: f64,
    /// Share of the frame's valid-depth pixels that lie on the support.
    pub floor_fraction: f64,
    /// Pixels left out because a raised region there reaches the image border.
    pub border_blob_pixels: usize,
    /// Number of interior pixels.
    pub interior_pixels: usize,
    /// Bounding rectangle of the interior.
    pub bounds: PixelRect,
    /// The interior as a mask of the frame's size.
    #[serde(skip)]
    pub mask: Mask,
}

impl DetectedWorkspace {
    /// The interior as a [`Workspace`].
    pub fn workspace(&self) -> Workspace {
        Workspace::Mask(self.mask.clone())
    }

    /// Pixels of the interior's outline (interior pixels with a 4-neighbour outside), for pictures.
    pub fn outline(&self) -> Vec<(u32, u32)> {
        let m = &self.mask;
        let mut out = Vec::new();
        for v in 0..m.height() {
            for u in 0..m.width() {
                if m.get(u, v)
                    && (u == 0
                        || v == 0
                        || !m.get(u - 1, v)
                        || !m.get(u + 1, v)
                        || !m.get(u, v - 1)
                        || !m.get(u, v + 1))
                {
                    out.push((u, v));
                }
            }
        }
        out
    }
}

/// One hull edge as a half-plane `n · x >= c` (n the unit inward normal).
#[derive(Clone, Copy, Debug)]
struct HalfPlane {
    nx: f64,
    ny: f64,
    c: f64,
}

/// Detects the workspace of `frame` (inside its current workspace, if any): see the module docs.
///
/// Errors: invalid parameters, no support ([`RgbdFrame::support`]'s errors), or
/// [`Error::EmptyScene`] when no part of the frame lies on the support.
pub fn detect_workspace(
    frame: &RgbdFrame,
    params: &WorkspaceDetectParams,
) -> Result<DetectedWorkspace> {
    params.validate()?;
    let support = frame.support()?;
    let (w, h) = (frame.width(), frame.height());
    let depth = frame.depth().data();
    let sd = support.depth();
    let band = params.floor_band_m as f32;
    let wall_h = params.wall_height_m as f32;
    // Cells of b x b pixels.
    let b = ((w.min(h) as f64 / 120.0).round() as u32).clamp(2, 16);
    let (cw, ch) = (w.div_ceil(b), h.div_ceil(b));
    let mut cell_floor = vec![0u32; (cw * ch) as usize];
    let mut cell_raised = vec![0u32; (cw * ch) as usize];
    let (mut n_valid, mut n_floor) = (0usize, 0usize);
    // Support depths of every 7th floor pixel (by index), as total-order keys for the median.
    let mut floor_keys: Vec<u32> = Vec::new();
    let mut flags: Vec<u16> = Vec::with_capacity(w as usize);
    for v in 0..h {
        let r = frame.workspace_row(v);
        if r.lo >= r.hi {
            continue;
        }
        let row0 = (v * w) as usize;
        let (zr, sr) = (&depth[row0..][..w as usize], &sd[row0..][..w as usize]);
        let cell_row = ((v / b) * cw) as usize;
        let (lo, hi) = (r.lo as usize, r.hi as usize);
        // Per pixel of the row's workspace span: 1 when floor, 256 when raised (a NaN depth or
        // support gives a NaN height, which is neither). A cell's sum of at most 16 pixels
        // holds both counts, one per byte.
        let flag = |(&z, &s): (&f32, &f32)| {
            let hgt = s - z;
            u16::from(hgt.abs() <= band) | (u16::from(hgt > wall_h) << 8)
        };
        flags.clear();
        match r.mask {
            None => {
                flags.extend(zr[lo..hi].iter().zip(&sr[lo..hi]).map(flag));
                n_valid += zr[lo..hi].iter().filter(|z| !z.is_nan()).count();
            }
            Some(m) => {
                let m = &m[lo..hi];
                flags.extend(
                    zr[lo..hi]
                        .iter()
                        .zip(&sr[lo..hi])
                        .zip(m)
                        .map(|(p, &k)| flag(p) * u16::from(k)),
                );
                n_valid += zr[lo..hi]
                    .iter()
                    .zip(m)
                    .filter(|&(z, &k)| k && !z.is_nan())
                    .count();
            }
        }
        for cx in r.lo / b..=(r.hi - 1) / b {
            let (u0, u1) = ((cx * b).max(r.lo) as usize, (cx * b + b).min(r.hi) as usize);
            let sum: u16 = flags[u0 - lo..u1 - lo].iter().sum();
            let (nf, nr) = (u32::from(sum & 0xff), u32::from(sum >> 8));
            n_floor += nf as usize;
            cell_raised[cell_row + cx as usize] += nr;
            cell_floor[cell_row + cx as usize] += nf;
        }
        // The floor pixels whose index is a multiple of 7.
        for u in ((7 - row0 % 7) % 7..w as usize).step_by(7) {
            if (sr[u] - zr[u]).abs() <= band && r.contains(u as u32) {
                floor_keys.push(total_order_key(sr[u]));
            }
        }
    }
    // A cell is floor when at least half of its pixels are.
    let cell_px = |cu: u32, cv: u32| (w - cu * b).min(b) * (h - cv * b).min(b);
    let mut is_floor: Vec<bool> = (0..cw * ch)
        .map(|i| 2 * cell_floor[i as usize] >= cell_px(i % cw, i / cw))
        .collect();
    drop_small_patches(&mut is_floor, cw, ch, params.min_patch_fraction);
    let mut pts: Vec<[f64; 2]> = Vec::new();
    for cv in 0..ch {
        let row = &is_floor[(cv * cw) as usize..((cv + 1) * cw) as usize];
        let (Some(l), Some(r)) = (row.iter().position(|&x| x), row.iter().rposition(|&x| x)) else {
            continue;
        };
        let y0 = (cv * b) as f64 - 0.5;
        let y1 = ((cv * b + b).min(h)) as f64 - 0.5;
        let x0 = (l as u32 * b) as f64 - 0.5;
        let x1 = ((r as u32 * b + b).min(w)) as f64 - 0.5;
        pts.extend([[x0, y0], [x0, y1], [x1, y0], [x1, y1]]);
    }
    let hull = convex_hull(pts);
    let m = floor_keys.len() / 2;
    let floor_key = select_nth_key(&mut floor_keys, m).filter(|_| hull.len() >= 3);
    let Some(floor_key) = floor_key else {
        return Err(Error::EmptyScene(
            "no part of the frame lies on the support: cannot detect a workspace".into(),
        ));
    };
    // The median of the sampled floor depths (the upper middle).
    let floor_depth = from_total_order_key(floor_key) as f64;
    let k = frame.intrinsics();
    let to_px = |m: f64| m * k.fx.min(k.fy) / floor_depth;
    let planes = half_planes(&hull);
    let n_edges = planes.len();

    // Walls: ring pixels outside the hull, each assigned to its most violated edge.
    let ring_px = to_px(params.ring_m).max(1.0);
    let ring_margins = vec![-ring_px; n_edges];
    let zero = vec![0.0; n_edges];
    let (mut ring_total, mut ring_valid, mut ring_wall) = (
        vec![0usize; n_edges],
        vec![0usize; n_edges],
        vec![0usize; n_edges],
    );
    // The hull's columns in each row (no margins).
    let hull_rows: Vec<Option<(u32, u32)>> = (0..h)
        .map(|v| row_interval(&planes, &zero, v as f64, w))
        .collect();
    for v in 0..h {
        let Some((a, z)) = row_interval(&planes, &ring_margins, v as f64, w) else {
            continue;
        };
        // The ring's columns are those of [a, z] outside the hull's [l, r].
        let (l, r) = hull_rows[v as usize].unwrap_or((u32::MAX, u32::MAX - 1));
        let ws = frame.workspace_row(v);
        for u in (a..(z + 1).min(l)).chain((r + 1).max(a)..z + 1) {
            if !ws.contains(u) {
                continue;
            }
            let (x, y) = (u as f64, v as f64);
            let mut e = 0;
            let mut worst = f64::INFINITY;
            for (j, p) in planes.iter().enumerate() {
                let s = p.nx * x + p.ny * y - p.c;
                if s < worst {
                    worst = s;
                    e = j;
                }
            }
            ring_total[e] += 1;
            let i = (v * w + u) as usize;
            let zd = depth[i];
            if !zd.is_nan() {
                ring_valid[e] += 1;
                if sd[i] - zd > wall_h {
                    ring_wall[e] += 1;
                }
            }
        }
    }
    let walled: Vec<bool> = (0..n_edges)
        .map(|e| {
            ring_total[e] > 0
                && ring_valid[e] * 10 >= ring_total[e] * 3
                && ring_wall[e] as f64 >= params.wall_fraction * ring_valid[e] as f64
        })
        .collect();
    let edge_len = |e: usize| {
        let (p, q) = (hull[e], hull[(e + 1) % hull.len()]);
        (q[0] - p[0]).hypot(q[1] - p[1])
    };
    let perimeter: f64 = (0..n_edges).map(edge_len).sum();
    let walled_len: f64 = (0..n_edges).filter(|&e| walled[e]).map(edge_len).sum();
    let wall_fraction = if perimeter > 0.0 {
        walled_len / perimeter
    } else {
        0.0
    };
    let margin_px = to_px(params.wall_margin_m);
    // The hull shrunk by `margin` along the walled edges, inside the frame's workspace; and its
    // number of pixels.
    let build = |margin: f64| {
        let margins: Vec<f64> = walled
            .iter()
            .map(|&wl| if wl { margin } else { 0.0 })
            .collect();
        let mut m = Mask::filled(w, h, false);
        let mut n = 0usize;
        for (v, out) in m.data_mut().chunks_exact_mut(w as usize).enumerate() {
            let Some((a, z)) = row_interval(&planes, &margins, v as f64, w) else {
                continue;
            };
            let ws = frame.workspace_row(v as u32);
            let (a, z1) = (a.max(ws.lo) as usize, (z + 1).min(ws.hi) as usize);
            if a >= z1 {
                continue;
            }
            match ws.mask {
                None => {
                    out[a..z1].fill(true);
                    n += z1 - a;
                }
                Some(k) => {
                    out[a..z1].copy_from_slice(&k[a..z1]);
                    n += k[a..z1].iter().filter(|&&x| x).count();
                }
            }
        }
        (m, n)
    };
    let (mut mask, mut n_in) = build(margin_px);
    let mut margin_used = margin_px;
    if n_in == 0 {
        (mask, n_in) = build(0.0);
        margin_used = 0.0;
    }
    let mut border_blob_pixels = 0;
    if params.exclude_border_blobs {
        // Seeds and flood inside the hull without margins (the margins keep the interior off the
        // border), the cut inside the interior.
        let in_hull = |u: u32, v: u32| {
            hull_rows[v as usize].is_some_and(|(l, r)| u >= l && u <= r) && frame.in_workspace(u, v)
        };
        let blob = border_blobs(&in_hull, &cell_raised, b, cw, ch, (w, h), &cell_px);
        // The blob cells dilated by r cells (a square), one direction at a time.
        let r = (margin_used / b as f64).ceil() as usize;
        let (cwu, chu) = (cw as usize, ch as usize);
        let mut wide = vec![false; blob.len()];
        for (i, _) in blob.iter().enumerate().filter(|(_, x)| **x) {
            let (x, y) = (i % cwu, i / cwu);
            wide[y * cwu + x.saturating_sub(r)..=y * cwu + (x + r).min(cwu - 1)].fill(true);
        }
        let mut cut = vec![false; blob.len()];
        for (i, _) in wide.iter().enumerate().filter(|(_, x)| **x) {
            let (x, y) = (i % cwu, i / cwu);
            for yy in y.saturating_sub(r)..=(y + r).min(chu - 1) {
                cut[yy * cwu + x] = true;
            }
        }
        // Every interior pixel of a cut cell leaves the interior.
        for (v, out) in mask.data_mut().chunks_exact_mut(w as usize).enumerate() {
            let cut_row = &cut[(v as u32 / b * cw) as usize..][..cw as usize];
            for (cx, _) in cut_row.iter().enumerate().filter(|(_, c)| **c) {
                let u0 = cx * b as usize;
                let u1 = (u0 + b as usize).min(w as usize);
                for o in &mut out[u0..u1] {
                    border_blob_pixels += usize::from(*o);
                    *o = false;
                }
            }
        }
        if border_blob_pixels == n_in {
            return Err(Error::EmptyScene(
                "everything inside the support's outline is a raised region reaching the image \
                 border"
                    .into(),
            ));
        }
        n_in -= border_blob_pixels;
    }
    let bounds = mask
        .bounds()
        .ok_or_else(|| Error::EmptyScene("the detected workspace holds no pixel".into()))?;
    Ok(DetectedWorkspace {
        kind: if wall_fraction >= 0.5 {
            WorkspaceKind::Bin
        } else {
            WorkspaceKind::Table
        },
        floor_hull: hull,
        walled_edges: walled,
        wall_fraction,
        margin_px: margin_used,
        floor_depth_m: floor_depth,
        floor_fraction: n_floor as f64 / n_valid.max(1) as f64,
        border_blob_pixels,
        interior_pixels: n_in,
        bounds,
        mask,
    })
}

/// Cells of raised regions inside `inside` (tested at the cell centres) that are 4-connected to a raised cell on the image
/// border (a cell is raised when at least half of its pixels are).
fn border_blobs(
    inside: &dyn Fn(u32, u32) -> bool,
    cell_raised: &[u32],
    b: u32,
    cw: u32,
    ch: u32,
    (w, h): (u32, u32),
    cell_px: &dyn Fn(u32, u32) -> u32,
) -> Vec<bool> {
    let n = (cw * ch) as usize;
    let ok: Vec<bool> = (0..n as u32)
        .map(|i| {
            let (x, y) = (i % cw, i / cw);
            let (cu, cv) = ((x * b + b / 2).min(w - 1), (y * b + b / 2).min(h - 1));
            2 * cell_raised[i as usize] >= cell_px(x, y) && inside(cu, cv)
        })
        .collect();
    let mut seen = vec![false; n];
    let mut stack: Vec<u32> = (0..n as u32)
        .filter(|&i| {
            let (x, y) = (i % cw, i / cw);
            ok[i as usize] && (x == 0 || y == 0 || x + 1 == cw || y + 1 == ch)
        })
        .collect();
    for &i in &stack {
        seen[i as usize] = true;
    }
    while let Some(i) = stack.pop() {
        let (x, y) = (i % cw, i / cw);
        let mut nb = Vec::with_capacity(4);
        if x > 0 {
            nb.push(i - 1);
        }
        if x + 1 < cw {
            nb.push(i + 1);
        }
        if y > 0 {
            nb.push(i - cw);
        }
        if y + 1 < ch {
            nb.push(i + cw);
        }
        for j in nb {
            if ok[j as usize] && !seen[j as usize] {
                seen[j as usize] = true;
                stack.push(j);
            }
        }
    }
    seen
}

/// Removes 4-connected patches of `cells` smaller than `fraction` of the largest.
fn drop_small_patches(cells: &mut [bool], cw: u32, ch: u32, fraction: f64) {
    let mut label = vec![u32::MAX; cells.len()];
    let mut sizes: Vec<usize> = Vec::new();
    let mut stack: Vec<u32> = Vec::new();
    for start in 0..cells.len() as u32 {
        if !cells[start as usize] || label[start as usize] != u32::MAX {
            continue;
        }
        let id = sizes.len() as u32;
        let mut size = 0usize;
        label[start as usize] = id;
        stack.push(start);
        while let Some(i) = stack.pop() {
            size += 1;
            for j in neighbours4(i as usize, cw as usize, ch as usize) {
                if cells[j] && label[j] == u32::MAX {
                    label[j] = id;
                    stack.push(j as u32);
                }
            }
        }
        sizes.push(size);
    }
    let largest = sizes.iter().copied().max().unwrap_or(0);
    let keep = (fraction * largest as f64).max(1.0);
    for (c, l) in cells.iter_mut().zip(&label) {
        if *c && (sizes[*l as usize] as f64) < keep {
            *c = false;
        }
    }
}

/// Convex hull (Andrew's monotone chain) of points, without collinear vertices.
pub(crate) fn convex_hull(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut lower: Vec<[f64; 2]> = Vec::new();
    for &p in &pts {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], p) <= 0.0 {
            lower.pop();
        }
        lower.push(p);
    }
    let mut upper: Vec<[f64; 2]> = Vec::new();
    for &p in pts.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], p) <= 0.0 {
            upper.pop();
        }
        upper.push(p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

fn half_planes(hull: &[[f64; 2]]) -> Vec<HalfPlane> {
    let n = hull.len();
    let (mut cx, mut cy) = (0.0, 0.0);
    for p in hull {
        cx += p[0];
        cy += p[1];
    }
    cx /= n as f64;
    cy /= n as f64;
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let (p, q) = (hull[i], hull[(i + 1) % n]);
        let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
        let len = dx.hypot(dy);
        if len <= 0.0 {
            continue;
        }
        let (mut nx, mut ny) = (-dy / len, dx / len);
        if nx * (cx - p[0]) + ny * (cy - p[1]) < 0.0 {
            nx = -nx;
            ny = -ny;
        }
        out.push(HalfPlane {
            nx,
            ny,
            c: nx * p[0] + ny * p[1],
        });
    }
    out
}

/// The columns `[a, z]` of row `v` (inside a `width`-wide image) with `n · x >= c + margin` for
/// every half-plane; `None` when empty.
fn row_interval(planes: &[HalfPlane], margins: &[f64], v: f64, width: u32) -> Option<(u32, u32)> {
    let (mut lo, mut hi) = (0.0f64, width as f64 - 1.0);
    for (p, m) in planes.iter().zip(margins) {
        let rhs = p.c + m - p.ny * v;
        if p.nx > 1e-12 {
            lo = lo.max(rhs / p.nx);
        } else if p.nx < -1e-12 {
            hi = hi.min(rhs / p.nx);
        } else if rhs > 0.0 {
            return None;
        }
    }
    let (a, z) = (lo.ceil(), hi.floor());
    (a <= z && z >= 0.0 && a < width as f64).then_some((a.max(0.0) as u32, z as u32))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mask_bounds_match_the_per_pixel_scan() {
        for (w, h, step) in [
            (1u32, 1u32, 1usize),
            (7, 5, 3),
            (40, 9, 17),
            (13, 31, 101),
            (8, 8, 0),
        ] {
            let data: Vec<bool> = (0..(w * h) as usize)
                .map(|i| step > 0 && (i * 7 + 3) % (step + 2) == 0)
                .collect();
            let m = Mask::new(w, h, data).unwrap();
            let (mut u0, mut v0, mut u1, mut v1) = (u32::MAX, u32::MAX, 0, 0);
            for v in 0..h {
                for u in 0..w {
                    if m.get(u, v) {
                        (u0, v0, u1, v1) = (u0.min(u), v0.min(v), u1.max(u + 1), v1.max(v + 1));
                    }
                }
            }
            let want = (u1 > u0).then_some(PixelRect { u0, v0, u1, v1 });
            assert_eq!(m.bounds(), want, "{w}x{h} step {step}");
            assert_eq!(Workspace::Mask(m).bounds(w, h), want);
        }
    }

    #[test]
    fn hull_of_a_square_with_inner_points() {
        let pts = vec![
            [0.0, 0.0],
            [4.0, 0.0],
            [4.0, 4.0],
            [0.0, 4.0],
            [2.0, 2.0],
            [2.0, 0.0],
        ];
        let h = convex_hull(pts);
        assert_eq!(h.len(), 4);
        let planes = half_planes(&h);
        assert_eq!(row_interval(&planes, &[0.0; 4], 2.0, 10), Some((0, 4)));
        assert_eq!(row_interval(&planes, &[1.0; 4], 2.0, 10), Some((1, 3)));
        assert_eq!(row_interval(&planes, &[0.0; 4], 5.0, 10), None);
        assert_eq!(row_interval(&planes, &[-1.0; 4], 4.5, 10), Some((0, 5)));
    }
}
