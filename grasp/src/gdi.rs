//! Scoring one grasp rectangle: free map, 5x5 median, GDI, GDI+ and the free-space refinement.

use crate::params::Refinement;
use dispick_core::{DepthImage, median_in_place};

/// Geometry of one rectangle in pixels, derived from the metric parameters at the support depth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RectGeometry {
    /// Cells along the closing axis (≈ opening in pixels).
    pub len: usize,
    /// Cells across (≈ finger width in pixels).
    pub wid: usize,
    /// Opening, pixels (unrounded).
    pub opening_px: f64,
    /// Finger width, pixels (unrounded).
    pub width_px: f64,
    /// Lateral clearance threshold, pixels.
    pub lct_px: f64,
    /// GDI+ strip half-width, pixels.
    pub strip_px: f64,
    /// Free landing zone per finger for the refinement, pixels (0 without refinement).
    pub zone_px: f64,
}

/// What scoring a rectangle gives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RectScore {
    pub gdi: f64,
    pub gdi_plus: f64,
    /// Shift of the centre along the closing axis by the refinement, pixels.
    pub shift_px: f64,
    /// Shift of the centre across the closing axis (along the plates), pixels.
    pub shift_perp_px: f64,
    /// Opening after the refinement, pixels.
    pub opening_px: f64,
    /// Opening in metres when the screen computes it (the fitted screen); else derived from
    /// `opening_px` at the support depth.
    pub opening_m: Option<f64>,
    /// Steepness of the object's sides where the plates meet them (fitted screen): the rise of
    /// the surface over the first `WALL_PROBE_M` inside each end of the object's run, divided
    /// by that distance, the smaller of the two ends (∞ for vertical walls, 1 for 45° faces).
    pub wall_slope: f64,
    /// Deepest valley of the surface inside the run (m): how far it dips between two higher
    /// points, the lower of the two.
    pub valley_m: f64,
    /// Share of the plate's columns whose own surface profile across the run dips more than
    /// the screen's `max_valley_m` (fitted screen; 0 otherwise): a gap or a groove between two
    /// objects that a few touching columns bridge in the highest-surface profile.
    pub split_frac: f64,
    /// Depth (camera-z) of the highest surface beyond a step down inside the run, walking out
    /// from the centre (fitted screen with `lower_step_m`): a lower object the plates would
    /// close on too.
    pub lower_m: Option<f32>,
    /// Whether the plates would close on another surface beyond such a step: a lower object
    /// (`lower_m`) or a neighbour of about the same height with a groove between the two
    /// (fitted screen with `lower_step_m`).
    pub second_surface: bool,
    /// Whether the surface steps down by more than `lower_step_m` anywhere inside the run
    /// (onto another surface, or into a gap or the table that the run spans): the run's end
    /// is then not one clean wall of the grasped object.
    pub stepped: bool,
    /// How far the object's face under each plate is from parallel to it (fitted screen; 0
    /// otherwise): on each side, the spread over the plate's columns of where each column
    /// last meets the object inside the run, the larger of the two sides (m). A plate
    /// closing on a face at an angle meets it at one corner first; the squeeze turns the
    /// object, and it slips out or squeezes out of the plates.
    pub face_skew_m: f64,
}

const ROUND_OFFSET_I: i64 = 1 << 24;
const ROUND_OFFSET: f64 = (1u64 << 24) as f64 + 0.5;

/// Reusable buffers for rectangle scoring.
#[derive(Clone, Debug, Default)]
pub(crate) struct RectScratch {
    free: Vec<u8>,
    clean: Vec<u8>,
    integral: Vec<u32>,
    /// The palm's hit map and its summed-area table (fitted screen).
    palm: Vec<u8>,
    palm_integral: Vec<u32>,
    /// Highest surface (smallest depth) across the plate columns, per row (fitted screen).
    row_top: Vec<f32>,
    /// Depth of every cell (fitted screen; missing depth and outside the image: NaN).
    cell_depth: Vec<f32>,
    /// Where `cell_depth` was sampled: the depth buffer (address, length), the grid's centre,
    /// closing axis and size (`None`: nothing sampled yet). The fitted screen scores the same
    /// rectangle at several fingertip depths; the samples do not depend on the depth.
    sampled: Option<SampleKey>,
}

/// See [`RectScratch::sampled`].
#[derive(Clone, Copy, Debug, PartialEq)]
struct SampleKey {
    depth: (usize, usize),
    centre: (f64, f64),
    sn_cs: (f64, f64),
    size: (usize, usize),
}

impl RectScratch {
    /// Forgets the samples of the last rectangle (a new frame may reuse the old one's memory).
    pub(crate) fn forget_samples(&mut self) {
        self.sampled = None;
    }
}

/// Median of the valid depths in the `(2r+1)²` window around (u, v) (r ≤ 8), without allocating.
pub(crate) fn centre_depth(depth: &DepthImage, u: i64, v: i64, r: u32) -> Option<f32> {
    let mut buf = [0f32; 289];
    let mut n = 0;
    let r = r.min(8) as i64;
    for y in v - r..=v + r {
        for x in u - r..=u + r {
            let d = depth.at_i(x, y);
            if !d.is_nan() {
                buf[n] = d;
                n += 1;
            }
        }
    }
    median_in_place(&mut buf[..n])
}

