//! The error type shared by every dispick component.

use std::path::PathBuf;

/// Result alias used throughout dispick.
pub type Result<T> = std::result::Result<T, Error>;

/// Everything that can go wrong in dispick-core, and the envelope component crates convert their
/// own errors into (through [`Error::Component`]).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Camera intrinsics that are not finite, have non-positive focal lengths, a principal point
    /// outside the image or an empty image size.
    #[error("invalid camera intrinsics: {0}")]
    InvalidIntrinsics(String),
    /// Two inputs whose sizes must agree do not.
    #[error("size mismatch: {0}")]
    SizeMismatch(String),
    /// Depth values that are neither valid metres nor a recognised "missing" marker.
    #[error("invalid depth: {0}")]
    InvalidDepth(String),
    /// An image smaller than an algorithm can work on.
    #[error("image too small: {width}x{height}, each side must be at least {min} px")]
    ImageTooSmall {
        /// Width of the offending image, pixels.
        width: u32,
        /// Height of the offending image, pixels.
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
    /// A scene that has nothing to work on (no workspace pixels, no valid support, ...).
    #[error("empty scene: {0}")]
    EmptyScene(String),
    /// Depth is missing where it is required (for example every pixel of the frame).
    #[error("missing depth: {0}")]
    MissingDepth(String),
    /// A frame that no real camera would give, or that shows no plausible support: planning on
    /// it would answer confidently from garbage (see [`crate::assess_frame`]).
    #[error("implausible frame: {0}")]
    Implausible(String),
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// A file was read but its content is not what was expected.
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// An error raised by a component crate (clutter model, grasp planner, ...).
    #[error(transparent)]
    Component(Box<dyn std::error::Error + Send + Sync>),
}

impl Error {
    /// Wraps any component error.
    pub fn component<E: std::error::Error + Send + Sync + 'static>(e: E) -> Self {
        Error::Component(Box::new(e))
    }

    pub(crate) fn format(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Error::Format {
            path: path.into(),
            message: message.into(),
        }
    }

    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}
