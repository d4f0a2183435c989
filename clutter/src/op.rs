//! One-dimensional linear operators (banded matrices) and the kernels that apply them along the
//! rows (x) or the columns (y) of an image.
//!
//! Every filtering step of the reference — reflect-101 'same' convolution, the overlap-normalised
//! zero-padded convolution, pyramid decimation, the zero-insert upsampling of the collapse and the
//! expand-then-reduce pooling of the orientation energies — is linear and acts on one axis at a
//! time.  Each step is therefore built once per image size as an [`Op1d`]: the literal 1-D
//! algorithm of the spec is run on unit vectors ("probing"), which yields the exact border
//! weights without re-deriving them by hand, and interior outputs are recognised as a plain
//! stride-1 kernel so they take a vectorisable fast path.

/// Reflect-101 index (`… x2 x1 | x0 x1 … xn-1 | xn-2 …`), repeated for long reaches.
pub(crate) fn refl(i: isize, n: usize) -> usize {
    if n == 1 {
        return 0;
    }
    let period = 2 * (n as isize - 1);
    let mut m = i.rem_euclid(period);
    if m >= n as isize {
        m = period - m;
    }
    m as usize
}

/// 'same' convolution with reflect-101 borders (the spec's CONV_R).  Kernels are odd-length.
pub(crate) fn conv_refl(x: &[f64], k: &[f64]) -> Vec<f64> {
    let n = x.len();
    let hs = (k.len() / 2) as isize;
    (0..n)
        .map(|i| {
            k.iter()
                .enumerate()
                .map(|(t, &w)| w * x[refl(i as isize + t as isize - hs, n)])
                .sum()
        })
        .collect()
}

/// Zero-padded 'same' convolution renormalised by the in-image kernel mass (the spec's OVL).
pub(crate) fn ovl(x: &[f64], k: &[f64]) -> Vec<f64> {
    let n = x.len() as isize;
    let hs = (k.len() / 2) as isize;
    let total: f64 = k.iter().sum();
    (0..n)
        .map(|i| {
            let mut acc = 0.0;
            let mut mass = 0.0;
            for (t, &w) in k.iter().enumerate() {
                let j = i + t as isize - hs;
                if (0..n).contains(&j) {
                    acc += w * x[j as usize];
                    mass += w;
                }
            }
            total * acc / mass
        })
        .collect()
}

/// Keep samples 0, 2, 4, …
pub(crate) fn decimate(x: &[f64]) -> Vec<f64> {
    x.iter().step_by(2).copied().collect()
}

/// Length-2n signal with `x` at the even positions and zeros elsewhere.
pub(crate) fn zero_insert(x: &[f64]) -> Vec<f64> {
    let mut z = vec![0.0; 2 * x.len()];
    for (i, &v) in x.iter().enumerate() {
        z[2 * i] = v;
    }
    z
}

/// A banded linear map `out[o] = Σ_j w[o][j] · in[start[o] + j]`.
///
/// Outputs in `interior` use `kernel` with `start[o] = o + offset` (stride 1); the kernels use
/// that to vectorise.  All weights are stored (also for interior rows) for the generic paths.
#[derive(Clone, Debug)]
pub(crate) struct Op1d<T> {
    pub n_in: usize,
    pub n_out: usize,
    pub width: usize,
    pub starts: Vec<usize>,
    pub weights: Vec<T>,
    pub interior: (usize, usize),
    pub offset: usize,
    pub kernel: Vec<T>,
    /// How to run every output through the interior kernel on a padded row (x-pass fast path).
    pub pad: Pad<T>,
}

/// Border handling that lets the interior kernel compute every output of a row.
#[derive(Clone, Debug, Default)]
pub(crate) enum Pad<T> {
    /// No padded form: border outputs use their explicit weights.
    #[default]
    None,
    /// Reflect-101 extension by `kernel.len() / 2`.
    Reflect,
    /// Zero extension; border outputs then multiplied by `scale[o]` (1 in the interior).
    Zero(Vec<T>),
}