/// Scores the rectangle centred at (cu, cv) whose closing axis points along `angle` (radians from
/// +u toward +v). `z_c` is the centre depth, `hct` the height clearance threshold (metres).
/// Returns `None` when the rectangle has no finger-zone or strip cell, or when the refinement
/// finds no free landing zone.
#[allow(clippy::too_many_arguments)]
pub(crate) fn score_rect(
    depth: &DepthImage,
    cu: f64,
    cv: f64,
    angle: f64,
    z_c: f32,
    hct: f32,
    g: &RectGeometry,
    median_radius: u32,
    refinement: Refinement,
    s: &mut RectScratch,
) -> Option<RectScore> {
    let (len, wid) = (g.len, g.wid);
    let n = len * wid;
    let thr = z_c + hct;
    let (sn, cs) = angle.sin_cos();
    let a0 = -((len - 1) as f64) / 2.0;
    let b0 = -((wid - 1) as f64) / 2.0;

    // Free map in rectangle coordinates: row i along the closing axis, column j across.
    s.free.clear();
    s.free.resize(n, 0);
    for_each_cell(depth, cu, cv, (sn, cs), (a0, b0), (len, wid), |i, j, d| {
        // NaN compares false: missing depth is not free.
        s.free[i * wid + j] = (d > thr) as u8;
    });
    let grid = filtered(
        &s.free,
        &mut s.clean,
        &mut s.integral,
        (len, wid),
        median_radius,
    );

    let (mut fz_cells, mut fz_free, mut st_cells, mut st_free) = (0u32, 0u32, 0u32, 0u32);
    for i in 0..len {
        let a = (a0 + i as f64).abs();
        let finger = a >= g.lct_px;
        let strip = a < g.strip_px;
        if !(finger || strip) {
            continue;
        }
        let free: u32 = grid[i * wid..(i + 1) * wid].iter().map(|&c| c as u32).sum();
        if finger {
            fz_cells += wid as u32;
            fz_free += free;
        }
        if strip {
            st_cells += wid as u32;
            st_free += free;
        }
    }
    if fz_cells == 0 || st_cells == 0 {
        return None;
    }
    let gdi = 100.0 * fz_free as f64 / fz_cells as f64;
    let gdi_plus = 100.0 * (st_cells - st_free) as f64 / st_cells as f64;

    let (shift_px, opening_px) = match refinement {
        Refinement::None => (0.0, g.opening_px),
        Refinement::FreeSpace { .. } => {
            let col_free = |i: usize| grid[i * wid..(i + 1) * wid].iter().all(|&c| c == 1);
            let ic = (len - 1) / 2;
            let zone = g.zone_px.ceil().max(1.0) as usize;
            // First fully free row (a line across the rectangle) on each side of the centre.
            let left = (0..=ic).rev().find(|&i| col_free(i))?;
            let right = (ic..len).find(|&i| col_free(i))?;
            let zl = (0..=left).rev().take_while(|&i| col_free(i)).count();
            let zr = (right..len).take_while(|&i| col_free(i)).count();
            if zl < zone || zr < zone {
                return None;
            }
            let mid = 0.5 * (left + right) as f64;
            let opening = ((right - left) as f64 + zone as f64).min(g.opening_px);
            (mid - ic as f64, opening)
        }
    };
    Some(RectScore {
        gdi,
        gdi_plus,
        shift_px,
        shift_perp_px: 0.0,
        opening_px,
        opening_m: None,
        wall_slope: f64::INFINITY,
        valley_m: 0.0,
        split_frac: 0.0,
        lower_m: None,
        second_surface: false,
        stepped: false,
        face_skew_m: 0.0,
    })
}

/// Calls `f(i, j, depth)` for every cell of a `len x wid` grid whose pixel lies in the image:
/// cell (i, j) sits at `origin + (i, j)` in rectangle coordinates (along the closing axis
/// `(cos, sin)` = `(sn_cs.1, sn_cs.0)`, across it), centred on (cu, cv).
#[inline(always)]
fn for_each_cell(
    depth: &DepthImage,
    cu: f64,
    cv: f64,
    sn_cs: (f64, f64),
    origin: (f64, f64),
    size: (usize, usize),
    mut f: impl FnMut(usize, usize, f32),
) {
    let (sn, cs) = sn_cs;
    let (w, h) = (depth.width() as i64, depth.height() as i64);
    let data = depth.data();
    for i in 0..size.0 {
        let a = origin.0 + i as f64;
        let (ru, rv) = (cu + a * cs, cv + a * sn);
        for j in 0..size.1 {
            let b = origin.1 + j as f64;
            // Round half up through a positive offset: a truncating cast instead of a libm call
            // (`f64::round` is not an instruction on baseline x86-64).
            let u = (ru - b * sn + ROUND_OFFSET) as i64 - ROUND_OFFSET_I;
            let v = (rv + b * cs + ROUND_OFFSET) as i64 - ROUND_OFFSET_I;
            if u >= 0 && v >= 0 && u < w && v < h {
                f(i, j, data[(v * w + u) as usize]);
            }
        }
    }
}

/// The free map after the majority filter of radius `r` (the map itself when `r == 0`).
fn filtered<'a>(
    free: &'a [u8],
    clean: &'a mut Vec<u8>,
    integral: &mut Vec<u32>,
    (len, wid): (usize, usize),
    r: u32,
) -> &'a [u8] {
    majority_filter(free, len, wid, r, integral, clean);
    if r == 0 { free } else { clean }
}

/// Median (majority) filter of a `len x wid` binary map over a clipped (2r+1)² window into
/// `clean`; exact ties keep the cell's own value. Does nothing when `r == 0`.
fn majority_filter(
    free: &[u8],
    len: usize,
    wid: usize,
    r: u32,
    integral: &mut Vec<u32>,
    clean: &mut Vec<u8>,
) {
    if r == 0 {
        return;
    }
    summed_area(free, len, wid, integral);
    clean.clear();
    clean.resize(len * wid, 0);
    let r = r as usize;
    for i in 0..len {
        for j in 0..wid {
            clean[i * wid + j] = majority_at(free, integral, (len, wid), r, i, j);
        }
    }
}

/// The free map after the majority filter of radius `r` ([`majority_filter`]), cell by cell
/// from the summed-area table: the fitted screen reads the plate columns of the run and a few
/// full rows (footprints, strip), not the whole grid.
struct Majority<'a> {
    free: &'a [u8],
    integral: &'a [u32],
    len: usize,
    wid: usize,
    r: usize,
}

impl<'a> Majority<'a> {
    fn new(free: &'a [u8], integral: &'a mut Vec<u32>, (len, wid): (usize, usize), r: u32) -> Self {
        if r > 0 {
            summed_area(free, len, wid, integral);
        }
        Majority {
            free,
            integral,
            len,
            wid,
            r: r as usize,
        }
    }

