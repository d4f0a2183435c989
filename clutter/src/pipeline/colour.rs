//! Colour clutter of one level (spec §5).

use super::buffers::grow;
use super::plan::LevelPlan;
use super::rows::{xrow_zp, yrow, yrow2, yrow4};
use super::stream::{Rings, bands, ring_cap_rows, ring_taps, ring_taps2, ring_taps4, y_hi};
use crate::op;
use pulp::{Arch, Simd, WithSimd};

/// Colour clutter of one level (spec §5), f64 throughout.
pub(super) fn colour_level(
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
    // Product rows carry the x-pass's zero padding (no copy into a padded row).
    let hs = lp.col_x.kernel.len() / 2;
    let pw = w + 2 * hs;
    bands(par, out, w, h, rings, |o0, rows, rg| {
        let Rings {
            c64: ring,
            scratch: s,
            ..
        } = rg;
        ring.reset(
            ring_cap_rows(&lp.col_y, 4),
            NM * w,
            op::y_taps(&lp.col_y, o0).0,
        );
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
            while ring.next < y_hi(&lp.col_y, o + nr - 1) {
                let y = ring.next;
                grow(&mut s.a64, NM * pw);
                let r = y * w..(y + 1) * w;
                arch.dispatch(ColourProducts {
                    l: &l[r.clone()],
                    a: &a[r.clone()],
                    b: &b[r],
                    p: &mut s.a64[..NM * pw],
                    hs,
                });
                let slot = ring.slot_mut(y);
                for m in 0..NM {
                    xrow_zp(
                        arch,
                        &lp.col_x,
                        &s.a64[m * pw..(m + 1) * pw],
                        &mut slot[m * w..(m + 1) * w],
                    );
                }
                ring.next += 1;
            }
            grow(&mut s.b64, 4 * NM * w);
            if nr == 4 {
                // The taps of map 0; map m reads the ring from offset m·w.
                s.t4_64.clear();
                ring_taps4(&mut s.t4_64, &lp.col_y, o, ring, 0, w);
                for m in 0..NM {
                    let dst = &mut s.b64[m * w..4 * NM * w];
                    yrow4(arch, &s.t4_64, &ring.data()[m * w..], dst, w, NM * w);
                }
                for r in 0..4 {
                    arch.dispatch(ColourFin {
                        e: &s.b64[r * NM * w..(r + 1) * NM * w],
                        out: &mut rows[(i + r) * w..(i + r + 1) * w],
                    });
                }
                i += 4;
            } else if nr == 2 {
                grow(&mut s.c64, NM * w);
                s.q64.clear();
                ring_taps2(&mut s.q64, &lp.col_y, o, ring, 0, w);
                for m in 0..NM {
                    let (da, db) = (
                        &mut s.b64[m * w..(m + 1) * w],
                        &mut s.c64[m * w..(m + 1) * w],
                    );
                    yrow2(arch, &s.q64, &ring.data()[m * w..], da, db);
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
                s.p64.clear();
                ring_taps(&mut s.p64, &lp.col_y, o, ring, 0, w);
                for m in 0..NM {
                    let dst = &mut s.b64[m * w..(m + 1) * w];
                    yrow(arch, &s.p64, &ring.data()[m * w..], dst);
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

/// L, a, b rows → the 9 rows L, a, b, L², a², b², La, Lb, ab, each stored with `hs` zeros on
/// both sides (the layout [`xrow_zp`] reads).
pub(super) struct ColourProducts<'a> {
    pub(super) l: &'a [f64],
    pub(super) a: &'a [f64],
    pub(super) b: &'a [f64],
    pub(super) p: &'a mut [f64],
    pub(super) hs: usize,
}
impl WithSimd for ColourProducts<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        let (w, hs) = (self.l.len(), self.hs);
        let mut it = self.p.chunks_exact_mut(w + 2 * hs).map(|r| {
            r[..hs].fill(0.0);
            r[hs + w..].fill(0.0);
            &mut r[hs..hs + w]
        });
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

/// Colour covariance determinant (f64) → `det^(1/6)`, element-wise over the 9 blurred rows.
pub(super) struct ColourFin<'a> {
    pub(super) e: &'a [f64],
    pub(super) out: &'a mut [f32],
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
            // det^(1/6) = √∛det: the cube root in f64, the square root of its f32 rounding
            // (16 lanes instead of 8; the result is f32 anyway).
            self.out[x] = (cbrt_fast(det.max(0.0)) as f32).sqrt();
        }
    }
}

/// Cube root of `x ≥ 0` to ~1e-14 relative: the reciprocal cube root `r` from a bit-level
/// guess (≤ 3.5 % off) and 4 division-free Newton steps `r += r(1 − x r³)/3`, then `x r²`.
/// libm's `cbrt` (and Newton on the cube root itself, one division per step) were a measurable
/// share of the frame time.  Branch-free so that it vectorises; `x = 0` (and subnormal `x`)
/// give 0.  The guess divides only the upper 32 bits of `x` by 3 (a 64-bit division by a
/// constant has no vector form on x86; a 32-bit one has), which moves it by < 2⁻²⁰ relative.
#[inline(always)]
pub(super) fn cbrt_fast(x: f64) -> f64 {
    let pos = x >= f64::MIN_POSITIVE;
    let xs = if pos { x } else { 1.0 };
    let hi = (xs.to_bits() >> 32) as u32;
    let mut r = f64::from_bits(u64::from(0x553E_F0FF_u32 - hi / 3) << 32);
    for _ in 0..4 {
        r += r * (1.0 - xs * r * r * r) * (1.0 / 3.0);
    }
    if pos { xs * r * r } else { 0.0 }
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