impl Op1d<f64> {
    /// Build the operator by applying `f` (a linear map of length `n_in` vectors) to unit vectors.
    ///
    /// `reach` bounds, in input samples, how far an output `o` reads from its centre
    /// `o · n_in / n_out`; impulses spaced further apart than twice that are probed together.
    pub(crate) fn probe(n_in: usize, reach: usize, f: impl Fn(&[f64]) -> Vec<f64>) -> Self {
        let spacing = 2 * reach + 2;
        // Non-zero responses (output, input, weight).
        let mut entries: Vec<(usize, usize, f64)> = Vec::new();
        let mut n_out = 0;
        let mut e = vec![0.0; n_in];
        if spacing >= n_in {
            for i in 0..n_in {
                e[i] = 1.0;
                let out = f(&e);
                e[i] = 0.0;
                n_out = out.len();
                entries.extend(
                    out.iter()
                        .enumerate()
                        .filter(|(_, v)| **v != 0.0)
                        .map(|(o, &v)| (o, i, v)),
                );
            }
        } else {
            for r in 0..spacing.min(n_in) {
                for i in (r..n_in).step_by(spacing) {
                    e[i] = 1.0;
                }
                let out = f(&e);
                for i in (r..n_in).step_by(spacing) {
                    e[i] = 0.0;
                }
                n_out = out.len();
                let last = r + (n_in - 1 - r) / spacing * spacing;
                for (o, &v) in out.iter().enumerate() {
                    if v == 0.0 {
                        continue;
                    }
                    // The impulse of this probe nearest to the output's centre.
                    let c = o as f64 * n_in as f64 / n_out as f64;
                    let k = ((c - r as f64) / spacing as f64).round().max(0.0) as usize;
                    let i = (r + k * spacing).min(last);
                    debug_assert!((i as f64 - c).abs() <= reach as f64 + 1.0);
                    entries.push((o, i, v));
                }
            }
        }
        Op1d::from_entries(n_in, n_out, entries)
    }

    /// The operator with the non-zero weights `(output, input, weight)`.
    fn from_entries(n_in: usize, n_out: usize, entries: Vec<(usize, usize, f64)>) -> Self {
        let mut lo = vec![usize::MAX; n_out];
        let mut hi = vec![0usize; n_out];
        for &(o, i, _) in &entries {
            lo[o] = lo[o].min(i);
            hi[o] = hi[o].max(i + 1);
        }
        for o in 0..n_out {
            if lo[o] == usize::MAX {
                lo[o] = 0;
                hi[o] = 0;
            }
        }
        let width = (0..n_out).map(|o| hi[o] - lo[o]).max().unwrap_or(0).max(1);
        let starts: Vec<usize> = lo
            .iter()
            .map(|&l| l.min(n_in.saturating_sub(width)))
            .collect();
        let mut weights = vec![0.0; n_out * width];
        for &(o, i, v) in &entries {
            weights[o * width + i - starts[o]] = v;
        }
        let mut op = Op1d {
            n_in,
            n_out,
            width,
            starts,
            weights,
            interior: (0, 0),
            offset: 0,
            kernel: Vec::new(),
            pad: Pad::None,
        };
        op.find_interior();
        op
    }

    /// Longest run of outputs that share one weight vector with `start = o - offset`.
    fn find_interior(&mut self) {
        let (w, n) = (self.width, self.n_out);
        let mut best = (0usize, 0usize, 0usize);
        let mut o = 0;
        while o < n {
            if self.starts[o] > o {
                o += 1;
                continue;
            }
            let off = o - self.starts[o];
            let row = &self.weights[o * w..(o + 1) * w];
            let mut e = o + 1;
            while e < n
                && e >= off
                && self.starts[e] == e - off
                && &self.weights[e * w..(e + 1) * w] == row
            {
                e += 1;
            }
            if e - o > best.1 - best.0 {
                best = (o, e, off);
            }
            o = e;
        }
        if best.1 > best.0 {
            self.interior = (best.0, best.1);
            self.offset = best.2;
            self.kernel = self.weights[best.0 * w..(best.0 + 1) * w].to_vec();
        }
    }