    /// The filtered value of cell (i, j): 1 free, 0 not.
    #[inline]
    fn at(&self, i: usize, j: usize) -> u8 {
        if self.r == 0 {
            return self.free[i * self.wid + j];
        }
        majority_at(self.free, self.integral, (self.len, self.wid), self.r, i, j)
    }

    /// Free cells of row `i`.
    fn row_sum(&self, i: usize) -> u32 {
        (0..self.wid).map(|j| u32::from(self.at(i, j))).sum()
    }
}

/// Summed-area table of a `len x wid` binary map into `integral` (`(len + 1) x (wid + 1)`).
fn summed_area(free: &[u8], len: usize, wid: usize, integral: &mut Vec<u32>) {
    let iw = wid + 1;
    integral.clear();
    integral.resize((len + 1) * iw, 0);
    for i in 0..len {
        let mut run = 0u32;
        for j in 0..wid {
            run += free[i * wid + j] as u32;
            integral[(i + 1) * iw + j + 1] = integral[i * iw + j + 1] + run;
        }
    }
}

/// The majority of the clipped `(2r+1)²` window around cell (i, j); exact ties keep the cell's
/// own value.
#[inline]
fn majority_at(
    free: &[u8],
    integral: &[u32],
    (len, wid): (usize, usize),
    r: usize,
    i: usize,
    j: usize,
) -> u8 {
    let iw = wid + 1;
    let (i0, i1) = (i.saturating_sub(r), (i + r + 1).min(len));
    let (j0, j1) = (j.saturating_sub(r), (j + r + 1).min(wid));
    let cnt = integral[i1 * iw + j1] + integral[i0 * iw + j0]
        - integral[i0 * iw + j1]
        - integral[i1 * iw + j0];
    let tot = ((i1 - i0) * (j1 - j0)) as u32;
    match (2 * cnt).cmp(&tot) {
        std::cmp::Ordering::Greater => 1,
        std::cmp::Ordering::Less => 0,
        std::cmp::Ordering::Equal => free[i * wid + j],
    }
}

/// Geometry of the fitted screen in pixels at the centre's depth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FittedGeometry {
    /// Cells sampled on each side of the centre along the closing axis.
    pub half_len: usize,
    /// Cells sampled on each side of the centre across (plate half width plus the side band).
    pub half_wid: usize,
    /// Plate half width, pixels (the span test looks at these columns).
    pub plate_half_px: f64,
    /// Largest half opening, pixels.
    pub max_half_px: f64,
    /// Object-to-plate clearance, pixels.
    pub clearance_px: f64,
    /// Footprint length along the axis (plate thickness plus the extra), pixels.
    pub footprint_px: f64,
    /// Palm half length along the axis, pixels.
    pub palm_half_px: f64,
    /// Band around the palm's footprint that is checked with it, pixels.
    pub palm_band_px: f64,
    /// GDI+ strip half-width, pixels.
    pub strip_px: f64,
    /// Metres per pixel at the centre's depth.
    pub m_per_px: f64,
    /// Largest share of the palm footprint allowed above the palm.
    pub max_palm_hit: f64,
    /// Principal point of the camera, pixels: the palm is looked for where the camera sees it
    /// (at its own depth, not the centre's).
    pub principal: (f64, f64),
    /// Depth (camera-z) of the centre, m: the scale of the grid.
    pub z_c: f32,
    /// How far along the plates the centre may look for the object's ends, pixels (0: no
    /// centring along the plates).
    pub perp_search_px: usize,
    /// A plate column whose profile across the run dips more than this splits the run (m;
    /// 0: not measured).
    pub split_valley_m: f64,
    /// A drop of the highest-surface profile by more than this between neighbouring rows of
    /// the run marks a lower object beyond it (m; 0: not measured).
    pub lower_step_m: f32,
    /// Whether the face skew is measured (0 is reported otherwise).
    pub face_skew: bool,
}

