//! FK against hand-computed poses, IK round trips, unreachable and singular poses, and a
//! product-of-exponentials cross-check of FK.

use std::f64::consts::{FRAC_PI_2, PI};

use dispick_robot::{
    JointLimits, Joints, RobotError, Singularity, SingularityTolerances, Unreachable, UrKinematics,
    UrModel, UrVariant,
};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;

fn kin(v: UrVariant) -> UrKinematics {
    UrKinematics::new(UrModel::of(v)).unwrap()
}

fn assert_pose(t: &Isometry3<f64>, x: [f64; 3], y: [f64; 3], z: [f64; 3], p: [f64; 3]) {
    let r = t.rotation.to_rotation_matrix();
    let m = r.matrix();
    for i in 0..3 {
        assert!((m[(i, 0)] - x[i]).abs() < 1e-12, "x axis {m} vs {x:?}");
        assert!((m[(i, 1)] - y[i]).abs() < 1e-12, "y axis {m} vs {y:?}");
        assert!((m[(i, 2)] - z[i]).abs() < 1e-12, "z axis {m} vs {z:?}");
        assert!(
            (t.translation.vector[i] - p[i]).abs() < 1e-12,
            "position {} vs {p:?}",
            t.translation.vector
        );
    }
}

// Poses worked out by hand from the DH table (see the derivations in the comments).
#[test]
fn fk_at_hand_computed_configurations() {
    for v in UrVariant::ALL {
        let k = kin(v);
        let d = k.model().dh;
        let (d1, a2, a3, d4, d5, d6) = (d.d1, d.a2, d.a3, d.d4, d.d5, d.d6);

        // q = 0: frames 1..3 keep x along base x; frame 4 is offset d4 along z3 = -y_base;
        // frame 5 d5 along z4 = -z_base; the flange d6 along z5 = -y_base.
        let t = k.fk_flange(&[0.0; 6]).unwrap();
        assert_pose(
            &t,
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, -1.0, 0.0],
            [a2 + a3, -d4 - d6, d1 - d5],
        );

        // Arm straight up: θ2 = −π/2 turns x2 to −z so the (negative) links point up; θ4 = −π/2
        // turns z4 to +z.
        let t = k
            .fk_flange(&[0.0, -FRAC_PI_2, 0.0, -FRAC_PI_2, 0.0, 0.0])
            .unwrap();
        assert_pose(
            &t,
            [-1.0, 0.0, 0.0],
            [0.0, 0.0, -1.0],
            [0.0, -1.0, 0.0],
            [0.0, -d4 - d6, d1 - a2 - a3 + d5],
        );

        // Base turned by π/2: the zero pose rotated about z.
        let t = k.fk_flange(&[FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
        assert_pose(
            &t,
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            [d4 + d6, a2 + a3, d1 - d5],
        );

        // Wrist 2 at π/2: z5 = −x4 = −x_base, so the flange moves d6 along −x.
        let t = k.fk_flange(&[0.0, 0.0, 0.0, 0.0, FRAC_PI_2, 0.0]).unwrap();
        assert_pose(
            &t,
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [-1.0, 0.0, 0.0],
            [a2 + a3 - d6, -d4, d1 - d5],
        );

        // Elbow at π/2: the forearm points along x3 = +z_base (a3 < 0 puts it below the shoulder).
        let t = k.fk_flange(&[0.0, 0.0, FRAC_PI_2, 0.0, 0.0, 0.0]).unwrap();
        assert_pose(
            &t,
            [0.0, 0.0, 1.0],
            [-1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
            [a2 + d5, -d4 - d6, d1 + a3],
        );
    }
}

#[test]
fn ur10_zero_pose_numbers() {
    // UR10: a2 + a3 = −1.1843, d4 + d6 = 0.256141, d1 − d5 = 0.0116.
    let t = kin(UrVariant::Ur10).fk_flange(&[0.0; 6]).unwrap();
    let p = t.translation.vector;
    assert!((p.x + 1.1843).abs() < 1e-12);
    assert!((p.y + 0.256141).abs() < 1e-12);
    assert!((p.z - 0.0116).abs() < 1e-12);
}

#[test]
fn tcp_offset_moves_along_flange_z() {
    let k = kin(UrVariant::Ur10)
        .with_tcp(Isometry3::translation(0.0, 0.0, 0.2))
        .unwrap();
    let q = [0.4, -1.0, 1.2, -1.7, -1.45, 0.3];
    let f = k.fk_flange(&q).unwrap();
    let t = k.fk_tcp(&q).unwrap();
    let expect = f.translation.vector + 0.2 * (f.rotation * Vector3::z());
    assert!((t.translation.vector - expect).norm() < 1e-12);
    let sols = k.ik_tcp(&t).unwrap();
    for s in &sols {
        assert!(pose_error(&k.fk_tcp(s).unwrap(), &t) < 1e-9);
    }
}

fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    let dp = (a.translation.vector - b.translation.vector).norm();
    let ra = a.rotation.to_rotation_matrix();
    let rb = b.rotation.to_rotation_matrix();
    let dr = (ra.matrix() - rb.matrix()).abs().max();
    dp.max(dr)
}

fn measures(k: &UrKinematics, q: &Joints) -> (f64, f64, f64) {
    let d = k.model().dh;
    let rho = d.a2 * q[1].cos() + d.a3 * (q[1] + q[2]).cos() + d.d5 * (q[1] + q[2] + q[3]).sin();
    (rho.abs(), q[2].sin().abs(), q[4].sin().abs())
}

fn same_angles(a: &Joints, b: &Joints) -> bool {
    (0..6).all(|j| {
        let d = (a[j] - b[j]).rem_euclid(2.0 * PI);
        d.min(2.0 * PI - d) < 1e-8
    })
}

#[test]
fn unreachable_pose_is_an_error() {
    let k = kin(UrVariant::Ur10);
    let far = Isometry3::translation(3.0, 0.0, 0.5);
    assert!(matches!(
        k.ik_flange(&far),
        Err(RobotError::Unreachable(Unreachable::OutOfReach))
    ));
    // Wrist centre on the base axis (inside the d4 cylinder).
    let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
    let on_axis = Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.3), down);
    assert!(matches!(
        k.ik_flange(&on_axis),
        Err(RobotError::Unreachable(Unreachable::InsideShoulderCylinder))
    ));
    // Non-finite input.
    let nan = Isometry3::translation(f64::NAN, 0.0, 0.0);
    assert!(matches!(
        k.ik_flange(&nan),
        Err(RobotError::InvalidInput(_))
    ));
    assert!(k.fk_flange(&[f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]).is_err());
}

