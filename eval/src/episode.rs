//! One heap (round) cleared by a policy in the simulator.

use crate::error::{EvalError, Result};
use crate::records::TrialRecord;
use dispick::core::{Decision, GraspCandidate, Outcome, Pixel, Policy, RgbdFrame};
use dispick::{DecisionTrace, Picker};
use dispick_sim::{
    GraspCause, NO_OBJECT, ObjectId, ObjectSpec, PileParams, Scene, SimConfig, SimError,
    Simulation, heap_seed, pile_kinds, ycb_library,
};
use std::any::Any;
use std::sync::{Arc, OnceLock};

/// Which benchmark protocol a heap follows (docs/SIMULATION.md §Protocols).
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
    /// "paper", "vgn" or "singles".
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

    /// Pile parameters: `objects` objects per heap when given (an inclusive range), else the
    /// protocol's count (the paper's `10..=20`, VGN's 5, one for singles).
    pub fn pile(&self, objects: Option<(usize, usize)>) -> PileParams {
        match (self, objects) {
            (_, Some((lo, hi))) => PileParams {
                count_min: lo,
                count_max: hi,
                ..PileParams::default()
            },
            (Protocol::Paper, None) => PileParams::default(),
            (Protocol::Vgn, None) => PileParams::with_count(5),
            (Protocol::Singles, None) => PileParams::with_count(1),
        }
    }
}

/// The YCB-like library of `dispick-sim`, built once per process.
pub fn default_library() -> Arc<[ObjectSpec]> {
    static LIB: OnceLock<Arc<[ObjectSpec]>> = OnceLock::new();
    LIB.get_or_init(|| ycb_library().into()).clone()
}

/// What a heap needs besides the policy.
#[derive(Clone, Debug)]
pub struct HeapSetup {
    /// Protocol.
    pub protocol: Protocol,
    /// Objects per heap, an inclusive range (`None`: the protocol's count).
    pub objects: Option<(usize, usize)>,
    /// Camera image size.
    pub resolution: (u32, u32),
    /// The object set heaps are drawn from (default: the YCB-like library).
    pub library: Arc<[ObjectSpec]>,
    /// The simulated cell: scene, gripper, camera and pile settings (`--sim-config`). The
    /// camera is scaled to `resolution`; the pile's object count comes from the protocol (or
    /// `objects`) and, for singles, its kinds too; every other setting is taken as given.
    pub sim: SimConfig,
}

