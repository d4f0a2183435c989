//! SIMD dispatch of the row (x) and column (y) passes: picks the register-blocked kernel of
//! [`crate::op`] for the instruction set and sample type.

use std::any::TypeId;

use crate::op::{self, Op1d, Real};
use pulp::{Arch, Simd, WithSimd};

pub(super) struct ApplyRow<'a, T> {
    pub(super) op: &'a Op1d<T>,
    pub(super) src: &'a [T],
    pub(super) dst: &'a mut [T],
    pub(super) buf: &'a mut Vec<T>,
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

/// [`ApplyRow`] on a row stored with `kernel.len() / 2` zeros on each side (`p`), for
/// zero-padded operators: the same blocks and sums, without copying the row.
pub(super) struct ApplyZeroPadded<'a, T> {
    pub(super) op: &'a Op1d<T>,
    pub(super) p: &'a [T],
    pub(super) dst: &'a mut [T],
}
impl<T: Real> WithSimd for ApplyZeroPadded<'_, T> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        let fma = TypeId::of::<S>() != TypeId::of::<pulp::Scalar>();
        let wide = std::mem::size_of::<T>() == 4;
        let (o, p, d) = (self.op, self.p, self.dst);
        // Same block sizes as `ApplyRow`, so the same outputs.
        let b = {
            #[cfg(target_arch = "x86_64")]
            if TypeId::of::<S>() == TypeId::of::<pulp::x86::V4>() {
                let n = d.len();
                match (wide, n >= 128, n >= 64) {
                    (true, true, _) => 128,
                    (true, false, _) => 16,
                    (false, _, true) => 64,
                    (false, _, false) => 8,
                }
            } else {
                match (wide, fma) {
                    (true, true) => 64,
                    (false, true) => 32,
                    (true, false) => 32,
                    (false, false) => 16,
                }
            }
            #[cfg(not(target_arch = "x86_64"))]
            match (wide, fma) {
                (true, true) => 64,
                (false, true) => 32,
                (true, false) => 32,
                (false, false) => 16,
            }
        };
        if !op::zero_padded(o, b) {
            let hs = o.kernel.len() / 2;
            let n = o.n_in;
            T::with_pad_buf(|buf| {
                ApplyRow {
                    op: o,
                    src: &p[hs..hs + n],
                    dst: d,
                    buf,
                }
                .with_simd(_simd)
            });
            return;
        }
        match (b, fma) {
            (128, _) => op::padded_core::<T, 128, true>(o, p, d),
            (64, true) => op::padded_core::<T, 64, true>(o, p, d),
            (32, true) => op::padded_core::<T, 32, true>(o, p, d),
            (16, true) => op::padded_core::<T, 16, true>(o, p, d),
            (8, true) => op::padded_core::<T, 8, true>(o, p, d),
            (32, false) => op::padded_core::<T, 32, false>(o, p, d),
            _ => op::padded_core::<T, 16, false>(o, p, d),
        }
    }
}

pub(super) struct Gather<'a, T> {
    pub(super) pairs: &'a [(T, usize)],
    pub(super) src: &'a [T],
    pub(super) dst: &'a mut [T],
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

pub(super) struct Gather2<'a, T> {
    pub(super) pairs: &'a [(T, T, usize)],
    pub(super) src: &'a [T],
    pub(super) da: &'a mut [T],
    pub(super) db: &'a mut [T],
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

pub(super) struct Gather4<'a, T> {
    pub(super) taps: &'a [([T; 4], usize)],
    pub(super) src: &'a [T],
    pub(super) dst: &'a mut [T],
    pub(super) n: usize,
    pub(super) stride: usize,
}
impl<T: Real> WithSimd for Gather4<'_, T> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        let fma = TypeId::of::<S>() != TypeId::of::<pulp::Scalar>();
        let wide = std::mem::size_of::<T>() == 4;
        let (t, s, d, n, st) = (self.taps, self.src, self.dst, self.n, self.stride);
        #[cfg(target_arch = "x86_64")]
        if TypeId::of::<S>() == TypeId::of::<pulp::x86::V4>() {
            // f32: 4 rows × 4 zmm, 16 accumulators.
            match (wide, n >= 64, n >= 16) {
                (true, true, _) => op::gather4::<T, 64, true>(t, s, d, n, st),
                (true, false, _) => op::gather4::<T, 16, true>(t, s, d, n, st),
                // f64: 4 rows × 2 zmm (with 4 zmm per row LLVM did not keep the block in
                // registers).
                (false, _, true) => op::gather4::<T, 16, true>(t, s, d, n, st),
                (false, _, false) => op::gather4::<T, 8, true>(t, s, d, n, st),
            }
            return;
        }
        // AVX2: 4 rows × 2 ymm (8 of the 16 registers, plus the 4 broadcast weights).
        match (wide, fma) {
            (true, true) => op::gather4::<T, 16, true>(t, s, d, n, st),
            (false, true) => op::gather4::<T, 8, true>(t, s, d, n, st),
            (true, false) => op::gather4::<T, 8, false>(t, s, d, n, st),
            (false, false) => op::gather4::<T, 4, false>(t, s, d, n, st),
        }
    }
}

pub(super) struct MultiRow<'a, T> {
    pub(super) ops: &'a [Op1d<T>],
    pub(super) src: &'a [T],
    pub(super) dst: &'a mut [T],
    pub(super) buf: &'a mut Vec<T>,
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
pub(super) fn xrows<T: Real>(arch: Arch, ops: &[Op1d<T>], src: &[T], dst: &mut [T]) {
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
pub(super) fn yrow2<T: Real>(
    arch: Arch,
    pairs: &[(T, T, usize)],
    src: &[T],
    da: &mut [T],
    db: &mut [T],
) {
    arch.dispatch(Gather2 { pairs, src, da, db });
}

/// Column pass of four output rows: row `r` into `dst[r·stride ..][..n]`.
#[inline(never)]
pub(super) fn yrow4<T: Real>(
    arch: Arch,
    taps: &[([T; 4], usize)],
    src: &[T],
    dst: &mut [T],
    n: usize,
    stride: usize,
) {
    arch.dispatch(Gather4 {
        taps,
        src,
        dst,
        n,
        stride,
    });
}

/// `dst = op(row)` for a zero-padded (overlap-normalised) operator, the row stored in `p`
/// with `op.kernel.len() / 2` zeros on each side.
#[inline(never)]
pub(super) fn xrow_zp<T: Real>(arch: Arch, op: &Op1d<T>, p: &[T], dst: &mut [T]) {
    arch.dispatch(ApplyZeroPadded { op, p, dst });
}

#[inline(never)]
pub(super) fn xrow<T: Real>(arch: Arch, op: &Op1d<T>, src: &[T], dst: &mut [T]) {
    T::with_pad_buf(|buf| arch.dispatch(ApplyRow { op, src, dst, buf }));
}

#[inline(never)]
pub(super) fn yrow<T: Real>(arch: Arch, pairs: &[(T, usize)], src: &[T], dst: &mut [T]) {
    arch.dispatch(Gather { pairs, src, dst });
}

/// Append the taps of column operator `op` at output row `o`, reading map `m` of an interleaved
/// buffer with `nm` maps of row length `w` (rows `[y][m][x]`).
#[inline]
pub(super) fn push_taps<T: Real>(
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
