//! The error type of dispick-clutter.

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, ClutterError>;

/// What can go wrong when computing a clutter map.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ClutterError {
    /// A side is shorter than the reference accepts (49 px with the default parameters).
    #[error("image too small: {width}x{height}, each side must be at least {min} px")]
    ImageTooSmall {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
        /// Smallest accepted side, pixels.
        min: u32,
    },
    /// An image with zero pixels.
    #[error("empty image (zero width or height)")]
    EmptyImage,
    /// A parameter outside its valid range.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    /// An error raised by dispick-core (building the [`dispick_core::ClutterMap`]).
    #[error(transparent)]
    Core(#[from] dispick_core::Error),
}

impl From<ClutterError> for dispick_core::Error {
    fn from(e: ClutterError) -> Self {
        match e {
            ClutterError::ImageTooSmall { width, height, min } => {
                dispick_core::Error::ImageTooSmall { width, height, min }
            }
            ClutterError::EmptyImage => dispick_core::Error::EmptyImage,
            e @ ClutterError::InvalidParameter(_) => dispick_core::Error::component(e),
            ClutterError::Core(e) => e,
        }
    }
}
