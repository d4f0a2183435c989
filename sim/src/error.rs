//! The error type of dispick-sim.

use dispick_core::ParamError;
use std::path::PathBuf;

/// Everything that can go wrong in the simulator.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A parameter is out of range, NaN or inconsistent; names the field (`pile.count_max`,
    /// `gripper.max_opening_m`, ...).
    #[error(transparent)]
    InvalidParameter(#[from] ParamError),
    /// An object specification cannot be built (degenerate shape, bad mass, ...): the object and
    /// its field ([`crate::ObjectSpec::validate`]: `mass_kg`, `parts[0].radius`, ...).
    #[error("invalid object `{name}`: `{}` {}", .reason.name, .reason.reason)]
    InvalidObject {
        /// Name of the object.
        name: String,
        /// What is wrong with it.
        reason: ParamError,
    },
    /// A body's state became NaN or infinite (the physics diverged).
    #[error("non-finite state of {what} at t = {time_s:.4} s")]
    NonFinite {
        /// Which body.
        what: String,
        /// Simulated time of the detection.
        time_s: f64,
    },
    /// A body moved faster than the explosion threshold.
    #[error(
        "explosion: {what} moves at {speed_m_s:.2} m/s (limit {limit_m_s:.2} m/s) at t = {time_s:.4} s"
    )]
    Explosion {
        /// Which body.
        what: String,
        /// Its speed.
        speed_m_s: f64,
        /// The configured limit.
        limit_m_s: f64,
        /// Simulated time of the detection.
        time_s: f64,
    },
    /// The object id is not (or no longer) in the scene.
    #[error("unknown object id {0}")]
    UnknownObject(u32),
    /// An action was asked that cannot be performed (e.g. a grasp point outside the table).
    #[error("invalid action: {0}")]
    InvalidAction(String),
    /// An object description (URDF, OBJ, `objects.toml`) is unreadable or wrong; the message
    /// names the element.
    #[error("{}: {message}", path.display())]
    ObjectFile {
        /// The file (or folder).
        path: PathBuf,
        /// What is wrong, and where in the file.
        message: String,
    },
    /// Reading a mesh file failed.
    #[error("cannot load mesh {path}: {message}")]
    Mesh {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// An error of dispick-core (frame construction).
    #[error(transparent)]
    Core(#[from] dispick_core::Error),
    /// An error of the robot time model (dispick-robot's kinematics or motion model: an
    /// unreachable pose, a singularity, a non-finite input, ...).
    #[error("robot time model: {0}")]
    Robot(#[from] dispick_robot::RobotError),
}

/// Result alias of dispick-sim.
pub type Result<T> = std::result::Result<T, SimError>;

impl SimError {
    /// The object `name` is invalid because of `reason`.
    pub fn invalid_object(name: &str, reason: ParamError) -> Self {
        SimError::InvalidObject {
            name: name.to_string(),
            reason,
        }
    }
}

impl From<SimError> for dispick_core::Error {
    /// The parameter error stays typed ([`dispick_core::Error::InvalidParameter`]), a core error
    /// is returned as it is, the others are boxed as a component error.
    fn from(e: SimError) -> Self {
        match e {
            SimError::InvalidParameter(p) => dispick_core::Error::InvalidParameter(p),
            SimError::Core(c) => c,
            other => dispick_core::Error::Component(Box::new(other)),
        }
    }
}

pub(crate) fn check_positive(name: &str, v: f64) -> std::result::Result<(), ParamError> {
    ParamError::check_positive(name, v)
}

pub(crate) fn check_non_negative(name: &str, v: f64) -> std::result::Result<(), ParamError> {
    ParamError::check_non_negative(name, v)
}