    /// Mark a stride-1 'same' operator built from the odd kernel `k` as computable on a padded
    /// row: reflect-101 (`zero = false`) or zero extension with the overlap renormalisation of
    /// [`ovl`] (`zero = true`).  Left as is when the interior does not match.
    pub(crate) fn with_pad(mut self, k: &[f64], zero: bool) -> Self {
        let hs = k.len() / 2;
        let ok = self.n_out == self.n_in
            && self.kernel.len() == k.len()
            && self.offset == hs
            && self.interior.1 > self.interior.0
            && (zero || hs < self.n_in);
        if !ok {
            return self;
        }
        self.pad = if zero {
            let n = self.n_in as isize;
            let mass = |o: isize| -> f64 {
                k.iter()
                    .enumerate()
                    .filter(|(t, _)| (0..n).contains(&(o + *t as isize - hs as isize)))
                    .map(|(_, &w)| w)
                    .sum()
            };
            let full = mass(self.interior.0 as isize);
            let (i0, i1) = self.interior;
            Pad::Zero(
                (0..self.n_out)
                    .map(|o| {
                        if o >= i0 && o < i1 {
                            1.0
                        } else {
                            full / mass(o as isize)
                        }
                    })
                    .collect(),
            )
        } else {
            Pad::Reflect
        };
        self
    }

    #[cfg(test)]
    fn with_pad_none(mut self) -> Self {
        self.pad = Pad::None;
        self
    }

    /// The same operator with weights rounded to `f32`.
    pub(crate) fn to_f32(&self) -> Op1d<f32> {
        Op1d {
            n_in: self.n_in,
            n_out: self.n_out,
            width: self.width,
            starts: self.starts.clone(),
            weights: self.weights.iter().map(|&v| v as f32).collect(),
            interior: self.interior,
            offset: self.offset,
            kernel: self.kernel.iter().map(|&v| v as f32).collect(),
            pad: match &self.pad {
                Pad::None => Pad::None,
                Pad::Reflect => Pad::Reflect,
                Pad::Zero(sc) => Pad::Zero(sc.iter().map(|&v| v as f32).collect()),
            },
        }
    }

    /// Composition `self ∘ first` (apply `first`, then `self`).
    ///
    /// The sparse product of the two weight matrices, summed in the order
    /// `self.apply_vec(&first.apply_vec(x))` would sum them, so the weights are the same bits
    /// as probing the composition with impulses (which took most of the per-size set-up).
    pub(crate) fn after(&self, first: &Op1d<f64>) -> Op1d<f64> {
        let mut entries = Vec::new();
        let mut acc: Vec<f64> = Vec::new();
        for o in 0..self.n_out {
            let s = self.starts[o];
            let rows = (s..s + self.width).take_while(|&r| r < first.n_out);
            let (mut lo, mut hi) = (usize::MAX, 0usize);
            for r in rows.clone() {
                lo = lo.min(first.starts[r]);
                hi = hi.max((first.starts[r] + first.width).min(first.n_in));
            }
            if lo >= hi {
                continue;
            }
            acc.clear();
            acc.resize(hi - lo, 0.0);
            for r in rows {
                let w2 = self.weights[o * self.width + (r - s)];
                let fs = first.starts[r];
                for jj in 0..first.width {
                    if fs + jj < first.n_in {
                        acc[fs + jj - lo] += w2 * first.weights[r * first.width + jj];
                    }
                }
            }
            entries.extend(
                acc.iter()
                    .enumerate()
                    .filter(|(_, v)| **v != 0.0)
                    .map(|(k, &v)| (o, lo + k, v)),
            );
        }
        Op1d::from_entries(first.n_in, self.n_out, entries)
    }

