//! The crate's error type.

use serde::{Deserialize, Serialize};

/// Which kinematic singularity a configuration is close to.
///
/// For the UR arms the Jacobian determinant factors as
/// `a2 · a3 · sin θ3 · sin θ5 · ρ`, where `ρ` is the horizontal distance of the wrist centre
/// (origin of DH frame 5) from the plane through the base axis and parallel to the arm plane; each
/// factor is one kind of singularity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Singularity {
    /// `ρ ≈ 0`: the wrist centre lies on the shoulder's offset cylinder (`r = d4`), joints 1 and 6
    /// can trade motion; the two shoulder (θ1) branches merge.
    Shoulder,
    /// `sin θ3 ≈ 0`: the arm is fully stretched or folded; the two elbow branches merge.
    Elbow,
    /// `sin θ5 ≈ 0`: the axes of joints 4 and 6 are parallel; only θ4 + θ6 is determined.
    Wrist,
}

impl std::fmt::Display for Singularity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Singularity::Shoulder => "shoulder",
            Singularity::Elbow => "elbow",
            Singularity::Wrist => "wrist",
        })
    }
}

/// Why a pose has no inverse-kinematics solution at all.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Unreachable {
    /// The wrist centre is closer to the base axis than the shoulder offset `d4`.
    InsideShoulderCylinder,
    /// The wrist is farther from (or closer to) the shoulder than the upper arm and forearm can
    /// span (`|cos θ3| > 1` for every branch).
    OutOfReach,
}

impl std::fmt::Display for Unreachable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Unreachable::InsideShoulderCylinder => {
                "wrist centre inside the shoulder offset cylinder (r < d4)"
            }
            Unreachable::OutOfReach => "wrist centre out of the arm's reach",
        })
    }
}

/// Errors of `dispick-robot`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RobotError {
    /// A parameter is out of its domain (negative speed, NaN length, inverted limits, ...); names
    /// the field.
    #[error(transparent)]
    InvalidParameter(#[from] dispick_core::ParamError),
    /// A pose or joint vector contains NaN/infinite values or is otherwise malformed.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// The pose cannot be reached by any arm configuration.
    #[error("pose unreachable: {0}")]
    Unreachable(Unreachable),
    /// Every analytic solution is within the singularity tolerance of a singular configuration.
    #[error("pose is near a {0} singularity")]
    NearSingular(Singularity),
    /// Solutions exist but none lies within the joint limits.
    #[error("no inverse-kinematics solution within the joint limits")]
    OutsideJointLimits,
    /// A straight-line Cartesian segment could not be followed continuously through IK.
    #[error("linear segment fails at sample {sample} of {samples}: {reason}")]
    CartesianPath {
        /// Index of the failing sample along the segment (0 = start).
        sample: usize,
        /// Number of samples of the segment.
        samples: usize,
        /// What went wrong (IK error, or a branch jump larger than the allowed joint step).
        reason: String,
    },
    /// An error of dispick-core (invalid intrinsics, depth, ...).
    #[error(transparent)]
    Core(#[from] dispick_core::Error),
}

impl From<RobotError> for dispick_core::Error {
    /// The parameter error stays typed ([`dispick_core::Error::InvalidParameter`]), a core error
    /// is returned as it is, the others are boxed as a component error.
    fn from(e: RobotError) -> Self {
        match e {
            RobotError::InvalidParameter(p) => dispick_core::Error::InvalidParameter(p),
            RobotError::Core(c) => c,
            other => dispick_core::Error::component(other),
        }
    }
}

/// `Result` with [`RobotError`].
pub type Result<T> = std::result::Result<T, RobotError>;
