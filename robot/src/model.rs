//! UR kinematic parameters (standard DH), joint limits and datasheet joint speeds, as data.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use serde::{Deserialize, Serialize};

use crate::error::Result;
use dispick_core::ParamError;

/// Number of joints of a UR arm.
pub const DOF: usize = 6;

/// A joint-space vector in radians (joint 1 = base ... joint 6 = wrist 3).
pub type Joints = [f64; DOF];

/// The six link parameters that, with the fixed twists `α = (π/2, 0, 0, π/2, −π/2, 0)`, make up the
/// standard Denavit–Hartenberg table of every Universal Robots arm (metres).
///
/// | joint | θ    | a    | d    | α     |
/// |-------|------|------|------|-------|
/// | 1     | θ1   | 0    | `d1` | π/2   |
/// | 2     | θ2   | `a2` | 0    | 0     |
/// | 3     | θ3   | `a3` | 0    | 0     |
/// | 4     | θ4   | 0    | `d4` | π/2   |
/// | 5     | θ5   | 0    | `d5` | −π/2  |
/// | 6     | θ6   | 0    | `d6` | 0     |
///
/// `a2` and `a3` are negative in UR's published tables (the arm points along −x at θ = 0).
/// Values are Universal Robots' published "DH parameters for calculations of kinematics and
/// dynamics"; the real arms carry per-robot calibration corrections that are not modelled.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct UrDh {
    /// Base height: shoulder axis above the base mounting plane (m).
    pub d1: f64,
    /// Upper-arm length, signed as in UR's table (m).
    pub a2: f64,
    /// Forearm length, signed as in UR's table (m).
    pub a3: f64,
    /// Shoulder offset between the arm plane and the base axis (m).
    pub d4: f64,
    /// Wrist 1 to wrist 2 offset (m).
    pub d5: f64,
    /// Wrist 2 to tool flange offset (m).
    pub d6: f64,
}

/// One row of a standard DH table: `T = Rz(θ + theta_offset) · Tz(d) · Tx(a) · Rx(alpha)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DhRow {
    /// Link length `a` (m).
    pub a: f64,
    /// Link twist `α` (rad).
    pub alpha: f64,
    /// Link offset `d` (m).
    pub d: f64,
    /// Constant added to the joint angle (rad); 0 for every UR joint.
    pub theta_offset: f64,
}

impl UrDh {
    /// The full standard DH table of these parameters.
    pub fn table(&self) -> [DhRow; DOF] {
        let row = |a, alpha, d| DhRow {
            a,
            alpha,
            d,
            theta_offset: 0.0,
        };
        [
            row(0.0, FRAC_PI_2, self.d1),
            row(self.a2, 0.0, 0.0),
            row(self.a3, 0.0, 0.0),
            row(0.0, FRAC_PI_2, self.d4),
            row(0.0, -FRAC_PI_2, self.d5),
            row(0.0, 0.0, self.d6),
        ]
    }

    /// Checks that every parameter is finite, `a2`, `a3` non-zero and `d6` positive.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        let all = [self.d1, self.a2, self.a3, self.d4, self.d5, self.d6];
        let names = ["d1", "a2", "a3", "d4", "d5", "d6"];
        if let Some((n, x)) = names.iter().zip(all).find(|(_, x)| !x.is_finite()) {
            return Err(ParamError::new(*n, format!("must be finite, got {x}")));
        }
        for (n, x) in [("a2", self.a2), ("a3", self.a3)] {
            if x == 0.0 {
                return Err(ParamError::new(n, "the link length must be non-zero"));
            }
        }
        ParamError::check_positive("d6", self.d6)?;
        Ok(())
    }

    /// Largest distance from the shoulder axis to the wrist centre, `|a2| + |a3|` (m).
    pub fn arm_span(&self) -> f64 {
        self.a2.abs() + self.a3.abs()
    }
}

/// Per-joint position limits (rad). Infinite bounds mean a continuous joint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointLimits {
    /// Lower bound of every joint (rad).
    pub min_rad: Joints,
    /// Upper bound of every joint (rad).
    pub max_rad: Joints,
}

impl JointLimits {
    /// ±2π on every joint: the range of every UR joint in PolyScope's default configuration.
    pub fn symmetric_two_pi() -> Self {
        Self {
            min_rad: [-TAU; DOF],
            max_rad: [TAU; DOF],
        }
    }

    /// The same bound `±limit_rad` on every joint.
    pub fn symmetric(limit_rad: f64) -> Self {
        Self {
            min_rad: [-limit_rad; DOF],
            max_rad: [limit_rad; DOF],
        }
    }

