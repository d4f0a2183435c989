//! Choice of the instruction set the kernels run on.

/// Instruction set of the clutter kernels, chosen with [`FeatureCongestion::with_simd`].
///
/// The default, [`Auto`](SimdLevel::Auto), picks the widest set the CPU offers at run time, so
/// no `-C target-cpu` flag is needed.  The other levels force a narrower path, to test or time
/// the fallbacks a machine without those instructions would take.  Every level gives the same
/// map up to rounding (agreement to 1e-5 relative, checked by the crate's tests).
///
/// ```
/// use dispick_clutter::{FcParams, FeatureCongestion, SimdLevel};
///
/// let fc = FeatureCongestion::new(FcParams::default())?.with_simd(SimdLevel::Scalar);
/// assert_eq!(fc.simd(), SimdLevel::Scalar);
/// # Ok::<(), dispick_clutter::ClutterError>(())
/// ```
///
/// [`FeatureCongestion::with_simd`]: crate::FeatureCongestion::with_simd
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SimdLevel {
    /// Portable scalar code on every architecture: no vector instructions and no fused
    /// multiply-add.
    Scalar,
    /// On x86-64, the 256-bit AVX2 + FMA kernels (the x86-64-v3 level) when the CPU has them,
    /// scalar code when it does not.  On other architectures, the same as
    /// [`Auto`](SimdLevel::Auto).
    Avx2Fma,
    /// The best instruction set the CPU supports, detected at run time: on x86-64 the 512-bit
    /// AVX-512 kernels (x86-64-v4), else AVX2 + FMA, else scalar code.  The default.
    #[default]
    Auto,
}

impl SimdLevel {
    /// The dispatcher of this level on the running CPU.
    pub(crate) fn arch(self) -> pulp::Arch {
        match self {
            SimdLevel::Scalar => pulp::Arch::Scalar,
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx2Fma => {
                pulp::x86::V3::try_new().map_or(pulp::Arch::Scalar, pulp::Arch::V3)
            }
            #[cfg(not(target_arch = "x86_64"))]
            SimdLevel::Avx2Fma => pulp::Arch::new(),
            SimdLevel::Auto => pulp::Arch::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_level_selects_the_scalar_dispatcher() {
        assert!(matches!(SimdLevel::Scalar.arch(), pulp::Arch::Scalar));
        assert_eq!(SimdLevel::default(), SimdLevel::Auto);
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_level_never_selects_avx512() {
        let arch = SimdLevel::Avx2Fma.arch();
        assert!(matches!(arch, pulp::Arch::V3(_) | pulp::Arch::Scalar));
        assert_eq!(
            matches!(arch, pulp::Arch::V3(_)),
            pulp::x86::V3::try_new().is_some()
        );
    }
}
