//! `Picker`: the components plus the decision rule, and the paper's four variants.

use crate::policy::{Choice, PolicyParams, Reason, RuleInput, choose_with};
use dispick_core::{
    ClutterMap, ClutterModel, Decision, DetectedWorkspace, Error, FrameQuality, GraspCandidate,
    GraspPlanner, ObjectCountEstimator, Outcome, Pixel, PlanContext, PlausibilityParams, Policy,
    PushPlanner, Result, RgbdFrame, SceneObservation, TopDownGrasp, TopDownInfo, TopDownParams,
    TopDownView, Warning, WorkspaceDetectParams,
};
use serde::Serialize;
use std::sync::Arc;
use std::time::Instant;

/// Wall-clock time of each stage of one decision, milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StageTimings {
    /// Plausibility checks and workspace detection (with the support fit they trigger).
    pub workspace_ms: f64,
    /// Clutter map (0 when not computed). With the `parallel` feature it runs beside the
    /// workspace stage, so the stages can add up to more than `total_ms`.
    pub clutter_ms: f64,
    /// Object area, k estimate and grasp planning.
    pub grasp_ms: f64,
    /// Push planning (0 when no push was planned).
    pub push_ms: f64,
    /// The whole decision.
    pub total_ms: f64,
}

/// Everything behind one decision, for logs, pictures and experiments.
#[derive(Clone, Debug, Serialize)]
pub struct DecisionTrace {
    /// Why the rule chose what it chose.
    pub reason: Reason,
    /// Global clutter score over the workspace (`None` when the variant computes no clutter).
    pub global_clutter: Option<f64>,
    /// Local clutter of the first `top_n` candidates, ranking order.
    pub local_clutter: Vec<f64>,
    /// Object pixels / workspace pixels.
    pub area_fraction: f64,
    /// Clusters the grasp planner was asked for.
    pub k: usize,
    /// Seed handed to the grasp planner.
    pub seed: u64,
    /// Ranked candidates.
    pub candidates: Vec<GraspCandidate>,
    /// Index of the chosen candidate (grasp) or of the candidate pushed from.
    pub chosen: Option<usize>,
    /// Consecutive failed grasps when the decision was made.
    pub consecutive_failures: usize,
    /// Candidates ranked last because they repeat a grasp that just failed (`avoid_repeats`).
    pub repeats_demoted: usize,
    /// Stage timings.
    pub timing: StageTimings,
    /// The workspace detected on the frame (`None` when detection is off or the frame came with
    /// a workspace).
    pub workspace: Option<DetectedWorkspace>,
    /// Plausibility measurements of the frame, with the support quality (`None` when the checks
    /// are off).
    pub quality: Option<FrameQuality>,
    /// Non-fatal findings: a suspicious frame, a failed workspace detection, an unreachable
    /// candidate skipped, ...
    pub warnings: Vec<Warning>,
    /// The robot side of the decision: base-frame TCP pose, joints, reachability, motion time
    /// (`None` without a [`crate::RobotCell`]).
    pub robot: Option<crate::robot::RobotPlan>,
    /// The virtual top-down view the decision was planned on when the camera looks at the
    /// support at a slant (`None`: planned along the camera axis). Candidates, decision and
    /// robot step are then already mapped back to the real camera.
    pub topdown: Option<TopDownTrace>,
    /// The clutter map (for overlays; on a top-down view it is the view's map), without the
    /// model's component maps ([`ClutterMap::components`] is `None`).
    #[serde(skip)]
    pub clutter_map: Option<Arc<ClutterMap>>,
}

/// How a decision used a virtual top-down view ([`dispick_core::TopDownView`]).
#[derive(Clone, Debug, Serialize)]
pub struct TopDownTrace {
    /// The virtual camera.
    pub view: TopDownInfo,
    /// The chosen grasp's 3D pose in the real camera frame (approach along −normal, yaw about
    /// the normal); `None` unless the decision is a grasp.
    pub grasp: Option<TopDownGrasp>,
    /// The view's border at the support in the real image, pixels (for pictures).
    pub outline_px: Vec<[f64; 2]>,
}

/// Which of the paper's variants (Table I) a [`Picker`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// The authors' GDI parameters, fixed k = 10, grasp only.
    Baseline,
    /// Tuned LCT/HCT, fixed k = 10, grasp only.
    GraspOptim,
    /// Tuned LCT/HCT and k from the regression, grasp only.
    GraspOptimAdaptive,
    /// GraspOptimAdaptive plus the clutter rule and push-to-move: the paper's method.
    DisperseGrasp,
    /// Disperse+Grasp with the project's improved rule and push (not in the paper): a grasp
    /// that just failed on an unchanged scene is not tried again (push instead), at most two
    /// consecutive pushes that move nothing, an object the image border cuts pulled into view
    /// before it is grasped, and a singulating push ([`dispick_push::SingulatingPush`]) instead
    /// of the push toward the freest point ([`PolicyParams::improved`]). It plans its grasps
    /// as Grasp-optim-adaptive does ([`grasp_optim_params`]).
    DisperseGraspPlus,
}

impl Variant {
    /// All five: the paper's four in its order, then the improved Disperse+Grasp.
    pub const ALL: [Variant; 5] = [
        Variant::Baseline,
        Variant::GraspOptim,
        Variant::GraspOptimAdaptive,
        Variant::DisperseGrasp,
        Variant::DisperseGraspPlus,
    ];

    /// The paper's four (Table I).
    pub const PAPER: [Variant; 4] = [
        Variant::Baseline,
        Variant::GraspOptim,
        Variant::GraspOptimAdaptive,
        Variant::DisperseGrasp,
    ];

