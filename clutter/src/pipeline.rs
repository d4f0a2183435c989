//! The Feature Congestion pipeline: per-size plan (all operators), workspace buffers and the
//! per-frame computation.

use crate::kernels;
use std::any::TypeId;

use crate::op::{self, Op1d, Real};
use crate::params::FcParams;
use pulp::{Arch, Simd, WithSimd};

/// Normalised Gaussian `G(hs, σ, c)` of the spec (§0.1).
pub(crate) fn gauss(hs: usize, sigma: f64, c: f64) -> Vec<f64> {
    let hs = hs as isize;
    let w: Vec<f64> = (-hs..=hs)
        .map(|t| (-(t as f64 - c).powi(2) / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f64 = w.iter().sum();
    w.into_iter().map(|v| v / s).collect()
}

/// Python's `round` (half to even), as a half-support.
pub(crate) fn py_round(x: f64) -> usize {
    x.round_ties_even().max(0.0) as usize
}

/// Pyramid kernel of pyrtools' `binom5` (unnormalised, Σ = √2).
pub(crate) fn binom5_sqrt2() -> [f64; 5] {
    let s = std::f64::consts::SQRT_2;
    [1.0, 4.0, 6.0, 4.0, 1.0].map(|v| v * s / 16.0)
}

/// Collapse kernel `[.05 .25 .4 .25 .05]`.
pub(crate) const K5: [f64; 5] = [0.05, 0.25, 0.4, 0.25, 0.05];

/// Separable terms of the diagonal kernels actually used (of the exact 7 x-even + 6 x-odd).
/// The dropped terms have singular values ≤ 1.3 % of the largest; on the 16 reference images
/// this changes the FC map by ≤ 1e-5 relative (the exact decomposition: ≤ 2e-6), for 78 fewer
/// multiply-adds per pixel and level.  See the crate README.
pub(crate) const ORIENT_EVEN_TERMS: usize = 6;
/// See [`ORIENT_EVEN_TERMS`].
pub(crate) const ORIENT_ODD_TERMS: usize = 4;

/// Operators of one pyramid level of side lengths `w × h`.
pub(crate) struct LevelPlan {
    pub w: usize,
    pub h: usize,
    col_x: Op1d<f64>,
    col_y: Op1d<f64>,
    con_x: Op1d<f64>,
    con_y: Op1d<f64>,
    /// x-passes of the inner and outer DoG Gaussians (run together, see [`xrows`]).
    dog_x: [Op1d<f64>; 2],
    dogi_y: Op1d<f64>,
    dogo_y: Op1d<f64>,
    /// x-pass orientation filters: H_X, H_Y, RE_V[..], RO_V[..].
    ori_x: Vec<Op1d<f32>>,
    /// y-pass orientation filters: H_Y (for H), H_X (for V), RE_U[..], RO_U[..].
    ori_y: Vec<Op1d<f32>>,
    /// Number of x-even terms in `ori_x` / `ori_y` (after H and V).
    n_even: usize,
    pool_x: Op1d<f32>,
    pool_y: Op1d<f32>,
    ocov_x: Op1d<f32>,
    ocov_y: Op1d<f32>,
    /// To the next level (None on the coarsest).
    pyr: Option<(Op1d<f64>, Op1d<f64>)>,
    /// Full-resolution reflect-101 binom5 row filter (the x-pass of `pyr`, before decimation).
    pyr_full_x: Op1d<f64>,
    /// Row filters of the zero-insert upsampling steps to level 0 (x-pass of `up`, vectorised).
    up_x_steps: Vec<Op1d<f32>>,
    /// Upsampling to the full-size grid, cropped (None on level 0).
    up: Option<(Op1d<f32>, Op1d<f32>)>,
}

impl LevelPlan {
    fn new(
        p: &FcParams,
        w: usize,
        h: usize,
        full: (usize, usize),
        level: usize,
        last: bool,
    ) -> Self {
        let gcol = gauss(py_round(2.0 * p.color_pool_sigma), p.color_pool_sigma, 0.0);
        let gcon = gauss(
            py_round(2.0 * p.contrast_pool_sigma),
            p.contrast_pool_sigma,
            0.0,
        );
        let a = py_round(3.0 * p.contrast_filt_sigma);
        let gi = gauss(a, 0.71 * p.contrast_filt_sigma, 0.0);
        let go = gauss(a, 1.14 * p.contrast_filt_sigma, 0.0);
        let ovl = |n: usize, k: &[f64]| {
            Op1d::probe(n, k.len() / 2 + 2, |x| op::ovl(x, k)).with_pad(k, true)
        };
        let conv = |n: usize, k: &[f64]| {
            Op1d::probe(n, k.len() / 2 + 2, |x| op::conv_refl(x, k)).with_pad(k, false)
        };
        let conv32 = |n: usize, k: &[f64]| conv(n, k).to_f32();
        let mut ori_x = vec![conv32(w, &kernels::H_X), conv32(w, &kernels::H_Y)];
        let mut ori_y = vec![conv32(h, &kernels::H_Y), conv32(h, &kernels::H_X)];
        let (ke, ko) = (ORIENT_EVEN_TERMS, ORIENT_ODD_TERMS);
        for (u, v) in kernels::RE_U.iter().zip(&kernels::RE_V).take(ke) {
            ori_x.push(conv32(w, v));
            ori_y.push(conv32(h, u));
        }
        for (u, v) in kernels::RO_U.iter().zip(&kernels::RO_V).take(ko) {
            ori_x.push(conv32(w, v));
            ori_y.push(conv32(h, u));
        }
        let pk = gauss(py_round(2.0 * 1.75), 1.75, 0.0);
        let pk2: Vec<f64> = pk.iter().map(|v| 2.0 * v).collect();
        let pool = |n: usize| {
            Op1d::probe(n, 10, |x| {
                op::decimate(&op::conv_refl(&op::ovl(&op::zero_insert(x), &pk2), &pk))
            })
            .to_f32()
        };
        let gori = gauss(py_round(8.0 * 3.5), 4.0 * 3.5, 0.0);
        let pyr = (!last).then(|| {
            let b = binom5_sqrt2();
            let f = |n: usize| Op1d::probe(n, 6, |x| op::decimate(&op::conv_refl(x, &b)));
            (f(w), f(h))
        });
        let up = (level > 0).then(|| {
            let one = |n: usize| Op1d::probe(n, 6, |x| op::conv_refl(&op::zero_insert(x), &K5));
            let chain = |n: usize, target: usize| {
                let mut o = one(n);
                for _ in 1..level {
                    o = one(o.n_out).after(&o);
                }
                crop(o, target).to_f32()
            };
            (chain(w, full.0), chain(h, full.1))
        });
        let b5 = binom5_sqrt2();
        let pyr_full_x = Op1d::probe(w, 4, |x| op::conv_refl(x, &b5)).with_pad(&b5, false);
        let up_x_steps = (0..level)
            .map(|j| {
                let n = w << (j + 1);
                Op1d::probe(n, 4, |x| op::conv_refl(x, &K5))
                    .with_pad(&K5, false)
                    .to_f32()
            })
            .collect();
        LevelPlan {
            w,
            h,
            pyr_full_x,
            up_x_steps,
            col_x: ovl(w, &gcol),
            col_y: ovl(h, &gcol),
            con_x: ovl(w, &gcon),
            con_y: ovl(h, &gcon),
            dog_x: [conv(w, &gi), conv(w, &go)],
            dogi_y: conv(h, &gi),
            dogo_y: conv(h, &go),
            ori_x,
            ori_y,
            n_even: ke,
            pool_x: pool(w),
            pool_y: pool(h),
            ocov_x: ovl(w, &gori).to_f32(),
            ocov_y: ovl(h, &gori).to_f32(),
            pyr,
            up,
        }
    }
}

/// Keep the first `n` outputs of an operator.
fn crop(mut o: Op1d<f64>, n: usize) -> Op1d<f64> {
    let n = n.min(o.n_out);
    o.n_out = n;
    o.starts.truncate(n);
    o.weights.truncate(n * o.width);
    o.interior = (o.interior.0.min(n), o.interior.1.min(n));
    o
}

/// Plans built in this process, most recent last (a few sizes at most: cameras rarely change).
static PLANS: std::sync::Mutex<Vec<std::sync::Arc<Plan>>> = std::sync::Mutex::new(Vec::new());

/// The plan of `(p, w, h)`, shared by every model and workspace of the process: the per-size
/// set-up is paid once per process and size, not once per [`crate::FeatureCongestion`].
pub(crate) fn shared_plan(p: &FcParams, w: usize, h: usize) -> std::sync::Arc<Plan> {
    const KEEP: usize = 4;
    let hit = |v: &Vec<std::sync::Arc<Plan>>| {
        v.iter()
            .find(|pl| pl.w == w && pl.h == h && pl.params == *p)
            .cloned()
    };
    if let Ok(v) = PLANS.lock()
        && let Some(pl) = hit(&v)
    {
        return pl;
    }
    // Built outside the lock (another thread may build the same plan meanwhile: both are equal).
    let pl = std::sync::Arc::new(Plan::new(p, w, h));
    if let Ok(mut v) = PLANS.lock() {
        if let Some(existing) = hit(&v) {
            return existing;
        }
        if v.len() >= KEEP {
            v.remove(0);
        }
        v.push(pl.clone());
    }
    pl
}

/// Per-size plan for all levels.
pub(crate) struct Plan {
    /// The parameters the operators were built for.
    pub params: FcParams,
    pub w: usize,
    pub h: usize,
    pub levels: Vec<LevelPlan>,
}

impl Plan {
    pub(crate) fn new(p: &FcParams, w: usize, h: usize) -> Self {
        let mut levels = Vec::with_capacity(p.numlevels);
        let (mut lw, mut lh) = (w, h);
        for k in 0..p.numlevels {
            levels.push(LevelPlan::new(p, lw, lh, (w, h), k, k + 1 == p.numlevels));
            lw = lw.div_ceil(2);
            lh = lh.div_ceil(2);
        }
        Plan {
            params: *p,
            w,
            h,
            levels,
        }
    }
}

/// Scratch of one row task.
#[derive(Default)]
pub(crate) struct Scratch {
    a64: Vec<f64>,
    b64: Vec<f64>,
    a32: Vec<f32>,
    b32: Vec<f32>,
    p64: Vec<(f64, usize)>,
    p32: Vec<(f32, usize)>,
    q64: Vec<(f64, f64, usize)>,
    q32: Vec<(f32, f32, usize)>,
    c64: Vec<f64>,
    c32: Vec<f32>,
    ring64: Ring<f64>,
}

/// Per-level buffers.
#[derive(Default)]
pub(crate) struct LevelBufs {
    /// L, a, b of this level (row-major, f64).
    lab: [Vec<f64>; 3],
    /// Level feature maps: colour, contrast, orientation.
    pub feat: [Vec<f32>; 3],
}

/// Reusable buffers (see [`crate::FcWorkspace`]).
#[derive(Default)]
pub(crate) struct Buffers {
    pub plan: Option<std::sync::Arc<Plan>>,
    pub levels: Vec<LevelBufs>,
    t64: Vec<f64>,
    t32: Vec<f32>,
    rings: Rings,
    scratch: Scratch,
    /// Collapsed colour, contrast, orientation maps (full size, un-normalised).
    pub collapsed: [Vec<f32>; 3],
    /// FC map.
    pub fc: Vec<f32>,
}

/// Make `v` at least `n` long (scratch: contents are overwritten by the caller).
fn grow<T: Clone + Default>(v: &mut Vec<T>, n: usize) {
    if v.len() < n {
        v.resize(n, T::default());
    }
}

/// The first `n` elements of a scratch map buffer, grown when needed (never shrunk or cleared).
fn buf<T: Clone + Default>(v: &mut Vec<T>, n: usize) -> &mut [T] {
    grow(v, n);
    &mut v[..n]
}

fn resize<T: Clone + Default>(v: &mut Vec<T>, n: usize) {
    if v.len() != n {
        v.clear();
        v.resize(n, T::default());
    }
}

/// Calls `f(row_index, row, scratch)` on each `row_len` chunk of `dst`; with the `rayon` feature
/// the rows run in parallel (the per-row computation is the same, so is the output).
fn for_rows<T: Send>(
    par: bool,
    dst: &mut [T],
    row_len: usize,
    scratch: &mut Scratch,
    f: impl Fn(usize, &mut [T], &mut Scratch) + Sync + Send,
) {
    #[cfg(feature = "rayon")]
    if par {
        use rayon::prelude::*;
        dst.par_chunks_mut(row_len)
            .enumerate()
            .for_each_init(Scratch::default, |s, (y, row)| f(y, row, s));
        return;
    }
    let _ = par;
    for (y, row) in dst.chunks_mut(row_len).enumerate() {
        f(y, row, scratch);
    }
}

struct ApplyRow<'a, T> {
    op: &'a Op1d<T>,
    src: &'a [T],
    dst: &'a mut [T],
    buf: &'a mut Vec<T>,
}
impl<T: Real> WithSimd for ApplyRow<'_, T> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        // Registers: 8 vector accumulators (64 f32 or 32 f64 with AVX2).
        let fma = TypeId::of::<S>() != TypeId::of::<pulp::Scalar>();
        let wide = std::mem::size_of::<T>() == 4;
        #[cfg(target_arch = "x86_64")]
        if TypeId::of::<S>() == TypeId::of::<pulp::x86::V4>() {
            // 8 zmm accumulators.
            // Short rows (coarse levels) take one-register blocks instead of the scalar path.
            let n = self.dst.len();
            match (wide, n >= 128, n >= 64) {
                (true, true, _) => {
                    op::apply_row::<T, 128, true>(self.op, self.src, self.dst, self.buf)
                }
                (true, false, _) => {
                    op::apply_row::<T, 16, true>(self.op, self.src, self.dst, self.buf)
                }
                (false, _, true) => {
                    op::apply_row::<T, 64, true>(self.op, self.src, self.dst, self.buf)
                }
                (false, _, false) => {
                    op::apply_row::<T, 8, true>(self.op, self.src, self.dst, self.buf)
                }
            }
            return;
        }
        match (wide, fma) {
            (true, true) => op::apply_row::<T, 64, true>(self.op, self.src, self.dst, self.buf),
            (false, true) => op::apply_row::<T, 32, true>(self.op, self.src, self.dst, self.buf),
            (true, false) => op::apply_row::<T, 32, false>(self.op, self.src, self.dst, self.buf),
            (false, false) => op::apply_row::<T, 16, false>(self.op, self.src, self.dst, self.buf),
        }
    }
}

