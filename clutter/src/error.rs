//! The error type of dispick-clutter.

use dispick_core::ParamError;

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, ClutterError>;

/// What can go wrong when computing a clutter map.
///
/// An image that is empty or too small for the parameters is the core's
/// [`dispick_core::Error::EmptyImage`] or [`dispick_core::Error::ImageTooSmall`] (49 px a side
/// with the default parameters), inside [`ClutterError::Core`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ClutterError {
    /// A parameter outside its valid range ([`crate::FcParams::validate`]); names the field.
    #[error(transparent)]
    InvalidParameter(#[from] ParamError),
    /// An error of dispick-core: an empty or too small image, an RGB buffer whose length does
    /// not match its size, or building the [`dispick_core::ClutterMap`].
    #[error(transparent)]
    Core(#[from] dispick_core::Error),
}

impl From<ClutterError> for dispick_core::Error {
    /// Lossless: the parameter error stays typed ([`dispick_core::Error::InvalidParameter`]),
    /// a core error is returned as it is.
    fn from(e: ClutterError) -> Self {
        match e {
            ClutterError::InvalidParameter(p) => dispick_core::Error::InvalidParameter(p),
            ClutterError::Core(e) => e,
        }
    }
}