    /// The kebab-case name used on the command line and in logs.
    pub fn name(&self) -> &'static str {
        match self {
            Variant::Baseline => "baseline",
            Variant::GraspOptim => "grasp-optim",
            Variant::GraspOptimAdaptive => "grasp-optim-adaptive",
            Variant::DisperseGrasp => "disperse-grasp",
            Variant::DisperseGraspPlus => "disperse-grasp-plus",
        }
    }

    /// Parses a kebab-case name.
    pub fn from_name(s: &str) -> Option<Variant> {
        Variant::ALL.into_iter().find(|v| v.name() == s)
    }
}

impl std::fmt::Display for Variant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A complete picking policy: clutter model, grasp planner, k estimator, push planner and the
/// Disperse+Grasp rule. Build one with [`Picker::builder`] or a variant constructor.
pub struct Picker {
    clutter: Box<dyn ClutterModel>,
    grasp: Box<dyn GraspPlanner>,
    estimator: Box<dyn ObjectCountEstimator>,
    push: Box<dyn PushPlanner>,
    params: PolicyParams,
    compute_clutter: bool,
    auto_workspace: Option<WorkspaceDetectParams>,
    plausibility: Option<PlausibilityParams>,
    robot: Option<crate::robot::RobotCell>,
    timer: Option<Box<dyn crate::robot::PickTimer>>,
    fill_holes: bool,
    topdown: Option<TopDownParams>,
    /// The last frame was planned on a top-down view (a tilted camera): with the `parallel`
    /// feature the clutter map is then not computed early on the camera frame (it would be
    /// dropped for the view's, a waste of a thread and of memory on large frames).
    last_on_view: bool,
    seed: u64,
    step: u64,
    consecutive_failures: usize,
    true_count: Option<usize>,
    /// The grasp of the last decision, until its outcome is reported.
    pending_grasp: Option<GraspCandidate>,
    /// Recent failed grasps (centre, camera-frame point, surface depth, decisions left).
    failed: Vec<FailedGrasp>,
    /// Consecutive pushes that moved nothing.
    idle_pushes: usize,
    consecutive_pushes: usize,
}

/// A grasp that failed, remembered while the scene around it does not change.
#[derive(Clone, Debug)]
struct FailedGrasp {
    center: Pixel,
    angle_rad: f64,
    point: dispick_core::Point3<f64>,
    depth_m: f64,
    ttl: u32,
}

/// Failed grasps are forgotten after this many decisions.
const FAILED_TTL: u32 = 6;
/// The scene counts as changed at a failed grasp when its centre depth moved more than this.
const CHANGED_DEPTH_M: f64 = 0.01;

impl std::fmt::Debug for Picker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Picker")
            .field("params", &self.params)
            .field("seed", &self.seed)
            .field("step", &self.step)
            .field("consecutive_failures", &self.consecutive_failures)
            .finish_non_exhaustive()
    }
}

/// Builder of a [`Picker`]; every component has a default.
pub struct PickerBuilder {
    clutter: Option<Box<dyn ClutterModel>>,
    grasp: Option<Box<dyn GraspPlanner>>,
    estimator: Option<Box<dyn ObjectCountEstimator>>,
    push: Option<Box<dyn PushPlanner>>,
    params: PolicyParams,
    compute_clutter: bool,
    auto_workspace: Option<WorkspaceDetectParams>,
    plausibility: Option<PlausibilityParams>,
    robot: Option<crate::robot::RobotCell>,
    timer: Option<Box<dyn crate::robot::PickTimer>>,
    fill_holes: bool,
    topdown: Option<TopDownParams>,
    seed: u64,
}

impl PickerBuilder {
    /// Uses this clutter model (default: Feature Congestion with the reference parameters).
    pub fn clutter_model(mut self, m: impl ClutterModel + 'static) -> Self {
        self.clutter = Some(Box::new(m));
        self
    }

    /// Uses this grasp planner (default: the optimised GDI planner).
    pub fn grasp_planner(mut self, g: impl GraspPlanner + 'static) -> Self {
        self.grasp = Some(Box::new(g));
        self
    }

    /// Uses this object-count estimator (default: the k regression).
    pub fn estimator(mut self, e: impl ObjectCountEstimator + 'static) -> Self {
        self.estimator = Some(Box::new(e));
        self
    }

    /// Uses this push planner (default: freest-point push).
    pub fn push_planner(mut self, p: impl PushPlanner + 'static) -> Self {
        self.push = Some(Box::new(p));
        self
    }

    /// Decision-rule parameters (default: [`PolicyParams::default`], Disperse+Grasp).
    pub fn policy(mut self, p: PolicyParams) -> Self {
        self.params = p;
        self
    }

    /// Compute the clutter map even when the rule does not need it (for traces; default true).
    pub fn compute_clutter(mut self, on: bool) -> Self {
        self.compute_clutter = on;
        self
    }

    /// Detect the workspace (bin or tray interior, or the visible table) on every frame that
    /// comes without one ([`dispick_core::detect_workspace`]); default off.
    pub fn auto_workspace(mut self, params: Option<WorkspaceDetectParams>) -> Self {
        self.auto_workspace = params;
        self
    }

    /// Plausibility checks run before planning ([`dispick_core::assess_frame`]); default on
    /// with [`PlausibilityParams::default`], `None` turns them off.
    pub fn plausibility(mut self, params: Option<PlausibilityParams>) -> Self {
        self.plausibility = params;
        self
    }

    /// Turns decisions into robot motion with this cell (see [`crate::robot`]); an unreachable
    /// grasp then gives way to the next reachable candidate in ranking order.
    pub fn robot(mut self, cell: crate::robot::RobotCell) -> Self {
        self.robot = Some(cell);
        self
    }

