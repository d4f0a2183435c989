//! One frame: Lab, the pyramid, the three features per level, the collapse and the FC sum.

use super::buffers::{Buffers, LevelBufs, buf, grow, resize};
use super::colour::colour_level;
use super::contrast::contrast_level;
use super::orientation::orient_level;
use super::plan::{binom5_sqrt2, shared_plan};
use super::rows::{push_taps, xrow, yrow};
use super::stream::for_rows;
use crate::op;
use crate::params::FcParams;
use pulp::{Arch, Simd, WithSimd};

pub(super) struct LabRows<'a> {
    pub(super) t: &'a crate::lab::LabTables,
    pub(super) rgb: &'a [u8],
    pub(super) l: &'a mut [f64],
    pub(super) a: &'a mut [f64],
    pub(super) b: &'a mut [f64],
}
impl WithSimd for LabRows<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        crate::lab::lab_rows(self.t, self.rgb, self.l, self.a, self.b);
    }
}

/// The pyramid's x-pass of one row (spec §3): the reflect-101 binom5 filter at the even
/// samples only, `dst[j] = Σ_t p_t · src[refl(2j + t − 2)]`, without a padded copy of the row
/// (that 5 KB copy per row went through `rep movsb` and cost ≈ 4 % of a frame).  The products
/// are summed in the order of [`crate::op::padded_core`] (fused on the vector levels), so the
/// values are those of filtering the whole row and keeping every other sample.
pub(super) struct PyrRow<'a> {
    pub(super) src: &'a [f64],
    pub(super) dst: &'a mut [f64],
    /// Scratch for the even and odd samples.
    pub(super) even: &'a mut Vec<f64>,
    pub(super) odd: &'a mut Vec<f64>,
}
impl WithSimd for PyrRow<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        if std::any::TypeId::of::<S>() == std::any::TypeId::of::<pulp::Scalar>() {
            pyr_row::<false>(self.src, self.dst, self.even, self.odd);
        } else {
            pyr_row::<true>(self.src, self.dst, self.even, self.odd);
        }
    }
}

#[inline(always)]
fn pyr_row<const FMA: bool>(src: &[f64], dst: &mut [f64], even: &mut Vec<f64>, odd: &mut Vec<f64>) {
    let k = binom5_sqrt2();
    let n = src.len();
    let border = |j: usize| {
        let mut acc = 0.0;
        for (t, &kt) in k.iter().enumerate() {
            let i = op::refl(2 * j as isize + t as isize - 2, n);
            acc = op::madd::<f64, FMA>(kt, src[i], acc);
        }
        acc
    };
    // Interior: 2j − 2 ≥ 0 and 2j + 2 ≤ n − 1, i.e. 1 ≤ j < j1.
    let j1 = if n >= 3 { (n - 3) / 2 + 1 } else { 1 };
    let j1 = j1.min(dst.len()).max(1);
    // Even and odd samples apart (contiguous, so that the sum below vectorises):
    // dst[j] = k0·e[j−1] + k1·o[j−1] + k2·e[j] + k3·o[j] + k4·e[j+1].
    let half = n / 2;
    grow(even, half + 1);
    grow(odd, half);
    for (i, pair) in src.chunks_exact(2).enumerate() {
        even[i] = pair[0];
        odd[i] = pair[1];
    }
    if n % 2 == 1 {
        even[half] = src[n - 1];
    }
    if let Some(d) = dst.first_mut() {
        *d = border(0);
    }
    if j1 > 1 {
        let m = j1 - 1;
        let (e0, e1, e2) = (&even[..m], &even[1..m + 1], &even[2..m + 2]);
        let (o0, o1) = (&odd[..m], &odd[1..m + 1]);
        for (i, d) in dst[1..j1].iter_mut().enumerate() {
            let mut acc = op::madd::<f64, FMA>(k[0], e0[i], 0.0);
            acc = op::madd::<f64, FMA>(k[1], o0[i], acc);
            acc = op::madd::<f64, FMA>(k[2], e1[i], acc);
            acc = op::madd::<f64, FMA>(k[3], o1[i], acc);
            *d = op::madd::<f64, FMA>(k[4], e2[i], acc);
        }
    }
    for (j, d) in dst.iter_mut().enumerate().skip(j1) {
        *d = border(j);
    }
}