/// Scores a rectangle with the fitted screen. `z_tip` is the depth (camera-z) the fingertips
/// reach, `z_palm` the depth of the palm's underside when they do. Returns `None` when the
/// object does not fit the opening, the centre is not on anything above fingertip level, or the
/// palm would hit a surface.
#[allow(clippy::too_many_arguments)]
pub(crate) fn score_fitted(
    depth: &DepthImage,
    cu: f64,
    cv: f64,
    angle: f64,
    z_tip: f32,
    z_palm: f32,
    g: &FittedGeometry,
    median_radius: u32,
    s: &mut RectScratch,
) -> Option<RectScore> {
    let len = 2 * g.half_len + 1;
    let wid = 2 * g.half_wid + 1;
    let n = len * wid;
    let (sn, cs) = angle.sin_cos();
    // Centre the plates on the object along their own direction too (toward the middle of
    // its extent, near the centre of mass: less torque and no squeeze-out on round objects).
    let perp = perpendicular_centre(depth, cu, cv, (-sn, cs), z_tip, g.perp_search_px);
    let (cu, cv) = (cu - perp * sn, cv + perp * cs);
    // The depth of every cell (NaN: missing depth or outside the image), sampled once per
    // rectangle: deeper fingertips see the same cells.
    let key = SampleKey {
        depth: (depth.data().as_ptr() as usize, depth.data().len()),
        centre: (cu, cv),
        sn_cs: (sn, cs),
        size: (len, wid),
    };
    if s.sampled != Some(key) {
        s.cell_depth.clear();
        s.cell_depth.resize(n, f32::NAN);
        let origin = (-(g.half_len as f64), -(g.half_wid as f64));
        for_each_cell(depth, cu, cv, (sn, cs), origin, (len, wid), |i, j, d| {
            s.cell_depth[i * wid + j] = d;
        });
        s.sampled = Some(key);
    }
    // free: surface below fingertip level (NaN and outside the image are not free). The palm
    // is looked up separately, where the camera sees it (`palm_hits`).
    s.free.clear();
    s.free
        .extend(s.cell_depth.iter().map(|&d| u8::from(d > z_tip)));
    // The plate's columns: the span test and the surface profile read these.
    let j_lo = (g.half_wid as f64 - g.plate_half_px).round().max(0.0) as usize;
    let j_hi = ((g.half_wid as f64 + g.plate_half_px).round() as usize).min(wid - 1);
    s.row_top.clear();
    s.row_top.extend(s.cell_depth.chunks_exact(wid).map(|row| {
        row[j_lo..=j_hi]
            .iter()
            .fold(f32::INFINITY, |t, &d| if d < t { d } else { t })
    }));
    let grid = Majority::new(&s.free, &mut s.integral, (len, wid), median_radius);

    // The object's run along the axis: rows where anything across the plate width is above
    // fingertip level, grown from the centre row.
    let blocked = |i: usize| (j_lo..=j_hi).any(|j| grid.at(i, j) == 0);
    let ic = g.half_len;
    if !blocked(ic) {
        return None;
    }
    let mut lo = ic;
    while lo > 0 && blocked(lo - 1) {
        lo -= 1;
    }
    let mut hi = ic;
    while hi + 1 < len && blocked(hi + 1) {
        hi += 1;
    }
    // Half the run, in pixels, from the middle of the first to the middle of the last cell
    // plus half a cell on each side.
    let half_run = 0.5 * (hi - lo + 1) as f64;
    let half_open = half_run + g.clearance_px;
    if half_open > g.max_half_px || lo == 0 || hi + 1 == len {
        return None;
    }
    let (lower_m, second_surface, stepped) =
        beyond_step(&s.row_top, ic, (lo, hi), g.lower_step_m, z_tip);
    let mid = 0.5 * (lo + hi) as f64; // row index of the new centre
    let wall_slope = wall_slope(&s.row_top, lo, hi, z_tip, g.m_per_px);

    // Finger footprints: [mid ± half_open, mid ± (half_open + footprint)], every column.
    let row_of = |x: f64| x.round() as i64;
    let (mut cells, mut free) = (0u32, 0u32);
    for side in [-1.0f64, 1.0] {
        let r0 = row_of(mid + side * half_open);
        let r1 = row_of(mid + side * (half_open + g.footprint_px));
        let (a, b) = (r0.min(r1), r0.max(r1));
        for i in a..=b {
            cells += wid as u32;
            if (0..len as i64).contains(&i) {
                free += grid.row_sum(i as usize);
            }
        }
    }
    if cells == 0 {
        return None;
    }
    let gdi = 100.0 * free as f64 / cells as f64;

    // The palm, over the plate width, where the camera sees it.
    let centre = (cu + (mid - ic as f64) * cs, cv + (mid - ic as f64) * sn);
    let (ph, pc) = palm_hits(
        depth,
        centre,
        (sn, cs),
        g,
        z_palm,
        median_radius,
        (&mut s.palm, &mut s.palm_integral),
    );
    if pc > 0 && ph as f64 > g.max_palm_hit * pc as f64 {
        return None;
    }

    // GDI+: the share of the strip around the new centre above fingertip level.
    let (mut st_cells, mut st_blocked) = (0u32, 0u32);
    let s0 = row_of(mid - g.strip_px).max(0) as usize;
    let s1 = (row_of(mid + g.strip_px).max(0) as usize).min(len - 1);
    for i in s0..=s1 {
        st_cells += wid as u32;
        st_blocked += wid as u32 - grid.row_sum(i);
    }
    let gdi_plus = 100.0 * st_blocked as f64 / st_cells.max(1) as f64;
    Some(RectScore {
        gdi,
        gdi_plus,
        shift_px: mid - ic as f64,
        shift_perp_px: perp,
        opening_px: 2.0 * half_open,
        opening_m: Some(2.0 * half_open * g.m_per_px),
        wall_slope,
        valley_m: valley(&s.row_top, lo, hi),
        split_frac: split_fraction(&s.cell_depth, wid, (j_lo, j_hi), (lo, hi), g.split_valley_m),
        lower_m,
        second_surface,
        stepped,
        face_skew_m: if g.face_skew {
            face_skew(&grid, (j_lo, j_hi), (lo, ic, hi)) as f64 * g.m_per_px
        } else {
            0.0
        },
    })
}

/// [`RectScore::face_skew_m`] in cells: on each side of the centre row `ic`, the outermost
/// row of the run `lo..=hi` in which each plate column `j_lo..=j_hi` is blocked (not free),
/// the spread of those rows over the columns that meet the object on that side, the larger
/// of the two sides.
fn face_skew(
    grid: &Majority<'_>,
    (j_lo, j_hi): (usize, usize),
    (lo, ic, hi): (usize, usize, usize),
) -> usize {
    // Rows from the run's end toward the centre; the outermost blocked one per column.
    let spread = |outer: usize, toward: isize| {
        let (mut near, mut far) = (usize::MAX, 0usize);
        let len = outer.abs_diff(ic);
        for j in j_lo..=j_hi {
            if let Some(t) = (0..=len).find(|&t| {
                let i = (outer as isize + toward * t as isize) as usize;
                grid.at(i, j) == 0
            }) {
                let d = len - t;
                near = near.min(d);
                far = far.max(d);
            }
        }
        far.saturating_sub(near)
    };
    spread(lo, 1).max(spread(hi, -1))
}

