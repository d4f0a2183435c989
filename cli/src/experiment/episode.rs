//! One heap (round) cleared by a policy in the simulator.

use super::records::TrialRecord;
use dispick::core::{Decision, Outcome, Policy, RgbdFrame};
use dispick::{DecisionTrace, Picker, mix_seed};
use dispick_sim::{
    Camera, GraspCause, GraspCommand, Gripper, NO_OBJECT, ObjectId, PileParams, PushCommand,
    Renderer, Scene, SceneParams, SimError, generate_pile, pile_kinds, ycb_library,
};
use std::sync::OnceLock;

/// Which benchmark protocol a heap follows (SIMULATION.md §Protocols).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Protocol {
    /// The paper's: heaps of `10..=20` objects, until empty, 10 consecutive failed actions or
    /// 3 x N actions.
    Paper,
    /// VGN/GIGA clutter removal: 5-object piles, 2 consecutive failures end a round.
    Vgn,
    /// The isolated-object ceiling: heap i holds one object, kind `i mod K` of the object set's
    /// default mix, and ends after the first action.
    Singles,
}

impl Protocol {
    /// "paper" or "vgn".
    pub fn name(&self) -> &'static str {
        match self {
            Protocol::Paper => "paper",
            Protocol::Vgn => "vgn",
            Protocol::Singles => "singles",
        }
    }

    /// Consecutive failed actions that end a heap.
    pub fn max_consecutive_failures(&self) -> usize {
        match self {
            Protocol::Paper => 10,
            Protocol::Vgn => 2,
            Protocol::Singles => 1,
        }
    }

    /// Pile parameters (object count range).
    pub fn pile(&self, objects: Option<usize>) -> PileParams {
        match (self, objects) {
            (_, Some(n)) => PileParams::with_count(n),
            (Protocol::Paper, None) => PileParams::default(),
            (Protocol::Vgn, None) => PileParams::with_count(5),
            (Protocol::Singles, None) => PileParams::with_count(1),
        }
    }
}

/// What a heap needs besides the policy.
#[derive(Clone, Debug)]
pub struct HeapSetup {
    /// Protocol.
    pub protocol: Protocol,
    /// Fixed number of objects (`None`: the protocol's range).
    pub objects: Option<usize>,
    /// Camera image size.
    pub resolution: (u32, u32),
}

impl Default for HeapSetup {
    fn default() -> Self {
        HeapSetup {
            protocol: Protocol::Paper,
            objects: None,
            resolution: (640, 480),
        }
    }
}

/// Labels written into every record of the heap.
#[derive(Clone, Debug)]
pub struct HeapLabels {
    /// Experiment name.
    pub experiment: String,
    /// Configuration label.
    pub config: String,
    /// Base seed.
    pub base_seed: u64,
    /// Heap index.
    pub heap: u64,
}

/// The seed of heap `heap` of a run: a function of (base seed, heap) only, so that every
/// configuration of an experiment sees the same heaps and shards can run anywhere.
pub fn heap_seed(base_seed: u64, heap: u64) -> u64 {
    mix_seed(base_seed ^ 0x6865_6170, heap)
}

fn library() -> &'static [dispick_sim::ObjectSpec] {
    static LIB: OnceLock<Vec<dispick_sim::ObjectSpec>> = OnceLock::new();
    LIB.get_or_init(ycb_library)
}

/// A step of a heap, for the demo's pictures and progress lines.
pub struct StepView<'a> {
    /// The frame the decision was made on.
    pub frame: &'a RgbdFrame,
    /// The decision.
    pub decision: &'a Decision,
    /// Its trace.
    pub trace: &'a DecisionTrace,
    /// The logged record (after execution).
    pub record: &'a TrialRecord,
}