    /// Apply to a vector (slow, for testing).
    #[cfg(test)]
    pub(crate) fn apply_vec(&self, x: &[f64]) -> Vec<f64> {
        (0..self.n_out)
            .map(|o| {
                let s = self.starts[o];
                (0..self.width)
                    .filter(|&j| s + j < x.len())
                    .map(|j| self.weights[o * self.width + j] * x[s + j])
                    .sum()
            })
            .collect()
    }
}

/// Floating-point sample type of the kernels (`f32` or `f64`).
pub(crate) trait Real:
    Copy
    + Default
    + Send
    + Sync
    + PartialEq
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::AddAssign
    + 'static
{
    const ZERO: Self;
    fn mul_add(self, b: Self, c: Self) -> Self;
    /// Runs `f` with this thread's padded-row scratch buffer.
    fn with_pad_buf<R>(f: impl FnOnce(&mut Vec<Self>) -> R) -> R;
}

thread_local! {
    static PAD32: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
    static PAD64: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}
impl Real for f32 {
    const ZERO: Self = 0.0;
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        f32::mul_add(self, b, c)
    }
    fn with_pad_buf<R>(f: impl FnOnce(&mut Vec<Self>) -> R) -> R {
        PAD32.with(|b| f(&mut b.borrow_mut()))
    }
}
impl Real for f64 {
    const ZERO: Self = 0.0;
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        f64::mul_add(self, b, c)
    }
    fn with_pad_buf<R>(f: impl FnOnce(&mut Vec<Self>) -> R) -> R {
        PAD64.with(|b| f(&mut b.borrow_mut()))
    }
}

/// `a · b + c`, fused when `FMA` (the caller runs with FMA enabled), plain otherwise.
#[inline(always)]
pub(crate) fn madd<T: Real, const FMA: bool>(a: T, b: T, c: T) -> T {
    if FMA { a.mul_add(b, c) } else { a * b + c }
}

/// `dst = op(src)` along one row.  Blocks of `B` outputs accumulate in registers; the last
/// partial block is recomputed overlapping the previous one (same values, no scalar tail).
#[inline(always)]
pub(crate) fn apply_row<T: Real, const B: usize, const FMA: bool>(
    op: &Op1d<T>,
    src: &[T],
    dst: &mut [T],
    buf: &mut Vec<T>,
) {
    if !matches!(op.pad, Pad::None) && op.n_out >= B {
        padded_row::<T, B, FMA>(op, src, dst, buf);
        return;
    }
    let (i0, i1) = op.interior;
    let w = op.width;
    let generic = |o: usize| -> T {
        let s = op.starts[o];
        let ws = &op.weights[o * w..(o + 1) * w];
        let xs = &src[s..(s + w).min(src.len())];
        let mut acc = T::ZERO;
        for (a, b) in ws.iter().zip(xs) {
            acc = madd::<T, FMA>(*a, *b, acc);
        }
        acc
    };
    for (o, d) in dst.iter_mut().enumerate().take(i0) {
        *d = generic(o);
    }
    for (o, d) in dst.iter_mut().enumerate().take(op.n_out).skip(i1) {
        *d = generic(o);
    }
    if i1 <= i0 {
        return;
    }
    let k = &op.kernel[..];
    let off = op.offset;
    if i1 - i0 < B {
        for o in i0..i1 {
            let base = o - off;
            let mut acc = T::ZERO;
            for (t, &kt) in k.iter().enumerate() {
                acc = madd::<T, FMA>(kt, src[base + t], acc);
            }
            dst[o] = acc;
        }
        return;
    }
    let mut o = i0;
    loop {
        let mut acc = [T::ZERO; B];
        let base = o - off;
        for (t, &kt) in k.iter().enumerate() {
            let xs: &[T; B] = src[base + t..base + t + B].try_into().expect("block");
            for j in 0..B {
                acc[j] = madd::<T, FMA>(kt, xs[j], acc[j]);
            }
        }
        dst[o..o + B].copy_from_slice(&acc);
        if o + B == i1 {
            break;
        }
        o = (o + B).min(i1 - B);
    }
}