/// Cells of the palm's footprint (the plate width across, `palm_half_px` either side of
/// `centre` along the closing axis, one cell a pixel at the centre's depth) under which the
/// camera sees a surface above the palm's underside `z_palm`, after the majority filter of
/// radius `median_radius` (isolated noisy pixels are not an obstacle; a rod three pixels wide
/// is), and the number of cells. Each cell is looked up where the palm is seen: the palm's
/// underside lies nearer the camera than the grasped surface, so its image is the grid's
/// scaled about the principal point by `z_c / z_palm` (a tall object next to an off-axis grasp
/// is seen further out than the grasp's own surface). Outside the image is unknown and counts
/// as a hit (a palm sweeping out of the view meets what the camera does not see); missing
/// depth inside it does not, as before (a sensor's dropouts at edges would otherwise reject
/// most grasps beside an object).
fn palm_hits(
    depth: &DepthImage,
    centre: (f64, f64),
    (sn, cs): (f64, f64),
    g: &FittedGeometry,
    z_palm: f32,
    median_radius: u32,
    (map, integral): (&mut Vec<u8>, &mut Vec<u32>),
) -> (u32, u32) {
    let k = if z_palm > 0.0 {
        f64::from(g.z_c) / f64::from(z_palm)
    } else {
        1.0
    };
    let (w, h) = (depth.width() as i64, depth.height() as i64);
    let data = depth.data();
    let (px, py) = g.principal;
    let na = (g.palm_half_px + g.palm_band_px).floor() as i64;
    let nb = (g.plate_half_px + g.palm_band_px).round() as i64;
    map.clear();
    for a in -na..=na {
        let a = a as f64;
        for b in -nb..=nb {
            let b = b as f64;
            let u = px + (centre.0 + a * cs - b * sn - px) * k;
            let v = py + (centre.1 + a * sn + b * cs - py) * k;
            let (u, v) = (
                (u + ROUND_OFFSET) as i64 - ROUND_OFFSET_I,
                (v + ROUND_OFFSET) as i64 - ROUND_OFFSET_I,
            );
            let outside = u < 0 || v < 0 || u >= w || v >= h;
            map.push(u8::from(outside || data[(v * w + u) as usize] < z_palm));
        }
    }
    let (rows, cols) = ((2 * na + 1) as usize, (2 * nb + 1) as usize);
    let filtered = Majority::new(map, integral, (rows, cols), median_radius);
    let hits = (0..rows).map(|i| filtered.row_sum(i)).sum();
    (hits, (rows * cols) as u32)
}

/// Walking the highest-surface profile `row_top` out from row `ic` to each end of the run
/// `lo..=hi`: at the first drop deeper than `step` between neighbouring rows, the surfaces
/// from there to the run's end that lie above fingertip level `z_tip` are another surface
/// the plates would close on (the second value). The first value is the highest of them
/// when it lies more than `step` below the centre row's surface — a lower object the
/// fingertips may stop above — the higher of the two sides. A row without any depth under
/// the plates ends a walk (what lies beyond it is unknown); rows below fingertip level are
/// the table (on a tilted camera's top-down view also the table seen past an occlusion
/// shadow) or a gap the plates cannot enter, not a surface they close on. The third value
/// says whether either walk met such a drop at all. `(None, false, false)` when `step` is not
/// positive.
fn beyond_step(
    row_top: &[f32],
    ic: usize,
    (lo, hi): (usize, usize),
    step: f32,
    z_tip: f32,
) -> (Option<f32>, bool, bool) {
    if step <= 0.0 || !(lo..=hi).contains(&ic) || !row_top[ic].is_finite() {
        return (None, false, false);
    }
    let top = row_top[ic];
    // The highest surface above fingertip level past the first drop, walking `rows` out
    // from the centre; a row without depth ends the walk.
    let side = |rows: &mut dyn Iterator<Item = usize>| {
        let mut prev = top;
        let mut dropped = false;
        let mut best: Option<f32> = None;
        for i in rows {
            let d = row_top[i];
            if !d.is_finite() {
                break;
            }
            if !dropped && d > prev + step {
                dropped = true;
            }
            if dropped && d < z_tip {
                best = Some(best.map_or(d, |b| b.min(d)));
            }
            prev = d;
        }
        (best, dropped)
    };
    let (right, right_drop) = side(&mut ((ic + 1)..=hi));
    let (left, left_drop) = side(&mut (lo..ic).rev());
    let second = right.is_some() || left.is_some();
    let lower = [left, right]
        .into_iter()
        .flatten()
        .filter(|&d| d > top + step)
        .reduce(f32::min);
    (lower, second, left_drop || right_drop)
}

/// Deepest dip of the surface between two higher points within rows `lo..=hi` (m). Left of
/// the run's highest row a dip is measured against the highest row before it, right of it
/// against the highest row after it; no allocation. Rows without depth are skipped.
fn valley(row_top: &[f32], lo: usize, hi: usize) -> f64 {
    valley_of(|i| row_top[i], lo, hi)
}

/// [`valley`] of the profile `at(i)`, `i` in `lo..=hi` (a column of the cell grid, or the
/// highest-surface profile).
#[inline]
fn valley_of(at: impl Fn(usize) -> f32, lo: usize, hi: usize) -> f64 {
    let mut g = None;
    let mut top = f32::INFINITY;
    for i in lo..=hi {
        let d = at(i);
        if d.is_finite() && d < top {
            top = d;
            g = Some(i);
        }
    }
    let Some(g) = g else {
        return 0.0;
    };
    let mut v = 0.0f64;
    let mut best = f32::INFINITY;
    for d in (lo..g).map(&at).filter(|d| d.is_finite()) {
        best = best.min(d);
        v = v.max((d - best) as f64);
    }
    best = f32::INFINITY;
    for d in (g + 1..=hi).rev().map(&at).filter(|d| d.is_finite()) {
        best = best.min(d);
        v = v.max((d - best) as f64);
    }
    v
}

/// Share of the columns `j_lo..=j_hi` of the `wid`-wide cell grid whose profile over rows
/// `lo..=hi` dips more than `limit_m` ([`valley_of`]); 0 when `limit_m` is not positive.
fn split_fraction(
    cells: &[f32],
    wid: usize,
    (j_lo, j_hi): (usize, usize),
    (lo, hi): (usize, usize),
    limit_m: f64,
) -> f64 {
    if limit_m <= 0.0 || j_hi < j_lo {
        return 0.0;
    }
    let split = (j_lo..=j_hi)
        .filter(|&j| valley_of(|i| cells[i * wid + j], lo, hi) > limit_m)
        .count();
    split as f64 / (j_hi - j_lo + 1) as f64
}

