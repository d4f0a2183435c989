//! # dispick-kestimate
//!
//! Estimates how many objects a scene holds — the k of the grasp planner's k-means — from two
//! cheap image statistics (the paper's §III-B, "k estimation"):
//!
//! `k = round(b0 + b1·A + b2·Gcs)`, clamped to `[1, k_max]`,
//!
//! where `A` is the object area fraction (object pixels / workspace pixels, from the grasp planner)
//! and `Gcs` the global clutter score (from the clutter map). The coefficients are fitted by
//! ordinary least squares (faer's QR) on `(A, Gcs, true count)` triples collected in the simulator,
//! and saved as JSON so a user can refit for their own objects ("recalculate only when object sizes
//! change dramatically").
//!
//! ```
//! use dispick_core::{ObjectCountEstimator, SceneObservation};
//! use dispick_kestimate::{KModel, Sample};
//!
//! // Scenes whose count is exactly 1 + 40 A + 2 Gcs.
//! let data: Vec<Sample> = (0..20)
//!     .map(|i| {
//!         let (a, g) = (0.02 * i as f64, 0.5 + 0.1 * (i % 7) as f64);
//!         Sample { area_fraction: a, global_clutter: g, count: 1.0 + 40.0 * a + 2.0 * g }
//!     })
//!     .collect();
//! let fit = KModel::fit(&data, 30)?;
//! assert!((fit.model.b1 - 40.0).abs() < 1e-9 && fit.r2 > 0.999_999);
//! let obs = SceneObservation { area_fraction: 0.2, global_clutter: 1.0, true_count: None };
//! assert_eq!(fit.model.estimate(&obs), 11); // 1 + 8 + 2
//! # Ok::<(), dispick_kestimate::KEstimateError>(())
//! ```
//!
//! A runnable version on a dozen made-up scenes — fit, estimate a new scene through
//! [`KEstimator`], save and load the model as JSON — is `examples/fit_k.rs`:
//! `cargo run -p dispick-kestimate --example fit_k`.
//!
//! Not for: counting objects precisely (it is a rough prior for k-means), or computing `A` and
//! `Gcs` themselves (`dispick-grasp` and `dispick-clutter` do).

use dispick_core::{ObjectCountEstimator, SceneObservation};
use faer::Mat;
use faer::linalg::solvers::SolveLstsq;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What can go wrong when fitting, loading or saving a model.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum KEstimateError {
    /// Fewer samples than coefficients, or samples that do not determine the coefficients
    /// (constant A or Gcs, collinear columns).
    #[error("cannot fit: {0}")]
    Degenerate(String),
    /// A sample that is not finite.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// A coefficient that is not finite, or `k_max` = 0 ([`KModel::validate`]); names the
    /// field.
    #[error(transparent)]
    InvalidParameter(#[from] dispick_core::ParamError),
    /// A model file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// A model file is not valid JSON of a [`KModel`].
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong with it.
        message: String,
    },
}

impl From<KEstimateError> for dispick_core::Error {
    /// The parameter error stays typed ([`dispick_core::Error::InvalidParameter`]); the others
    /// are boxed as a component error.
    fn from(e: KEstimateError) -> Self {
        match e {
            KEstimateError::InvalidParameter(p) => dispick_core::Error::InvalidParameter(p),
            other => dispick_core::Error::component(other),
        }
    }
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, KEstimateError>;

/// The error of `k_max` = 0.
fn k_max_error() -> dispick_core::ParamError {
    dispick_core::ParamError::new("k_max", "must be at least 1, got 0")
}

/// One observed scene with its true object count.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Object area fraction A (0..=1).
    pub area_fraction: f64,
    /// Global clutter score Gcs.
    pub global_clutter: f64,
    /// True number of objects (a float so that averaged counts can be fitted too).
    pub count: f64,
}

/// The linear model `k = round(b0 + b1·A + b2·Gcs)`, clamped to `[1, k_max]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct KModel {
    /// Intercept.
    pub b0: f64,
    /// Coefficient of the area fraction A.
    pub b1: f64,
    /// Coefficient of the global clutter score Gcs.
    pub b2: f64,
    /// Largest k returned.
    pub k_max: usize,
}