/// Two column-pass outputs at once: `da[x] = Σ wa · src[off + x]`, `db[x] = Σ wb · src[off + x]`
/// over `pairs = (wa, wb, off)`.  Adjacent output rows share all but one input row, so each
/// loaded input feeds two accumulators (half the loads of two [`gather`] calls).
#[inline(always)]
pub(crate) fn gather2<T: Real, const B: usize, const FMA: bool>(
    pairs: &[(T, T, usize)],
    src: &[T],
    da: &mut [T],
    db: &mut [T],
) {
    let n = da.len();
    if n < B {
        for x in 0..n {
            let (mut a, mut b) = (T::ZERO, T::ZERO);
            for &(wa, wb, off) in pairs {
                let v = src[off + x];
                a = madd::<T, FMA>(wa, v, a);
                b = madd::<T, FMA>(wb, v, b);
            }
            da[x] = a;
            db[x] = b;
        }
        return;
    }
    let mut c = 0;
    loop {
        let mut acc_a = [T::ZERO; B];
        let mut acc_b = [T::ZERO; B];
        for &(wa, wb, off) in pairs {
            let xs: &[T; B] = src[off + c..off + c + B].try_into().expect("block");
            for j in 0..B {
                acc_a[j] = madd::<T, FMA>(wa, xs[j], acc_a[j]);
                acc_b[j] = madd::<T, FMA>(wb, xs[j], acc_b[j]);
            }
        }
        da[c..c + B].copy_from_slice(&acc_a);
        db[c..c + B].copy_from_slice(&acc_b);
        if c + B == n {
            break;
        }
        c = (c + B).min(n - B);
    }
}

/// Four column-pass outputs at once: row `r` of the block, `dst[r·stride ..][..n]`, is
/// `Σ w[r] · src[off + x]` over `taps = (w, off)` (the union of the four rows' taps, zero
/// weights where a row does not read an input row).  Each loaded input feeds four accumulators
/// (a quarter of the loads of four [`gather`] calls).  A zero-weight multiply-add leaves its
/// accumulator unchanged, so every row is the same as computed by [`gather`] or [`gather2`].
#[inline(always)]
pub(crate) fn gather4<T: Real, const B: usize, const FMA: bool>(
    taps: &[([T; 4], usize)],
    src: &[T],
    dst: &mut [T],
    n: usize,
    stride: usize,
) {
    if n < B {
        for x in 0..n {
            let mut acc = [T::ZERO; 4];
            for &(ws, off) in taps {
                let v = src[off + x];
                for r in 0..4 {
                    acc[r] = madd::<T, FMA>(ws[r], v, acc[r]);
                }
            }
            for r in 0..4 {
                dst[r * stride + x] = acc[r];
            }
        }
        return;
    }
    let mut c = 0;
    loop {
        let mut acc = [[T::ZERO; B]; 4];
        for &(ws, off) in taps {
            let xs: &[T; B] = src[off + c..off + c + B].try_into().expect("block");
            for r in 0..4 {
                let w = ws[r];
                for j in 0..B {
                    acc[r][j] = madd::<T, FMA>(w, xs[j], acc[r][j]);
                }
            }
        }
        for r in 0..4 {
            dst[r * stride + c..r * stride + c + B].copy_from_slice(&acc[r]);
        }
        if c + B == n {
            break;
        }
        c = (c + B).min(n - B);
    }
}