#[test]
fn singular_configurations_are_typed_errors() {
    let k = kin(UrVariant::Ur10);
    // Wrist: θ5 = 0 makes joints 4 and 6 parallel. The other shoulder branch is regular, so IK
    // answers with it and never with the singular branch.
    let q = [0.3, -1.2, 1.1, -1.4, 0.0, 0.5];
    let t = k.fk_flange(&q).unwrap();
    let sols = k.ik_flange(&t).unwrap();
    for s in &sols {
        assert!(s[4].sin().abs() >= 1e-5, "{s:?}");
        assert!(pose_error(&k.fk_flange(s).unwrap(), &t) < 1e-9);
        assert!(!same_angles(s, &q));
    }
    // With tolerances that make every branch singular, the singularity is the error.
    let strict = |t: SingularityTolerances| kin(UrVariant::Ur10).with_tolerances(t).unwrap();
    let regular = k.fk_flange(&[0.3, -1.2, 1.1, -1.4, 0.8, 0.5]).unwrap();
    let wrist = strict(SingularityTolerances {
        wrist: 1.01,
        ..Default::default()
    });
    assert!(matches!(
        wrist.ik_flange(&regular),
        Err(RobotError::NearSingular(Singularity::Wrist))
    ));
    let elbow = strict(SingularityTolerances {
        elbow: 1.01,
        ..Default::default()
    });
    assert!(matches!(
        elbow.ik_flange(&regular),
        Err(RobotError::NearSingular(Singularity::Elbow))
    ));
    assert!(
        kin(UrVariant::Ur10)
            .with_tolerances(SingularityTolerances {
                wrist: f64::NAN,
                ..Default::default()
            })
            .is_err()
    );
    // Shoulder: arm straight up with θ234 = 0 puts the wrist centre on the d4 cylinder.
    let t = k
        .fk_flange(&[0.2, -FRAC_PI_2, 0.0, FRAC_PI_2, 1.0, 0.0])
        .unwrap();
    assert!(matches!(
        k.ik_flange(&t),
        Err(RobotError::NearSingular(Singularity::Shoulder))
    ));
    // Elbow: a stretched arm; whatever is returned must be regular.
    let q = [0.2, -0.7, 0.0, -1.0, 1.1, 0.4];
    let t = k.fk_flange(&q).unwrap();
    match k.ik_flange(&t) {
        Ok(sols) => {
            for s in &sols {
                assert!(s[2].sin().abs() >= 1e-5, "{s:?}");
                assert!(pose_error(&k.fk_flange(s).unwrap(), &t) < 1e-9);
                assert!(!same_angles(s, &q));
            }
        }
        Err(e) => assert!(matches!(e, RobotError::NearSingular(Singularity::Elbow))),
    }
}