impl Default for KModel {
    /// Fitted in the simulator on 1820 logged decisions of the LCT x HCT sweep (every action's
    /// A, Gcs and the true object count), R² = 0.94, RMS residual 1.0 objects:
    /// `dispick experiment gdi-sweep --trials 40 --seed 100 --out runs/sweep` then
    /// `dispick fit-k runs/sweep/trials.jsonl` (see docs/EXPERIMENTS.md). The coefficients hold
    /// for the simulator's YCB-like objects, its 0.7 m top-down D435-like camera and the Feature
    /// Congestion scores of its textures; refit with [`KModel::fit`] for other objects or cameras.
    fn default() -> Self {
        KModel {
            b0: -7.356,
            b1: 16.224,
            b2: 4.328,
            k_max: 30,
        }
    }
}

/// A fitted model and how well it fits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fit {
    /// The coefficients.
    pub model: KModel,
    /// Coefficient of determination on the fitting data (1 = perfect; 1 when the counts are all
    /// equal and fitted exactly).
    pub r2: f64,
    /// `count - prediction` (unrounded) of every sample, in input order.
    pub residuals: Vec<f64>,
    /// Root-mean-square residual, objects.
    pub rmse: f64,
}

impl KModel {
    /// A model with the given coefficients (finite) and `k_max >= 1`.
    pub fn new(b0: f64, b1: f64, b2: f64, k_max: usize) -> Result<Self> {
        let m = KModel { b0, b1, b2, k_max };
        m.validate()?;
        Ok(m)
    }

    /// Checks the coefficients are finite and `k_max >= 1`; the error names the field.
    pub fn validate(&self) -> std::result::Result<(), dispick_core::ParamError> {
        for (name, b) in [("b0", self.b0), ("b1", self.b1), ("b2", self.b2)] {
            if !b.is_finite() {
                return Err(dispick_core::ParamError::new(
                    name,
                    format!("coefficient must be finite, got {b}"),
                ));
            }
        }
        if self.k_max == 0 {
            return Err(k_max_error());
        }
        Ok(())
    }

    /// The unrounded, unclamped prediction `b0 + b1·A + b2·Gcs`.
    pub fn predict_raw(&self, area_fraction: f64, global_clutter: f64) -> f64 {
        self.b0 + self.b1 * area_fraction + self.b2 * global_clutter
    }

    /// k for a scene: rounded and clamped to `[1, k_max]`; non-finite inputs give 1.
    pub fn predict(&self, area_fraction: f64, global_clutter: f64) -> usize {
        let raw = self.predict_raw(area_fraction, global_clutter);
        if !raw.is_finite() {
            return 1;
        }
        (raw.round().max(1.0) as usize).min(self.k_max.max(1))
    }