/// All outputs of a padded-form operator through the interior kernel.
#[inline(always)]
fn padded_row<T: Real, const B: usize, const FMA: bool>(
    op: &Op1d<T>,
    src: &[T],
    dst: &mut [T],
    buf: &mut Vec<T>,
) {
    let n = op.n_in;
    let k = &op.kernel[..];
    let hs = k.len() / 2;
    if buf.len() < n + 2 * hs {
        buf.resize(n + 2 * hs, T::ZERO);
    }
    let p = &mut buf[..n + 2 * hs];
    p[hs..hs + n].copy_from_slice(&src[..n]);
    match &op.pad {
        Pad::Reflect => {
            for d in 1..=hs {
                p[hs - d] = src[refl(-(d as isize), n)];
                p[hs + n - 1 + d] = src[refl((n - 1 + d) as isize, n)];
            }
        }
        _ => {
            for d in 0..hs {
                p[d] = T::ZERO;
                p[hs + n + d] = T::ZERO;
            }
        }
    }
    padded_core::<T, B, FMA>(op, p, dst);
}

/// Whether [`apply_row`] with blocks of `B` runs `op` through [`padded_core`] (zero padding).
#[inline(always)]
pub(crate) fn zero_padded<T: Real>(op: &Op1d<T>, b: usize) -> bool {
    matches!(op.pad, Pad::Zero(_)) && op.n_out >= b
}

/// The padded-form computation of [`padded_row`] on a row `p` already extended by
/// `kernel.len() / 2` samples on each side (zeros for [`Pad::Zero`], reflected for
/// [`Pad::Reflect`]): callers that write their rows into such a layout skip the copy.
#[inline(always)]
pub(crate) fn padded_core<T: Real, const B: usize, const FMA: bool>(
    op: &Op1d<T>,
    p: &[T],
    dst: &mut [T],
) {
    let k = &op.kernel[..];
    let m = op.n_out;
    let mut o = 0;
    loop {
        let mut acc = [T::ZERO; B];
        for (t, &kt) in k.iter().enumerate() {
            let xs: &[T; B] = p[o + t..o + t + B].try_into().expect("block");
            for j in 0..B {
                acc[j] = madd::<T, FMA>(kt, xs[j], acc[j]);
            }
        }
        dst[o..o + B].copy_from_slice(&acc);
        if o + B == m {
            break;
        }
        o = (o + B).min(m - B);
    }
    if let Pad::Zero(scale) = &op.pad {
        let (i0, i1) = op.interior;
        for o in (0..i0).chain(i1..m) {
            dst[o] = dst[o] * scale[o];
        }
    }
}

/// Whether [`padded_rows_multi`] can run `ops` together: every operator in reflect-101 padded
/// form over the same row length with kernels of one length (then every output goes through its
/// interior kernel on the one padded copy of the row), `NF` of them at most
/// [`MULTI_MAX_TAPS`] long.
pub(crate) fn multi_ok<T: Real>(ops: &[Op1d<T>]) -> bool {
    let Some(first) = ops.first() else {
        return false;
    };
    ops.iter().all(|op| {
        matches!(op.pad, Pad::Reflect)
            && op.n_in == first.n_in
            && op.n_out == op.n_in
            && op.kernel.len() == first.kernel.len()
            && op.kernel.len() <= MULTI_MAX_TAPS
    })
}

/// Longest kernel [`padded_rows_multi`] takes.
pub(crate) const MULTI_MAX_TAPS: usize = 32;