    /// Times picks with this model, for a rule that weighs robot time
    /// ([`PolicyParams::quick_margin_s`]; without that option the timer is never asked).
    pub fn pick_timer(mut self, timer: impl crate::robot::PickTimer + 'static) -> Self {
        self.timer = Some(Box::new(timer));
        self
    }

    /// Compute the clutter map on a colour image whose depth holes are filled from the nearest
    /// pixel with depth ([`dispick_core::fill_colour_holes`]); default off. Only the clutter
    /// side: grasps and pushes keep missing depth as unknown.
    pub fn fill_colour_holes(mut self, on: bool) -> Self {
        self.fill_holes = on;
        self
    }

    /// Plan on a virtual top-down view along the support normal when the support plane is
    /// tilted more than `min_tilt_deg` against the optical axis ([`TopDownView`]); default on
    /// with [`TopDownParams::default`] (30°), `None` always plans along the camera axis. Needs
    /// a plane background (the default).
    pub fn topdown_view(mut self, params: Option<TopDownParams>) -> Self {
        self.topdown = params;
        self
    }

    /// Base seed of every random choice.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// The picker; errors when a parameter is invalid.
    pub fn build(self) -> Result<Picker> {
        self.params.validate().map_err(|e| e.within("policy"))?;
        if let Some(p) = &self.auto_workspace {
            p.validate().map_err(|e| e.within("auto_workspace"))?;
        }
        if let Some(p) = &self.topdown {
            p.validate().map_err(|e| e.within("topdown_view"))?;
        }
        let clutter = match self.clutter {
            Some(c) => c,
            None => Box::new(dispick_clutter::FeatureCongestion::new(Default::default())?),
        };
        let grasp = match self.grasp {
            Some(g) => g,
            None => Box::new(dispick_grasp::GdiPlanner::new(Default::default())?),
        };
        let estimator = match self.estimator {
            Some(e) => e,
            None => Box::new(dispick_kestimate::KModel::default()),
        };
        let push = match self.push {
            Some(p) => p,
            None => Box::new(dispick_push::FreestPointPush::new(Default::default())?),
        };
        Ok(Picker {
            clutter,
            grasp,
            estimator,
            push,
            params: self.params,
            compute_clutter: self.compute_clutter,
            auto_workspace: self.auto_workspace,
            plausibility: self.plausibility,
            robot: self.robot,
            timer: self.timer,
            fill_holes: self.fill_holes,
            topdown: self.topdown,
            last_on_view: false,
            seed: self.seed,
            step: 0,
            consecutive_failures: 0,
            true_count: None,
            pending_grasp: None,
            failed: Vec::new(),
            idle_pushes: 0,
            consecutive_pushes: 0,
        })
    }
}

/// The GDI parameters of the optimised variants (Grasp-optim, Grasp-optim-adaptive and both
/// Disperse+Grasp variants): the gripper-consistent collision screen
/// ([`dispick_grasp::Screen::Fitted`]) — the opening fitted to the object at fingertip height,
/// the finger footprints and the palm checked at the depth the fingertips reach — and an object
/// mask 5 mm above the support (10 mm hid the 8–10 mm scissors). The paper's LCT/HCT pair only
/// matters for [`dispick_grasp::Screen::Paper`] (the Baseline and the Fig. 7 sweep). Measured
/// in docs/EXPERIMENTS.md ("Grasp success in clutter").
pub fn grasp_optim_params() -> dispick_grasp::GdiParams {
    dispick_grasp::GdiParams {
        lct: dispick_grasp::Lct::Metres(0.045),
        hct_m: 0.005,
        screen: dispick_grasp::Screen::Fitted(dispick_grasp::FittedScreen::default()),
        ..dispick_grasp::GdiParams::default()
    }
}

/// The seed mixer of the workspace (per-step seeds from (base seed, step)).
pub use dispick_core::mix_seed;

impl Picker {
    /// A builder with every default component.
    pub fn builder() -> PickerBuilder {
        PickerBuilder {
            clutter: None,
            grasp: None,
            estimator: None,
            push: None,
            params: PolicyParams::default(),
            compute_clutter: true,
            auto_workspace: None,
            plausibility: Some(PlausibilityParams::default()),
            robot: None,
            timer: None,
            fill_holes: false,
            topdown: Some(TopDownParams::default()),
            seed: 0,
        }
    }

    /// The paper's variant `v` with the project's default (calibrated where calibrated)
    /// parameters: [`crate::config::PickerConfig::preset`]`(v).build(seed)`, where the presets
    /// are written down.
    pub fn variant(v: Variant, seed: u64) -> Result<Picker> {
        crate::config::PickerConfig::preset(v)
            .build(seed)
            .map_err(|e| Error::from(dispick_core::ParamError::new("variant", e)))
    }

    /// The decision-rule parameters.
    pub fn params(&self) -> &PolicyParams {
        &self.params
    }

    /// Consecutive failed grasps reported so far.
    pub fn consecutive_failures(&self) -> usize {
        self.consecutive_failures
    }

    /// Tells the estimator the true object count of the next frames (simulation only; used by
    /// the `Exact` estimator of the k ablation).
    pub fn set_true_count(&mut self, n: Option<usize>) {
        self.true_count = n;
    }

    /// Resets the failure counter and the step counter (a new heap), keeping the base seed.
    pub fn reset(&mut self) {
        self.consecutive_failures = 0;
        self.step = 0;
        self.pending_grasp = None;
        self.failed.clear();
        self.idle_pushes = 0;
        self.consecutive_pushes = 0;
    }

