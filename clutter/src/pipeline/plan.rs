//! The per-size plan: the 1-D kernels of the spec and every operator of every pyramid level,
//! built once per image size and parameter set and shared by the process.

use crate::kernels;
use crate::op::{self, Op1d};
use crate::params::FcParams;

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
pub(super) fn binom5_sqrt2() -> [f64; 5] {
    let s = std::f64::consts::SQRT_2;
    [1.0, 4.0, 6.0, 4.0, 1.0].map(|v| v * s / 16.0)
}

/// Collapse kernel `[.05 .25 .4 .25 .05]`.
pub(super) const K5: [f64; 5] = [0.05, 0.25, 0.4, 0.25, 0.05];

/// Separable terms of the diagonal kernels actually used (of the exact 7 x-even + 6 x-odd).
/// The dropped terms have singular values ≤ 1.3 % of the largest; on the 16 reference images
/// this changes the FC map by ≤ 1e-5 relative (the exact decomposition: ≤ 2e-6), for 78 fewer
/// multiply-adds per pixel and level.  See the crate README.
pub(super) const ORIENT_EVEN_TERMS: usize = 6;
/// See [`ORIENT_EVEN_TERMS`].
pub(super) const ORIENT_ODD_TERMS: usize = 4;

/// Operators of one pyramid level of side lengths `w × h`.
pub(crate) struct LevelPlan {
    pub w: usize,
    pub h: usize,
    pub(super) col_x: Op1d<f64>,
    pub(super) col_y: Op1d<f64>,
    /// Contrast pooling (f32: see [`super::contrast`]).
    pub(super) con_x: Op1d<f32>,
    pub(super) con_y: Op1d<f32>,
    /// x-passes of the inner and outer DoG Gaussians (run together, see [`xrows`]).
    pub(super) dog_x: [Op1d<f64>; 2],
    pub(super) dogi_y: Op1d<f64>,
    pub(super) dogo_y: Op1d<f64>,
    /// x-pass orientation filters: H_X, H_Y, RE_V[..], RO_V[..].
    pub(super) ori_x: Vec<Op1d<f32>>,
    /// y-pass orientation filters: H_Y (for H), H_X (for V), RE_U[..], RO_U[..].
    pub(super) ori_y: Vec<Op1d<f32>>,
    /// Number of x-even terms in `ori_x` / `ori_y` (after H and V).
    pub(super) n_even: usize,
    pub(super) pool_x: Op1d<f32>,
    pub(super) pool_y: Op1d<f32>,
    pub(super) ocov_x: Op1d<f32>,
    pub(super) ocov_y: Op1d<f32>,
    /// To the next level (None on the coarsest).
    pub(super) pyr: Option<(Op1d<f64>, Op1d<f64>)>,
    /// Row filters of the zero-insert upsampling steps to level 0 (x-pass of `up`, vectorised).
    pub(super) up_x_steps: Vec<Op1d<f32>>,
    /// Upsampling to the full-size grid, cropped (None on level 0).
    pub(super) up: Option<(Op1d<f32>, Op1d<f32>)>,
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
            up_x_steps,
            col_x: ovl(w, &gcol),
            col_y: ovl(h, &gcol),
            con_x: ovl(w, &gcon).to_f32(),
            con_y: ovl(h, &gcon).to_f32(),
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
pub(super) fn crop(mut o: Op1d<f64>, n: usize) -> Op1d<f64> {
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
    pub(super) fn new(p: &FcParams, w: usize, h: usize) -> Self {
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
