//! Robot motion time: how long the arm would take for the motions of an action.
//!
//! The simulator's gripper floats; the time a real arm needs for the same action is asked from
//! a [`RobotTimeModel`] with the action's world-frame TCP positions. The default is
//! [`UrTimeModel`], dispick-robot's UR10 model of the default tabletop cell (synchronised
//! trapezoidal joint moves, IK-sampled linear moves, gripper times); its errors (unreachable
//! pose, singularity, ...) reach the caller typed, as [`SimError::Robot`](crate::SimError::Robot).

use crate::error::Result;
use dispick_robot::MotionTimeModel;
use nalgebra::Point3;

/// Robot time of the simulator's actions (world frame: z up, table top z = 0).
pub trait RobotTimeModel: Send + Sync + std::fmt::Debug {
    /// Seconds of a full pick cycle (home, above, down, close, lift, drop, open, home) whose
    /// TCP (fingertip centre) reaches `tcp_world` at the bottom of the descent with the closing
    /// axis at `yaw_world_rad` about world z.
    fn pick_seconds(&self, tcp_world: &Point3<f64>, yaw_world_rad: f64) -> Result<f64>;
    /// Seconds of a full push cycle with the TCP at push height from `start_world` to
    /// `end_world`.
    fn push_seconds(&self, start_world: &Point3<f64>, end_world: &Point3<f64>) -> Result<f64>;
}

/// dispick-robot's UR motion-time model (default: UR10 in the default tabletop cell).
#[derive(Clone, Debug)]
pub struct UrTimeModel {
    model: dispick_robot::UrMotionModel,
}

impl UrTimeModel {
    /// The UR10 of the default tabletop cell (`UrMotionModel::ur10_tabletop`).
    pub fn ur10_tabletop() -> Result<Self> {
        Ok(Self {
            model: dispick_robot::UrMotionModel::ur10_tabletop()?,
        })
    }

    /// Wrap any configured model.
    pub fn new(model: dispick_robot::UrMotionModel) -> Self {
        Self { model }
    }

    /// The wrapped model.
    pub fn model(&self) -> &dispick_robot::UrMotionModel {
        &self.model
    }
}

impl RobotTimeModel for UrTimeModel {
    fn pick_seconds(&self, tcp_world: &Point3<f64>, yaw_world_rad: f64) -> Result<f64> {
        let g = self.model.grasp_from_world(tcp_world, yaw_world_rad)?;
        Ok(self.model.pick_seconds(&g)?)
    }

    fn push_seconds(&self, start_world: &Point3<f64>, end_world: &Point3<f64>) -> Result<f64> {
        let p = self.model.push_from_world(start_world, end_world)?;
        Ok(self.model.push_seconds(&p)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::SimError;
    use dispick_robot::RobotError;

    #[test]
    fn ur10_times_are_plausible() {
        let m = UrTimeModel::ur10_tabletop().unwrap();
        let pick = m
            .pick_seconds(&Point3::new(0.05, -0.02, 0.03), 0.4)
            .unwrap();
        assert!(pick > 3.0 && pick < 20.0, "{pick}");
        let push = m
            .push_seconds(&Point3::new(0.0, 0.0, 0.01), &Point3::new(0.1, 0.0, 0.01))
            .unwrap();
        assert!(push > 2.0 && push < 20.0, "{push}");
    }

    #[test]
    fn robot_errors_stay_typed() {
        let m = UrTimeModel::ur10_tabletop().unwrap();
        // Far above the arm's reach.
        let far = m.pick_seconds(&Point3::new(0.0, 0.0, 5.0), 0.0);
        assert!(
            matches!(far, Err(SimError::Robot(RobotError::Unreachable(_)))),
            "{far:?}"
        );
        let nan = m.pick_seconds(&Point3::new(f64::NAN, 0.0, 0.0), 0.0);
        assert!(matches!(nan, Err(SimError::Robot(_))), "{nan:?}");
    }
}
