//! [`Simulation`]: one bundle of scene, camera, gripper and heap settings, with the loop an
//! experiment runs (new heap, observe, act) and the planner's types at its boundary.

use crate::camera::{Camera, Renderer};
use crate::error::Result;
use crate::gripper::{
    GraspCommand, GraspOutcome, Gripper, GripperParams, PushCommand, PushOutcome,
};
use crate::objects::{ObjectSpec, ycb_library};
use crate::pile::{PileParams, PileReport, heap_seed};
use crate::scene::{Scene, SceneParams};
use dispick_core::{GraspCandidate, Outcome, PushPlan, RgbdFrame};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Every setting of a simulated cell (serde: load it from a TOML/JSON experiment file).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SimConfig {
    /// Table, workspace, physics.
    pub scene: SceneParams,
    /// Heap generation.
    pub pile: PileParams,
    /// Gripper geometry, forces and motions.
    pub gripper: GripperParams,
    /// The RGB-D camera.
    pub camera: Camera,
}

/// A simulated cell: the current heap, the camera and the gripper.
#[derive(Debug)]
pub struct Simulation {
    config: SimConfig,
    library: Arc<[ObjectSpec]>,
    scene: Scene,
    renderer: Renderer,
    gripper: Gripper,
}

impl Simulation {
    /// A cell with the YCB-like library and an empty table.
    pub fn new(config: SimConfig) -> Result<Self> {
        Self::with_library(config, ycb_library())
    }

    /// A cell with a custom object library.
    pub fn with_library(config: SimConfig, library: Vec<ObjectSpec>) -> Result<Self> {
        Self::with_shared_library(config, library.into())
    }

    /// A cell with an object library shared with other cells (one copy for every heap of an
    /// experiment).
    pub fn with_shared_library(config: SimConfig, library: Arc<[ObjectSpec]>) -> Result<Self> {
        config.pile.validate()?;
        let scene = Scene::new(config.scene.clone())?;
        let renderer = Renderer::new(config.camera.clone())?;
        let gripper = Gripper::new(config.gripper.clone())?;
        Ok(Self {
            config,
            library,
            scene,
            renderer,
            gripper,
        })
    }

    /// Replace the gripper (e.g. to use another robot time model).
    pub fn set_gripper(&mut self, gripper: Gripper) {
        self.gripper = gripper;
    }

    /// Replaces the heap parameters of the next [`Simulation::new_heap`] (validated first; on
    /// error the old ones stay).
    pub fn set_pile(&mut self, pile: PileParams) -> Result<()> {
        pile.validate()?;
        self.config.pile = pile;
        Ok(())
    }