impl Default for HeapSetup {
    fn default() -> Self {
        HeapSetup {
            protocol: Protocol::Paper,
            objects: None,
            resolution: (640, 480),
            library: default_library(),
            sim: SimConfig::default(),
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

/// A step of a heap, for the demo's pictures and progress lines.
pub struct StepView<'a> {
    /// The frame the decision was made on.
    pub frame: &'a RgbdFrame,
    /// The decision.
    pub decision: &'a Decision,
    /// Its trace, when the policy is a [`Picker`] (other policies give none).
    pub trace: Option<&'a DecisionTrace>,
    /// The logged record (after execution).
    pub record: &'a TrialRecord,
}

/// The robot time the simulator charges for a pick ([`Simulation::planned_pick_seconds`]), as
/// a picker's pick timer: the candidates are in the simulated camera's frame.
struct SimPickTimer {
    gripper: dispick_sim::Gripper,
    camera: dispick_sim::Camera,
}

impl dispick::PickTimer for SimPickTimer {
    fn pick_seconds(&self, c: &GraspCandidate, _: &dispick::core::CameraIntrinsics) -> Option<f64> {
        let cmd = dispick_sim::GraspCommand::from_candidate(c);
        self.gripper.planned_pick_seconds(&self.camera, &cmd).ok()
    }
}

/// The [`Picker`] behind a policy, when it is one: the loop then logs the picker's trace
/// (clutter scores, A, k, planning time, reason) and tells it the true object count (for the
/// `Exact` estimator of the k ablation). Any other [`Policy`] is run through `decide` and
/// `report` alone.
fn as_picker<P: Policy + 'static>(policy: &mut P) -> Option<&mut Picker> {
    (policy as &mut dyn Any).downcast_mut::<Picker>()
}

/// Generates heap `labels.heap` and clears it with `policy`; `on_step` sees every action.
///
/// A simulator failure (a body faster than the speed limit, NaN) or a decision error ends the
/// heap with an `error` record carrying the message, after the actions that completed: it is
/// deterministic, so the heap replays identically, and the metrics skip it.
///
/// A set-up the simulator refuses (a resolution below its minimum, an object set without the
/// kinds asked for) is logged the same way, as the heap's only record. `Err`
/// ([`EvalError::Run`]) only when a heap produced no record at all.
pub fn run_heap<P: Policy + 'static>(
    policy: &mut P,
    setup: &HeapSetup,
    labels: &HeapLabels,
    on_step: impl FnMut(&StepView<'_>),
) -> Result<Vec<TrialRecord>> {
    let mut records = Vec::new();
    if let Err(msg) = try_heap(policy, setup, labels, on_step, &mut records) {
        records.push(TrialRecord {
            heap_objects: records.first().map_or(0, |r| r.heap_objects),
            action_index: records.len(),
            action: "error".into(),
            reason: msg,
            ..heap_record(setup, labels)
        });
    } else if records.is_empty() {
        return Err(EvalError::Run(format!("heap {}: no record", labels.heap)));
    }
    let n = records.len();
    for r in &mut records {
        r.heap_actions = n;
    }
    Ok(records)
}

/// The simulated cell of one heap: `setup.sim` with the camera at `resolution`, and the heap's
/// pile (singles: one object of the kind `heap mod K`).
fn heap_simulation(setup: &HeapSetup, heap: u64) -> std::result::Result<Simulation, String> {
    let base = &setup.sim;
    let count = setup.protocol.pile(setup.objects);
    let mut pile = PileParams {
        count_min: count.count_min,
        count_max: count.count_max,
        ..base.pile.clone()
    };
    if setup.protocol == Protocol::Singles {
        let kinds = pile_kinds(&setup.library, &pile).map_err(|e| e.to_string())?;
        let kind = &kinds[(heap % kinds.len().max(1) as u64) as usize];
        pile = PileParams {
            kinds: Some(vec![kind.name.clone()]),
            count_min: 1,
            count_max: 1,
            ..pile
        };
    }
    let camera = base
        .camera
        .scaled(setup.resolution.0, setup.resolution.1)
        .map_err(|e| e.to_string())?;
    let config = SimConfig {
        camera,
        pile,
        ..base.clone()
    };
    Simulation::with_shared_library(config, setup.library.clone()).map_err(|e| e.to_string())
}

fn try_heap<P: Policy + 'static>(
    policy: &mut P,
    setup: &HeapSetup,
    labels: &HeapLabels,
    mut on_step: impl FnMut(&StepView<'_>),
    records: &mut Vec<TrialRecord>,
) -> std::result::Result<(), String> {
    let seed = heap_seed(labels.base_seed, labels.heap);
    let mut sim = heap_simulation(setup, labels.heap)?;
    let report = sim
        .new_heap(labels.base_seed, labels.heap)
        .map_err(|e| format!("heap {}: pile generation: {e}", labels.heap))?;
    if let Some(p) = as_picker(policy) {
        p.reset();
        // A rule that weighs robot time asks the simulated cell's own time model.
        p.set_pick_timer(Some(Box::new(SimPickTimer {
            gripper: sim.gripper().clone(),
            camera: sim.camera().clone(),
        })));
    }
    let n0 = sim.objects_left();
    let cap = match setup.protocol {
        Protocol::Singles => 1,
        _ => 3 * report.requested.max(1),
    };
    let mut consecutive_failed = 0usize;
    if n0 == 0 {
        // Every object of the pile ended outside the workspace: an empty heap, logged as such.
        records.push(TrialRecord {
            action: "done".into(),
            reason: "empty_heap".into(),
            ..heap_record(setup, labels)
        });
        return Ok(());
    }
    let fail = |e: &dyn std::fmt::Display| format!("heap {} (seed {seed}): {e}", labels.heap);
    while sim.objects_left() > 0
        && records.len() < cap
        && consecutive_failed < setup.protocol.max_consecutive_failures()
    {
        let before = sim.objects_left();
        let (frame, labels_img) = sim.observe_labelled().map_err(|e| fail(&e))?;
        let object_at = |p: Pixel| -> Option<ObjectId> {
            let (u, v) = p.to_index(frame.width(), frame.height())?;
            let l = labels_img[(v as usize) * frame.width() as usize + u as usize];
            (l != NO_OBJECT).then_some(ObjectId(l))
        };
        let t0 = std::time::Instant::now();
        let (decision, trace) = match as_picker(policy) {
            Some(p) => {
                p.set_true_count(Some(before));
                let (d, t) = p.decide_traced(&frame).map_err(|e| fail(&e))?;
                (d, Some(t))
            }
            None => (policy.decide(&frame).map_err(|e| fail(&e))?, None),
        };
        let wall_ms = t0.elapsed().as_secs_f64() * 1e3;
        let chosen = trace
            .as_ref()
            .and_then(|t| t.chosen.and_then(|i| t.candidates.get(i)));
        let target_id = match &decision {
            Decision::Grasp(c) => object_at(c.center),
            Decision::Push(p) => object_at(p.from),
            Decision::Done => None,
        };
        let mut rec = TrialRecord {
            heap_objects: n0,
            action_index: records.len(),
            action: decision.kind().into(),
            objects_before: before,
            target: target_id.and_then(|id| kind_of(sim.scene(), id)),
            gdi: chosen.map(|c| c.gdi),
            gdi_plus: chosen.map(|c| c.gdi_plus),
            planning_ms: wall_ms,
            ..heap_record(setup, labels)
        };
        if let Some(t) = &trace {
            rec.reason = serde_json::to_value(t.reason)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default();
            rec.global_clutter = t.global_clutter;
            rec.local_clutter = t.chosen.and_then(|i| t.local_clutter.get(i).copied());
            rec.area_fraction = t.area_fraction;
            rec.k = t.k;
            rec.planning_ms = t.timing.total_ms;
        }
        match &decision {
            Decision::Grasp(c) => {
                rec.gdi = Some(c.gdi);
                rec.gdi_plus = Some(c.gdi_plus);
                rec.opening_m = Some(c.opening_m);
                rec.grasp_depth_m = c.grasp_depth_m;
                rec.second_object_share = c.second_object_share;
                rec.centre_px = Some([c.center.u, c.center.v]);
                rec.angle_deg = Some(c.angle_rad.to_degrees().rem_euclid(180.0));
                rec.com_offset_m = target_id.and_then(|id| com_offset(&sim, c, id));
                let out = match sim.grasp(c) {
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
                        rec.lifted_kinds = out.lifted_names.clone();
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
                        policy.report(&Outcome::from(out));
                    }
                    None => {
                        rec.cause = Some(GraspCause::Invalid.name().into());
                        policy.report(&Outcome::GraspFailed);
                    }
                }
                if rec.success {
                    consecutive_failed = 0
                } else {
                    consecutive_failed += 1
                }
            }
            Decision::Push(p) => {
                rec.clearance_before =
                    target_id.and_then(|t| sim.scene().clearance(t).ok().flatten());
                let out = sim.push(p).map_err(|e| fail(&e))?;
                rec.clearance_after = target_id
                    .filter(|t| !out.lost.contains(t))
                    .and_then(|t| sim.scene().clearance(t).ok().flatten());
                rec.moved = out.moved.len();
                rec.success = out.any_moved();
                rec.lost = out.lost.len();
                rec.robot_s = out.robot_seconds;
                rec.sim_s = out.sim_seconds;
                policy.report(&Outcome::from(&out));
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
            trace: trace.as_ref(),
            record: &rec,
        });
        records.push(rec);
        if done {
            break;
        }
        sim.scene_mut().remove_lost();
    }
    Ok(())
}