    /// Forgets failed grasps whose surroundings changed or that are old; ranks candidates that
    /// repeat a remembered one last (stable). Returns how many were moved and how many of the
    /// leading candidates are repeats.
    fn demote_repeats(
        &mut self,
        frame: &RgbdFrame,
        candidates: &mut Vec<GraspCandidate>,
    ) -> (usize, usize) {
        let depth = frame.depth();
        self.failed.retain_mut(|f| {
            f.ttl = f.ttl.saturating_sub(1);
            let now = f
                .center
                .to_index(frame.width(), frame.height())
                .and_then(|(u, v)| depth.median_around(u, v, 1));
            f.ttl > 0 && now.is_some_and(|z| (z as f64 - f.depth_m).abs() <= CHANGED_DEPTH_M)
        });
        if !self.params.avoid_repeats || self.failed.is_empty() {
            return (0, 0);
        }
        let r = self.params.repeat_radius_m;
        let same_axis = |a: f64, b: f64| match self.params.repeat_angle_deg {
            None => true,
            Some(max) => {
                // Closing axes are lines: compare angles modulo 180°.
                let d = (a - b).rem_euclid(std::f64::consts::PI);
                d.min(std::f64::consts::PI - d).to_degrees() <= max
            }
        };
        let is_repeat = |c: &GraspCandidate| {
            self.failed.iter().any(|f| {
                (c.point_camera_m - f.point).norm() <= r && same_axis(c.angle_rad, f.angle_rad)
            })
        };
        let (fresh, repeats): (Vec<GraspCandidate>, Vec<GraspCandidate>) =
            candidates.drain(..).partition(|c| !is_repeat(c));
        let leading = if fresh.is_empty() { repeats.len() } else { 0 };
        let moved = repeats.len();
        candidates.extend(fresh);
        candidates.extend(repeats);
        (moved, leading)
    }

    /// The first of `candidates` (ranking order, repeats left out) that the improved rule
    /// would grasp without a push: footprints free, plates on steep sides around one surface
    /// (when the planner tests it), its object inside the image, one object between the plates
    /// (`free_grasp_before_push`).
    fn free_grasp(
        &self,
        frame: &RgbdFrame,
        candidates: &[GraspCandidate],
    ) -> Result<Option<usize>> {
        let Some(g) = self.params.clear_gdi else {
            return Ok(None);
        };
        for (j, c) in candidates.iter().enumerate() {
            if c.gdi >= g
                && c.fits_sides != Some(false)
                && !self.closes_on_two(c)
                && !self.cut_by_border(frame, c)?
            {
                return Ok(Some(j));
            }
        }
        Ok(None)
    }

    /// Whether the rule pulls `c`'s object into view first (`pull_border_cut`): centred within
    /// `pull_border_within_m` of the image border on an object the border cuts.
    fn cut_by_border(&self, frame: &RgbdFrame, c: &GraspCandidate) -> Result<bool> {
        Ok(self.params.pull_border_cut && border_cut(frame, c, self.params.pull_border_within_m)?)
    }

    /// Whether `c`'s plates would close on a second object over the rule's threshold
    /// (`push_two_objects`).
    fn closes_on_two(&self, c: &GraspCandidate) -> bool {
        matches!(
            (self.params.push_two_objects, c.second_object_share),
            (Some(t), Some(share)) if share > t
        )
    }

    /// The robot cell, when decisions are turned into robot motion.
    pub fn robot_cell(&self) -> Option<&crate::robot::RobotCell> {
        self.robot.as_ref()
    }

    /// Sets or removes the robot cell (see [`PickerBuilder::robot`]).
    pub fn set_robot(&mut self, cell: Option<crate::robot::RobotCell>) {
        self.robot = cell;
    }

    /// Sets or removes the pick timer (see [`PickerBuilder::pick_timer`]).
    pub fn set_pick_timer(&mut self, timer: Option<Box<dyn crate::robot::PickTimer>>) {
        self.timer = timer;
    }

    /// Turns colour hole filling for the clutter map on or off (see
    /// [`PickerBuilder::fill_colour_holes`]).
    pub fn set_fill_colour_holes(&mut self, on: bool) {
        self.fill_holes = on;
    }

    /// Turns the top-down view for tilted cameras on or off (see
    /// [`PickerBuilder::topdown_view`]).
    pub fn set_topdown_view(&mut self, params: Option<TopDownParams>) {
        self.topdown = params;
    }

    /// Turns workspace detection on or off (see [`PickerBuilder::auto_workspace`]).
    pub fn set_auto_workspace(&mut self, params: Option<WorkspaceDetectParams>) {
        self.auto_workspace = params;
    }

    /// The frame checks, the workspace detection and a tilted camera's top-down view.
    fn prepare(&self, frame: &RgbdFrame) -> Result<Prepared> {
        let mut warnings = Vec::new();
        let quality = match &self.plausibility {
            Some(p) => {
                let (q, w) = dispick_core::assess_frame(frame, p)?;
                warnings.extend(w);
                Some(q)
            }
            None => None,
        };
        let mut detected = None;
        let mut restricted = None;
        if let (Some(p), None) = (&self.auto_workspace, frame.workspace()) {
            match frame.clone().with_detected_workspace(p) {
                Ok((f, d)) => {
                    detected = Some(d);
                    restricted = Some(f);
                }
                Err(Error::EmptyScene(m)) => warnings.push(Warning::new(
                    "no_workspace",
                    format!("workspace detection failed ({m}); planning on the whole frame"),
                )),
                Err(e) => return Err(e),
            }
        }
        // A camera looking at the support at a slant: plan on the view along the normal.
        let view = match &self.topdown {
            Some(p) => topdown_view(
                restricted.as_ref().unwrap_or(frame),
                p,
                quality.and_then(|q| q.plane_tilt_deg),
                &mut warnings,
            )?,
            None => None,
        };
        Ok(Prepared {
            quality,
            warnings,
            detected,
            restricted,
            view,
        })
    }