struct Gather<'a, T> {
    pairs: &'a [(T, usize)],
    src: &'a [T],
    dst: &'a mut [T],
}
impl<T: Real> WithSimd for Gather<'_, T> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        let fma = TypeId::of::<S>() != TypeId::of::<pulp::Scalar>();
        let wide = std::mem::size_of::<T>() == 4;
        #[cfg(target_arch = "x86_64")]
        if TypeId::of::<S>() == TypeId::of::<pulp::x86::V4>() {
            // 8 zmm accumulators.
            let n = self.dst.len();
            match (wide, n >= 128, n >= 64) {
                (true, true, _) => op::gather::<T, 128, true>(self.pairs, self.src, self.dst),
                (true, false, _) => op::gather::<T, 16, true>(self.pairs, self.src, self.dst),
                (false, _, true) => op::gather::<T, 64, true>(self.pairs, self.src, self.dst),
                (false, _, false) => op::gather::<T, 8, true>(self.pairs, self.src, self.dst),
            }
            return;
        }
        match (wide, fma) {
            (true, true) => op::gather::<T, 64, true>(self.pairs, self.src, self.dst),
            (false, true) => op::gather::<T, 32, true>(self.pairs, self.src, self.dst),
            (true, false) => op::gather::<T, 32, false>(self.pairs, self.src, self.dst),
            (false, false) => op::gather::<T, 16, false>(self.pairs, self.src, self.dst),
        }
    }
}

