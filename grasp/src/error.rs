//! The error type of dispick-grasp.

use dispick_core::ParamError;

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, GraspError>;

/// What can go wrong when planning grasps.
///
/// A frame without valid depth (none at all, or none where the planner needs it) is the core's
/// [`dispick_core::Error::MissingDepth`], inside [`GraspError::Core`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GraspError {
    /// A parameter outside its valid range ([`crate::GdiParams::validate`], also a gripper that
    /// projects to too few pixels); names the field.
    #[error(transparent)]
    InvalidParameter(#[from] ParamError),
    /// k-means failed (only the optional linfa backend can fail).
    #[error("k-means failed: {0}")]
    Clustering(String),
    /// An error of dispick-core: missing depth, the support fit, the object mask, the
    /// deprojection.
    #[error(transparent)]
    Core(#[from] dispick_core::Error),
}

impl From<GraspError> for dispick_core::Error {
    /// Lossless: the parameter error stays typed ([`dispick_core::Error::InvalidParameter`]),
    /// a core error is returned as it is, a clustering failure is boxed as a component error.
    fn from(e: GraspError) -> Self {
        match e {
            GraspError::InvalidParameter(p) => dispick_core::Error::InvalidParameter(p),
            GraspError::Core(e) => e,
            e @ GraspError::Clustering(_) => dispick_core::Error::component(e),
        }
    }
}
