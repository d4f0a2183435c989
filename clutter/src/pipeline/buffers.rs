//! Workspace buffers: per-level maps, collapsed maps, row scratch.  Grown on the first frame of
//! a size and reused after it.

use super::plan::Plan;
use super::stream::{Ring, Rings};

/// Scratch of one row task.
#[derive(Default)]
pub(super) struct Scratch {
    pub(super) a64: Vec<f64>,
    pub(super) b64: Vec<f64>,
    pub(super) a32: Vec<f32>,
    pub(super) b32: Vec<f32>,
    pub(super) p64: Vec<(f64, usize)>,
    pub(super) p32: Vec<(f32, usize)>,
    pub(super) q64: Vec<(f64, f64, usize)>,
    pub(super) q32: Vec<(f32, f32, usize)>,
    pub(super) t4_64: Vec<([f64; 4], usize)>,
    pub(super) t4_32: Vec<([f32; 4], usize)>,
    pub(super) c64: Vec<f64>,
    pub(super) ring64: Ring<f64>,
}

/// Per-level buffers.
#[derive(Default)]
pub(crate) struct LevelBufs {
    /// L, a, b of this level (row-major, f64).
    pub(super) lab: [Vec<f64>; 3],
    /// Level feature maps: colour, contrast, orientation.
    pub feat: [Vec<f32>; 3],
}

/// Reusable buffers (see [`crate::FcWorkspace`]).
#[derive(Default)]
pub(crate) struct Buffers {
    pub plan: Option<std::sync::Arc<Plan>>,
    pub levels: Vec<LevelBufs>,
    pub(super) t64: Vec<f64>,
    pub(super) t32: Vec<f32>,
    pub(super) rings: Rings,
    pub(super) scratch: Scratch,
    /// Collapsed colour, contrast, orientation maps (full size, un-normalised).
    pub collapsed: [Vec<f32>; 3],
    /// FC map.
    pub fc: Vec<f32>,
}

/// Make `v` at least `n` long (scratch: contents are overwritten by the caller).
pub(super) fn grow<T: Clone + Default>(v: &mut Vec<T>, n: usize) {
    if v.len() < n {
        v.resize(n, T::default());
    }
}

/// The first `n` elements of a scratch map buffer, grown when needed (never shrunk or cleared).
pub(super) fn buf<T: Clone + Default>(v: &mut Vec<T>, n: usize) -> &mut [T] {
    grow(v, n);
    &mut v[..n]
}

pub(super) fn resize<T: Clone + Default>(v: &mut Vec<T>, n: usize) {
    if v.len() != n {
        v.clear();
        v.resize(n, T::default());
    }
}