#[test]
fn joint_limits_filter_solutions() {
    let q = [1.0, -1.2, 1.4, -1.8, -1.5, 0.2];
    let full = kin(UrVariant::Ur10);
    let t = full.fk_flange(&q).unwrap();
    let n_full = full.ik_flange(&t).unwrap().len();
    assert_eq!(n_full, 8);
    // Restrict the elbow to positive angles: only elbow branches with θ3 > 0 remain.
    let mut lim = JointLimits::symmetric_two_pi();
    lim.min_rad[2] = 0.0;
    lim.max_rad[2] = PI;
    let model = UrModel::ur10().with_limits(lim).unwrap();
    let k = UrKinematics::new(model).unwrap();
    let sols = k.ik_flange(&t).unwrap();
    assert_eq!(sols.len(), 4);
    for s in &sols {
        assert!(lim.contains(s));
        assert!(s[2] > 0.0);
    }
    // Tiny limits around zero: nothing fits.
    let model = UrModel::ur10()
        .with_limits(JointLimits::symmetric(0.1))
        .unwrap();
    let k = UrKinematics::new(model).unwrap();
    assert!(matches!(
        k.ik_flange(&t),
        Err(RobotError::OutsideJointLimits)
    ));
}

#[test]
fn closest_to_recovers_turned_joints() {
    let k = kin(UrVariant::Ur10);
    // Joints beyond ±π are legal (±2π) and must come back as given.
    let q = [4.0, -1.2, 1.4, -4.5, -1.5, 5.0];
    let t = k.fk_flange(&q).unwrap();
    let sols = k.ik_flange(&t).unwrap();
    let c = sols.closest_to(&q).unwrap();
    for j in 0..6 {
        assert!((c[j] - q[j]).abs() < 1e-9, "{c:?} vs {q:?}");
    }
    assert!(sols.closest_to(&[f64::NAN; 6]).is_err());
}

/// Product of exponentials, written from the zero-configuration geometry independently of the
/// DH chain: `T(q) = e^[S1]q1 ⋯ e^[S6]q6 · M`.
fn fk_poe(k: &UrKinematics, q: &Joints) -> Isometry3<f64> {
    let d = k.model().dh;
    let (d1, a2, a3, d4, d5, d6) = (d.d1, d.a2, d.a3, d.d4, d.d5, d.d6);
    // (axis direction, a point on the axis) at q = 0.
    let axes: [(Vector3<f64>, Vector3<f64>); 6] = [
        (Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.0, 0.0, 0.0)),
        (Vector3::new(0.0, -1.0, 0.0), Vector3::new(0.0, 0.0, d1)),
        (Vector3::new(0.0, -1.0, 0.0), Vector3::new(a2, 0.0, d1)),
        (Vector3::new(0.0, -1.0, 0.0), Vector3::new(a2 + a3, 0.0, d1)),
        (Vector3::new(0.0, 0.0, -1.0), Vector3::new(a2 + a3, -d4, d1)),
        (
            Vector3::new(0.0, -1.0, 0.0),
            Vector3::new(a2 + a3, -d4, d1 - d5),
        ),
    ];
    let m_rot = Matrix3::from_columns(&[
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(0.0, -1.0, 0.0),
    ]);
    let m = Isometry3::from_parts(
        Translation3::new(a2 + a3, -d4 - d6, d1 - d5),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m_rot)),
    );
    let mut t = Isometry3::identity();
    for ((w, p), &theta) in axes.iter().zip(q.iter()) {
        // Rotation by theta about the line through p with direction w: x -> R (x - p) + p.
        let r = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(*w), theta);
        let trans = p - r * p;
        t *= Isometry3::from_parts(Translation3::from(trans), r);
    }
    t * m
}