/// How far inside each end of the object's run the side's steepness is read (m).
pub(crate) const WALL_PROBE_M: f64 = 0.005;

/// The smaller of the two ends' steepness: the height of the surface above fingertip level
/// `WALL_PROBE_M` inside the run's end (rows `lo`, `hi` are its first and last rows), divided
/// by that distance. Vertical walls give large values, a 45° face 1; ∞ when the run is too
/// short to probe (a thin object, whose sides the fingers meet below its top). Missing depth
/// inside the probe counts as a vertical wall (an occlusion edge).
fn wall_slope(row_top: &[f32], lo: usize, hi: usize, z_tip: f32, m_per_px: f64) -> f64 {
    let k = ((WALL_PROBE_M / m_per_px).round() as usize).max(1);
    if hi < lo + 2 * k {
        return f64::INFINITY;
    }
    let rise = |i: usize| {
        let d = row_top[i];
        if d.is_finite() {
            (z_tip - d) as f64
        } else {
            f64::INFINITY
        }
    };
    let probe = k as f64 * m_per_px;
    rise(lo + k).min(rise(hi - k)) / probe
}

/// Reusable buffers of [`connected_rise`].
#[derive(Clone, Debug, Default)]
pub(crate) struct RiseScratch {
    seen: Vec<bool>,
    stack: Vec<(i32, i32)>,
}

/// How far the surface connected to the grasped one rises above it (m, ≥ 0): a 4-connected
/// walk from pixel (u, v) over the pixels within `radius_px` of it whose surface lies no more
/// than `band` below `z_s` (camera-z of the grasped surface), returning `z_s` minus the
/// highest surface met. Missing depth and the image border end the walk. An object resting on
/// the grasped one, or leaning on it, is connected to it this way and higher; a neighbour
/// with a gap down to a lower surface in between is not.
pub(crate) fn connected_rise(
    depth: &DepthImage,
    (u, v): (i64, i64),
    z_s: f32,
    band: f32,
    radius_px: usize,
    s: &mut RiseScratch,
) -> f32 {
    let (w, h) = (i64::from(depth.width()), i64::from(depth.height()));
    if !z_s.is_finite() || u < 0 || v < 0 || u >= w || v >= h {
        return 0.0;
    }
    let r = radius_px.min(2048) as i64;
    let side = (2 * r + 1) as usize;
    s.seen.clear();
    s.seen.resize(side * side, false);
    s.stack.clear();
    let at = |a: i64, b: i64| ((b - v + r) as usize) * side + (a - u + r) as usize;
    let limit = z_s + band;
    s.seen[at(u, v)] = true;
    s.stack.push((u as i32, v as i32));
    let mut top = z_s;
    while let Some((a, b)) = s.stack.pop() {
        let (a, b) = (i64::from(a), i64::from(b));
        for (na, nb) in [(a + 1, b), (a - 1, b), (a, b + 1), (a, b - 1)] {
            if na < 0 || nb < 0 || na >= w || nb >= h || (na - u).pow(2) + (nb - v).pow(2) > r * r {
                continue;
            }
            let i = at(na, nb);
            if s.seen[i] {
                continue;
            }
            s.seen[i] = true;
            let z = depth.at_i(na, nb);
            // NaN fails the test: missing depth ends the walk.
            if z <= limit {
                top = top.min(z);
                s.stack.push((na as i32, nb as i32));
            }
        }
    }
    (z_s - top).max(0.0)
}

/// A rise of more than this between neighbouring pixels (m) separates two objects.
const RISE_M: f32 = 0.015;