/// `dst[m·n ..][..n] = ops[m](src)` for every operator of `ops` (see [`multi_ok`]), `NF`
/// filters at a time: each loaded input vector feeds `NF` accumulators and each broadcast
/// weight `B / lanes` of them, where one filter at a time ([`apply_row`]) loads once per
/// multiply-add.  Each output sums the same products in the same order as [`apply_row`], so
/// the result is bit-identical.
#[inline(always)]
pub(crate) fn padded_rows_multi<T: Real, const B: usize, const NF: usize, const FMA: bool>(
    ops: &[Op1d<T>],
    src: &[T],
    dst: &mut [T],
    buf: &mut Vec<T>,
) {
    let n = ops[0].n_in;
    let kl = ops[0].kernel.len();
    let hs = kl / 2;
    if buf.len() < n + 2 * hs {
        buf.resize(n + 2 * hs, T::ZERO);
    }
    let p = &mut buf[..n + 2 * hs];
    p[hs..hs + n].copy_from_slice(&src[..n]);
    for d in 1..=hs {
        p[hs - d] = src[refl(-(d as isize), n)];
        p[hs + n - 1 + d] = src[refl((n - 1 + d) as isize, n)];
    }
    let p = &*p;
    for (g, group) in ops.chunks(NF).enumerate() {
        let nf = group.len();
        // Kernels of the group, tap-major (`kt[t][f]`), zero-filled past `nf`.
        let mut kt = [[T::ZERO; NF]; MULTI_MAX_TAPS];
        let kt = &mut kt[..kl];
        for (f, op) in group.iter().enumerate() {
            for (t, &w) in op.kernel.iter().enumerate() {
                kt[t][f] = w;
            }
        }
        if n < B {
            for (f, op) in group.iter().enumerate() {
                let m = g * NF + f;
                for o in 0..n {
                    let mut acc = T::ZERO;
                    for (t, &w) in op.kernel.iter().enumerate() {
                        acc = madd::<T, FMA>(w, p[o + t], acc);
                    }
                    dst[m * n + o] = acc;
                }
            }
            continue;
        }
        let mut o = 0;
        loop {
            let mut acc = [[T::ZERO; B]; NF];
            for (t, ws) in kt.iter().enumerate() {
                let xs: &[T; B] = p[o + t..o + t + B].try_into().expect("block");
                for f in 0..NF {
                    let w = ws[f];
                    for j in 0..B {
                        acc[f][j] = madd::<T, FMA>(w, xs[j], acc[f][j]);
                    }
                }
            }
            for (f, a) in acc.iter().enumerate().take(nf) {
                let m = g * NF + f;
                dst[m * n + o..m * n + o + B].copy_from_slice(a);
            }
            if o + B == n {
                break;
            }
            o = (o + B).min(n - B);
        }
    }
}

/// `dst[x] = Σ (w, off) ∈ pairs: w · src[off + x]` (the column pass: rows combined
/// element-wise), register-blocked like [`apply_row`].
#[inline(always)]
pub(crate) fn gather<T: Real, const B: usize, const FMA: bool>(
    pairs: &[(T, usize)],
    src: &[T],
    dst: &mut [T],
) {
    let n = dst.len();
    if n < B {
        for (x, d) in dst.iter_mut().enumerate() {
            let mut acc = T::ZERO;
            for &(wt, off) in pairs {
                acc = madd::<T, FMA>(wt, src[off + x], acc);
            }
            *d = acc;
        }
        return;
    }
    let mut c = 0;
    loop {
        let mut acc = [T::ZERO; B];
        for &(wt, off) in pairs {
            let xs: &[T; B] = src[off + c..off + c + B].try_into().expect("block");
            for j in 0..B {
                acc[j] = madd::<T, FMA>(wt, xs[j], acc[j]);
            }
        }
        dst[c..c + B].copy_from_slice(&acc);
        if c + B == n {
            break;
        }
        c = (c + B).min(n - B);
    }
}

