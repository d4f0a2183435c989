//! Forward kinematics (standard DH product) and analytic inverse kinematics of UR arms.
//!
//! # Inverse kinematics
//!
//! The UR arms have three parallel axes (joints 2, 3, 4) and an offset wrist, which makes the
//! inverse problem solvable in closed form with up to eight solutions (2 shoulder × 2 wrist ×
//! 2 elbow branches). With the flange pose `T = [x6 y6 z6 | p]` in the base frame:
//!
//! 1. **Shoulder (θ1).** The wrist centre `p5 = p − d6·z6` satisfies `p5 · z1 = d4` with
//!    `z1 = (sin θ1, −cos θ1, 0)`, so with `r = |p5_xy|`, `φ = atan2(p5y, p5x)` and
//!    `ρ = √(r² − d4²)`: `θ1 = φ + atan2(d4, ±ρ)`. `r < d4` is unreachable, `ρ ≈ 0` the shoulder
//!    singularity.
//! 2. **Wrist 2 (θ5).** `z6 · z1 = cos θ5`, so `θ5 = atan2(±√(1 − c5²), c5)`; `sin θ5 ≈ 0` is the
//!    wrist singularity.
//! 3. **Wrist 3 (θ6).** `z1` expressed in frame 6 is `(cos θ6 sin θ5, −sin θ6 sin θ5, cos θ5)`, so
//!    `θ6 = atan2(−(z1·y6)/s5, (z1·x6)/s5)`.
//! 4. **Planar 3R (θ2, θ3, θ4).** Frame 4 follows from frame 6 and θ5, θ6
//!    (`z4 = −y5`, `x4 = c5·x5 − s5·z6`, `p4 = p5 − d5·z4`). In frame 1 its origin is
//!    `(a2 c2 + a3 c23, a2 s2 + a3 s23, d4)` and its x axis `(c234, s234, 0)`: the law of cosines
//!    gives `θ3 = ±acos(..)` (`sin θ3 ≈ 0` is the elbow singularity), then θ2 and `θ4 = θ234 − θ2 − θ3`.
//!
//! Each solution is wrapped into `(−π, π]` and then moved by whole turns into the joint limits;
//! [`IkSolutions::closest_to`] picks, for every joint, the `2πk` representative nearest the
//! current configuration.

use std::f64::consts::{PI, TAU};

use nalgebra::{Isometry3, Matrix3, Matrix4, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, RobotError, Singularity, Unreachable};
use crate::model::{DOF, DhRow, JointLimits, Joints, UrModel};
use dispick_core::ParamError;

/// Distances below which a configuration counts as singular.
///
/// A solution whose singularity measure is below its tolerance is not returned (its angles would
/// be ill-conditioned); if every solution is dropped this way, IK fails with
/// [`RobotError::NearSingular`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SingularityTolerances {
    /// Minimum horizontal offset `ρ` of the wrist centre from the shoulder plane (m).
    pub shoulder_m: f64,
    /// Minimum `|sin θ3|`.
    pub elbow: f64,
    /// Minimum `|sin θ5|`.
    pub wrist: f64,
}

impl Default for SingularityTolerances {
    /// `1e-5` for every measure (10 µm for the shoulder; about 0.0006° for the elbow and wrist).
    /// Beyond these, angles are accurate to better than 1e-10 rad in f64.
    fn default() -> Self {
        Self {
            shoulder_m: 1e-5,
            elbow: 1e-5,
            wrist: 1e-5,
        }
    }
}

