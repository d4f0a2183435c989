//! Seeded k-means on 2-D pixel positions: a native k-means++/Lloyd hot path and the
//! `linfa-clustering` backend it is checked against.

use crate::error::Result;
use crate::params::KMeansBackend;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A clustering of 2-D points.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Clustering {
    /// Cluster centres, (u, v) pixels.
    pub centroids: Vec<[f64; 2]>,
    /// Cluster index of every point.
    pub labels: Vec<usize>,
    /// Sum of squared distances of the points to their centres, pixels².
    pub inertia: f64,
}

/// k-means options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KMeansOptions {
    /// Clusters (clamped to the number of points; at least 1).
    pub k: usize,
    /// Restarts; the lowest inertia wins (the first on ties).
    pub restarts: usize,
    /// Largest number of Lloyd iterations per restart.
    pub max_iterations: usize,
    /// A restart stops when no centre moves more than this, pixels.
    pub tolerance_px: f64,
    /// Seed of the k-means++ draws.
    pub seed: u64,
    /// Implementation.
    pub backend: KMeansBackend,
}

/// Reusable buffers of the native k-means.
#[derive(Clone, Debug, Default)]
pub struct KMeansScratch {
    xs: Vec<f32>,
    ys: Vec<f32>,
    best_d: Vec<f32>,
    labels: Vec<u32>,
    cx: Vec<f32>,
    cy: Vec<f32>,
    sums: Vec<[f64; 3]>,
    best_cx: Vec<f32>,
    best_cy: Vec<f32>,
    upper: Vec<f32>,
    lower: Vec<f32>,
    half_sep: Vec<f32>,
    moves: Vec<f32>,
}

/// Clusters `points` ((u, v) pixels). Empty input gives an empty clustering.
pub fn kmeans(points: &[[f32; 2]], opts: &KMeansOptions) -> Result<Clustering> {
    let mut scratch = KMeansScratch::default();
    let mut out = Clustering::default();
    kmeans_into(points, opts, &mut scratch, &mut out)?;
    Ok(out)
}

/// As [`kmeans`], reusing `scratch` and `out`.
pub fn kmeans_into(
    points: &[[f32; 2]],
    opts: &KMeansOptions,
    scratch: &mut KMeansScratch,
    out: &mut Clustering,
) -> Result<()> {
    out.centroids.clear();
    out.labels.clear();
    out.inertia = 0.0;
    if points.is_empty() {
        return Ok(());
    }
    if points
        .iter()
        .any(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(
            dispick_core::ParamError::new("points", "k-means points must be finite").into(),
        );
    }
    let k = opts.k.clamp(1, points.len());
    let opts = KMeansOptions {
        k,
        restarts: opts.restarts.max(1),
        max_iterations: opts.max_iterations.max(1),
        ..*opts
    };
    match opts.backend {
        KMeansBackend::Native => native(points, &opts, scratch, out),
        KMeansBackend::Linfa => linfa_backend(points, &opts, out),
    }
    Ok(())
}

/// Assigns every point to its nearest centre. Centre-outer, point-inner over equal-length slices
/// so the inner loop vectorises; the first centre wins ties.
fn assign(xs: &[f32], ys: &[f32], cx: &[f32], cy: &[f32], best: &mut [f32], lab: &mut [u32]) {
    let n = xs.len();
    let (ys, best, lab) = (&ys[..n], &mut best[..n], &mut lab[..n]);
    best.fill(f32::INFINITY);
    for (j, (&px, &py)) in cx.iter().zip(cy).enumerate() {
        let j = j as u32;
        for i in 0..n {
            let dx = xs[i] - px;
            let dy = ys[i] - py;
            let d = dx * dx + dy * dy;
            let closer = d < best[i];
            best[i] = if closer { d } else { best[i] };
            lab[i] = if closer { j } else { lab[i] };
        }
    }
}