struct Gather2<'a, T> {
    pairs: &'a [(T, T, usize)],
    src: &'a [T],
    da: &'a mut [T],
    db: &'a mut [T],
}
impl<T: Real> WithSimd for Gather2<'_, T> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        let fma = TypeId::of::<S>() != TypeId::of::<pulp::Scalar>();
        let wide = std::mem::size_of::<T>() == 4;
        let (p, s, a, b) = (self.pairs, self.src, self.da, self.db);
        #[cfg(target_arch = "x86_64")]
        if TypeId::of::<S>() == TypeId::of::<pulp::x86::V4>() {
            let n = a.len();
            match (wide, n >= 64, n >= 32) {
                (true, true, _) => op::gather2::<T, 64, true>(p, s, a, b),
                (true, false, _) => op::gather2::<T, 16, true>(p, s, a, b),
                (false, _, true) => op::gather2::<T, 32, true>(p, s, a, b),
                (false, _, false) => op::gather2::<T, 8, true>(p, s, a, b),
            }
            return;
        }
        match (wide, fma) {
            (true, true) => op::gather2::<T, 32, true>(p, s, a, b),
            (false, true) => op::gather2::<T, 16, true>(p, s, a, b),
            (true, false) => op::gather2::<T, 16, false>(p, s, a, b),
            (false, false) => op::gather2::<T, 8, false>(p, s, a, b),
        }
    }
}

struct LabRows<'a> {
    t: &'a crate::lab::LabTables,
    rgb: &'a [u8],
    l: &'a mut [f64],
    a: &'a mut [f64],
    b: &'a mut [f64],
}
impl WithSimd for LabRows<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        crate::lab::lab_rows(self.t, self.rgb, self.l, self.a, self.b);
    }
}