impl SingularityTolerances {
    fn validate(&self) -> std::result::Result<(), ParamError> {
        for (name, v) in [
            ("shoulder_m", self.shoulder_m),
            ("elbow", self.elbow),
            ("wrist", self.wrist),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(ParamError::new(
                    name,
                    format!("singularity tolerance must be finite and >= 0, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// Up to eight IK solutions, all within the joint limits (no allocation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSolutions {
    solutions: [Joints; 8],
    len: usize,
    limits: JointLimits,
}

impl IkSolutions {
    /// Number of solutions (1..=8).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always `false` for a value returned by IK (an empty set is an error); kept for clippy.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The solutions, each wrapped into the joint limits (into `(−π, π]` when that range fits).
    pub fn as_slice(&self) -> &[Joints] {
        &self.solutions[..self.len]
    }

    /// Iterates over the solutions.
    pub fn iter(&self) -> std::slice::Iter<'_, Joints> {
        self.as_slice().iter()
    }

    /// The solution nearest `current` (Euclidean joint distance), every joint moved by whole
    /// turns to the representative within the limits closest to `current`.
    pub fn closest_to(&self, current: &Joints) -> Result<Joints> {
        self.best_by(current, |from, to| {
            (0..DOF).map(|j| (to[j] - from[j]).powi(2)).sum::<f64>()
        })
    }

    /// The solution minimising `cost(current, candidate)`, where each candidate is first moved
    /// joint-wise by whole turns to the representative closest to `current` within the limits.
    /// Non-finite costs are skipped; if every cost is non-finite the first solution is returned.
    pub fn best_by<F>(&self, current: &Joints, mut cost: F) -> Result<Joints>
    where
        F: FnMut(&Joints, &Joints) -> f64,
    {
        check_joints(current)?;
        let mut best = self.near(&self.solutions[0], current);
        let mut best_cost = f64::INFINITY;
        for sol in self.as_slice() {
            let cand = self.near(sol, current);
            let c = cost(current, &cand);
            if c.is_finite() && c < best_cost {
                best_cost = c;
                best = cand;
            }
        }
        Ok(best)
    }

    /// The same solutions, each joint moved by whole turns to the representative within the
    /// limits closest to `current`.
    pub fn near_all(&self, current: &Joints) -> Result<IkSolutions> {
        check_joints(current)?;
        let mut out = *self;
        for i in 0..self.len {
            out.solutions[i] = self.near(&self.solutions[i], current);
        }
        Ok(out)
    }

    fn near(&self, sol: &Joints, current: &Joints) -> Joints {
        let mut out = *sol;
        for j in 0..DOF {
            if let Some(r) = self.limits.representative_near(j, sol[j], current[j]) {
                out[j] = r;
            }
        }
        out
    }
}

impl<'a> IntoIterator for &'a IkSolutions {
    type Item = &'a Joints;
    type IntoIter = std::slice::Iter<'a, Joints>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

pub(crate) fn check_joints(q: &Joints) -> Result<()> {
    if q.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(RobotError::InvalidInput(format!(
            "joint vector must be finite: {q:?}"
        )))
    }
}

pub(crate) fn check_pose(t: &Isometry3<f64>, what: &str) -> Result<()> {
    let q = t.rotation.quaternion();
    let finite = t.translation.vector.iter().all(|x| x.is_finite())
        && q.coords.iter().all(|x| x.is_finite());
    if !finite {
        return Err(RobotError::InvalidInput(format!("{what} must be finite")));
    }
    if (q.norm() - 1.0).abs() > 1e-6 {
        return Err(RobotError::InvalidInput(format!(
            "{what} rotation is not a unit quaternion (norm {})",
            q.norm()
        )));
    }
    Ok(())
}

/// Wraps an angle into `(−π, π]`.
pub fn wrap_angle(a: f64) -> f64 {
    let mut w = a % TAU;
    if w > PI {
        w -= TAU;
    } else if w <= -PI {
        w += TAU;
    }
    w
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct DhCached {
    a: f64,
    d: f64,
    theta_offset: f64,
    sa: f64,
    ca: f64,
}

/// Kinematics of one UR arm with a tool (TCP) offset: FK and analytic IK.
///
/// ```
/// use dispick_robot::{UrKinematics, UrModel};
/// let kin = UrKinematics::new(UrModel::ur10()).unwrap();
/// let q = [0.3, -1.2, 1.4, -1.8, -1.57, 0.2];
/// let flange = kin.fk_flange(&q).unwrap();
/// let sols = kin.ik_flange(&flange).unwrap();
/// assert!(sols.len() >= 1 && sols.len() <= 8);
/// let back = sols.closest_to(&q).unwrap();
/// for j in 0..6 { assert!((back[j] - q[j]).abs() < 1e-9); }
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct UrKinematics {
    model: UrModel,
    tcp_in_flange: Isometry3<f64>,
    flange_in_tcp: Isometry3<f64>,
    tolerances: SingularityTolerances,
    rows: [DhCached; DOF],
}

impl UrKinematics {
    /// Validates the model; the TCP is the flange (no tool offset) until [`Self::with_tcp`].
    pub fn new(model: UrModel) -> Result<Self> {
        model.validate()?;
        let rows = model.dh.table().map(|r: DhRow| DhCached {
            a: r.a,
            d: r.d,
            theta_offset: r.theta_offset,
            sa: r.alpha.sin(),
            ca: r.alpha.cos(),
        });
        Ok(Self {
            model,
            tcp_in_flange: Isometry3::identity(),
            flange_in_tcp: Isometry3::identity(),
            tolerances: SingularityTolerances::default(),
            rows,
        })
    }

    /// Sets the TCP pose in the flange frame (gripper length along the flange z axis, for a
    /// straight gripper: `Isometry3::translation(0.0, 0.0, length_m)`).
    pub fn with_tcp(mut self, tcp_in_flange: Isometry3<f64>) -> Result<Self> {
        check_pose(&tcp_in_flange, "TCP offset")?;
        self.tcp_in_flange = tcp_in_flange;
        self.flange_in_tcp = tcp_in_flange.inverse();
        Ok(self)
    }

    /// Sets the singularity tolerances.
    pub fn with_tolerances(mut self, tolerances: SingularityTolerances) -> Result<Self> {
        tolerances.validate()?;
        self.tolerances = tolerances;
        Ok(self)
    }

    /// The arm model.
    pub fn model(&self) -> &UrModel {
        &self.model
    }

    /// The joint limits.
    pub fn limits(&self) -> &JointLimits {
        &self.model.limits
    }

    /// The TCP pose in the flange frame.
    pub fn tcp_in_flange(&self) -> &Isometry3<f64> {
        &self.tcp_in_flange
    }

    /// The singularity tolerances.
    pub fn tolerances(&self) -> &SingularityTolerances {
        &self.tolerances
    }

    /// Flange pose in the base frame as a homogeneous matrix, `A1(θ1) ⋯ A6(θ6)`.
    pub fn fk_matrix(&self, q: &Joints) -> Result<Matrix4<f64>> {
        check_joints(q)?;
        Ok(self.fk_matrix_unchecked(q))
    }

    fn fk_matrix_unchecked(&self, q: &Joints) -> Matrix4<f64> {
        // Accumulate R (3x3) and p (3) through the chain.
        let mut r = Matrix3::<f64>::identity();
        let mut p = Vector3::<f64>::zeros();
        for (row, &theta) in self.rows.iter().zip(q.iter()) {
            let (st, ct) = (theta + row.theta_offset).sin_cos();
            let a = Matrix3::new(
                ct,
                -st * row.ca,
                st * row.sa,
                st,
                ct * row.ca,
                -ct * row.sa,
                0.0,
                row.sa,
                row.ca,
            );
            let t = Vector3::new(row.a * ct, row.a * st, row.d);
            p += r * t;
            r *= a;
        }
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&p);
        m
    }

    /// Flange pose in the base frame.
    pub fn fk_flange(&self, q: &Joints) -> Result<Isometry3<f64>> {
        let m = self.fk_matrix(q)?;
        Ok(matrix_to_isometry(&m))
    }

    /// TCP pose in the base frame.
    pub fn fk_tcp(&self, q: &Joints) -> Result<Isometry3<f64>> {
        Ok(self.fk_flange(q)? * self.tcp_in_flange)
    }

    /// All analytic solutions (up to 8) for a TCP pose in the base frame.
    pub fn ik_tcp(&self, tcp_in_base: &Isometry3<f64>) -> Result<IkSolutions> {
        check_pose(tcp_in_base, "TCP pose")?;
        self.ik_flange(&(tcp_in_base * self.flange_in_tcp))
    }

    /// All analytic solutions (up to 8) for a flange pose in the base frame.
    ///
    /// Errors: [`RobotError::Unreachable`] when no configuration exists,
    /// [`RobotError::NearSingular`] when every configuration is within the tolerances of a
    /// singularity, [`RobotError::OutsideJointLimits`] when no regular solution fits the limits.
    pub fn ik_flange(&self, flange_in_base: &Isometry3<f64>) -> Result<IkSolutions> {
        check_pose(flange_in_base, "flange pose")?;
        let rot = flange_in_base.rotation.to_rotation_matrix();
        let m = rot.matrix();
        let x6 = m.column(0).into_owned();
        let y6 = m.column(1).into_owned();
        let z6 = m.column(2).into_owned();
        let p = flange_in_base.translation.vector;
        self.ik_raw(&x6, &y6, &z6, &p)
    }

    fn ik_raw(
        &self,
        x6: &Vector3<f64>,
        y6: &Vector3<f64>,
        z6: &Vector3<f64>,
        p: &Vector3<f64>,
    ) -> Result<IkSolutions> {
        let dh = &self.model.dh;
        let tol = &self.tolerances;
        let limits = self.model.limits;
        let mut out = IkSolutions {
            solutions: [[0.0; DOF]; 8],
            len: 0,
            limits,
        };

        // 1. Shoulder.
        let p5 = p - dh.d6 * z6;
        let r2 = p5.x * p5.x + p5.y * p5.y;
        let rho2 = r2 - dh.d4 * dh.d4;
        // An imaginary ρ larger than the tolerance is unreachable; a tiny one is rounding at
        // the shoulder singularity.
        let tol_sq = (tol.shoulder_m * tol.shoulder_m).max(1e-24);
        if rho2 < -tol_sq {
            return Err(RobotError::Unreachable(Unreachable::InsideShoulderCylinder));
        }
        let rho = rho2.max(0.0).sqrt();
        if rho < tol.shoulder_m {
            return Err(RobotError::NearSingular(Singularity::Shoulder));
        }
        let inv_r2 = 1.0 / (rho2 + dh.d4 * dh.d4);

        let mut geometric = 0usize;
        let mut regular = 0usize;
        let mut singular: Option<Singularity> = None;
        let a2a3 = dh.a2 * dh.a3;
        let a_sq = dh.a2 * dh.a2 + dh.a3 * dh.a3;

        for s1sign in [1.0, -1.0] {
            // θ1 = φ + α with cos α = ±ρ/r, sin α = d4/r (angle addition, no trig).
            let sr = s1sign * rho;
            let c1 = (p5.x * sr - p5.y * dh.d4) * inv_r2;
            let s1 = (p5.y * sr + p5.x * dh.d4) * inv_r2;
            let t1 = s1.atan2(c1);
            // 2. Wrist 2.
            let c5 = (z6.x * s1 - z6.y * c1).clamp(-1.0, 1.0);
            let s5abs = (1.0 - c5 * c5).max(0.0).sqrt();
            if s5abs < tol.wrist {
                // Both wrist branches are singular; each would give two elbow branches.
                geometric += 4;
                singular.get_or_insert(Singularity::Wrist);
                continue;
            }
            // 3. Wrist 3 from z1 . x6 = c6 s5 and z1 . y6 = −s6 s5.
            let zx = x6.x * s1 - x6.y * c1;
            let zy = y6.x * s1 - y6.y * c1;
            let h = (zx * zx + zy * zy).sqrt();
            let t5p = s5abs.atan2(c5);
            let t6p = (-zy).atan2(zx);
            let (c6p, s6p) = (zx / h, -zy / h);
            for s5sign in [1.0, -1.0] {
                // The negative wrist branch: θ5 → −θ5, θ6 → θ6 + π.
                let s5 = s5sign * s5abs;
                let t5 = s5sign * t5p;
                let (t6, c6, s6) = if s5sign > 0.0 {
                    (t6p, c6p, s6p)
                } else {
                    (wrap_near(t6p + PI), -c6p, -s6p)
                };
                // 4. Frame 4 from frame 6.
                let x5 = c6 * x6 - s6 * y6;
                let y5 = s6 * x6 + c6 * y6;
                let z4 = -y5;
                let x4 = c5 * x5 - s5 * z6;
                let p4 = p5 - dh.d5 * z4;
                let px = p4.x * c1 + p4.y * s1;
                let py = p4.z - dh.d1;
                let c234 = x4.x * c1 + x4.y * s1;
                let s234 = x4.z;
                let t234 = s234.atan2(c234);
                let c3 = (px * px + py * py - a_sq) / (2.0 * a2a3);
                if c3.abs() > 1.0 + 1e-12 {
                    continue;
                }
                let c3 = c3.clamp(-1.0, 1.0);
                let s3abs = (1.0 - c3 * c3).max(0.0).sqrt();
                geometric += 2;
                if s3abs < tol.elbow {
                    singular.get_or_insert(Singularity::Elbow);
                    continue;
                }
                regular += 2;
                let gamma = py.atan2(px);
                let t3p = s3abs.atan2(c3);
                let beta = (dh.a3 * s3abs).atan2(dh.a2 + dh.a3 * c3);
                for s3sign in [1.0, -1.0] {
                    // The other elbow branch: θ3 → −θ3 and the triangle angle flips.
                    let t3 = s3sign * t3p;
                    let t2 = wrap_near(gamma - s3sign * beta);
                    let t4 = wrap_near(t234 - t2 - t3);
                    let raw = [t1, t2, t3, t4, t5, t6];
                    if let Some(q) = fit_limits(&raw, &limits) {
                        out.solutions[out.len] = q;
                        out.len += 1;
                    }
                }
            }
        }
        if out.len > 0 {
            return Ok(out);
        }
        if geometric == 0 {
            return Err(RobotError::Unreachable(Unreachable::OutOfReach));
        }
        match singular {
            Some(s) if regular == 0 => Err(RobotError::NearSingular(s)),
            _ => Err(RobotError::OutsideJointLimits),
        }
    }
}

fn fit_limits(raw: &Joints, limits: &JointLimits) -> Option<Joints> {
    let mut q = *raw;
    for j in 0..DOF {
        let a = raw[j];
        if !(a >= limits.min_rad[j] && a <= limits.max_rad[j]) {
            q[j] = limits.representative_near(j, a, a)?;
        }
    }
    Some(q)
}

/// Wraps a finite angle within a few turns of zero into `(−π, π]` without `fmod`.
#[inline]
fn wrap_near(mut a: f64) -> f64 {
    while a > PI {
        a -= TAU;
    }
    while a <= -PI {
        a += TAU;
    }
    a
}

/// Converts a homogeneous matrix with an orthonormal rotation block to an isometry.
pub fn matrix_to_isometry(m: &Matrix4<f64>) -> Isometry3<f64> {
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Isometry3::from_parts(Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]), rot)
}