fn native(points: &[[f32; 2]], opts: &KMeansOptions, s: &mut KMeansScratch, out: &mut Clustering) {
    let n = points.len();
    let k = opts.k;
    s.xs.clear();
    s.ys.clear();
    s.xs.extend(points.iter().map(|p| p[0]));
    s.ys.extend(points.iter().map(|p| p[1]));
    s.best_d.resize(n, 0.0);
    s.labels.resize(n, 0);
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let tol2 = (opts.tolerance_px * opts.tolerance_px) as f32;
    let mut best_inertia = f64::INFINITY;
    for _ in 0..opts.restarts {
        plus_plus_init(s, k, &mut rng);
        hamerly(s, opts.max_iterations, tol2);
        assign(&s.xs, &s.ys, &s.cx, &s.cy, &mut s.best_d, &mut s.labels);
        let inertia: f64 = s.best_d.iter().map(|&d| d as f64).sum();
        if inertia < best_inertia {
            best_inertia = inertia;
            s.best_cx.clone_from(&s.cx);
            s.best_cy.clone_from(&s.cy);
        }
    }
    // Labels of the winning restart.
    assign(
        &s.xs,
        &s.ys,
        &s.best_cx,
        &s.best_cy,
        &mut s.best_d,
        &mut s.labels,
    );
    out.inertia = s.best_d.iter().map(|&d| d as f64).sum();
    out.centroids.extend(
        s.best_cx
            .iter()
            .zip(&s.best_cy)
            .map(|(&x, &y)| [x as f64, y as f64]),
    );
    out.labels.extend(s.labels.iter().map(|&l| l as usize));
}

/// Lloyd iterations with Hamerly's bounds (an upper bound on the distance to the own centre, a
/// lower bound on the distance to every other centre): the same assignments as plain Lloyd, but
/// most points skip the distance computations after the first iterations.
fn hamerly(s: &mut KMeansScratch, max_iterations: usize, tol2: f32) {
    let n = s.xs.len();
    let k = s.cx.len();
    s.upper.resize(n, 0.0);
    s.lower.resize(n, 0.0);
    s.half_sep.resize(k, 0.0);
    s.moves.resize(k, 0.0);
    // Exact first assignment with the two nearest distances.
    for i in 0..n {
        full_search(s, i);
    }
    for _ in 0..max_iterations {
        let moved = update_centres(s);
        // Bounds follow the centres.
        let (mut m1, mut m1j, mut m2) = (0.0f32, usize::MAX, 0.0f32);
        for (j, &m) in s.moves.iter().enumerate() {
            if m > m1 {
                m2 = m1;
                m1 = m;
                m1j = j;
            } else if m > m2 {
                m2 = m;
            }
        }
        for i in 0..n {
            let a = s.labels[i] as usize;
            s.upper[i] += s.moves[a];
            s.lower[i] -= if a == m1j { m2 } else { m1 };
        }
        if moved <= tol2 {
            break;
        }
        for j in 0..k {
            let mut d = f32::INFINITY;
            for jj in 0..k {
                if jj != j {
                    let dd = (s.cx[j] - s.cx[jj]).hypot(s.cy[j] - s.cy[jj]);
                    d = d.min(dd);
                }
            }
            s.half_sep[j] = 0.5 * d;
        }
        for i in 0..n {
            let a = s.labels[i] as usize;
            let bound = s.half_sep[a].max(s.lower[i]);
            if s.upper[i] <= bound {
                continue;
            }
            s.upper[i] = (s.xs[i] - s.cx[a]).hypot(s.ys[i] - s.cy[a]);
            if s.upper[i] <= bound {
                continue;
            }
            full_search(s, i);
        }
    }
}

/// Nearest and second-nearest centre of point `i` (first centre on ties).
#[inline]
fn full_search(s: &mut KMeansScratch, i: usize) {
    let (x, y) = (s.xs[i], s.ys[i]);
    let (mut d1, mut d2, mut a) = (f32::INFINITY, f32::INFINITY, 0u32);
    for (j, (&px, &py)) in s.cx.iter().zip(&s.cy).enumerate() {
        let d = (x - px) * (x - px) + (y - py) * (y - py);
        if d < d1 {
            d2 = d1;
            d1 = d;
            a = j as u32;
        } else if d < d2 {
            d2 = d;
        }
    }
    s.labels[i] = a;
    s.upper[i] = d1.sqrt();
    s.lower[i] = d2.sqrt();
}