struct MultiRow<'a, T> {
    ops: &'a [Op1d<T>],
    src: &'a [T],
    dst: &'a mut [T],
    buf: &'a mut Vec<T>,
}
impl<T: Real> WithSimd for MultiRow<'_, T> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        let wide = std::mem::size_of::<T>() == 4;
        let (o, s, d, b) = (self.ops, self.src, self.dst, self.buf);
        #[cfg(target_arch = "x86_64")]
        if TypeId::of::<S>() == TypeId::of::<pulp::x86::V4>() {
            // 4 filters × 4 zmm (f32) / 2 filters × 4 zmm (f64): 16 or 8 accumulators.
            if wide {
                op::padded_rows_multi::<T, 64, 4, true>(o, s, d, b);
            } else {
                op::padded_rows_multi::<T, 32, 2, true>(o, s, d, b);
            }
            return;
        }
        if TypeId::of::<S>() != TypeId::of::<pulp::Scalar>() {
            // 3 (f32) or 2 (f64) filters × 4 ymm: 12 or 8 of the 16 registers.
            if wide {
                op::padded_rows_multi::<T, 32, 3, true>(o, s, d, b);
            } else {
                op::padded_rows_multi::<T, 16, 2, true>(o, s, d, b);
            }
            return;
        }
        if wide {
            op::padded_rows_multi::<T, 16, 2, false>(o, s, d, b);
        } else {
            op::padded_rows_multi::<T, 8, 2, false>(o, s, d, b);
        }
    }
}

/// `dst[m·w ..][..w] = ops[m](src)` for every operator: together when [`op::multi_ok`]
/// (one padded copy, each load feeding several filters), else one by one.
#[inline(never)]
fn xrows<T: Real>(arch: Arch, ops: &[Op1d<T>], src: &[T], dst: &mut [T]) {
    if op::multi_ok(ops) {
        T::with_pad_buf(|buf| arch.dispatch(MultiRow { ops, src, dst, buf }));
    } else {
        let w = src.len();
        for (m, opx) in ops.iter().enumerate() {
            xrow(arch, opx, src, &mut dst[m * w..(m + 1) * w]);
        }
    }
}

#[inline(never)]
fn yrow2<T: Real>(arch: Arch, pairs: &[(T, T, usize)], src: &[T], da: &mut [T], db: &mut [T]) {
    arch.dispatch(Gather2 { pairs, src, da, db });
}

#[inline(never)]
fn xrow<T: Real>(arch: Arch, op: &Op1d<T>, src: &[T], dst: &mut [T]) {
    T::with_pad_buf(|buf| arch.dispatch(ApplyRow { op, src, dst, buf }));
}

#[inline(never)]
fn yrow<T: Real>(arch: Arch, pairs: &[(T, usize)], src: &[T], dst: &mut [T]) {
    arch.dispatch(Gather { pairs, src, dst });
}

/// Append the taps of column operator `op` at output row `o`, reading map `m` of an interleaved
/// buffer with `nm` maps of row length `w` (rows `[y][m][x]`).
#[inline]
fn push_taps<T: Real>(
    pairs: &mut Vec<(T, usize)>,
    op: &Op1d<T>,
    o: usize,
    m: usize,
    nm: usize,
    w: usize,
    scale: T,
) {
    let (s, ws) = op::y_taps(op, o);
    for (j, &wt) in ws.iter().enumerate() {
        if wt != T::ZERO {
            pairs.push((scale * wt, ((s + j) * nm + m) * w));
        }
    }
}

/// Compute everything for an RGB image of `w × h` (interleaved u8 RGB) into `b`.
pub(crate) fn compute(
    arch: Arch,
    par: bool,
    p: &FcParams,
    rgb: &[u8],
    w: usize,
    h: usize,
    b: &mut Buffers,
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
                // Full-resolution filter (vectorised), then keep the even samples.
                grow(&mut s.a64, lp.w);
                xrow(
                    arch,
                    &lp.pyr_full_x,
                    &src[y * lp.w..(y + 1) * lp.w],
                    &mut s.a64[..lp.w],
                );
                for (d, v) in row.iter_mut().zip(s.a64.iter().step_by(2)) {
                    *d = *v;
                }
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
    // Features per level.
    for k in 0..nl {
        let lp = &plan.levels[k];
        let lb = &mut levels[k];
        for f in lb.feat.iter_mut() {
            resize(f, lp.w * lp.h);
        }
        let [fcol, fcon, fori] = &mut lb.feat;
        colour_level(arch, par, lp, &lb.lab, rings, fcol);
        contrast_level(arch, par, lp, &lb.lab[0], rings, fcon);
        orient_level(arch, par, lp, &lb.lab[0], rings, fori);
    }
    // Collapse.
    for (fi, out) in collapsed.iter_mut().enumerate() {
        resize(out, w * h);
        out.copy_from_slice(&levels[0].feat[fi]);
        for k in 1..nl {
            let lp = &plan.levels[k];
            let (ux, uy) = lp.up.as_ref().expect("level > 0");
            let (cw, ch) = (ux.n_out, uy.n_out);
            let src = &levels[k].feat[fi];
            let tb = buf(t32, lp.h * cw);
            for_rows(par, tb, cw, scratch, |y, row, s| {
                // Zero-insert + 5-tap filter, once per level step, then crop.
                let mut n = lp.w;
                grow(&mut s.b32, lp.w << k);
                s.b32[..n].copy_from_slice(&src[y * lp.w..(y + 1) * lp.w]);
                for step in &lp.up_x_steps {
                    grow(&mut s.a32, 2 * n);
                    for (pair, &v) in s.a32[..2 * n].chunks_exact_mut(2).zip(&s.b32[..n]) {
                        pair[0] = v;
                        pair[1] = 0.0;
                    }
                    xrow(arch, step, &s.a32[..2 * n], &mut s.b32[..2 * n]);
                    n *= 2;
                }
                row.copy_from_slice(&s.b32[..cw]);
            });
            let t = &*tb;
            for_rows(par, &mut out[..ch * w], w, scratch, |o, row, s| {
                s.p32.clear();
                push_taps(&mut s.p32, uy, o, 0, 1, cw, 1.0);
                grow(&mut s.a32, cw);
                yrow(arch, &s.p32, t, &mut s.a32[..cw]);
                for (m, &u) in row[..cw].iter_mut().zip(&s.a32) {
                    *m = m.max(u);
                }
            });
        }
    }
    resize(fc, w * h);
    let [c0, c1, c2] = &*collapsed;
    let (k0, k1, k2) = (1.0 / 0.2088, 1.0 / 0.0660, 1.0 / 0.0269);
    for i in 0..w * h {
        fc[i] = (f64::from(c0[i]) * k0 + f64::from(c1[i]) * k1 + f64::from(c2[i]) * k2) as f32;
    }
}