/// Where the target's centre of mass lies against a grasp in the table plane: `[distance
/// from the closing line, signed offset along the closing axis]`, metres (ground truth).
fn com_offset(sim: &Simulation, c: &GraspCandidate, id: ObjectId) -> Option<[f64; 2]> {
    let com = sim.scene().object_centre(id).ok()?;
    let camera = sim.camera();
    let at = camera.camera_to_world(&c.point_camera_m);
    let axis = camera.camera_dir_to_world(&dispick::core::Vector3::new(
        c.angle_rad.cos(),
        c.angle_rad.sin(),
        0.0,
    ));
    let a = axis.xy().try_normalize(1e-9)?;
    let d = (com - at).xy();
    Some([(d.x * a.y - d.y * a.x).abs(), d.dot(&a)])
}

/// A record with the heap's labels filled in and everything else empty.
fn heap_record(setup: &HeapSetup, labels: &HeapLabels) -> TrialRecord {
    TrialRecord {
        experiment: labels.experiment.clone(),
        config: labels.config.clone(),
        protocol: setup.protocol.name().into(),
        base_seed: labels.base_seed,
        heap: labels.heap,
        heap_seed: heap_seed(labels.base_seed, labels.heap),
        ..Default::default()
    }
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
pub fn removed<'a>(records: impl IntoIterator<Item = &'a TrialRecord>) -> usize {
    records
        .into_iter()
        .map(|r| {
            if r.is_grasp() && r.success {
                r.lifted
            } else {
                0
            }
        })
        .sum()
}