fn joints() -> impl Strategy<Value = Joints> {
    prop::array::uniform6(-PI..PI)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn poe_matches_dh(q in joints(), vi in 0usize..7) {
        let k = kin(UrVariant::ALL[vi]);
        let a = k.fk_flange(&q).unwrap();
        let b = fk_poe(&k, &q);
        prop_assert!(pose_error(&a, &b) < 1e-12, "{a} vs {b}");
    }

    #[test]
    fn fk_of_ik_is_identity(q in joints(), vi in 0usize..7) {
        let k = kin(UrVariant::ALL[vi]);
        let t = k.fk_flange(&q).unwrap();
        match k.ik_flange(&t) {
            Ok(sols) => {
                prop_assert!(!sols.is_empty() && sols.len() <= 8);
                for s in &sols {
                    let e = pose_error(&k.fk_flange(s).unwrap(), &t);
                    prop_assert!(e < 1e-9, "solution {s:?} error {e}");
                    prop_assert!(k.limits().contains(s));
                }
                let (rho, s3, s5) = measures(&k, &q);
                if rho > 1e-4 && s3 > 1e-4 && s5 > 1e-4 {
                    // The generating configuration is one of the solutions...
                    prop_assert!(sols.iter().any(|s| same_angles(s, &q)));
                    let c = sols.closest_to(&q).unwrap();
                    prop_assert!(same_angles(&c, &q));
                    for j in 0..6 { prop_assert!((c[j] - q[j]).abs() < 1e-8); }
                }
            }
            Err(RobotError::NearSingular(_)) => {
                let (rho, s3, s5) = measures(&k, &q);
                prop_assert!(rho < 1e-4 || s3 < 1e-4 || s5 < 1e-4);
            }
            Err(e) => prop_assert!(false, "unexpected error {e} for {q:?}"),
        }
    }

    #[test]
    fn random_poses_solve_or_fail_typed(
        x in -1.6f64..1.6, y in -1.6f64..1.6, z in -1.2f64..1.8,
        axis in prop::array::uniform3(-1.0f64..1.0), angle in -PI..PI,
    ) {
        let k = kin(UrVariant::Ur10);
        let axis = Vector3::from(axis);
        prop_assume!(axis.norm() > 1e-3);
        let rot = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle);
        let t = Isometry3::from_parts(Translation3::new(x, y, z), rot);
        match k.ik_flange(&t) {
            Ok(sols) => for s in &sols {
                prop_assert!(pose_error(&k.fk_flange(s).unwrap(), &t) < 1e-9);
            },
            Err(RobotError::Unreachable(why)) => {
                let d = k.model().dh;
                let p5 = t.translation.vector - d.d6 * (rot * Vector3::z());
                let r = (p5.x * p5.x + p5.y * p5.y).sqrt();
                match why {
                    Unreachable::InsideShoulderCylinder => prop_assert!(r < d.d4),
                    Unreachable::OutOfReach => prop_assert!(r >= d.d4),
                }
            }
            Err(RobotError::NearSingular(_)) => {}
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }

    /// Reachable implies |p5 − shoulder| ≤ √((|a2| + |a3| + d5)² + d4²); beyond it IK must fail
    /// with `Unreachable`.
    #[test]
    fn poses_beyond_the_reach_bound_are_unreachable(
        dir in prop::array::uniform3(-1.0f64..1.0), extra in 0.001f64..2.0,
        axis in prop::array::uniform3(-1.0f64..1.0), angle in -PI..PI, vi in 0usize..7,
    ) {
        let k = kin(UrVariant::ALL[vi]);
        let d = k.model().dh;
        let dir = Vector3::from(dir);
        let axis = Vector3::from(axis);
        prop_assume!(dir.norm() > 1e-3 && axis.norm() > 1e-3);
        let rot = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle);
        let bound = ((d.arm_span() + d.d5).powi(2) + d.d4 * d.d4).sqrt();
        let p5 = Vector3::new(0.0, 0.0, d.d1) + dir.normalize() * (bound + extra);
        let p6 = p5 + d.d6 * (rot * Vector3::z());
        let t = Isometry3::from_parts(Translation3::from(p6), rot);
        prop_assert!(matches!(k.ik_flange(&t), Err(RobotError::Unreachable(_))));
    }
}

/// A bad parameter is `RobotError::InvalidParameter` naming the field, dotted from the model
/// (`dh.d6`), and stays typed through the core envelope.
#[test]
fn parameter_errors_name_the_field() {
    let mut m = UrModel::of(UrVariant::Ur5e);
    m.dh.d6 = -0.1;
    let e = UrKinematics::new(m).unwrap_err();
    assert!(
        matches!(&e, RobotError::InvalidParameter(p) if p.name == "dh.d6"),
        "{e}"
    );
    assert!(
        e.to_string().starts_with("invalid parameter `dh.d6`: "),
        "{e}"
    );
    let core: dispick_core::Error = e.into();
    assert!(matches!(core, dispick_core::Error::InvalidParameter(p) if p.name == "dh.d6"));
}