    /// The object library heaps are drawn from.
    pub fn library(&self) -> &[ObjectSpec] {
        &self.library
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The current scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The current scene, mutable.
    pub fn scene_mut(&mut self) -> &mut Scene {
        &mut self.scene
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        self.renderer.camera()
    }

    /// Clear the table and build heap `index` of a run with `base_seed` (seed from
    /// [`heap_seed`], so heaps can be built in any order or shard).
    pub fn new_heap(&mut self, base_seed: u64, index: u64) -> Result<PileReport> {
        self.scene = Scene::new(self.config.scene.clone())?;
        self.scene.drop_pile(
            &self.config.pile,
            &self.library,
            heap_seed(base_seed, index),
        )
    }

    /// Objects left on the table.
    pub fn objects_left(&self) -> usize {
        self.scene.object_count()
    }

    /// An RGB-D frame of the current scene.
    pub fn observe(&mut self) -> Result<RgbdFrame> {
        self.scene.settle_for_observation()?;
        self.renderer.render_frame(&self.scene)
    }

    /// [`Simulation::observe`] with the ground-truth label image: per pixel (row-major) the
    /// [`crate::ObjectId`] value of the object seen there, [`crate::NO_OBJECT`] elsewhere.
    pub fn observe_labelled(&mut self) -> Result<(RgbdFrame, Vec<u32>)> {
        self.scene.settle_for_observation()?;
        self.renderer.render_frame_labelled(&self.scene)
    }

    /// Execute a planner's grasp candidate.
    pub fn grasp(&mut self, candidate: &GraspCandidate) -> Result<GraspOutcome> {
        self.grasp_command(&GraspCommand::from_candidate(candidate))
    }

    /// The robot seconds a grasp of `candidate` would be charged if its descent reached the
    /// target ([`Gripper::planned_pick_seconds`]); nothing moves.
    pub fn planned_pick_seconds(&self, candidate: &GraspCandidate) -> Result<f64> {
        self.gripper.planned_pick_seconds(
            self.renderer.camera(),
            &GraspCommand::from_candidate(candidate),
        )
    }

    /// The gripper (its parameters and robot time model).
    pub fn gripper(&self) -> &Gripper {
        &self.gripper
    }

    /// Execute a grasp command.
    pub fn grasp_command(&mut self, cmd: &GraspCommand) -> Result<GraspOutcome> {
        let camera = self.renderer.camera().clone();
        self.gripper.execute_grasp(&mut self.scene, &camera, cmd)
    }

    /// Execute a planner's push.
    pub fn push(&mut self, plan: &PushPlan) -> Result<PushOutcome> {
        self.push_command(&PushCommand::from_plan(plan))
    }

    /// Execute a push command.
    pub fn push_command(&mut self, cmd: &PushCommand) -> Result<PushOutcome> {
        let camera = self.renderer.camera().clone();
        self.gripper.execute_push(&mut self.scene, &camera, cmd)
    }
}

/// What the policy is told after a grasp: the objects lifted, or a failure.
impl From<&GraspOutcome> for Outcome {
    fn from(o: &GraspOutcome) -> Self {
        if o.success {
            Outcome::Grasped {
                objects: o.lifted.len(),
            }
        } else {
            Outcome::GraspFailed
        }
    }
}

/// What the policy is told after a push: whether anything moved, or that the push was blocked.
impl From<&PushOutcome> for Outcome {
    fn from(o: &PushOutcome) -> Self {
        if o.blocked {
            Outcome::PushFailed
        } else {
            Outcome::Pushed {
                moved: o.any_moved(),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gripper::GraspCause;
    use crate::scene::ObjectId;

    #[test]
    fn outcomes_for_the_policy() {
        let mut g = GraspOutcome {
            cause: GraspCause::MultiPick,
            descent_contacts: Vec::new(),
            between_plates: Vec::new(),
            tip_height_m: 0.01,
            success: true,
            lifted: vec![ObjectId(1), ObjectId(4)],
            lifted_names: vec!["a".into(), "b".into()],
            multi_pick: true,
            lost: Vec::new(),
            contact_stopped_early: false,
            final_opening_m: 0.03,
            sim_seconds: 1.0,
            robot_seconds: 5.0,
        };
        assert_eq!(Outcome::from(&g), Outcome::Grasped { objects: 2 });
        g.success = false;
        g.lifted.clear();
        assert_eq!(Outcome::from(&g), Outcome::GraspFailed);
        let mut p = PushOutcome {
            moved: vec![ObjectId(2)],
            displacements: vec![(ObjectId(2), 0.03)],
            lost: Vec::new(),
            blocked: false,
            sim_seconds: 1.0,
            robot_seconds: 4.0,
        };
        assert_eq!(Outcome::from(&p), Outcome::Pushed { moved: true });
        p.moved.clear();
        assert_eq!(Outcome::from(&p), Outcome::Pushed { moved: false });
        p.blocked = true;
        assert_eq!(Outcome::from(&p), Outcome::PushFailed);
    }

    #[test]
    fn labelled_observation_is_the_observation() {
        let config = SimConfig {
            pile: PileParams::with_count(2),
            camera: Camera::default().scaled(96, 72).unwrap(),
            ..SimConfig::default()
        };
        let mut a = Simulation::new(config.clone()).unwrap();
        let mut b = Simulation::new(config).unwrap();
        a.new_heap(1, 2).unwrap();
        b.new_heap(1, 2).unwrap();
        let (fa, labels) = a.observe_labelled().unwrap();
        let fb = b.observe().unwrap();
        assert_eq!(fa.rgb(), fb.rgb());
        assert_eq!(labels.len(), 96 * 72);
        let ids: Vec<u32> = a.scene().object_ids().iter().map(|i| i.0).collect();
        assert!(labels.iter().any(|l| ids.contains(l)));
        let bad = PileParams {
            count_min: 5,
            count_max: 3,
            ..PileParams::default()
        };
        assert!(a.set_pile(bad).is_err());
        assert_eq!(a.config().pile.count_max, 2);
        a.set_pile(PileParams::with_count(3)).unwrap();
        assert_eq!(a.new_heap(1, 2).unwrap().requested, 3);
    }

    #[test]
    fn heap_observe_act() {
        let config = SimConfig {
            pile: PileParams::with_count(4),
            camera: Camera::default().scaled(160, 120).unwrap(),
            ..SimConfig::default()
        };
        let mut sim = Simulation::new(config).unwrap();
        let r = sim.new_heap(5, 0).unwrap();
        assert_eq!(sim.objects_left(), r.placed.len());
        let frame = sim.observe().unwrap();
        assert_eq!(frame.width(), 160);
        // Same heap index, same heap.
        let a: Vec<_> = sim
            .scene()
            .object_ids()
            .iter()
            .map(|id| sim.scene().object_pose(*id).unwrap())
            .collect();
        // The same steps again (observing lets the scene come to rest first).
        sim.new_heap(5, 0).unwrap();
        sim.observe().unwrap();
        let b: Vec<_> = sim
            .scene()
            .object_ids()
            .iter()
            .map(|id| sim.scene().object_pose(*id).unwrap())
            .collect();
        assert_eq!(a, b);
        let json = serde_json::to_string(sim.config()).unwrap();
        let back: SimConfig = serde_json::from_str(&json).unwrap();
        assert_eq!(&back, sim.config());
    }
}
