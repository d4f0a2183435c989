//! Orientation clutter of one level (spec §7).

use super::buffers::grow;
use super::plan::LevelPlan;
use super::rows::{xrow, xrow_zp, xrows, yrow, yrow2, yrow4};
use super::stream::{Rings, bands, ring_cap_rows, ring_taps, ring_taps2, ring_taps4, y_hi};
use crate::op;
use pulp::{Arch, Simd, WithSimd};

/// Orientation clutter of one level (spec §7), f32, as three chained streamed stages:
/// o1 = x-passes of the 15 separable filter terms; o2 = energies (H, V, L, R), x-pooled;
/// o3 = hv, dd, hv², hv·dd, dd², x-blurred; then the column blur and the determinant.
pub(super) fn orient_level(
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
    // Opponent rows carry the covariance x-pass's zero padding (no copy into a padded row).
    let hs = lp.ocov_x.kernel.len() / 2;
    let pw = w + 2 * hs;
    bands(par, out, w, h, rings, |o0, rows, rg| {
        let Rings {
            o1,
            o2,
            o3,
            scratch: s,
            ..
        } = rg;
        o3.reset(
            ring_cap_rows(&lp.ocov_y, 4),
            5 * w,
            op::y_taps(&lp.ocov_y, o0).0,
        );
        let q0 = op::y_taps(&lp.pool_y, o3.next).0;
        o2.reset(ring_cap_rows(&lp.pool_y, 4), 4 * w, q0);
        let p0 = (0..n_ori)
            .map(|m| op::y_taps(&lp.ori_y[m], q0).0)
            .min()
            .unwrap_or(0);
        let cap1 = lp
            .ori_y
            .iter()
            .map(|op| ring_cap_rows(op, 4))
            .max()
            .unwrap_or(1);
        o1.reset(cap1, n_ori * w, p0);
        let n_rows = rows.len() / w;
        let mut i = 0;
        while i < n_rows {
            let o = o0 + i;
            // Output rows per column pass: 4, 2 or 1 (same values either way).
            let nr = if i + 4 <= n_rows {
                4
            } else if i + 2 <= n_rows {
                2
            } else {
                1
            };
            let target3 = y_hi(&lp.ocov_y, o + nr - 1);
            while o3.next < target3 {
                let r = o3.next;
                // Stage 2 runs ahead by up to 4 rows (the ring holds them), 4 rows per pass.
                let target2 = y_hi(&lp.pool_y, (r + 3).min(target3 - 1));
                while o2.next < target2 {
                    let q = o2.next;
                    let nq = (target2 - q).min(4);
                    let nq = if nq == 3 { 2 } else { nq };
                    let last = q + nq - 1;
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
                    // Filter responses H, V, A_even, A_odd at rows q .. q + nq (row k at
                    // e[4w·k ..]), then energies.
                    grow(&mut s.a32, 16 * w);
                    let e = &mut s.a32[..16 * w];
                    let groups: [std::ops::Range<usize>; 4] =
                        [0..1, 1..2, 2..2 + ne, 2 + ne..n_ori];
                    for (g, range) in groups.into_iter().enumerate() {
                        match nq {
                            4 => {
                                s.t4_32.clear();
                                for m in range {
                                    ring_taps4(&mut s.t4_32, &lp.ori_y[m], q, o1, m, w);
                                }
                                yrow4(arch, &s.t4_32, o1.data(), &mut e[g * w..], w, 4 * w);
                            }
                            2 => {
                                s.q32.clear();
                                for m in range {
                                    ring_taps2(&mut s.q32, &lp.ori_y[m], q, o1, m, w);
                                }
                                let (ka, kb) = e[g * w..].split_at_mut(4 * w);
                                yrow2(arch, &s.q32, o1.data(), &mut ka[..w], &mut kb[..w]);
                            }
                            _ => {
                                s.p32.clear();
                                for m in range {
                                    ring_taps(&mut s.p32, &lp.ori_y[m], q, o1, m, w);
                                }
                                yrow(arch, &s.p32, o1.data(), &mut e[g * w..(g + 1) * w]);
                            }
                        }
                    }
                    for k in 0..nq {
                        let ek = &mut e[4 * w * k..4 * w * (k + 1)];
                        arch.dispatch(Energies { e: &mut *ek });
                        let slot = o2.slot_mut(q + k);
                        for m in 0..4 {
                            xrow(
                                arch,
                                &lp.pool_x,
                                &ek[m * w..(m + 1) * w],
                                &mut slot[m * w..(m + 1) * w],
                            );
                        }
                    }
                    o2.next += nq;
                }
                // Pooled energies of rows r .. r + n3 (row k at a32[4w·k ..]), 4 rows per pass
                // when stage 2 is that far ahead.
                let n3 = if r + 4 <= target3 && y_hi(&lp.pool_y, r + 3) <= o2.next {
                    4
                } else {
                    1
                };
                grow(&mut s.a32, 16 * w);
                // The taps of map 0; map m reads the ring from offset m·w.
                s.t4_32.clear();
                s.p32.clear();
                if n3 == 4 {
                    ring_taps4(&mut s.t4_32, &lp.pool_y, r, o2, 0, w);
                } else {
                    ring_taps(&mut s.p32, &lp.pool_y, r, o2, 0, w);
                }
                for m in 0..4 {
                    let src = &o2.data()[m * w..];
                    if n3 == 4 {
                        yrow4(arch, &s.t4_32, src, &mut s.a32[m * w..16 * w], w, 4 * w);
                    } else {
                        yrow(arch, &s.p32, src, &mut s.a32[m * w..(m + 1) * w]);
                    }
                }
                for k in 0..n3 {
                    grow(&mut s.b32, 5 * pw);
                    arch.dispatch(Opponent {
                        p: &s.a32[4 * w * k..4 * w * (k + 1)],
                        q: &mut s.b32[..5 * pw],
                        hs,
                    });
                    let slot = o3.slot_mut(r + k);
                    for m in 0..5 {
                        xrow_zp(
                            arch,
                            &lp.ocov_x,
                            &s.b32[m * pw..(m + 1) * pw],
                            &mut slot[m * w..(m + 1) * w],
                        );
                    }
                }
                o3.next += n3;
            }
            // Column blur of the 5 maps for rows o .. o + nr (row k at a32[5w·k ..]).
            grow(&mut s.a32, 20 * w);
            let e = &mut s.a32[..20 * w];
            // The taps of map 0; map m reads the ring from offset m·w.
            s.t4_32.clear();
            s.q32.clear();
            s.p32.clear();
            match nr {
                4 => ring_taps4(&mut s.t4_32, &lp.ocov_y, o, o3, 0, w),
                2 => ring_taps2(&mut s.q32, &lp.ocov_y, o, o3, 0, w),
                _ => ring_taps(&mut s.p32, &lp.ocov_y, o, o3, 0, w),
            }
            for m in 0..5 {
                let src = &o3.data()[m * w..];
                match nr {
                    4 => yrow4(arch, &s.t4_32, src, &mut e[m * w..], w, 5 * w),
                    2 => {
                        let (ka, kb) = e[m * w..].split_at_mut(5 * w);
                        yrow2(arch, &s.q32, src, &mut ka[..w], &mut kb[..w]);
                    }
                    _ => yrow(arch, &s.p32, src, &mut e[m * w..(m + 1) * w]),
                }
            }
            for k in 0..nr {
                arch.dispatch(OrientFin {
                    e: &e[5 * w * k..5 * w * (k + 1)],
                    out: &mut rows[(i + k) * w..(i + k + 1) * w],
                });
            }
            i += nr;
        }
    });
}