/// k-means++: the first centre uniformly, each next one with probability proportional to the
/// squared distance to the nearest centre so far.
fn plus_plus_init(s: &mut KMeansScratch, k: usize, rng: &mut ChaCha8Rng) {
    let n = s.xs.len();
    s.cx.clear();
    s.cy.clear();
    let first = rng.gen_range(0..n);
    s.cx.push(s.xs[first]);
    s.cy.push(s.ys[first]);
    let (fx, fy) = (s.xs[first], s.ys[first]);
    for ((&x, &y), b) in s.xs.iter().zip(&s.ys).zip(s.best_d.iter_mut()) {
        *b = (x - fx) * (x - fx) + (y - fy) * (y - fy);
    }
    while s.cx.len() < k {
        let total: f64 = s.best_d.iter().map(|&d| d as f64).sum();
        let pick = if total > 0.0 {
            let r = rng.r#gen::<f64>() * total;
            let mut acc = 0.0;
            let mut pick = n - 1;
            for (i, &d) in s.best_d.iter().enumerate() {
                acc += d as f64;
                if acc > r {
                    pick = i;
                    break;
                }
            }
            pick
        } else {
            rng.gen_range(0..n)
        };
        let (px, py) = (s.xs[pick], s.ys[pick]);
        s.cx.push(px);
        s.cy.push(py);
        for ((&x, &y), b) in s.xs.iter().zip(&s.ys).zip(s.best_d.iter_mut()) {
            let d = (x - px) * (x - px) + (y - py) * (y - py);
            *b = b.min(d);
        }
    }
}

/// Moves every centre to the mean of its points; an empty cluster takes the point with the
/// largest distance bound to its own centre. Records each centre's move (pixels) in `moves` and
/// returns the largest squared move.
fn update_centres(s: &mut KMeansScratch) -> f32 {
    let k = s.cx.len();
    s.sums.clear();
    s.sums.resize(k, [0.0; 3]);
    for ((&x, &y), &l) in s.xs.iter().zip(&s.ys).zip(&s.labels) {
        let e = &mut s.sums[l as usize];
        e[0] += x as f64;
        e[1] += y as f64;
        e[2] += 1.0;
    }
    let mut moved = 0.0f32;
    for j in 0..k {
        let [sx, sy, c] = s.sums[j];
        let (nx, ny) = if c > 0.0 {
            ((sx / c) as f32, (sy / c) as f32)
        } else {
            // The point farthest from its own centre (by its bound; first on ties) becomes this
            // centre and joins it (distance 0); its lower bound is reset so it is re-examined.
            let mut far = 0;
            for (i, &d) in s.upper.iter().enumerate() {
                if d > s.upper[far] {
                    far = i;
                }
            }
            s.labels[far] = j as u32;
            s.upper[far] = 0.0;
            s.lower[far] = 0.0;
            (s.xs[far], s.ys[far])
        };
        let d = (nx - s.cx[j]) * (nx - s.cx[j]) + (ny - s.cy[j]) * (ny - s.cy[j]);
        s.moves[j] = d.sqrt();
        moved = moved.max(d);
        s.cx[j] = nx;
        s.cy[j] = ny;
    }
    moved
}