/// Generates heap `labels.heap` and clears it with `picker`; `on_step` sees every action.
///
/// A simulator failure (a body faster than the speed limit, NaN) ends the heap with an `error`
/// record carrying the message, after the actions that completed: it is deterministic, so the
/// heap replays identically, and the metrics skip it. Configuration errors are returned.
pub fn run_heap(
    picker: &mut Picker,
    setup: &HeapSetup,
    labels: &HeapLabels,
    on_step: impl FnMut(&StepView<'_>),
) -> Result<Vec<TrialRecord>, String> {
    let mut records = Vec::new();
    if let Err(HeapError::Sim(msg)) = try_heap(picker, setup, labels, on_step, &mut records) {
        let seed = heap_seed(labels.base_seed, labels.heap);
        records.push(TrialRecord {
            experiment: labels.experiment.clone(),
            config: labels.config.clone(),
            protocol: setup.protocol.name().into(),
            base_seed: labels.base_seed,
            heap: labels.heap,
            heap_seed: seed,
            heap_objects: records.first().map_or(0, |r| r.heap_objects),
            action_index: records.len(),
            action: "error".into(),
            reason: msg,
            ..Default::default()
        });
    } else if records.is_empty() {
        return Err(format!("heap {}: no record", labels.heap));
    }
    let n = records.len();
    for r in &mut records {
        r.heap_actions = n;
    }
    Ok(records)
}

enum HeapError {
    Sim(String),
}

fn try_heap(
    picker: &mut Picker,
    setup: &HeapSetup,
    labels: &HeapLabels,
    mut on_step: impl FnMut(&StepView<'_>),
    records: &mut Vec<TrialRecord>,
) -> Result<(), HeapError> {
    let seed = heap_seed(labels.base_seed, labels.heap);
    let scene_params = SceneParams::default();
    let mut pile = setup.protocol.pile(setup.objects);
    if setup.protocol == Protocol::Singles {
        let kinds = pile_kinds(library(), &pile).map_err(|e| HeapError::Sim(e.to_string()))?;
        let kind = &kinds[(labels.heap % kinds.len().max(1) as u64) as usize];
        pile = PileParams {
            kinds: Some(vec![kind.name.clone()]),
            ..PileParams::with_count(1)
        };
    }
    let (mut scene, report) = generate_pile(&scene_params, &pile, library(), seed)
        .map_err(|e| HeapError::Sim(format!("heap {}: pile generation: {e}", labels.heap)))?;
    let camera = Camera::default()
        .scaled(setup.resolution.0, setup.resolution.1)
        .map_err(|e| HeapError::Sim(e.to_string()))?;
    let mut renderer = Renderer::new(camera.clone()).map_err(|e| HeapError::Sim(e.to_string()))?;
    let gripper = Gripper::new(Default::default()).map_err(|e| HeapError::Sim(e.to_string()))?;
    picker.reset();
    let n0 = scene.object_count();
    let cap = match setup.protocol {
        Protocol::Singles => 1,
        _ => 3 * report.requested.max(1),
    };
    let mut consecutive_failed = 0usize;
    if n0 == 0 {
        // Every object of the pile ended outside the workspace: an empty heap, logged as such.
        records.push(TrialRecord {
            experiment: labels.experiment.clone(),
            config: labels.config.clone(),
            protocol: setup.protocol.name().into(),
            base_seed: labels.base_seed,
            heap: labels.heap,
            heap_seed: seed,
            action: "done".into(),
            reason: "empty_heap".into(),
            ..Default::default()
        });
        return Ok(());
    }
    let fail = |e: &dyn std::fmt::Display| {
        HeapError::Sim(format!("heap {} (seed {seed}): {e}", labels.heap))
    };
    while scene.object_count() > 0
        && records.len() < cap
        && consecutive_failed < setup.protocol.max_consecutive_failures()
    {
        let before = scene.object_count();
        picker.set_true_count(Some(before));
        scene.settle_for_observation().map_err(|e| fail(&e))?;
        let (frame, labels_img) = renderer
            .render_frame_labelled(&scene)
            .map_err(|e| fail(&e))?;
        let object_at = |p: dispick::core::Pixel| -> Option<ObjectId> {
            let (u, v) = p.to_index(frame.width(), frame.height())?;
            let l = labels_img[(v as usize) * frame.width() as usize + u as usize];
            (l != NO_OBJECT).then_some(ObjectId(l))
        };
        let (decision, trace) = picker.decide_traced(&frame).map_err(|e| fail(&e))?;
        let chosen = trace.chosen.and_then(|i| trace.candidates.get(i));
        let target_id = match &decision {
            Decision::Grasp(c) => object_at(c.center),
            Decision::Push(p) => object_at(p.from),
            Decision::Done => None,
        };
        let mut rec = TrialRecord {
            experiment: labels.experiment.clone(),
            config: labels.config.clone(),
            protocol: setup.protocol.name().into(),
            base_seed: labels.base_seed,
            heap: labels.heap,
            heap_seed: seed,
            heap_objects: n0,
            action_index: records.len(),
            action: decision.kind().into(),
            reason: serde_json::to_value(trace.reason)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default(),
            objects_before: before,
            global_clutter: trace.global_clutter,
            local_clutter: trace
                .chosen
                .and_then(|i| trace.local_clutter.get(i).copied()),
            area_fraction: trace.area_fraction,
            k: trace.k,
            planning_ms: trace.timing.total_ms,
            target: target_id.and_then(|id| kind_of(&scene, id)),
            gdi: chosen.map(|c| c.gdi),
            gdi_plus: chosen.map(|c| c.gdi_plus),
            ..Default::default()
        };
        match &decision {
            Decision::Grasp(c) => {
                rec.gdi = Some(c.gdi);
                rec.gdi_plus = Some(c.gdi_plus);
                rec.opening_m = Some(c.opening_m);
                let out = match gripper.execute_grasp(
                    &mut scene,
                    &camera,
                    &GraspCommand::from_candidate(c),
                ) {
                    Ok(out) => Some(out),
                    // A command the robot cannot execute is the planner's failed attempt.
                    Err(SimError::InvalidAction(_)) => None,
                    Err(e) => return Err(fail(&e)),
                };
                match &out {
                    Some(out) => {
                        rec.success = out.success;
                        rec.multi_pick = out.multi_pick;
                        rec.lifted = out.lifted.len();
                        rec.lost = out.lost.len();
                        rec.robot_s = out.robot_seconds;
                        rec.sim_s = out.sim_seconds;
                        rec.cause = Some(out.cause.name().into());
                        if out.cause == GraspCause::DescentCollision {
                            let on_target =
                                target_id.is_some_and(|t| out.descent_contacts.contains(&t));
                            let on_other =
                                out.descent_contacts.iter().any(|&o| Some(o) != target_id);
                            rec.contact = Some(
                                match (on_target, on_other) {
                                    (true, true) => "both",
                                    (true, false) => "target",
                                    _ => "neighbour",
                                }
                                .into(),
                            );
                        }
                    }
                    None => rec.cause = Some(GraspCause::Invalid.name().into()),
                }
                let success = rec.success;
                let o = if success {
                    Outcome::Grasped {
                        objects: rec.lifted,
                    }
                } else {
                    Outcome::GraspFailed
                };
                picker.report(&o);
                if success {
                    consecutive_failed = 0
                } else {
                    consecutive_failed += 1
                }
            }
            Decision::Push(p) => {
                rec.clearance_before = target_id.and_then(|t| scene.clearance(t).ok().flatten());
                let out = gripper
                    .execute_push(&mut scene, &camera, &PushCommand::from_plan(p))
                    .map_err(|e| fail(&e))?;
                rec.clearance_after = target_id
                    .filter(|t| !out.lost.contains(t))
                    .and_then(|t| scene.clearance(t).ok().flatten());
                rec.moved = out.moved.len();
                rec.success = out.any_moved();
                rec.lost = out.lost.len();
                rec.robot_s = out.robot_seconds;
                rec.sim_s = out.sim_seconds;
                picker.report(&if out.blocked {
                    Outcome::PushFailed
                } else {
                    Outcome::Pushed {
                        moved: out.any_moved(),
                    }
                });
                if rec.success {
                    consecutive_failed = 0
                } else {
                    consecutive_failed += 1
                }
            }
            Decision::Done => {}
        }
        let done = matches!(decision, Decision::Done);
        on_step(&StepView {
            frame: &frame,
            decision: &decision,
            trace: &trace,
            record: &rec,
        });
        records.push(rec);
        if done {
            break;
        }
        scene.remove_lost();
    }
    Ok(())
}

/// The kind (library name) of a scene object.
fn kind_of(scene: &Scene, id: ObjectId) -> Option<String> {
    scene
        .objects()
        .iter()
        .find(|o| o.id == id)
        .map(|o| o.spec.name.clone())
}

/// Objects removed from a heap (lifted) by its records.
pub fn removed(records: &[TrialRecord]) -> usize {
    records
        .iter()
        .map(|r| {
            if r.is_grasp() && r.success {
                r.lifted
            } else {
                0
            }
        })
        .sum()
}

/// Re-exported so protocols can build scenes for pictures.
pub type SimScene = Scene;