    /// The clutter map of a frame's colour image (holes filled first when asked), without the
    /// model's component maps: the decision uses the map alone, and the components would be
    /// held through grasp planning (three image-sized maps).
    fn clutter_of(&self, frame: &RgbdFrame) -> Result<ClutterMap> {
        let map = if self.fill_holes {
            let (rgb, _) = dispick_core::fill_colour_holes(frame.rgb(), frame.depth())?;
            self.clutter.clutter_map(&rgb)
        } else {
            self.clutter.clutter_map(frame.rgb())
        };
        map.map(ClutterMap::without_components)
    }

    /// Decides on `frame` and returns the decision with its trace.
    ///
    /// Errors: [`Error::Implausible`] when the plausibility checks reject the frame, else the
    /// components' errors.
    pub fn decide_traced(&mut self, frame: &RgbdFrame) -> Result<(Decision, DecisionTrace)> {
        let t0 = Instant::now();
        let seed = mix_seed(self.seed, self.step);
        self.step += 1;
        let mut timing = StageTimings::default();

        let needs_clutter = self.compute_clutter || self.params.disperse;
        // The frame checks and the workspace detection read depth; the clutter map reads colour
        // (and depth for hole filling) of the same pixels: with the `parallel` feature the two
        // run side by side. A tilted camera's top-down view replaces the frame, and its clutter
        // map is then computed after (the early one is dropped; after a frame planned on a view
        // the early map is not started).
        // The checks, the detection and the view work on a clone (sharing colour and depth):
        // what they cache on it, the real frame's support, goes when a view replaces the frame.
        let own = frame.clone();
        let ((prepared, prep_ms), early) = join(
            || {
                let t = Instant::now();
                let p = self.prepare(&own);
                (p, ms(t))
            },
            || {
                (cfg!(feature = "parallel") && needs_clutter && !self.last_on_view).then(|| {
                    let t = Instant::now();
                    let m = self.clutter_of(frame);
                    (m, ms(t))
                })
            },
        );
        let Prepared {
            quality,
            mut warnings,
            detected,
            restricted,
            view,
        } = prepared?;
        self.last_on_view = view.is_some();
        // The real camera's intrinsics are all the rest needs of the real frame once a view
        // replaces it: the real frame's support and the frame restricted to the detected
        // workspace (its mask) are dropped then, before the view's clutter map.
        let real_k = *frame.intrinsics();
        let kept = match &view {
            Some(_) => {
                drop((own, restricted));
                None
            }
            None => Some(restricted.unwrap_or(own)),
        };
        let frame = match (&view, &kept) {
            (Some(v), _) => v.frame(),
            (None, Some(f)) => f,
            (None, None) => frame,
        };
        timing.workspace_ms = prep_ms;

        let clutter_map = match early {
            Some((m, t)) if view.is_none() => {
                timing.clutter_ms = t;
                Some(Arc::new(m?))
            }
            _ if needs_clutter => {
                let t = Instant::now();
                let m = self.clutter_of(frame)?;
                timing.clutter_ms = ms(t);
                Some(Arc::new(m))
            }
            _ => None,
        };
        let global = match (&clutter_map, frame.workspace()) {
            (Some(m), Some(ws)) => Some(m.global_in(ws)?),
            (Some(m), None) => Some(m.global()),
            (None, _) => None,
        };

        let t = Instant::now();
        let area_fraction = self.grasp.object_area_fraction(frame)?;
        let obs = SceneObservation {
            area_fraction,
            global_clutter: global.unwrap_or(0.0),
            true_count: self.true_count,
        };
        let k = self.estimator.estimate(&obs).max(1);
        let mut candidates = if area_fraction > 0.0 {
            self.grasp.plan(frame, &PlanContext { k, seed })?
        } else {
            Vec::new()
        };
        let (repeats_demoted, leading_repeats) = self.demote_repeats(frame, &mut candidates);
        timing.grasp_ms = ms(t);

        let n_local = self.params.top_n.min(candidates.len());
        let local_clutter = match &clutter_map {
            Some(m) => candidates[..n_local]
                .iter()
                .map(|c| m.local_disc(c.center, 0.5 * c.opening_px))
                .collect::<Result<Vec<f64>>>()?,
            None => Vec::new(),
        };

        let gdi: Vec<f64> = candidates[..n_local].iter().map(|c| c.gdi).collect();
        // Robot time of the top N, in the real camera's frame (a top-down view's candidates
        // mapped back), for the quick choice; unknown (never the quicker grasp) for an object
        // the image border cuts: the quicker picks lie toward the arm, where the border cuts
        // objects, and such grasps failed a third of the time when the rule took them for time.
        let pick_s: Vec<f64> = match (&self.timer, self.params.quick_margin_s) {
            (Some(timer), Some(_)) => {
                let mut t = Vec::with_capacity(n_local);
                for c in &candidates[..n_local] {
                    if border_cut(frame, c, f64::INFINITY)? {
                        t.push(f64::NAN);
                        continue;
                    }
                    let real = match &view {
                        Some(v) => v.map_grasp(c, &real_k).ok().map(|m| m.0),
                        None => Some(c.clone()),
                    };
                    t.push(
                        real.and_then(|c| timer.pick_seconds(&c, &real_k))
                            .filter(|t| t.is_finite())
                            .unwrap_or(f64::NAN),
                    );
                }
                t
            }
            (None, Some(_)) => {
                warnings.push(Warning::new(
                    "no_pick_timer",
                    "policy.quick_margin_s is set but the picker has no pick timer \
                     (PickerBuilder::pick_timer): the rule's own choice stands",
                ));
                Vec::new()
            }
            (_, None) => Vec::new(),
        };
        let points_m: Vec<[f64; 3]> = if pick_s.is_empty() {
            Vec::new()
        } else {
            candidates[..n_local]
                .iter()
                .map(|c| [c.point_camera_m.x, c.point_camera_m.y, c.point_camera_m.z])
                .collect()
        };
        let (mut choice, mut reason) = choose_with(
            &self.params,
            &RuleInput {
                has_objects: area_fraction > 0.0,
                n_candidates: candidates.len(),
                global: global.unwrap_or(f64::INFINITY),
                local: &local_clutter,
                gdi: &gdi,
                leading_repeats,
                consecutive_failures: self.consecutive_failures,
                idle_pushes: self.idle_pushes,
                consecutive_pushes: self.consecutive_pushes,
                pick_s: &pick_s,
                points_m: &points_m,
            },
        );
        // An object the image border cuts is pulled into view before it is grasped.
        let mut grasp_instead = 0;
        if let Choice::Grasp(i) = choice
            && self.params.disperse
            && self.idle_pushes == 0
            && self.consecutive_pushes < MAX_BORDER_PULLS
            && self.cut_by_border(frame, &candidates[i])?
        {
            (choice, reason, grasp_instead) = (Choice::Push(Some(i)), Reason::BorderCut, i);
        }
        // A grasp that would close on two objects: push them apart first.
        if let Choice::Grasp(i) = choice
            && self.params.disperse
            && self.consecutive_pushes == 0
            && self.closes_on_two(&candidates[i])
        {
            (choice, reason, grasp_instead) = (Choice::Push(Some(i)), Reason::TwoObjects, i);
        }
        // A push chosen for want of a clean grasp among the top N waits while a candidate
        // further down needs none.
        if let Choice::Push(Some(_)) = choice
            && self.params.free_grasp_before_push
            && matches!(
                reason,
                Reason::SparseBlocked
                    | Reason::AllCluttered
                    | Reason::BorderCut
                    | Reason::TwoObjects
            )
            && let Some(j) =
                self.free_grasp(frame, &candidates[..candidates.len() - repeats_demoted])?
        {
            (choice, reason) = (Choice::Grasp(j), Reason::FreeGraspFirst);
        }
        self.pending_grasp = None;
        let (mut decision, mut chosen) = match choice {
            Choice::Done => (Decision::Done, None),
            Choice::Grasp(i) => {
                self.pending_grasp = Some(candidates[i].clone());
                (Decision::Grasp(candidates[i].clone()), Some(i))
            }
            Choice::Push(from) => {
                let t = Instant::now();
                // Where to push from: the chosen candidate, then the other top-N ones (a push
                // with no room behind the chosen object for the closed fingers stops on
                // contact and moves nothing, and the unchanged scene would plan it again);
                // with no candidate, the centre of each object region, largest first.
                let origins: Vec<(Option<usize>, Result<Pixel>)> = match from {
                    // The pull is for that object only.
                    Some(i0) if matches!(reason, Reason::BorderCut | Reason::TwoObjects) => {
                        vec![(Some(i0), Ok(candidates[i0].center))]
                    }
                    Some(i0) => {
                        let n = self.params.top_n.min(candidates.len());
                        std::iter::once(i0)
                            .chain((0..n).filter(|&j| j != i0))
                            .map(|j| (Some(j), Ok(candidates[j].center)))
                            .collect()
                    }
                    None => match object_origins(frame, MAX_OBJECT_ORIGINS) {
                        Ok(o) => o.into_iter().map(|p| (None, Ok(p))).collect(),
                        Err(e) => vec![(None, Err(e))],
                    },
                };
                let (from, plan) = first_safe_push(self.push.as_ref(), frame, origins);
                timing.push_ms = ms(t);
                match plan {
                    Ok(plan) => (Decision::Push(plan), from),
                    // No push can be planned (no free space, an origin the push planner refuses,
                    // objects too low for its mask): grasp the best candidate instead, or stop
                    // when there is none — never end the run on a push that cannot be planned.
                    Err(_) if !candidates.is_empty() => {
                        reason = Reason::PushUnplannable;
                        let j = grasp_instead;
                        self.pending_grasp = Some(candidates[j].clone());
                        (Decision::Grasp(candidates[j].clone()), Some(j))
                    }
                    // Nothing to grasp and the push planner refuses every origin (no room
                    // behind an object cut by the image edge, no free space): stop.
                    Err(Error::EmptyScene(_)) => {
                        reason = Reason::PushUnplannable;
                        (Decision::Done, None)
                    }
                    Err(Error::Component(e))
                        if e.downcast_ref::<dispick_push::PushError>().is_some() =>
                    {
                        reason = Reason::PushUnplannable;
                        (Decision::Done, None)
                    }
                    Err(e) => return Err(e),
                }
            }
        };
        // Back to the real camera: candidates, decision, and the grasp's 3D pose.
        let topdown = match &view {
            Some(v) => {
                let k = &real_k;
                for c in candidates.iter_mut() {
                    *c = v.map_grasp(c, k)?.0;
                }
                let grasp = match &mut decision {
                    Decision::Grasp(c) => {
                        let (m, pose) = v.map_grasp(c, k)?;
                        *c = m;
                        Some(pose)
                    }
                    Decision::Push(p) => {
                        *p = v.map_push(p, k)?;
                        None
                    }
                    Decision::Done => None,
                };
                Some(TopDownTrace {
                    view: v.info(),
                    grasp,
                    outline_px: v.outline_in(k).iter().map(|p| [p.u, p.v]).collect(),
                })
            }
            None => None,
        };
        let robot = match &self.robot {
            Some(cell) => {
                let (mut plan, mut swap) =
                    robot_step(cell, &real_k, &decision, chosen, &candidates, &mut warnings)?;
                // A pull into view the robot cannot reach: the grasp it replaced.
                if reason == Reason::BorderCut && plan.as_ref().is_some_and(|p| !p.reachable) {
                    let j = grasp_instead;
                    (decision, chosen, reason) = (
                        Decision::Grasp(candidates[j].clone()),
                        Some(j),
                        Reason::PushUnplannable,
                    );
                    self.pending_grasp = Some(candidates[j].clone());
                    (plan, swap) =
                        robot_step(cell, &real_k, &decision, chosen, &candidates, &mut warnings)?;
                }
                if let Some(j) = swap {
                    decision = Decision::Grasp(candidates[j].clone());
                    self.pending_grasp = Some(candidates[j].clone());
                    chosen = Some(j);
                }
                plan
            }
            None => None,
        };
        timing.total_ms = ms(t0);
        let trace = DecisionTrace {
            reason,
            global_clutter: global,
            local_clutter,
            area_fraction,
            k,
            seed,
            candidates,
            chosen,
            consecutive_failures: self.consecutive_failures,
            repeats_demoted,
            timing,
            workspace: detected,
            quality,
            warnings,
            robot,
            topdown,
            clutter_map,
        };
        Ok((decision, trace))
    }
}

