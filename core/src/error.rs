//! The error type shared by every dispick component.

use std::path::PathBuf;

/// A parameter outside its valid range: which one, and why.
///
/// The one parameter error of the workspace. Every `validate()` of a parameter struct returns
/// `Result<(), ParamError>`, and every crate's error enum holds it in an
/// `InvalidParameter(#[from] ParamError)` variant, so `?` converts it and a caller can match the
/// field by name, whichever crate raised it:
///
/// ```
/// use dispick_core::{Error, ParamError, TopDownParams};
///
/// let p = TopDownParams { max_side: 10, ..Default::default() };
/// let e: Error = p.validate().unwrap_err().into();
/// assert!(matches!(&e, Error::InvalidParameter(p) if p.name == "max_side"));
/// assert_eq!(
///     ParamError::new("max_side", "must be at least 49, got 10").within("topdown").to_string(),
///     "invalid parameter `topdown.max_side`: must be at least 49, got 10"
/// );
/// ```
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("invalid parameter `{name}`: {reason}")]
#[non_exhaustive]
pub struct ParamError {
    /// The parameter: a field of the struct that was validated, dotted for a nested one
    /// (`screen.max_palm_hit`), or the name of a function argument (`sx`).
    pub name: String,
    /// What is wrong with its value, for example `must be finite and positive, got -1`.
    pub reason: String,
}

impl ParamError {
    /// Parameter `name` is invalid because of `reason`.
    pub fn new(name: impl Into<String>, reason: impl Into<String>) -> Self {
        ParamError {
            name: name.into(),
            reason: reason.into(),
        }
    }

    /// The same error with the name seen from the enclosing struct: `prefix.name` (`lct_m`
    /// checked inside the `gdi` table becomes `gdi.lct_m`).
    pub fn within(mut self, prefix: &str) -> Self {
        self.name = format!("{prefix}.{}", self.name);
        self
    }

    /// `Ok` when `value` is finite and > 0, else an error naming `name`.
    pub fn check_positive(name: &str, value: f64) -> std::result::Result<(), ParamError> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(ParamError::new(
                name,
                format!("must be finite and positive, got {value}"),
            ))
        }
    }

    /// `Ok` when `value` is finite and ≥ 0, else an error naming `name`.
    pub fn check_non_negative(name: &str, value: f64) -> std::result::Result<(), ParamError> {
        if value.is_finite() && value >= 0.0 {
            Ok(())
        } else {
            Err(ParamError::new(
                name,
                format!("must be finite and non-negative, got {value}"),
            ))
        }
    }
}

/// Result alias used throughout dispick.
pub type Result<T> = std::result::Result<T, Error>;

/// Everything that can go wrong in dispick-core, and the envelope component crates convert their
/// own errors into (through [`Error::Component`]).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Camera intrinsics that are not finite, have non-positive focal lengths, a principal point
    /// outside the image or an empty image size; the parameter error names the field (`fx`,
    /// `cx`, `width`, ...).
    #[error("invalid camera intrinsics: `{}` {}", .0.name, .0.reason)]
    InvalidIntrinsics(ParamError),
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
    /// A parameter (a field of a parameter struct or an argument) outside its valid range. Every
    /// component crate's parameter error converts into this variant unchanged.
    #[error(transparent)]
    InvalidParameter(#[from] ParamError),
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