/// Compute everything for an RGB image of `w × h` (interleaved u8 RGB) into `b`.
///
/// With `keep_levels` false the level-0 feature maps are collapsed in place (moved into
/// `b.collapsed`, leaving them empty) instead of copied: three full-size maps fewer, for
/// callers that want only the collapsed and FC maps. The values are the same.
#[allow(clippy::too_many_arguments)]
pub(crate) fn compute(
    arch: Arch,
    par: bool,
    p: &FcParams,
    rgb: &[u8],
    w: usize,
    h: usize,
    b: &mut Buffers,
    keep_levels: bool,
) {
    if b.plan
        .as_ref()
        .is_none_or(|pl| pl.w != w || pl.h != h || pl.params != *p)
    {
        b.plan = Some(shared_plan(p, w, h));
    }
    let Buffers {
        plan,
        levels,
        t64,
        t32,
        rings,
        scratch,
        collapsed,
        fc,
    } = b;
    let plan = plan.as_ref().expect("plan set above");
    let nl = plan.levels.len();
    levels.resize_with(nl, LevelBufs::default);

    // Lab at level 0 (bit-identical table form of the conversion; tables built once).
    static LAB: std::sync::OnceLock<crate::lab::LabTables> = std::sync::OnceLock::new();
    let tables = LAB.get_or_init(crate::lab::LabTables::new);
    {
        let n = w * h;
        for c in levels[0].lab.iter_mut() {
            resize(c, n);
        }
        let [l, a, bb] = &mut levels[0].lab;
        arch.dispatch(LabRows {
            t: tables,
            rgb,
            l,
            a,
            b: bb,
        });
    }
    // Pyramid.
    for k in 0..nl.saturating_sub(1) {
        let lp = &plan.levels[k];
        let (nw, nh) = (lp.w.div_ceil(2), lp.h.div_ceil(2));
        let (_, py) = lp.pyr.as_ref().expect("not the last level");
        let (cur, rest) = levels.split_at_mut(k + 1);
        for c in 0..3 {
            let src = &cur[k].lab[c];
            let tb = buf(t64, lp.h * nw);
            for_rows(par, tb, nw, scratch, |y, row, s| {
                arch.dispatch(PyrRow {
                    src: &src[y * lp.w..(y + 1) * lp.w],
                    dst: row,
                    even: &mut s.a64,
                    odd: &mut s.b64,
                });
            });
            let dst = &mut rest[0].lab[c];
            resize(dst, nw * nh);
            let t = &*tb;
            for_rows(par, dst, nw, scratch, |o, row, s| {
                s.p64.clear();
                push_taps(&mut s.p64, py, o, 0, 1, nw, 1.0);
                yrow(arch, &s.p64, t, row);
            });
        }
    }
    // Without `keep_levels` the buffers of a stage are released once it is done (the pyramid's
    // scratch, then each level's a and b after its colour clutter, its L after its orientation
    // clutter), and each feature map is allocated when its pass starts: the peak then holds one
    // level's Lab with one feature map, not every buffer of the frame at once.
    if !keep_levels {
        *t64 = Vec::new();
    }
    // Features per level.
    for k in 0..nl {
        let lp = &plan.levels[k];
        let LevelBufs { lab, feat } = &mut levels[k];
        let [fcol, fcon, fori] = feat;
        resize(fcol, lp.w * lp.h);
        colour_level(arch, par, lp, lab, rings, fcol);
        if !keep_levels {
            lab[1] = Vec::new();
            lab[2] = Vec::new();
        }
        resize(fcon, lp.w * lp.h);
        contrast_level(arch, par, lp, &lab[0], rings, fcon);
        resize(fori, lp.w * lp.h);
        orient_level(arch, par, lp, &lab[0], rings, fori);
        if !keep_levels {
            lab[0] = Vec::new();
        }
    }
    // Collapse.  The upsampled level 1 covers the whole image (its size is ≥ the image's), so
    // its pass writes max(level 0, U) directly; the copy of level 0 is only made otherwise.
    let covers = |k: usize| {
        plan.levels
            .get(k)
            .and_then(|lp| lp.up.as_ref())
            .is_some_and(|(ux, uy)| ux.n_out == w && uy.n_out == h)
    };
    let (level0, coarser) = levels.split_at_mut(1);
    for (fi, out) in collapsed.iter_mut().enumerate() {
        // In place: `out` holds level 0 and each coarser level is max-ed into it (the fused
        // pass below computes the same max(level 0, U)).
        let fused = keep_levels && covers(1);
        if keep_levels {
            resize(out, w * h);
            if !fused {
                out.copy_from_slice(&level0[0].feat[fi]);
            }
        } else {
            *out = std::mem::take(&mut level0[0].feat[fi]);
        }
        let f0 = &level0[0].feat[fi];
        for k in 1..nl {
            let lp = &plan.levels[k];
            let (ux, uy) = lp.up.as_ref().expect("level > 0");
            let (cw, ch) = (ux.n_out, uy.n_out);
            let src = &coarser[k - 1].feat[fi];
            let tb = buf(t32, lp.h * cw);
            for_rows(par, tb, cw, scratch, |y, row, s| {
                // Zero-insert + 5-tap filter, once per level step, then crop (the last step
                // writes into `row` when it is exactly `cw` long).
                let mut n = lp.w;
                grow(&mut s.b32, lp.w << k);
                let steps = lp.up_x_steps.len();
                for (j, step) in lp.up_x_steps.iter().enumerate() {
                    grow(&mut s.a32, 2 * n);
                    let from = if j == 0 {
                        &src[y * lp.w..(y + 1) * lp.w]
                    } else {
                        &s.b32[..n]
                    };
                    for (pair, &v) in s.a32[..2 * n].chunks_exact_mut(2).zip(from) {
                        pair[0] = v;
                        pair[1] = 0.0;
                    }
                    if j + 1 == steps && 2 * n == cw {
                        xrow(arch, step, &s.a32[..2 * n], row);
                        return;
                    }
                    xrow(arch, step, &s.a32[..2 * n], &mut s.b32[..2 * n]);
                    n *= 2;
                }
                row.copy_from_slice(&s.b32[..cw]);
            });
            let t = &*tb;
            let first = k == 1 && fused;
            for_rows(par, &mut out[..ch * w], w, scratch, |o, row, s| {
                s.p32.clear();
                push_taps(&mut s.p32, uy, o, 0, 1, cw, 1.0);
                grow(&mut s.a32, cw);
                yrow(arch, &s.p32, t, &mut s.a32[..cw]);
                if first {
                    let base = &f0[o * w..o * w + cw];
                    for ((m, &u), &b) in row[..cw].iter_mut().zip(&s.a32).zip(base) {
                        *m = b.max(u);
                    }
                } else {
                    for (m, &u) in row[..cw].iter_mut().zip(&s.a32) {
                        *m = m.max(u);
                    }
                }
            });
        }
    }
    if !keep_levels {
        // Dead until the next frame's later stages: the collapse scratch, the coarser levels'
        // feature maps and the orientation rings (the colour ring, in use at the next frame's
        // peak, is kept).
        *t32 = Vec::new();
        for lb in coarser.iter_mut() {
            lb.feat = Default::default();
        }
        rings.o1 = Default::default();
        rings.o2 = Default::default();
        rings.o3 = Default::default();
    }
    resize(fc, w * h);
    let [c0, c1, c2] = &*collapsed;
    let (k0, k1, k2) = (1.0 / 0.2088, 1.0 / 0.0660, 1.0 / 0.0269);
    for i in 0..w * h {
        fc[i] = (f64::from(c0[i]) * k0 + f64::from(c1[i]) * k1 + f64::from(c2[i]) * k2) as f32;
    }
}