/// Rows `r` of a virtual `[rows][nm][w]` image, kept in `cap` slots (`r % cap`): the x-pass
/// output a column pass needs, streamed instead of stored whole.
#[derive(Default)]
pub(crate) struct Ring<T> {
    data: Vec<T>,
    /// First element of slot 0: `data` is over-allocated so that slot 0 starts on a 64-byte
    /// boundary (then every row does when `row` is a multiple of 64 bytes, e.g. widths that
    /// are multiples of 16): the column passes' vector loads then never split cache lines.
    base: usize,
    cap: usize,
    row: usize,
    next: usize,
}

impl<T: Real> Ring<T> {
    fn reset(&mut self, cap: usize, row: usize, start: usize) {
        let extra = 64 / std::mem::size_of::<T>();
        grow(&mut self.data, cap * row + extra);
        let addr = self.data.as_ptr() as usize;
        self.base = ((64 - addr % 64) % 64) / std::mem::size_of::<T>();
        self.cap = cap;
        self.row = row;
        self.next = start;
    }
    fn slot_mut(&mut self, r: usize) -> &mut [T] {
        let s = self.base + (r % self.cap) * self.row;
        &mut self.data[s..s + self.row]
    }
    fn data(&self) -> &[T] {
        &self.data[self.base..self.base + self.cap * self.row]
    }
}

/// One past the last input row column operator `op` reads for output row `o`.
fn y_hi<T: Real>(op: &Op1d<T>, o: usize) -> usize {
    let (s, ws) = op::y_taps(op, o);
    s + ws.len()
}

/// Slots a column pass of `op` needs at once.
fn ring_cap<T: Real>(op: &Op1d<T>) -> usize {
    (op.width + 1).min(op.n_in)
}

/// Append the taps of column operator `op` at output row `o` for map `m` of ring `ring`
/// (rows of `nm` maps of length `w`).
#[inline]
fn ring_taps<T: Real>(
    pairs: &mut Vec<(T, usize)>,
    op: &Op1d<T>,
    o: usize,
    ring: &Ring<T>,
    m: usize,
    w: usize,
) {
    let (s, ws) = op::y_taps(op, o);
    for (j, &wt) in ws.iter().enumerate() {
        if wt != T::ZERO {
            pairs.push((wt, ((s + j) % ring.cap) * ring.row + m * w));
        }
    }
}

/// Taps of column operator `op` for the two output rows `o` and `o + 1` together.
#[inline]
fn ring_taps2<T: Real>(
    pairs: &mut Vec<(T, T, usize)>,
    op: &Op1d<T>,
    o: usize,
    ring: &Ring<T>,
    m: usize,
    w: usize,
) {
    let (sa, wa) = op::y_taps(op, o);
    let (sb, wb) = op::y_taps(op, o + 1);
    let (lo, hi) = (sa.min(sb), (sa + wa.len()).max(sb + wb.len()));
    let get = |s: usize, ws: &[T], r: usize| {
        if r >= s && r < s + ws.len() {
            ws[r - s]
        } else {
            T::ZERO
        }
    };
    for r in lo..hi {
        let (a, b) = (get(sa, wa, r), get(sb, wb, r));
        if a != T::ZERO || b != T::ZERO {
            pairs.push((a, b, (r % ring.cap) * ring.row + m * w));
        }
    }
}

/// Ring buffers of one band of output rows.
#[derive(Default)]
pub(crate) struct Rings {
    c64: Ring<f64>,
    o1: Ring<f32>,
    o2: Ring<f32>,
    o3: Ring<f32>,
    scratch: Scratch,
}

/// Runs `f(first_row, rows_of_out, rings)` over bands of output rows.  Sequentially one band
/// covers the map and uses `rings`; with `rayon` bands run in parallel with their own rings.
/// Every output row is computed the same way in both cases, so the output is identical.
fn bands(
    par: bool,
    out: &mut [f32],
    w: usize,
    h: usize,
    rings: &mut Rings,
    f: impl Fn(usize, &mut [f32], &mut Rings) + Sync + Send,
) {
    #[cfg(feature = "rayon")]
    if par {
        use rayon::prelude::*;
        let n = rayon::current_num_threads().max(1) * 2;
        let band = h.div_ceil(n).max(16);
        out.par_chunks_mut(band * w)
            .enumerate()
            .for_each(|(b, chunk)| f(b * band, chunk, &mut Rings::default()));
        return;
    }
    let _ = (par, w, h);
    f(0, out, rings);
}