    /// Ordinary least squares fit of `count ~ 1 + A + Gcs` (faer, QR). Needs at least 3 samples
    /// whose (1, A, Gcs) columns are linearly independent.
    pub fn fit(samples: &[Sample], k_max: usize) -> Result<Fit> {
        if k_max == 0 {
            return Err(k_max_error().into());
        }
        let n = samples.len();
        if n < 3 {
            return Err(KEstimateError::Degenerate(format!(
                "{n} samples for 3 coefficients"
            )));
        }
        if let Some(s) = samples.iter().find(|s| {
            !(s.area_fraction.is_finite() && s.global_clutter.is_finite() && s.count.is_finite())
        }) {
            return Err(KEstimateError::InvalidInput(format!(
                "sample {s:?} is not finite"
            )));
        }
        // Centre and scale the columns so the rank test is independent of units.
        let mean = |f: fn(&Sample) -> f64| samples.iter().map(f).sum::<f64>() / n as f64;
        let (ma, mg) = (mean(|s| s.area_fraction), mean(|s| s.global_clutter));
        let sd = |f: fn(&Sample) -> f64, m: f64| {
            (samples.iter().map(|s| (f(s) - m).powi(2)).sum::<f64>() / n as f64).sqrt()
        };
        let (sa, sg) = (sd(|s| s.area_fraction, ma), sd(|s| s.global_clutter, mg));
        if sa <= 1e-12 * ma.abs().max(1.0) || sg <= 1e-12 * mg.abs().max(1.0) {
            return Err(KEstimateError::Degenerate(
                "A or Gcs is constant over the samples".into(),
            ));
        }
        let x = Mat::<f64>::from_fn(n, 3, |i, j| match j {
            0 => 1.0,
            1 => (samples[i].area_fraction - ma) / sa,
            _ => (samples[i].global_clutter - mg) / sg,
        });
        let y = Mat::<f64>::from_fn(n, 1, |i, _| samples[i].count);
        let qr = x.col_piv_qr();
        // Rank check on the pivoted R diagonal.
        let r = qr.R();
        let d0 = r[(0, 0)].abs();
        let tiny = 1e-9 * d0.max(1e-300);
        if (0..3).any(|i| r[(i, i)].is_nan() || r[(i, i)].abs() <= tiny) {
            return Err(KEstimateError::Degenerate(
                "A and Gcs are collinear over the samples".into(),
            ));
        }
        let beta = qr.solve_lstsq(&y);
        let (c0, c1, c2) = (beta[(0, 0)], beta[(1, 0)], beta[(2, 0)]);
        // Undo the scaling: count = c0 + c1 (A - ma)/sa + c2 (G - mg)/sg.
        let b1 = c1 / sa;
        let b2 = c2 / sg;
        let b0 = c0 - b1 * ma - b2 * mg;
        let model = KModel::new(b0, b1, b2, k_max)
            .map_err(|_| KEstimateError::Degenerate("the fit is not finite".into()))?;
        let residuals: Vec<f64> = samples
            .iter()
            .map(|s| s.count - model.predict_raw(s.area_fraction, s.global_clutter))
            .collect();
        let my = samples.iter().map(|s| s.count).sum::<f64>() / n as f64;
        let ss_tot: f64 = samples.iter().map(|s| (s.count - my).powi(2)).sum();
        let ss_res: f64 = residuals.iter().map(|r| r * r).sum();
        let r2 = if ss_tot > 0.0 {
            1.0 - ss_res / ss_tot
        } else if ss_res <= 1e-18 {
            1.0
        } else {
            0.0
        };
        Ok(Fit {
            model,
            r2,
            rmse: (ss_res / n as f64).sqrt(),
            residuals,
        })
    }

    /// The model as pretty JSON.
    pub fn to_json(&self) -> String {
        // A struct of three floats and an integer always serialises.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// A model from JSON (validated).
    pub fn from_json(s: &str) -> Result<Self> {
        let m: KModel = serde_json::from_str(s).map_err(|e| KEstimateError::Format {
            path: "<string>".into(),
            message: e.to_string(),
        })?;
        m.validate()?;
        Ok(m)
    }

    /// Writes the model as JSON.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        std::fs::write(path, self.to_json()).map_err(|source| KEstimateError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    /// Reads a model written by [`KModel::save`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let s = std::fs::read_to_string(path).map_err(|source| KEstimateError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_json(&s).map_err(|e| match e {
            KEstimateError::Format { message, .. } => KEstimateError::Format {
                path: path.display().to_string(),
                message,
            },
            e => e,
        })
    }
}

impl ObjectCountEstimator for KModel {
    fn estimate(&self, obs: &SceneObservation) -> usize {
        self.predict(obs.area_fraction, obs.global_clutter)
    }
}

/// The k estimators of the paper's ablation (Fig. 6).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum KEstimator {
    /// A fixed k (at least 1).
    Naive {
        /// The k.
        k: usize,
    },
    /// The true object count when the observation carries it (simulation), else the fallback
    /// model's estimate; never below 1 (the true count is not capped: the planner clamps k to
    /// its own bounds).
    Exact {
        /// Used when `true_count` is absent (the documented [`KModel::default`] unless given).
        fallback: KModel,
    },
    /// The fitted linear model.
    Regression {
        /// The model.
        model: KModel,
    },
}

impl KEstimator {
    /// Naive estimator with a fixed k.
    pub fn naive(k: usize) -> Self {
        KEstimator::Naive { k }
    }

    /// Exact estimator falling back to [`KModel::default`].
    pub fn exact() -> Self {
        KEstimator::Exact {
            fallback: KModel::default(),
        }
    }

    /// Regression estimator.
    pub fn regression(model: KModel) -> Self {
        KEstimator::Regression { model }
    }
}