/// Filter responses (H, V, A_even, A_odd) → energies H², V², L² = (Ae − Ao)², R² = (Ae + Ao)².
pub(super) struct Energies<'a> {
    pub(super) e: &'a mut [f32],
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

/// Pooled energies (H, V, L, R rows) → hv, dd, hv², hv·dd, dd² rows, each stored with `hs`
/// zeros on both sides (the layout [`xrow_zp`] reads).
pub(super) struct Opponent<'a> {
    pub(super) p: &'a [f32],
    pub(super) q: &'a mut [f32],
    pub(super) hs: usize,
}
impl WithSimd for Opponent<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        let (w, hs) = (self.p.len() / 4, self.hs);
        let (ph, rest) = self.p.split_at(w);
        let (pv, rest) = rest.split_at(w);
        let (pl, pr) = rest.split_at(w);
        let mut it = self.q.chunks_exact_mut(w + 2 * hs).map(|r| {
            r[..hs].fill(0.0);
            r[hs + w..].fill(0.0);
            &mut r[hs..hs + w]
        });
        let mut nx = || it.next().expect("5 rows");
        let (q0, q1, q2, q3, q4) = (nx(), nx(), nx(), nx(), nx());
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
pub(super) struct OrientFin<'a> {
    pub(super) e: &'a [f32],
    pub(super) out: &'a mut [f32],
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
            // The determinant in f64 (it cancels), its fourth root in f32 (the output's type).
            self.out[x] = (((c11 * c22 - c12 * c12).max(0.0)) as f32).sqrt().sqrt();
        }
    }
}
