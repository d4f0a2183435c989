//! Parameters of the Feature Congestion measure.

use serde::{Deserialize, Serialize};

use dispick_core::ParamError;

/// Parameters of [`crate::FeatureCongestion`]; the defaults are those of the reference
/// (`Vlc(numlevels=3, contrast_filt_sigma=1, contrast_pool_sigma=3, color_pool_sigma=3)`,
/// `getClutter_FC(p=1)`).  The orientation constants are hard-wired, as in the reference.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FcParams {
    /// Number of pyramid levels (1..=6).
    pub numlevels: usize,
    /// σ of the centre-surround (DoG) contrast filter, pixels.
    pub contrast_filt_sigma: f64,
    /// σ of the Gaussian window of the contrast variance, pixels.
    pub contrast_pool_sigma: f64,
    /// σ of the Gaussian window of the colour covariance, pixels.
    pub color_pool_sigma: f64,
    /// Minkowski exponent of the scalar, `(mean FC^p)^(1/p)` ([`crate::FeatureCongestion::scalar`]).
    pub p: f64,
}

impl Default for FcParams {
    fn default() -> Self {
        FcParams {
            numlevels: 3,
            contrast_filt_sigma: 1.0,
            contrast_pool_sigma: 3.0,
            color_pool_sigma: 3.0,
            p: 1.0,
        }
    }
}

impl FcParams {
    /// Checks every field; called by [`crate::FeatureCongestion::new`]. The error names the
    /// field.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        if !(1..=6).contains(&self.numlevels) {
            return Err(ParamError::new(
                "numlevels",
                format!("must be 1..=6, got {}", self.numlevels),
            ));
        }
        for (name, v) in [
            ("contrast_filt_sigma", self.contrast_filt_sigma),
            ("contrast_pool_sigma", self.contrast_pool_sigma),
            ("color_pool_sigma", self.color_pool_sigma),
        ] {
            if !v.is_finite() || v <= 0.0 || v > 50.0 {
                return Err(ParamError::new(
                    name,
                    format!("must be in (0, 50] px, got {v}"),
                ));
            }
        }
        ParamError::check_positive("p", self.p)?;
        Ok(())
    }

    /// Smallest side (pixels) the reference accepts with these parameters: the coarsest level
    /// must still hold the 13-tap orientation filter and the DoG filter under reflect-101
    /// borders (49 px for the defaults).
    pub fn min_side(&self) -> u32 {
        let dog = 2 * crate::pipeline::py_round(3.0 * self.contrast_filt_sigma) + 1;
        let need = dog.max(13);
        let mut s = need;
        loop {
            let mut c = s;
            for _ in 1..self.numlevels {
                c = c.div_ceil(2);
            }
            if c >= need {
                return s as u32;
            }
            s += 1;
        }
    }
}