/// How many object regions a push with no candidate tries to start from.
const MAX_OBJECT_ORIGINS: usize = 4;

/// Most pulls into view in a row (`PolicyParams::pull_border_cut`).
const MAX_BORDER_PULLS: usize = 2;

/// True when `c` is centred within `within_m` of the image border (metres at the support's
/// depth there) on an object that reaches the border (the singulating push's test, with its
/// default tolerances).
fn border_cut(frame: &RgbdFrame, c: &GraspCandidate, within_m: f64) -> Result<bool> {
    let (w, h) = (frame.width() as f64, frame.height() as f64);
    let at = c.center;
    let d_px =
        at.u.min(at.v)
            .min(w - 1.0 - at.u)
            .min(h - 1.0 - at.v)
            .max(0.0);
    let z = at
        .to_index(frame.width(), frame.height())
        .map(|(u, v)| frame.support().map(|s| s.depth_at(u, v) as f64))
        .transpose()?
        .filter(|z| z.is_finite() && *z > 0.0)
        .unwrap_or(c.depth_m);
    if frame.intrinsics().pixels_to_metres(d_px, z) > within_m {
        return Ok(false);
    }
    let d = dispick_push::SingulateParams::default();
    Ok(dispick_push::image_border_cut(frame, at, d.free_tolerance_m, d.border_step_m)?.is_some())
}

