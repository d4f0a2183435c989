//! The one seed mixer of the workspace.

/// SplitMix64 mixing of (`seed`, `step`): decorrelated derived seeds for every random choice
/// that depends on a base seed and an index — the per-decision seeds of a picker (step = the
/// decision's index) and the heap seeds of the simulator (`dispick_sim::heap_seed`).
///
/// ```
/// let a = dispick_core::mix_seed(7, 0);
/// assert_eq!(a, dispick_core::mix_seed(7, 0));
/// assert_ne!(a, dispick_core::mix_seed(7, 1));
/// assert_ne!(a, dispick_core::mix_seed(8, 0));
/// ```
pub fn mix_seed(seed: u64, step: u64) -> u64 {
    let mut z = seed ^ step.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