    /// Checks that no bound is NaN and that `min < max` on every joint.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        for j in 0..DOF {
            let (lo, hi) = (self.min_rad[j], self.max_rad[j]);
            if lo.is_nan() || hi.is_nan() || lo >= hi {
                return Err(ParamError::new(
                    format!("min_rad[{j}]"),
                    format!(
                        "joint {} limits must satisfy min < max, got [{lo}, {hi}]",
                        j + 1
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `true` when every joint of `q` is within its limits (inclusive).
    pub fn contains(&self, q: &Joints) -> bool {
        (0..DOF).all(|j| q[j] >= self.min_rad[j] && q[j] <= self.max_rad[j])
    }

    /// The angle `angle + 2πk` within the limits of joint `joint` that is closest to `reference`,
    /// or `None` when no such representative fits.
    pub fn representative_near(&self, joint: usize, angle: f64, reference: f64) -> Option<f64> {
        let (lo, hi) = (self.min_rad[joint], self.max_rad[joint]);
        if (reference - angle).abs() <= PI && angle >= lo && angle <= hi {
            return Some(angle);
        }
        let k = ((reference - angle) / TAU).round();
        let mut best = angle + TAU * k;
        // Closest to `reference` is `best`; walk into the limits if it is outside.
        if best > hi {
            let steps = ((best - hi) / TAU).ceil();
            best -= TAU * steps;
        } else if best < lo {
            let steps = ((lo - best) / TAU).ceil();
            best += TAU * steps;
        }
        (best >= lo && best <= hi).then_some(best)
    }
}

/// A named UR arm model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum UrVariant {
    /// UR3 (CB3).
    Ur3,
    /// UR5 (CB3).
    Ur5,
    /// UR10 (CB3), the arm of the paper.
    Ur10,
    /// UR3e.
    Ur3e,
    /// UR5e.
    Ur5e,
    /// UR10e.
    Ur10e,
    /// UR16e.
    Ur16e,
}

impl UrVariant {
    /// Every variant, in declaration order.
    pub const ALL: [UrVariant; 7] = [
        UrVariant::Ur3,
        UrVariant::Ur5,
        UrVariant::Ur10,
        UrVariant::Ur3e,
        UrVariant::Ur5e,
        UrVariant::Ur10e,
        UrVariant::Ur16e,
    ];
}

/// Kinematic model of a UR arm: DH parameters, joint limits and datasheet joint speeds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UrModel {
    /// Which arm this is (`None` for a user-defined parameter set).
    pub variant: Option<UrVariant>,
    /// DH link parameters.
    pub dh: UrDh,
    /// Joint position limits.
    pub limits: JointLimits,
    /// Maximum joint speeds from the datasheet (rad/s).
    pub max_speed_rad_s: Joints,
}

const DEG: f64 = PI / 180.0;

impl UrModel {
    /// Builds and validates a custom model.
    pub fn new(dh: UrDh, limits: JointLimits, max_speed_rad_s: Joints) -> Result<Self> {
        let m = Self {
            variant: None,
            dh,
            limits,
            max_speed_rad_s,
        };
        m.validate()?;
        Ok(m)
    }

    /// Checks DH parameters, limits and speeds.
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        self.dh.validate().map_err(|e| e.within("dh"))?;
        self.limits.validate().map_err(|e| e.within("limits"))?;
        if self
            .max_speed_rad_s
            .iter()
            .any(|v| !v.is_finite() || *v <= 0.0)
        {
            return Err(ParamError::new(
                "max_speed_rad_s",
                "maximum joint speeds must be finite and positive",
            ));
        }
        Ok(())
    }

    /// The model of a named variant.
    ///
    /// Joint ranges are ±360° (the wrist 3 of UR3 and UR3e is continuous); speeds are the
    /// datasheet maxima: UR3/UR3e 180°/s (base, shoulder, elbow) and 360°/s (wrists); UR5/UR5e
    /// 180°/s everywhere; UR10/UR10e/UR16e 120°/s (base, shoulder) and 180°/s (elbow, wrists).
    pub fn of(variant: UrVariant) -> Self {
        let dh = |d1, a2, a3, d4, d5, d6| UrDh {
            d1,
            a2,
            a3,
            d4,
            d5,
            d6,
        };
        let (dh, speeds_deg, continuous_wrist3) = match variant {
            UrVariant::Ur3 => (
                dh(0.1519, -0.24365, -0.21325, 0.11235, 0.08535, 0.0819),
                [180.0, 180.0, 180.0, 360.0, 360.0, 360.0],
                true,
            ),
            UrVariant::Ur5 => (
                dh(0.089159, -0.425, -0.39225, 0.10915, 0.09465, 0.0823),
                [180.0; DOF],
                false,
            ),
            UrVariant::Ur10 => (
                dh(0.1273, -0.612, -0.5723, 0.163941, 0.1157, 0.0922),
                [120.0, 120.0, 180.0, 180.0, 180.0, 180.0],
                false,
            ),
            UrVariant::Ur3e => (
                dh(0.15185, -0.24355, -0.2132, 0.13105, 0.08535, 0.0921),
                [180.0, 180.0, 180.0, 360.0, 360.0, 360.0],
                true,
            ),
            UrVariant::Ur5e => (
                dh(0.1625, -0.425, -0.3922, 0.1333, 0.0997, 0.0996),
                [180.0; DOF],
                false,
            ),
            UrVariant::Ur10e => (
                dh(0.1807, -0.6127, -0.57155, 0.17415, 0.11985, 0.11655),
                [120.0, 120.0, 180.0, 180.0, 180.0, 180.0],
                false,
            ),
            UrVariant::Ur16e => (
                dh(0.1807, -0.4784, -0.36, 0.17415, 0.11985, 0.11655),
                [120.0, 120.0, 180.0, 180.0, 180.0, 180.0],
                false,
            ),
        };
        let mut limits = JointLimits::symmetric_two_pi();
        if continuous_wrist3 {
            limits.min_rad[5] = f64::NEG_INFINITY;
            limits.max_rad[5] = f64::INFINITY;
        }
        Self {
            variant: Some(variant),
            dh,
            limits,
            max_speed_rad_s: speeds_deg.map(|s| s * DEG),
        }
    }

    /// UR3 (CB3).
    pub fn ur3() -> Self {
        Self::of(UrVariant::Ur3)
    }
    /// UR5 (CB3).
    pub fn ur5() -> Self {
        Self::of(UrVariant::Ur5)
    }
    /// UR10 (CB3), the arm of the paper.
    pub fn ur10() -> Self {
        Self::of(UrVariant::Ur10)
    }
    /// UR3e.
    pub fn ur3e() -> Self {
        Self::of(UrVariant::Ur3e)
    }
    /// UR5e.
    pub fn ur5e() -> Self {
        Self::of(UrVariant::Ur5e)
    }
    /// UR10e.
    pub fn ur10e() -> Self {
        Self::of(UrVariant::Ur10e)
    }
    /// UR16e.
    pub fn ur16e() -> Self {
        Self::of(UrVariant::Ur16e)
    }

    /// Replaces the joint limits (validated).
    pub fn with_limits(mut self, limits: JointLimits) -> Result<Self> {
        limits.validate()?;
        self.limits = limits;
        Ok(self)
    }
}

impl Default for UrModel {
    /// The UR10 of the paper.
    fn default() -> Self {
        Self::ur10()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_variant_validates() {
        for v in UrVariant::ALL {
            UrModel::of(v).validate().unwrap();
        }
    }

    #[test]
    fn ur10_speeds_match_datasheet() {
        let m = UrModel::ur10();
        assert!((m.max_speed_rad_s[0] - 120.0_f64.to_radians()).abs() < 1e-15);
        assert!((m.max_speed_rad_s[1] - 120.0_f64.to_radians()).abs() < 1e-15);
        for j in 2..DOF {
            assert!((m.max_speed_rad_s[j] - PI).abs() < 1e-15);
        }
    }

    #[test]
    fn bad_parameters_are_rejected() {
        let mut dh = UrModel::ur10().dh;
        dh.a2 = f64::NAN;
        assert!(UrModel::new(dh, JointLimits::symmetric_two_pi(), [1.0; DOF]).is_err());
        let dh = UrModel::ur10().dh;
        let mut lim = JointLimits::symmetric_two_pi();
        lim.min_rad[2] = 4.0;
        lim.max_rad[2] = 3.0;
        assert!(UrModel::new(dh, lim, [1.0; DOF]).is_err());
        assert!(UrModel::new(dh, JointLimits::symmetric_two_pi(), [0.0; DOF]).is_err());
    }

    #[test]
    fn representative_walks_into_limits() {
        let lim = JointLimits::symmetric(PI / 2.0);
        // 3π/4 has no representative in ±π/2.
        assert_eq!(lim.representative_near(0, 0.75 * PI, 0.0), None);
        let lim = JointLimits::symmetric_two_pi();
        let r = lim.representative_near(0, -0.1, 6.0).unwrap();
        assert!((r - (-0.1 + TAU)).abs() < 1e-12);
        let r = lim.representative_near(0, -0.1, 100.0).unwrap();
        assert!((r - (-0.1 + TAU)).abs() < 1e-12);
        let r = lim.representative_near(0, 0.1, -100.0).unwrap();
        assert!((r - (0.1 - TAU)).abs() < 1e-12);
        // 0.1 + 2π is beyond 2π: the nearest legal representative of 0.1 to 6.0 is 0.1 itself.
        let r = lim.representative_near(0, 0.1, 6.0).unwrap();
        assert!((r - 0.1).abs() < 1e-12);
        let cont = JointLimits {
            min_rad: [f64::NEG_INFINITY; DOF],
            max_rad: [f64::INFINITY; DOF],
        };
        let r = cont.representative_near(5, 0.1, 100.0).unwrap();
        assert!((r - 100.0).abs() <= PI);
    }
}
