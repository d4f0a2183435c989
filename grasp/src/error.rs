//! The error type of dispick-grasp.

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, GraspError>;

/// What can go wrong when planning grasps.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GraspError {
    /// A parameter outside its valid range (also: a gripper that projects to too few pixels).
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    /// The frame has no valid depth at all (or none where the planner needs it).
    #[error("missing depth: {0}")]
    MissingDepth(String),
    /// k-means failed (only the optional linfa backend can fail).
    #[error("k-means failed: {0}")]
    Clustering(String),
    /// An error raised by dispick-core (support fit, object mask, deprojection).
    #[error(transparent)]
    Core(#[from] dispick_core::Error),
}

impl From<GraspError> for dispick_core::Error {
    fn from(e: GraspError) -> Self {
        match e {
            e @ GraspError::InvalidParameter(_) => dispick_core::Error::component(e),
            GraspError::MissingDepth(s) => dispick_core::Error::MissingDepth(s),
            GraspError::Core(e) => e,
            e @ GraspError::Clustering(_) => dispick_core::Error::component(e),
        }
    }
}