/// Plans a push from each origin in turn and keeps the first safe plan (room behind the object
/// for the closed fingers); else the first plan at all; else the first error. Returns the
/// origin's candidate index with the plan.
fn first_safe_push(
    push: &dyn PushPlanner,
    frame: &RgbdFrame,
    origins: Vec<(Option<usize>, Result<Pixel>)>,
) -> (Option<usize>, Result<dispick_core::PushPlan>) {
    let mut fallback: Option<(Option<usize>, Result<dispick_core::PushPlan>)> = None;
    for (i, origin) in origins {
        let plan = origin.and_then(|o| push.plan(frame, o));
        if plan.as_ref().is_ok_and(|p| p.safe) {
            return (i, plan);
        }
        let replace = match &fallback {
            None => true,
            Some((_, f)) => f.is_err() && plan.is_ok(),
        };
        if replace {
            fallback = Some((i, plan));
        }
    }
    fallback.unwrap_or_else(|| {
        (
            None,
            Err(Error::EmptyScene("no object pixel to push from".into())),
        )
    })
}

/// Push origins when there is no candidate: for each connected region of object pixels (8-
/// connected), largest first, its pixel nearest to the region's centroid; at most `max`.
fn object_origins(frame: &RgbdFrame, max: usize) -> Result<Vec<Pixel>> {
    use imageproc::region_labelling::{Connectivity, connected_components};
    let mask = frame.object_mask(dispick_core::DEFAULT_OBJECT_HEIGHT_M)?;
    let (w, h) = (mask.width(), mask.height());
    let img = image::GrayImage::from_fn(w, h, |u, v| image::Luma([255 * mask.get(u, v) as u8]));
    let labels = connected_components(&img, Connectivity::Eight, image::Luma([0u8]));
    // Per label: pixel count and coordinate sums (label 0 is the background).
    let mut stats: Vec<(usize, f64, f64)> = Vec::new();
    for (u, v, l) in labels.enumerate_pixels() {
        let l = l.0[0] as usize;
        if l == 0 {
            continue;
        }
        if stats.len() < l {
            stats.resize(l, (0, 0.0, 0.0));
        }
        let s = &mut stats[l - 1];
        s.0 += 1;
        s.1 += u as f64;
        s.2 += v as f64;
    }
    if stats.is_empty() {
        return Err(Error::EmptyScene("no object pixel to push from".into()));
    }
    let mut order: Vec<usize> = (0..stats.len()).collect();
    // Largest first; equal sizes keep the label order (row-major first pixel).
    order.sort_by_key(|&i| std::cmp::Reverse(stats[i].0));
    order.truncate(max);
    let centroids: Vec<Pixel> = order
        .iter()
        .map(|&i| {
            Pixel::new(
                stats[i].1 / stats[i].0 as f64,
                stats[i].2 / stats[i].0 as f64,
            )
        })
        .collect();
    let mut best = vec![(f64::INFINITY, Pixel::new(0.0, 0.0)); order.len()];
    for (u, v, l) in labels.enumerate_pixels() {
        let l = l.0[0] as usize;
        let Some(k) = (l > 0)
            .then(|| order.iter().position(|&i| i == l - 1))
            .flatten()
        else {
            continue;
        };
        let p = Pixel::new(u as f64, v as f64);
        let d = p.distance(&centroids[k]);
        if d < best[k].0 {
            best[k] = (d, p);
        }
    }
    Ok(best.into_iter().map(|(_, p)| p).collect())
}

