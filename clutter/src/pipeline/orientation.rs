//! Orientation clutter of one level (spec §7).

use super::buffers::grow;
use super::plan::LevelPlan;
use super::rows::{xrow, xrows, yrow, yrow2};
use super::stream::{Rings, bands, ring_cap, ring_taps, ring_taps2, y_hi};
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

/// Pooled energies (H, V, L, R rows) → hv, dd, hv², hv·dd, dd² rows.
pub(super) struct Opponent<'a> {
    pub(super) p: &'a [f32],
    pub(super) q: &'a mut [f32],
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
            self.out[x] = (c11 * c22 - c12 * c12).max(0.0).sqrt().sqrt() as f32;
        }
    }
}