fn linfa_backend(points: &[[f32; 2]], opts: &KMeansOptions, out: &mut Clustering) {
    use linfa::prelude::*;
    use linfa_clustering::{KMeans, KMeansInit};
    let n = points.len();
    let data = ndarray::Array2::from_shape_fn((n, 2), |(i, j)| points[i][j] as f64);
    let ds = linfa::DatasetBase::from(data.clone());
    let model = KMeans::params_with_rng(opts.k, ChaCha8Rng::seed_from_u64(opts.seed))
        .n_runs(opts.restarts)
        .max_n_iterations(opts.max_iterations as u64)
        .tolerance(opts.tolerance_px.max(1e-9))
        .init_method(KMeansInit::KMeansPlusPlus)
        .fit(&ds);
    let Ok(model) = model else {
        // linfa refuses only invalid hyper-parameters, which the clamps above exclude; fall back
        // to the native result rather than fail.
        let mut s = KMeansScratch::default();
        native(points, opts, &mut s, out);
        return;
    };
    let labels = model.predict(&data);
    let c = model.centroids();
    out.centroids
        .extend((0..c.nrows()).map(|j| [c[(j, 0)], c[(j, 1)]]));
    out.labels.extend(labels.iter().copied());
    out.inertia = points
        .iter()
        .zip(&out.labels)
        .map(|(p, &l)| {
            let cc = out.centroids[l];
            (p[0] as f64 - cc[0]).powi(2) + (p[1] as f64 - cc[1]).powi(2)
        })
        .sum();
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blobs(seed: u64, centres: &[[f32; 2]], per: usize, spread: f32) -> Vec<[f32; 2]> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut v = Vec::new();
        for c in centres {
            for _ in 0..per {
                v.push([
                    c[0] + rng.gen_range(-spread..spread),
                    c[1] + rng.gen_range(-spread..spread),
                ]);
            }
        }
        v
    }

    fn opts(k: usize, backend: KMeansBackend) -> KMeansOptions {
        KMeansOptions {
            k,
            restarts: 3,
            max_iterations: 50,
            tolerance_px: 0.01,
            seed: 7,
            backend,
        }
    }

    #[test]
    fn finds_separated_blobs_and_agrees_with_linfa() {
        let centres = [[20.0, 20.0], [200.0, 40.0], [120.0, 200.0], [300.0, 300.0]];
        let pts = blobs(1, &centres, 200, 10.0);
        let a = kmeans(&pts, &opts(4, KMeansBackend::Native)).unwrap();
        let b = kmeans(&pts, &opts(4, KMeansBackend::Linfa)).unwrap();
        for c in &centres {
            for r in [&a, &b] {
                let near = r
                    .centroids
                    .iter()
                    .map(|q| ((q[0] - c[0] as f64).powi(2) + (q[1] - c[1] as f64).powi(2)).sqrt())
                    .fold(f64::INFINITY, f64::min);
                assert!(near < 2.0, "centre {c:?} missed: {:?}", r.centroids);
            }
        }
        assert!((a.inertia - b.inertia).abs() <= 1e-3 * b.inertia);
        // Every point carries the label of its nearest centre.
        for (p, &l) in pts.iter().zip(&a.labels) {
            let d = |q: [f64; 2]| (p[0] as f64 - q[0]).powi(2) + (p[1] as f64 - q[1]).powi(2);
            let dl = d(a.centroids[l]);
            assert!(a.centroids.iter().all(|&q| dl <= d(q) + 1e-3));
        }
    }

    #[test]
    fn native_is_not_worse_than_linfa_on_overlapping_data() {
        let centres: Vec<[f32; 2]> = (0..12)
            .map(|i| [(i % 4) as f32 * 40.0, (i / 4) as f32 * 40.0])
            .collect();
        let pts = blobs(3, &centres, 150, 25.0);
        let a = kmeans(&pts, &opts(12, KMeansBackend::Native)).unwrap();
        let b = kmeans(&pts, &opts(12, KMeansBackend::Linfa)).unwrap();
        assert!(
            a.inertia <= b.inertia * 1.05,
            "{} vs {}",
            a.inertia,
            b.inertia
        );
    }

    #[test]
    fn seeded_and_clamped() {
        let pts = blobs(2, &[[0.0, 0.0], [50.0, 50.0]], 30, 5.0);
        let a = kmeans(&pts, &opts(5, KMeansBackend::Native)).unwrap();
        let b = kmeans(&pts, &opts(5, KMeansBackend::Native)).unwrap();
        assert_eq!(a, b);
        let tiny = [[1.0, 1.0], [1.0, 1.0], [3.0, 3.0]];
        let c = kmeans(&tiny, &opts(10, KMeansBackend::Native)).unwrap();
        assert_eq!(c.centroids.len(), 3);
        assert_eq!(c.labels.len(), 3);
        assert!(
            kmeans(&[], &opts(3, KMeansBackend::Native))
                .unwrap()
                .centroids
                .is_empty()
        );
        assert!(kmeans(&[[f32::NAN, 0.0]], &opts(1, KMeansBackend::Native)).is_err());
    }
}