/// Colour clutter of one level (spec §5), f64 throughout.
fn colour_level(
    arch: Arch,
    par: bool,
    lp: &LevelPlan,
    lab: &[Vec<f64>; 3],
    rings: &mut Rings,
    out: &mut [f32],
) {
    const NM: usize = 9;
    let (w, h) = (lp.w, lp.h);
    let [l, a, b] = lab;
    bands(par, out, w, h, rings, |o0, rows, rg| {
        let Rings {
            c64: ring,
            scratch: s,
            ..
        } = rg;
        ring.reset(ring_cap(&lp.col_y), NM * w, op::y_taps(&lp.col_y, o0).0);
        let n_rows = rows.len() / w;
        let mut i = 0;
        while i < n_rows {
            let o = o0 + i;
            let two = i + 1 < n_rows;
            while ring.next < y_hi(&lp.col_y, if two { o + 1 } else { o }) {
                let y = ring.next;
                grow(&mut s.a64, NM * w);
                let r = y * w..(y + 1) * w;
                arch.dispatch(ColourProducts {
                    l: &l[r.clone()],
                    a: &a[r.clone()],
                    b: &b[r],
                    p: &mut s.a64[..NM * w],
                });
                let slot = ring.slot_mut(y);
                for m in 0..NM {
                    xrow(
                        arch,
                        &lp.col_x,
                        &s.a64[m * w..(m + 1) * w],
                        &mut slot[m * w..(m + 1) * w],
                    );
                }
                ring.next += 1;
            }
            grow(&mut s.b64, NM * w);
            if two {
                grow(&mut s.c64, NM * w);
                for m in 0..NM {
                    s.q64.clear();
                    ring_taps2(&mut s.q64, &lp.col_y, o, ring, m, w);
                    let (da, db) = (
                        &mut s.b64[m * w..(m + 1) * w],
                        &mut s.c64[m * w..(m + 1) * w],
                    );
                    yrow2(arch, &s.q64, ring.data(), da, db);
                }
                let (ra, rb) = rows[i * w..(i + 2) * w].split_at_mut(w);
                arch.dispatch(ColourFin {
                    e: &s.b64[..NM * w],
                    out: ra,
                });
                arch.dispatch(ColourFin {
                    e: &s.c64[..NM * w],
                    out: rb,
                });
                i += 2;
            } else {
                for m in 0..NM {
                    s.p64.clear();
                    ring_taps(&mut s.p64, &lp.col_y, o, ring, m, w);
                    yrow(arch, &s.p64, ring.data(), &mut s.b64[m * w..(m + 1) * w]);
                }
                let row = &mut rows[i * w..(i + 1) * w];
                arch.dispatch(ColourFin {
                    e: &s.b64[..NM * w],
                    out: row,
                });
                i += 1;
            }
        }
    });
}

/// L, a, b rows → the 9 rows L, a, b, L², a², b², La, Lb, ab.
struct ColourProducts<'a> {
    l: &'a [f64],
    a: &'a [f64],
    b: &'a [f64],
    p: &'a mut [f64],
}
impl WithSimd for ColourProducts<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        let w = self.l.len();
        let mut it = self.p.chunks_exact_mut(w);
        let mut nx = || it.next().expect("9 rows");
        let (p0, p1, p2, p3, p4, p5, p6, p7, p8) =
            (nx(), nx(), nx(), nx(), nx(), nx(), nx(), nx(), nx());
        let (l, a, b) = (self.l, &self.a[..w], &self.b[..w]);
        for x in 0..w {
            let (lv, av, bv) = (l[x], a[x], b[x]);
            p0[x] = lv;
            p1[x] = av;
            p2[x] = bv;
            p3[x] = lv * lv;
            p4[x] = av * av;
            p5[x] = bv * bv;
            p6[x] = lv * av;
            p7[x] = lv * bv;
            p8[x] = av * bv;
        }
    }
}

/// Contrast clutter of one level (spec §6), f64 throughout.
fn contrast_level(
    arch: Arch,
    par: bool,
    lp: &LevelPlan,
    l: &[f64],
    rings: &mut Rings,
    out: &mut [f32],
) {
    let (w, h) = (lp.w, lp.h);
    bands(par, out, w, h, rings, |o0, rows, rg| {
        // Stage 1 (ring a): DoG x-passes of L.  Stage 2 (ring b): |DoG|, its square, x-pooled.
        let Rings {
            c64: rb,
            scratch: s,
            ..
        } = rg;
        let ra = &mut s.ring64;
        rb.reset(ring_cap(&lp.con_y), 2 * w, op::y_taps(&lp.con_y, o0).0);
        let first = op::y_taps(&lp.dogi_y, rb.next)
            .0
            .min(op::y_taps(&lp.dogo_y, rb.next).0);
        ra.reset(ring_cap(&lp.dogi_y).max(ring_cap(&lp.dogo_y)), 2 * w, first);
        for (i, row) in rows.chunks_mut(w).enumerate() {
            let o = o0 + i;
            while rb.next < y_hi(&lp.con_y, o) {
                let q = rb.next;
                let need = y_hi(&lp.dogi_y, q).max(y_hi(&lp.dogo_y, q));
                while ra.next < need {
                    let y = ra.next;
                    let src = &l[y * w..(y + 1) * w];
                    xrows(arch, &lp.dog_x, src, &mut ra.slot_mut(y)[..2 * w]);
                    ra.next += 1;
                }
                grow(&mut s.a64, 2 * w);
                let (inner, outer) = s.a64[..2 * w].split_at_mut(w);
                s.p64.clear();
                ring_taps(&mut s.p64, &lp.dogi_y, q, ra, 0, w);
                yrow(arch, &s.p64, ra.data(), inner);
                s.p64.clear();
                ring_taps(&mut s.p64, &lp.dogo_y, q, ra, 1, w);
                yrow(arch, &s.p64, ra.data(), outer);
                grow(&mut s.b64, 2 * w);
                let (c1, c2) = s.b64[..2 * w].split_at_mut(w);
                for x in 0..w {
                    let c = (inner[x] - outer[x]).abs();
                    c1[x] = c;
                    c2[x] = c * c;
                }
                let slot = rb.slot_mut(q);
                let (r0, r1) = slot.split_at_mut(w);
                xrow(arch, &lp.con_x, c1, r0);
                xrow(arch, &lp.con_x, c2, r1);
                rb.next += 1;
            }
            grow(&mut s.a64, 2 * w);
            for m in 0..2 {
                s.p64.clear();
                ring_taps(&mut s.p64, &lp.con_y, o, rb, m, w);
                yrow(arch, &s.p64, rb.data(), &mut s.a64[m * w..(m + 1) * w]);
            }
            let (m1, m2) = s.a64[..2 * w].split_at(w);
            for x in 0..w {
                row[x] = (m2[x] - m1[x] * m1[x]).abs().sqrt() as f32;
            }
        }
    });
}

