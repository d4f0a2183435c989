//! Contrast clutter of one level (spec §6).

use super::buffers::grow;
use super::plan::LevelPlan;
use super::rows::{xrow, xrows, yrow};
use super::stream::{Rings, bands, ring_cap, ring_taps, y_hi};
use crate::op;
use pulp::Arch;

/// Contrast clutter of one level (spec §6), f64 throughout.
pub(super) fn contrast_level(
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
