//! Streaming: ring buffers of x-pass rows that the column passes read, their tap lists, and
//! the (optionally parallel) drivers over rows and bands of output rows.

use super::buffers::{Scratch, grow};
use crate::op::{self, Op1d, Real};

/// Calls `f(row_index, row, scratch)` on each `row_len` chunk of `dst`; with the `parallel`
/// feature the rows run in parallel (the per-row computation is the same, so is the output).
pub(super) fn for_rows<T: Send>(
    par: bool,
    dst: &mut [T],
    row_len: usize,
    scratch: &mut Scratch,
    f: impl Fn(usize, &mut [T], &mut Scratch) + Sync + Send,
) {
    #[cfg(feature = "parallel")]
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

/// Rows `r` of a virtual `[rows][nm][w]` image, kept in `cap` slots (`r % cap`): the x-pass
/// output a column pass needs, streamed instead of stored whole.
#[derive(Default)]
pub(super) struct Ring<T> {
    pub(super) data: Vec<T>,
    /// First element of slot 0: `data` is over-allocated so that slot 0 starts on a 64-byte
    /// boundary (then every row does when `row` is a multiple of 64 bytes, e.g. widths that
    /// are multiples of 16): the column passes' vector loads then never split cache lines.
    pub(super) base: usize,
    pub(super) cap: usize,
    pub(super) row: usize,
    pub(super) next: usize,
}

impl<T: Real> Ring<T> {
    pub(super) fn reset(&mut self, cap: usize, row: usize, start: usize) {
        let extra = 64 / std::mem::size_of::<T>();
        grow(&mut self.data, cap * row + extra);
        let addr = self.data.as_ptr() as usize;
        self.base = ((64 - addr % 64) % 64) / std::mem::size_of::<T>();
        self.cap = cap;
        self.row = row;
        self.next = start;
    }
    pub(super) fn slot_mut(&mut self, r: usize) -> &mut [T] {
        let s = self.base + (r % self.cap) * self.row;
        &mut self.data[s..s + self.row]
    }
    pub(super) fn data(&self) -> &[T] {
        &self.data[self.base..self.base + self.cap * self.row]
    }
}

/// One past the last input row column operator `op` reads for output row `o`.
pub(super) fn y_hi<T: Real>(op: &Op1d<T>, o: usize) -> usize {
    let (s, ws) = op::y_taps(op, o);
    s + ws.len()
}

/// Slots a column pass of `op` needs at once.
pub(super) fn ring_cap<T: Real>(op: &Op1d<T>) -> usize {
    (op.width + 1).min(op.n_in)
}

/// Append the taps of column operator `op` at output row `o` for map `m` of ring `ring`
/// (rows of `nm` maps of length `w`).
#[inline]
pub(super) fn ring_taps<T: Real>(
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

/// Taps of column operator `op` for the four output rows `o .. o + 4` together.
#[inline]
pub(super) fn ring_taps4<T: Real>(
    taps: &mut Vec<([T; 4], usize)>,
    op: &Op1d<T>,
    o: usize,
    ring: &Ring<T>,
    m: usize,
    w: usize,
) {
    let spans: [(usize, &[T]); 4] = std::array::from_fn(|r| op::y_taps(op, o + r));
    let lo = spans.iter().map(|s| s.0).min().unwrap_or(0);
    let hi = spans.iter().map(|s| s.0 + s.1.len()).max().unwrap_or(0);
    for row in lo..hi {
        let ws: [T; 4] = std::array::from_fn(|r| {
            let (s, ws) = spans[r];
            if row >= s && row < s + ws.len() {
                ws[row - s]
            } else {
                T::ZERO
            }
        });
        if ws.iter().any(|&v| v != T::ZERO) {
            taps.push((ws, (row % ring.cap) * ring.row + m * w));
        }
    }
}

/// Slots a column pass of `op` needs to produce `rows` consecutive output rows at once.
pub(super) fn ring_cap_rows<T: Real>(op: &Op1d<T>, rows: usize) -> usize {
    (op.width + rows - 1).min(op.n_in)
}

/// Taps of column operator `op` for the two output rows `o` and `o + 1` together.
#[inline]
pub(super) fn ring_taps2<T: Real>(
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
pub(super) struct Rings {
    pub(super) c64: Ring<f64>,
    pub(super) o1: Ring<f32>,
    pub(super) o2: Ring<f32>,
    pub(super) o3: Ring<f32>,
    pub(super) scratch: Scratch,
}

/// Runs `f(first_row, rows_of_out, rings)` over bands of output rows.  Sequentially one band
/// covers the map and uses `rings`; with the `parallel` feature one band per thread runs in
/// parallel with its own rings (one per thread, not more: every band boundary recomputes the
/// column passes' halo, 38 rows of the orientation cascade at each level). Every output row is
/// computed the same way in both cases, so the output is identical.
pub(super) fn bands(
    par: bool,
    out: &mut [f32],
    w: usize,
    h: usize,
    rings: &mut Rings,
    f: impl Fn(usize, &mut [f32], &mut Rings) + Sync + Send,
) {
    #[cfg(feature = "parallel")]
    if par {
        use rayon::prelude::*;
        let n = rayon::current_num_threads().max(1);
        let band = h.div_ceil(n).max(16);
        out.par_chunks_mut(band * w)
            .enumerate()
            .for_each(|(b, chunk)| f(b * band, chunk, &mut Rings::default()));
        return;
    }
    let _ = (par, w, h);
    f(0, out, rings);
}