/// The top-down view of `frame` when its support plane is tilted more than
/// `p.min_tilt_deg` against the optical axis; `None` for top-down cameras, non-plane
/// backgrounds, or (with a warning) when the view cannot be rendered. The tilt is the
/// plausibility check's (`quality_tilt`, the whole frame's plane, so the view is used exactly
/// when `tilted_camera` is warned) when it ran, else that of `frame`'s own support plane; the
/// view is rendered along `frame`'s support plane (the one the planners use).
fn topdown_view(
    frame: &RgbdFrame,
    p: &TopDownParams,
    quality_tilt: Option<f64>,
    warnings: &mut Vec<Warning>,
) -> Result<Option<TopDownView>> {
    let Some(plane) = frame.support()?.plane().copied() else {
        return Ok(None);
    };
    let tilt = quality_tilt.unwrap_or_else(|| dispick_core::plane_tilt_deg(&plane));
    if tilt <= p.min_tilt_deg {
        return Ok(None);
    }
    match TopDownView::render(frame, &plane, p) {
        Ok(v) => {
            for w in warnings.iter_mut().filter(|w| w.code == "tilted_camera") {
                w.message = format!(
                    "the support is tilted {tilt:.0} degrees against the optical axis: planned \
                     on a top-down view along the support normal"
                );
            }
            Ok(Some(v))
        }
        Err(e) => {
            warnings.push(Warning::new(
                "topdown_failed",
                format!("no top-down view ({e}); planning along the camera axis"),
            ));
            Ok(None)
        }
    }
}

/// The robot side of `decision`: the plan, and the candidate to grasp instead when the chosen
/// one is unreachable.
fn robot_step(
    cell: &crate::robot::RobotCell,
    k: &dispick_core::CameraIntrinsics,
    decision: &Decision,
    chosen: Option<usize>,
    candidates: &[GraspCandidate],
    warnings: &mut Vec<Warning>,
) -> Result<(Option<crate::robot::RobotPlan>, Option<usize>)> {
    match decision {
        Decision::Done => Ok((None, None)),
        Decision::Push(p) => {
            let plan = cell.plan_push(p, chosen)?;
            if let Some(r) = &plan.reason {
                warnings.push(Warning::new("unreachable", format!("push: {r}")));
            }
            Ok((Some(plan), None))
        }
        Decision::Grasp(c) => {
            let first = match cell.plan_grasp(c, k, chosen) {
                Ok(p) if p.reachable => return Ok((Some(p), None)),
                Ok(p) => p,
                Err(e) => crate::robot::RobotPlan::unreachable(cell, chosen, e.to_string()),
            };
            let mut skipped = vec![(
                chosen.unwrap_or(0),
                first.reason.clone().unwrap_or_default(),
            )];
            for (j, cand) in candidates.iter().enumerate() {
                if Some(j) == chosen {
                    continue;
                }
                match cell.plan_grasp(cand, k, Some(j)) {
                    Ok(mut p) if p.reachable => {
                        warnings.push(Warning::new(
                            "unreachable_skipped",
                            format!(
                                "{} candidate(s) out of the robot's reach; grasping candidate {j}",
                                skipped.len()
                            ),
                        ));
                        p.skipped = skipped;
                        return Ok((Some(p), Some(j)));
                    }
                    Ok(p) => skipped.push((j, p.reason.unwrap_or_default())),
                    Err(e) => skipped.push((j, e.to_string())),
                }
            }
            warnings.push(Warning::new(
                "unreachable",
                format!(
                    "no candidate is within the robot's reach ({})",
                    first.reason.as_deref().unwrap_or("unknown")
                ),
            ));
            let mut p = first;
            p.skipped = skipped;
            Ok((Some(p), None))
        }
    }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

impl Policy for Picker {
    fn decide(&mut self, frame: &RgbdFrame) -> Result<Decision> {
        self.decide_traced(frame).map(|(d, _)| d)
    }

    fn report(&mut self, outcome: &Outcome) {
        match outcome {
            Outcome::GraspFailed => {
                self.consecutive_failures += 1;
                self.consecutive_pushes = 0;
                if let Some(c) = self.pending_grasp.take() {
                    self.failed.push(FailedGrasp {
                        center: c.center,
                        angle_rad: c.angle_rad,
                        point: c.point_camera_m,
                        depth_m: c.depth_m,
                        ttl: FAILED_TTL,
                    });
                }
            }
            Outcome::Grasped { .. } => {
                self.consecutive_failures = 0;
                self.idle_pushes = 0;
                self.consecutive_pushes = 0;
            }
            Outcome::Pushed { moved } => {
                self.consecutive_failures = 0;
                self.idle_pushes = if *moved { 0 } else { self.idle_pushes + 1 };
                self.consecutive_pushes += 1;
            }
            Outcome::PushFailed => {
                self.idle_pushes += 1;
                self.consecutive_pushes += 1;
            }
        }
        self.pending_grasp = None;
    }
}

/// What [`Picker::prepare`] found out about a frame.
struct Prepared {
    quality: Option<FrameQuality>,
    warnings: Vec<Warning>,
    detected: Option<DetectedWorkspace>,
    /// The frame with its detected workspace (`None`: the input frame as it came).
    restricted: Option<RgbdFrame>,
    view: Option<TopDownView>,
}

/// Both closures, on the rayon pool side by side with the `parallel` feature, one after the
/// other without it.
fn join<A: Send, B: Send>(a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
    #[cfg(feature = "parallel")]
    {
        rayon::join(a, b)
    }
    #[cfg(not(feature = "parallel"))]
    {
        let ra = a();
        (ra, b())
    }
}