/// Rows `start .. start + width` of the column operator for output row `o`, clipped to the image.
#[inline(always)]
pub(crate) fn y_taps<T: Real>(op: &Op1d<T>, o: usize) -> (usize, &[T]) {
    let s = op.starts[o];
    let w = op.width.min(op.n_in - s);
    (s, &op.weights[o * op.width..o * op.width + w])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sparse-product composition gives the same weights, bit for bit, as probing the
    /// composed map with impulses (the former implementation), on the pyramid's upsampling
    /// chains of odd and even sizes.
    #[test]
    fn composition_matches_probing_bit_for_bit() {
        let k5 = [0.05, 0.25, 0.4, 0.25, 0.05];
        for n in [7usize, 60, 61, 121, 160, 241] {
            let one = |n: usize| Op1d::probe(n, 6, |x| conv_refl(&zero_insert(x), &k5));
            let mut fast = one(n);
            let mut slow = one(n);
            for _ in 0..3 {
                let next = one(fast.n_out);
                let probed = Op1d::probe(slow.n_in, 4 * (slow.width + next.width) + 8, |x| {
                    next.apply_vec(&slow.apply_vec(x))
                });
                fast = next.after(&fast);
                slow = probed;
                assert_eq!(
                    (fast.n_in, fast.n_out, fast.width),
                    (slow.n_in, slow.n_out, slow.width)
                );
                assert_eq!(fast.starts, slow.starts, "n = {n}");
                assert!(
                    fast.weights
                        .iter()
                        .zip(&slow.weights)
                        .all(|(a, b)| a.to_bits() == b.to_bits()),
                    "n = {n}"
                );
                assert_eq!((fast.interior, fast.offset), (slow.interior, slow.offset));
            }
        }
    }

    #[test]
    fn refl_is_reflect_101() {
        let n = 5;
        let got: Vec<usize> = (-4..9).map(|i| refl(i, n)).collect();
        assert_eq!(got, vec![4, 3, 2, 1, 0, 1, 2, 3, 4, 3, 2, 1, 0]);
    }

    #[test]
    fn probe_reproduces_the_literal_operator() {
        let k = [0.1, 0.2, 0.4, 0.2, 0.1];
        let x: Vec<f64> = (0..17).map(|i| ((i * 7) % 5) as f64 - 1.5).collect();
        for f in [conv_refl, ovl] {
            let op = Op1d::probe(x.len(), 4, |v| f(v, &k));
            let a = op.apply_vec(&x);
            let b = f(&x, &k);
            for (p, q) in a.iter().zip(&b) {
                assert!((p - q).abs() < 1e-14);
            }
            assert_eq!(op.kernel.len(), 5);
            let mut dst = vec![0.0; x.len()];
            apply_row::<f64, 4, false>(&op, &x, &mut dst, &mut Vec::new());
            for (p, q) in dst.iter().zip(&b) {
                assert!((p - q).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn padded_rows_match_the_explicit_border_weights() {
        let k: Vec<f64> = (0..13)
            .map(|t| (-((t as f64 - 6.0) / 3.0).powi(2)).exp())
            .collect();
        for n in [13usize, 20, 40, 77] {
            let x: Vec<f64> = (0..n).map(|i| ((i * 37) % 11) as f64 * 0.3 - 1.0).collect();
            for zero in [false, true] {
                let plain = if zero {
                    Op1d::probe(n, 8, |v| ovl(v, &k))
                } else {
                    Op1d::probe(n, 8, |v| conv_refl(v, &k))
                };
                let padded = plain.clone().with_pad(&k, zero);
                // Too short for a kernel-wide interior: the explicit weights are used instead.
                assert_eq!(
                    matches!(padded.pad, Pad::None),
                    n <= k.len(),
                    "n={n} zero={zero}"
                );
                let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
                apply_row::<f64, 8, false>(
                    &plain.clone().with_pad_none(),
                    &x,
                    &mut a,
                    &mut Vec::new(),
                );
                apply_row::<f64, 8, false>(&padded, &x, &mut b, &mut Vec::new());
                for (p, q) in a.iter().zip(&b) {
                    assert!((p - q).abs() < 1e-13, "n={n} zero={zero}: {p} vs {q}");
                }
            }
        }
    }

    #[test]
    fn decimating_operator_has_no_stride1_interior_but_applies() {
        let k = [0.1, 0.2, 0.4, 0.2, 0.1];
        let x: Vec<f64> = (0..40).map(|i| (i as f64).sin()).collect();
        let op = Op1d::probe(x.len(), 4, |v| decimate(&conv_refl(v, &k)));
        let want = decimate(&conv_refl(&x, &k));
        let mut dst = vec![0.0; op.n_out];
        apply_row::<f64, 4, false>(&op, &x, &mut dst, &mut Vec::new());
        for (p, q) in dst.iter().zip(&want) {
            assert!((p - q).abs() < 1e-14);
        }
    }
}