impl Default for KEstimator {
    /// The regression with the simulator-fitted [`KModel::default`].
    fn default() -> Self {
        KEstimator::regression(KModel::default())
    }
}

impl ObjectCountEstimator for KEstimator {
    fn estimate(&self, obs: &SceneObservation) -> usize {
        match self {
            KEstimator::Naive { k } => (*k).max(1),
            KEstimator::Exact { fallback } => match obs.true_count {
                Some(c) => c.max(1),
                None => fallback.estimate(obs),
            },
            KEstimator::Regression { model } => model.estimate(obs),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn predict_rounds_and_clamps() {
        let m = KModel::new(0.4, 10.0, 1.0, 8).unwrap();
        assert_eq!(m.predict(0.0, 0.0), 1); // 0.4 -> 0 -> clamped to 1
        assert_eq!(m.predict(0.2, 0.2), 3); // 2.6
        assert_eq!(m.predict(5.0, 0.0), 8);
        assert_eq!(m.predict(f64::NAN, 0.0), 1);
        assert_eq!(m.predict(-3.0, 0.0), 1);
        assert!(KModel::new(f64::INFINITY, 0.0, 0.0, 3).is_err());
        assert!(KModel::new(0.0, 0.0, 0.0, 0).is_err());
    }

    #[test]
    fn degenerate_fits_are_errors() {
        let s = |a, g, c| Sample {
            area_fraction: a,
            global_clutter: g,
            count: c,
        };
        assert!(matches!(
            KModel::fit(&[s(0.1, 1.0, 2.0), s(0.2, 2.0, 3.0)], 10),
            Err(KEstimateError::Degenerate(_))
        ));
        // Constant Gcs.
        let d: Vec<Sample> = (0..10).map(|i| s(i as f64 * 0.1, 1.0, i as f64)).collect();
        assert!(matches!(
            KModel::fit(&d, 10),
            Err(KEstimateError::Degenerate(_))
        ));
        // Gcs = 2 A exactly: collinear.
        let d: Vec<Sample> = (0..10)
            .map(|i| s(i as f64 * 0.1, i as f64 * 0.2, i as f64))
            .collect();
        assert!(matches!(
            KModel::fit(&d, 10),
            Err(KEstimateError::Degenerate(_))
        ));
        let d = vec![s(f64::NAN, 1.0, 1.0); 5];
        assert!(matches!(
            KModel::fit(&d, 10),
            Err(KEstimateError::InvalidInput(_))
        ));
        assert!(matches!(
            KModel::fit(&[], 0),
            Err(KEstimateError::InvalidParameter(p)) if p.name == "k_max"
        ));
        let e = KModel::new(f64::NAN, 0.0, 0.0, 5).unwrap_err();
        assert!(
            matches!(&e, KEstimateError::InvalidParameter(p) if p.name == "b0"),
            "{e}"
        );
        let core: dispick_core::Error = e.into();
        assert!(matches!(core, dispick_core::Error::InvalidParameter(p) if p.name == "b0"));
    }

    #[test]
    fn estimators() {
        let obs = |c| SceneObservation {
            area_fraction: 0.1,
            global_clutter: 2.0,
            true_count: c,
        };
        assert_eq!(KEstimator::naive(7).estimate(&obs(Some(3))), 7);
        assert_eq!(KEstimator::naive(0).estimate(&obs(None)), 1);
        assert_eq!(KEstimator::exact().estimate(&obs(Some(3))), 3);
        assert_eq!(KEstimator::exact().estimate(&obs(Some(0))), 1);
        assert_eq!(KEstimator::exact().estimate(&obs(Some(500))), 500);
        // Without the true count: the default (fitted) model, -7.356 + 16.224 * 0.1 + 4.328 * 2
        // = 2.92, rounded to 3.
        assert_eq!(KEstimator::exact().estimate(&obs(None)), 3);
        assert_eq!(KEstimator::default().estimate(&obs(Some(9))), 3);
        let e = KEstimator::regression(KModel::new(2.0, 0.0, 1.0, 20).unwrap());
        assert_eq!(e.estimate(&obs(None)), 4);
        let s = serde_json::to_string(&e).unwrap();
        let back: KEstimator = serde_json::from_str(&s).unwrap();
        assert_eq!(back, e);
    }
}