/// Orientation clutter of one level (spec §7), f32, as three chained streamed stages:
/// o1 = x-passes of the 15 separable filter terms; o2 = energies (H, V, L, R), x-pooled;
/// o3 = hv, dd, hv², hv·dd, dd², x-blurred; then the column blur and the determinant.
fn orient_level(
    arch: Arch,
    par: bool,
    lp: &LevelPlan,
    l: &[f64],
    rings: &mut Rings,
    out: &mut [f32],
) {
    let (w, h) = (lp.w, lp.h);
    let ne = lp.n_even;
    let n_ori = lp.ori_x.len();
    bands(par, out, w, h, rings, |o0, rows, rg| {
        let Rings {
            o1,
            o2,
            o3,
            scratch: s,
            ..
        } = rg;
        o3.reset(ring_cap(&lp.ocov_y), 5 * w, op::y_taps(&lp.ocov_y, o0).0);
        let q0 = op::y_taps(&lp.pool_y, o3.next).0;
        o2.reset(ring_cap(&lp.pool_y), 4 * w, q0);
        let p0 = (0..n_ori)
            .map(|m| op::y_taps(&lp.ori_y[m], q0).0)
            .min()
            .unwrap_or(0);
        let cap1 = lp.ori_y.iter().map(ring_cap).max().unwrap_or(1);
        o1.reset(cap1, n_ori * w, p0);
        let n_rows = rows.len() / w;
        let mut i = 0;
        while i < n_rows {
            let o = o0 + i;
            let two = i + 1 < n_rows;
            while o3.next < y_hi(&lp.ocov_y, if two { o + 1 } else { o }) {
                let r = o3.next;
                let target2 = y_hi(&lp.pool_y, r);
                while o2.next < target2 {
                    let q = o2.next;
                    let two = q + 1 < target2;
                    let last = if two { q + 1 } else { q };
                    let need = lp.ori_y.iter().map(|op| y_hi(op, last)).max().unwrap_or(0);
                    while o1.next < need {
                        let y = o1.next;
                        grow(&mut s.a32, w);
                        for (d, &v) in s.a32[..w].iter_mut().zip(&l[y * w..(y + 1) * w]) {
                            *d = v as f32;
                        }
                        let slot = o1.slot_mut(y);
                        xrows(arch, &lp.ori_x, &s.a32[..w], &mut slot[..n_ori * w]);
                        o1.next += 1;
                    }
                    // Filter responses H, V, A_even, A_odd at rows q (and q + 1), then energies.
                    grow(&mut s.a32, 4 * w);
                    grow(&mut s.c32, 4 * w);
                    let (ea, eb) = (&mut s.a32[..4 * w], &mut s.c32[..4 * w]);
                    let groups: [std::ops::Range<usize>; 4] =
                        [0..1, 1..2, 2..2 + ne, 2 + ne..n_ori];
                    for (g, range) in groups.into_iter().enumerate() {
                        let (da, db) = (&mut ea[g * w..(g + 1) * w], &mut eb[g * w..(g + 1) * w]);
                        if two {
                            s.q32.clear();
                            for m in range {
                                ring_taps2(&mut s.q32, &lp.ori_y[m], q, o1, m, w);
                            }
                            yrow2(arch, &s.q32, o1.data(), da, db);
                        } else {
                            s.p32.clear();
                            for m in range {
                                ring_taps(&mut s.p32, &lp.ori_y[m], q, o1, m, w);
                            }
                            yrow(arch, &s.p32, o1.data(), da);
                        }
                    }
                    for (k, e) in
                        [&mut *ea, &mut *eb]
                            .into_iter()
                            .enumerate()
                            .take(if two { 2 } else { 1 })
                    {
                        arch.dispatch(Energies { e: &mut *e });
                        let slot = o2.slot_mut(q + k);
                        for m in 0..4 {
                            xrow(
                                arch,
                                &lp.pool_x,
                                &e[m * w..(m + 1) * w],
                                &mut slot[m * w..(m + 1) * w],
                            );
                        }
                    }
                    o2.next += if two { 2 } else { 1 };
                }
                grow(&mut s.a32, 4 * w);
                for m in 0..4 {
                    s.p32.clear();
                    ring_taps(&mut s.p32, &lp.pool_y, r, o2, m, w);
                    yrow(arch, &s.p32, o2.data(), &mut s.a32[m * w..(m + 1) * w]);
                }
                grow(&mut s.b32, 5 * w);
                arch.dispatch(Opponent {
                    p: &s.a32[..4 * w],
                    q: &mut s.b32[..5 * w],
                });
                let slot = o3.slot_mut(r);
                for m in 0..5 {
                    xrow(
                        arch,
                        &lp.ocov_x,
                        &s.b32[m * w..(m + 1) * w],
                        &mut slot[m * w..(m + 1) * w],
                    );
                }
                o3.next += 1;
            }
            grow(&mut s.a32, 5 * w);
            if two {
                grow(&mut s.c32, 5 * w);
                for m in 0..5 {
                    s.q32.clear();
                    ring_taps2(&mut s.q32, &lp.ocov_y, o, o3, m, w);
                    let (da, db) = (
                        &mut s.a32[m * w..(m + 1) * w],
                        &mut s.c32[m * w..(m + 1) * w],
                    );
                    yrow2(arch, &s.q32, o3.data(), da, db);
                }
                let (ra, rb) = rows[i * w..(i + 2) * w].split_at_mut(w);
                arch.dispatch(OrientFin {
                    e: &s.a32[..5 * w],
                    out: ra,
                });
                arch.dispatch(OrientFin {
                    e: &s.c32[..5 * w],
                    out: rb,
                });
                i += 2;
            } else {
                for m in 0..5 {
                    s.p32.clear();
                    ring_taps(&mut s.p32, &lp.ocov_y, o, o3, m, w);
                    yrow(arch, &s.p32, o3.data(), &mut s.a32[m * w..(m + 1) * w]);
                }
                let row = &mut rows[i * w..(i + 1) * w];
                arch.dispatch(OrientFin {
                    e: &s.a32[..5 * w],
                    out: row,
                });
                i += 1;
            }
        }
    });
}