/// Offset (pixels along `dir`) from (cu, cv) to the middle of the object's run through it: the
/// pixels above fingertip level, stopped by missing depth and by a rise onto another object.
/// 0 when the run is not bounded within `search` pixels on both sides.
fn perpendicular_centre(
    depth: &DepthImage,
    cu: f64,
    cv: f64,
    dir: (f64, f64),
    z_tip: f32,
    search: usize,
) -> f64 {
    let at = |t: i64| {
        let u = (cu + t as f64 * dir.0 + ROUND_OFFSET) as i64 - ROUND_OFFSET_I;
        let v = (cv + t as f64 * dir.1 + ROUND_OFFSET) as i64 - ROUND_OFFSET_I;
        depth.at_i(u, v)
    };
    let d0 = at(0);
    if d0.is_nan() || d0 > z_tip {
        return 0.0;
    }
    let mut ends = [0i64; 2];
    for (k, step) in [-1i64, 1].into_iter().enumerate() {
        let (mut t, mut prev) = (0i64, d0);
        let mut bounded = false;
        while t.unsigned_abs() < search as u64 {
            let d = at(t + step);
            // Missing depth or a rise onto something else ends the run unbounded.
            if d.is_nan() || d < prev - RISE_M {
                break;
            }
            if d > z_tip {
                bounded = true;
                break;
            }
            t += step;
            prev = d;
        }
        if !bounded {
            return 0.0;
        }
        ends[k] = t;
    }
    0.5 * (ends[0] + ends[1]) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geom(len: usize, wid: usize, lct: f64, strip: f64) -> RectGeometry {
        RectGeometry {
            len,
            wid,
            opening_px: len as f64,
            width_px: wid as f64,
            lct_px: lct,
            strip_px: strip,
            zone_px: 3.0,
        }
    }

    #[test]
    fn bar_on_table() {
        // A 6 px wide bar (columns 27..33) 5 cm above a table at 0.6 m.
        let (w, h) = (60u32, 40u32);
        let mut z = vec![0.6f32; (w * h) as usize];
        for v in 0..h {
            for u in 27..33 {
                z[(v * w + u) as usize] = 0.55;
            }
        }
        let d = DepthImage::from_metres(w, h, z).unwrap();
        let mut s = RectScratch::default();
        let g = geom(41, 7, 8.0, 3.0);
        // Across the bar: finger zones free, strip full.
        let r = score_rect(
            &d,
            29.5,
            20.0,
            0.0,
            0.55,
            0.02,
            &g,
            2,
            Refinement::None,
            &mut s,
        )
        .unwrap();
        assert_eq!((r.gdi, r.gdi_plus), (100.0, 100.0));
        // Along the bar: everything is bar.
        let r = score_rect(
            &d,
            29.5,
            20.0,
            std::f64::consts::FRAC_PI_2,
            0.55,
            0.02,
            &g,
            2,
            Refinement::None,
            &mut s,
        )
        .unwrap();
        assert!(r.gdi < 30.0, "{r:?}");
        // Refinement: the span 27..=32 around the centre 28; slide to its middle 29.5.
        let r = score_rect(
            &d,
            28.0,
            20.0,
            0.0,
            0.55,
            0.02,
            &g,
            0,
            Refinement::FreeSpace {
                min_free_zone_m: 0.0,
            },
            &mut s,
        )
        .unwrap();
        assert!((r.shift_px - 1.5).abs() < 0.01, "{r:?}");
        assert!(r.opening_px < 41.0);
        // LCT beyond the half length: no finger zone.
        let g2 = geom(41, 7, 25.0, 3.0);
        assert!(
            score_rect(
                &d,
                29.5,
                20.0,
                0.0,
                0.55,
                0.02,
                &g2,
                2,
                Refinement::None,
                &mut s
            )
            .is_none()
        );
    }

    #[test]
    fn beyond_step_finds_lower_objects_and_neighbours_but_not_the_table_or_the_unknown() {
        // Camera-z per row; the centre row is 3, its surface at 0.60, fingertips at 0.63.
        let at = |p: &[f32]| beyond_step(p, 3, (0, p.len() - 1), 0.008, 0.63);
        let nan = f32::NAN;
        // One flat top: nothing beyond.
        assert_eq!(
            at(&[0.6, 0.6, 0.6, 0.6, 0.6, 0.6, 0.6]),
            (None, false, false)
        );
        // A step down onto a lower object still above the fingertips: all three.
        assert_eq!(
            at(&[0.6, 0.6, 0.6, 0.6, 0.6, 0.62, 0.621]),
            (Some(0.62), true, true)
        );
        // A groove, then a neighbour about as high: a second surface, not a lower one.
        assert_eq!(
            at(&[0.6, 0.6, 0.6, 0.6, 0.7, 0.605, 0.605]),
            (None, true, true)
        );
        // The table (below the fingertips) past the drop is no surface the plates close on,
        // but the run steps down.
        assert_eq!(
            at(&[0.6, 0.6, 0.6, 0.6, 0.7, 0.7, 0.7]),
            (None, false, true)
        );
        // A row without depth under the plates ends the walk: beyond it is unknown.
        assert_eq!(
            at(&[0.6, 0.6, 0.6, 0.6, nan, 0.62, 0.62]),
            (None, false, false)
        );
        assert_eq!(
            at(&[0.6, 0.6, 0.6, 0.6, 0.7, nan, 0.62]),
            (None, false, true)
        );
        // Either side counts; the higher of two lower objects is the one kept.
        assert_eq!(
            at(&[0.625, 0.62, 0.6, 0.6, 0.6, 0.615, 0.616]),
            (Some(0.615), true, true)
        );
        // Off without a step.
        let off = beyond_step(&[0.6, 0.6, 0.6, 0.6, 0.7, 0.62, 0.62], 3, (0, 6), 0.0, 0.63);
        assert_eq!(off, (None, false, false));
    }

    #[test]
    fn valley_matches_the_two_sided_definition() {
        // Brute force: at every row, the dip below the lower of the highest rows on each side.
        fn brute(r: &[f32]) -> f64 {
            let mut v = 0.0f64;
            for i in 0..r.len() {
                if !r[i].is_finite() {
                    continue;
                }
                let l = r[..=i]
                    .iter()
                    .filter(|d| d.is_finite())
                    .fold(f32::INFINITY, |a, &b| a.min(b));
                let rt = r[i..]
                    .iter()
                    .filter(|d| d.is_finite())
                    .fold(f32::INFINITY, |a, &b| a.min(b));
                v = v.max((r[i] - l.max(rt)) as f64);
            }
            v
        }
        let n = f32::NAN;
        for r in [
            vec![0.5, 0.5, 0.5],
            vec![0.50, 0.52, 0.55, 0.52, 0.51],
            vec![0.55, 0.50, 0.53, 0.56, 0.52, 0.54],
            vec![n, 0.5, n, 0.53, 0.51, n],
            vec![n, n],
            vec![0.6, 0.5, 0.6],
        ] {
            let got = valley(&r, 0, r.len() - 1);
            assert!(
                (got - brute(&r)).abs() < 1e-9,
                "{r:?}: {got} vs {}",
                brute(&r)
            );
        }
        assert!((valley(&[0.55, 0.50, 0.53, 0.50], 0, 3) - 0.03).abs() < 1e-6);
    }

    #[test]
    fn centre_depth_is_a_robust_median() {
        let mut z = vec![0.5f32; 25];
        z[12] = 0.1; // a spike at the centre
        z[0] = f32::NAN;
        let d = DepthImage::from_metres(5, 5, z).unwrap();
        assert_eq!(centre_depth(&d, 2, 2, 1), Some(0.5));
        assert_eq!(centre_depth(&d, 2, 2, 0), Some(0.1));
        assert_eq!(centre_depth(&d, -5, -5, 1), None);
    }

    /// Table at 0.70 m; a box top at 0.65 m over x 10..30; a slab at 0.62 m resting on it over
    /// x 28..36; a tall object at 0.55 m over x 40..48 with table between.
    fn stacked() -> DepthImage {
        let (w, h) = (60u32, 20u32);
        let z = (0..w * h)
            .map(|i| match i % w {
                10..=27 => 0.65,
                28..=36 => 0.62,
                40..=48 => 0.55,
                _ => 0.70,
            })
            .collect();
        DepthImage::from_metres(w, h, z).unwrap()
    }

    #[test]
    fn connected_rise_sees_what_rests_on_the_surface_only() {
        let d = stacked();
        let mut s = RiseScratch::default();
        // From the box: the slab resting on it is 3 cm higher; the tall object beyond the
        // table gap is not connected.
        let r = connected_rise(&d, (15, 10), 0.65, 0.005, 40, &mut s);
        assert!((r - 0.03).abs() < 1e-6, "{r}");
        // Out of reach within a small radius.
        assert_eq!(connected_rise(&d, (15, 10), 0.65, 0.005, 5, &mut s), 0.0);
        // From the slab (the top of its pile) nothing is higher.
        assert_eq!(connected_rise(&d, (32, 10), 0.62, 0.005, 40, &mut s), 0.0);
        // A band reaching the table connects the tall object too.
        let r = connected_rise(&d, (15, 10), 0.65, 0.06, 40, &mut s);
        assert!((r - 0.10).abs() < 1e-6, "{r}");
        // A missing pixel row between box and slab ends the walk.
        let mut z = d.data().to_vec();
        for v in 0..20 {
            z[v * 60 + 27] = f32::NAN;
        }
        let d = DepthImage::from_metres(60, 20, z).unwrap();
        assert_eq!(connected_rise(&d, (15, 10), 0.65, 0.005, 40, &mut s), 0.0);
        // Off the image or without a surface: nothing.
        assert_eq!(connected_rise(&d, (-1, 10), 0.65, 0.005, 40, &mut s), 0.0);
        assert_eq!(
            connected_rise(&d, (15, 10), f32::NAN, 0.005, 40, &mut s),
            0.0
        );
    }
    /// A fitted geometry whose palm is `palm_half` cells long and 5 cells wide, the grid at
    /// depth `z_c`, principal point `pp`.
    fn palm_geom(palm_half: f64, z_c: f32, pp: (f64, f64)) -> FittedGeometry {
        FittedGeometry {
            half_len: 60,
            half_wid: 4,
            plate_half_px: 2.0,
            max_half_px: 40.0,
            clearance_px: 4.0,
            footprint_px: 5.0,
            palm_half_px: palm_half,
            palm_band_px: 0.0,
            strip_px: 2.0,
            m_per_px: 0.002,
            max_palm_hit: 0.02,
            principal: pp,
            z_c,
            perp_search_px: 0,
            face_skew: false,
            split_valley_m: 0.0,
            lower_step_m: 0.0,
        }
    }

    #[test]
    fn the_palm_is_looked_for_where_the_camera_sees_it() {
        // A 200 x 100 image, principal point (20, 50); a grasp at u = 120 on a surface at
        // 0.5 m, closing along v, palm underside at 0.4 m: its image is the grid's scaled by
        // 0.5 / 0.4 about the principal point, so it is seen around u = 20 + 100 * 1.25 = 145.
        let (w, h) = (200u32, 100u32);
        let mut z = vec![0.6f32; (w * h) as usize];
        // Something above the palm where the palm is seen (u 143..148), not where the grid at
        // the centre's depth lies (u 118..123).
        for v in 40..60 {
            for u in 143..148 {
                z[(v * w + u) as usize] = 0.3;
            }
        }
        let d = DepthImage::from_metres(w, h, z.clone()).unwrap();
        let g = palm_geom(20.0, 0.5, (20.0, 50.0));
        let (sn, cs) = std::f64::consts::FRAC_PI_2.sin_cos();
        let (mut m, mut ig) = (Vec::new(), Vec::new());
        let (hits, cells) = palm_hits(&d, (120.0, 50.0), (sn, cs), &g, 0.4, 0, (&mut m, &mut ig));
        assert_eq!(cells, 41 * 5);
        assert!(hits as f64 > 0.3 * cells as f64, "{hits} of {cells}");
        // The same obstacle where the grid lies is not under the palm.
        let mut z2 = vec![0.6f32; (w * h) as usize];
        for v in 40..60 {
            for u in 118..123 {
                z2[(v * w + u) as usize] = 0.3;
            }
        }
        let d2 = DepthImage::from_metres(w, h, z2).unwrap();
        assert_eq!(
            palm_hits(&d2, (120.0, 50.0), (sn, cs), &g, 0.4, 0, (&mut m, &mut ig)).0,
            0
        );
        // The majority filter: one noisy pixel under the palm is not an obstacle, a rod three
        // pixels wide across it is.
        let mut z4 = vec![0.6f32; (w * h) as usize];
        z4[(50 * w + 145) as usize] = 0.3;
        let d4 = DepthImage::from_metres(w, h, z4.clone()).unwrap();
        assert_eq!(
            palm_hits(&d4, (120.0, 50.0), (sn, cs), &g, 0.4, 0, (&mut m, &mut ig)).0,
            1
        );
        assert_eq!(
            palm_hits(&d4, (120.0, 50.0), (sn, cs), &g, 0.4, 2, (&mut m, &mut ig)).0,
            0
        );
        for v in 48..52 {
            for u in 140..152 {
                z4[(v * w + u) as usize] = 0.3;
            }
        }
        let d4 = DepthImage::from_metres(w, h, z4).unwrap();
        assert!(palm_hits(&d4, (120.0, 50.0), (sn, cs), &g, 0.4, 2, (&mut m, &mut ig)).0 >= 10);
        // A palm reaching out of the image counts the cells outside as hits; missing depth
        // inside does not.
        let mut z3 = vec![0.6f32; (w * h) as usize];
        z3[(75 * w + 120) as usize] = f32::NAN; // seen at a = -20
        z3[(75 * w + 121) as usize] = f32::NAN;
        let d3 = DepthImage::from_metres(w, h, z3).unwrap();
        let g3 = palm_geom(20.0, 0.5, (120.0, 50.0));
        let (hits, _) = palm_hits(&d3, (120.0, 90.0), (sn, cs), &g3, 0.4, 0, (&mut m, &mut ig));
        // Cell a along the axis is seen at v = 50 + 1.25 (40 + a), outside the image (v >= 100)
        // for a = 0..=20: 21 rows of 5 cells.
        assert_eq!(hits, 21 * 5);
    }
}
