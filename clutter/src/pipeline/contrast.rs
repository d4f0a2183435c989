//! Contrast clutter of one level (spec §6).

use super::buffers::grow;
use super::plan::LevelPlan;
use super::rows::{xrow_zp, xrows, yrow, yrow4};
use super::stream::{Rings, bands, ring_cap, ring_cap_rows, ring_taps, ring_taps4, y_hi};
use crate::op;
use pulp::Arch;

/// Contrast clutter of one level (spec §6): the DoG in f64, the pooling of |DoG| and its square
/// in f32 (|DoG| ≥ 0 vanishes in flat regions, so E[c²] − E[c]² has no large common part to
/// cancel there; the difference itself is taken in f64).
pub(super) fn contrast_level(
    arch: Arch,
    par: bool,
    lp: &LevelPlan,
    l: &[f64],
    rings: &mut Rings,
    out: &mut [f32],
) {
    let (w, h) = (lp.w, lp.h);
    // |DoG| rows carry the pooling x-pass's zero padding (no copy into a padded row).
    let hs = lp.con_x.kernel.len() / 2;
    let pw = w + 2 * hs;
    bands(par, out, w, h, rings, |o0, rows, rg| {
        // Stage 1 (ring a): DoG x-passes of L.  Stage 2 (ring b): |DoG|, its square, x-pooled.
        let Rings {
            o3: rb, scratch: s, ..
        } = rg;
        let ra = &mut s.ring64;
        rb.reset(
            ring_cap_rows(&lp.con_y, 4),
            2 * w,
            op::y_taps(&lp.con_y, o0).0,
        );
        let first = op::y_taps(&lp.dogi_y, rb.next)
            .0
            .min(op::y_taps(&lp.dogo_y, rb.next).0);
        ra.reset(ring_cap(&lp.dogi_y).max(ring_cap(&lp.dogo_y)), 2 * w, first);
        let n_rows = rows.len() / w;
        let mut i = 0;
        while i < n_rows {
            let o = o0 + i;
            // Output rows per column pass: 4 or 1 (same values either way).
            let nr = if i + 4 <= n_rows { 4 } else { 1 };
            while rb.next < y_hi(&lp.con_y, o + nr - 1) {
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
                // |DoG| and its square, stored with the pooling x-pass's zero padding.
                grow(&mut s.b32, 2 * pw);
                let (c1, c2) = s.b32[..2 * pw].split_at_mut(pw);
                for c in [&mut *c1, &mut *c2] {
                    c[..hs].fill(0.0);
                    c[hs + w..].fill(0.0);
                }
                for x in 0..w {
                    let c = (inner[x] - outer[x]).abs();
                    c1[hs + x] = c as f32;
                    c2[hs + x] = (c * c) as f32;
                }
                let slot = rb.slot_mut(q);
                let (r0, r1) = slot.split_at_mut(w);
                xrow_zp(arch, &lp.con_x, c1, r0);
                xrow_zp(arch, &lp.con_x, c2, r1);
                rb.next += 1;
            }
            grow(&mut s.a32, 8 * w);
            // The taps of map 0; map m reads the ring from offset m·w.
            s.t4_32.clear();
            s.p32.clear();
            if nr == 4 {
                ring_taps4(&mut s.t4_32, &lp.con_y, o, rb, 0, w);
            } else {
                ring_taps(&mut s.p32, &lp.con_y, o, rb, 0, w);
            }
            for m in 0..2 {
                let src = &rb.data()[m * w..];
                if nr == 4 {
                    yrow4(arch, &s.t4_32, src, &mut s.a32[m * w..8 * w], w, 2 * w);
                } else {
                    yrow(arch, &s.p32, src, &mut s.a32[m * w..(m + 1) * w]);
                }
            }
            for k in 0..nr {
                let (m1, m2) = s.a32[2 * w * k..2 * w * (k + 1)].split_at(w);
                let row = &mut rows[(i + k) * w..(i + k + 1) * w];
                for x in 0..w {
                    let (e1, e2) = (f64::from(m1[x]), f64::from(m2[x]));
                    row[x] = (e2 - e1 * e1).abs().sqrt() as f32;
                }
            }
            i += nr;
        }
    });
}