/// Filter responses (H, V, A_even, A_odd) → energies H², V², L² = (Ae − Ao)², R² = (Ae + Ao)².
struct Energies<'a> {
    e: &'a mut [f32],
}
impl WithSimd for Energies<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        let w = self.e.len() / 4;
        let (hh, rest) = self.e.split_at_mut(w);
        let (vv, rest) = rest.split_at_mut(w);
        let (ae, ao) = rest.split_at_mut(w);
        for x in 0..w {
            hh[x] *= hh[x];
            vv[x] *= vv[x];
            let (rr, ll) = (ae[x] + ao[x], ae[x] - ao[x]);
            ae[x] = ll * ll;
            ao[x] = rr * rr;
        }
    }
}

/// Colour covariance determinant → `det^(1/6)`, element-wise over the 9 blurred rows.
struct ColourFin<'a> {
    e: &'a [f64],
    out: &'a mut [f32],
}
impl WithSimd for ColourFin<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        const DL2: f64 = 0.0007 * 0.0007;
        const DA2: f64 = 0.1 * 0.1;
        const DB2: f64 = 0.05 * 0.05;
        let w = self.out.len();
        let r = |m: usize| &self.e[m * w..(m + 1) * w];
        let (el, ea, eb, ell, eaa, ebb, ela, elb, eab) =
            (r(0), r(1), r(2), r(3), r(4), r(5), r(6), r(7), r(8));
        for x in 0..w {
            let (ml, ma, mb) = (el[x], ea[x], eb[x]);
            let cll = ell[x] - ml * ml + DL2;
            let caa = eaa[x] - ma * ma + DA2;
            let cbb = ebb[x] - mb * mb + DB2;
            let cla = ela[x] - ml * ma;
            let clb = elb[x] - ml * mb;
            let cab = eab[x] - ma * mb;
            let det = cll * (caa * cbb - cab * cab) - cla * (cla * cbb - cab * clb)
                + clb * (cla * cab - caa * clb);
            self.out[x] = cbrt_fast(det.max(0.0).sqrt()) as f32;
        }
    }
}

/// Cube root of `x ≥ 0` to ~1e-14 relative: the reciprocal cube root `r` from a bit-level
/// guess (≤ 3.5 % off) and 4 division-free Newton steps `r += r(1 − x r³)/3`, then `x r²`.
/// libm's `cbrt` (and Newton on the cube root itself, one division per step) were a measurable
/// share of the frame time.  Branch-free so that it vectorises; `x = 0` (and subnormal `x`)
/// give 0.
#[inline(always)]
fn cbrt_fast(x: f64) -> f64 {
    let pos = x >= f64::MIN_POSITIVE;
    let xs = if pos { x } else { 1.0 };
    let mut r = f64::from_bits(0x553E_F0FF_289D_D796 - xs.to_bits() / 3);
    for _ in 0..4 {
        r += r * (1.0 - xs * r * r * r) * (1.0 / 3.0);
    }
    if pos { xs * r * r } else { 0.0 }
}

/// Pooled energies (H, V, L, R rows) → hv, dd, hv², hv·dd, dd² rows.
struct Opponent<'a> {
    p: &'a [f32],
    q: &'a mut [f32],
}
impl WithSimd for Opponent<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        let w = self.p.len() / 4;
        let (ph, rest) = self.p.split_at(w);
        let (pv, rest) = rest.split_at(w);
        let (pl, pr) = rest.split_at(w);
        let (q0, rest) = self.q.split_at_mut(w);
        let (q1, rest) = rest.split_at_mut(w);
        let (q2, rest) = rest.split_at_mut(w);
        let (q3, q4) = rest.split_at_mut(w);
        for x in 0..w {
            let tot = ph[x] + pv[x] + pl[x] + pr[x] + 1.0;
            let hv = (ph[x] - pv[x]) / tot;
            let dd = (pr[x] - pl[x]) / tot;
            q0[x] = hv;
            q1[x] = dd;
            q2[x] = hv * hv;
            q3[x] = hv * dd;
            q4[x] = dd * dd;
        }
    }
}

/// Orientation covariance → `(C11·C22 − C12²)^(1/4)`, element-wise over the 5 blurred rows.
struct OrientFin<'a> {
    e: &'a [f32],
    out: &'a mut [f32],
}
impl WithSimd for OrientFin<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        let w = self.out.len();
        let r = |m: usize| &self.e[m * w..(m + 1) * w];
        let (eh, ed, ehh, ehd, edd) = (r(0), r(1), r(2), r(3), r(4));
        for x in 0..w {
            let (mh, md) = (f64::from(eh[x]), f64::from(ed[x]));
            let c11 = f64::from(ehh[x]) - mh * mh + 0.001;
            let c12 = f64::from(ehd[x]) - mh * md;
            let c22 = f64::from(edd[x]) - md * md + 0.001;
            self.out[x] = (c11 * c22 - c12 * c12).max(0.0).sqrt().sqrt() as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn cbrt_fast_is_accurate() {
        for &x in &[1e-30, 1.2e-11, 3.3e-7, 0.5, 1.0, 2.0, 27.0, 1e6, 1e300] {
            let (a, b) = (cbrt_fast(x), f64::cbrt(x));
            assert!(((a - b) / b).abs() < 1e-13, "{x}: {a} vs {b}");
        }
        assert_eq!(cbrt_fast(0.0), 0.0);
    }
}
