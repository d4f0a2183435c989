//! The Feature Congestion pipeline, one module per concern:
//!
//! * [`plan`]: the spec's 1-D kernels and the per-size operators of every level (built once
//!   per process and size);
//! * [`buffers`]: the workspace buffers reused from frame to frame;
//! * [`stream`]: ring buffers of x-pass rows for the column passes, and the row / band drivers
//!   (parallel with the `parallel` feature, same output);
//! * [`rows`]: SIMD dispatch of the row and column passes onto the kernels of [`crate::op`];
//! * [`colour`], [`contrast`], [`orientation`]: the three features of one level (spec §5–§7);
//! * [`frame`]: one frame — Lab, pyramid, features per level, collapse, FC.

mod buffers;
mod colour;
mod contrast;
mod frame;
mod orientation;
mod plan;
mod rows;
mod stream;

pub(crate) use buffers::Buffers;
pub(crate) use frame::compute;
#[cfg(test)]
pub(crate) use plan::gauss;
pub(crate) use plan::{py_round, shared_plan};
