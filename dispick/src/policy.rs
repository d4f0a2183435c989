//! The Disperse+Grasp decision rule of the paper (§III-A-2), as a pure function.

use serde::{Deserialize, Serialize};

/// Thresholds and switches of the decision rule.
///
/// The paper does not publish `T_global` and `T_local`. The defaults were calibrated in the
/// simulator (camera 0.7 m above the table) by a 3 x 3 sweep with Disperse+Grasp on heaps
/// seeded apart from the evaluation seeds, 150 grasp attempts per cell (`dispick experiment
/// threshold-sweep --trials 150 --seed 7`, docs/EXPERIMENTS.md): `T_global = 2.75`,
/// `T_local = 8.0` had the most successful picks per hour (367 MPPH, GS_wm 94.7 % [89.8, 97.3],
/// 8 pushes per 150 grasps); every cell's GS_wm lies inside the others' intervals but one, and
/// the cells that push more lose time without gaining grasp success. The Feature Congestion
/// scale depends on the scene's textures and the camera: recalibrate for a real set-up.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PolicyParams {
    /// Below this global clutter score the scene is sparse: grasp the best candidate.
    pub t_global: f64,
    /// A candidate whose local clutter is below this is clear enough to grasp.
    pub t_local: f64,
    /// How many of the best candidates are checked for local clutter.
    pub top_n: usize,
    /// After this many consecutive failed grasps, push whatever the clutter.
    pub max_consecutive_failures: usize,
    /// Use the clutter rule and pushing at all (false = grasp-only variants).
    pub disperse: bool,
    /// Learn from a failed grasp: candidates within `repeat_radius_m` of a grasp that failed on
    /// a scene that has not changed there since (the depth at its centre moved less than 1 cm)
    /// go to the end of the ranking, and when every one of the top N is such a repeat the rule
    /// pushes (Disperse+Grasp) instead of trying the same grasp again. Off in the paper's rule.
    pub avoid_repeats: bool,
    /// Radius of "the same grasp", metres (camera frame).
    pub repeat_radius_m: f64,
    /// With `avoid_repeats`: a candidate only repeats a failed grasp when its closing axis is
    /// also within this many degrees of the failed one's (`None`: any axis — the centre alone
    /// decides). A grasp across the other axis of the same object is a different grasp.
    #[serde(default)]
    pub repeat_angle_deg: Option<f64>,
    /// After this many consecutive pushes that moved nothing, grasp the best candidate instead
    /// of pushing again (0 = no cap, the paper's rule).
    pub max_idle_pushes: usize,
    /// With the clutter rule: a top-N candidate also counts as locally clear when its GDI (the
    /// free share of the finger footprints) is at least this, whatever its colour clutter
    /// (`None` = colour clutter only, the paper's rule).
    pub clear_gdi: Option<f64>,
    /// With `clear_gdi`: in a sparse scene (global clutter below `t_global`) grasp the first of
    /// the top N whose footprints are free (GDI ≥ `clear_gdi`), and push when none is, instead
    /// of grasping the best whatever it touches (false = the paper's rule).
    #[serde(default)]
    pub sparse_needs_clear: bool,
    /// After this many consecutive pushes, grasp the best candidate instead of pushing again,
    /// or stop when there is none (0 = no cap, the paper's rule).
    #[serde(default)]
    pub max_consecutive_pushes: usize,
    /// With the clutter rule: when the chosen grasp's object reaches the image border (its
    /// depth segment runs off the camera's view, [`dispick_push::image_border_cut`]), push it
    /// into view first ([`Reason::BorderCut`]; the singulating push pulls it in from past the
    /// border) — at most twice in a row, and not right after a push that moved nothing. A
    /// grasp on the part of an object the camera sees closes far from its centre of mass:
    /// in the simulator such grasps failed 60 % of the time (docs/EXPERIMENTS.md). Off in the
    /// paper's rule.
    #[serde(default)]
    pub pull_border_cut: bool,
    /// With `pull_border_cut`: only a grasp centred within this distance of the image border
    /// is replaced by a pull (metres on the support; the camera sees little of such an object).
    /// Grasps farther in fail little more often than others: in the simulator (8000 attempts
    /// of Grasp-optim-adaptive and Disperse+Grasp+ at the development seeds 101 and 102, camera
    /// at 0.7 m) grasps centred 0–3.4 cm from the image border failed 79 % of the time,
    /// 3.4–4.5 cm 27 %, 4.5–5.7 cm 17 %, 5.7–6.8 cm 13 % and beyond 7 cm 4–5 %, while a pull
    /// costs about three quarters of a grasp's robot time (docs/EXPERIMENTS.md).
    #[serde(default = "default_pull_border_within")]
    pub pull_border_within_m: f64,
    /// With the clutter rule: when the chosen grasp's plates would close on a second object —
    /// more than this share of the surface between them belongs to another depth-connected
    /// segment ([`dispick_core::GraspCandidate::second_object_share`], measured by the GDI
    /// planner's fitted screen) — push that object apart from its neighbour first
    /// ([`Reason::TwoObjects`]), once, not right after another push (`None` = off, the
    /// paper's rule).
    #[serde(default)]
    pub push_two_objects: Option<f64>,
    /// With `clear_gdi`: before a push chosen for want of a clean grasp among the top N
    /// ([`Reason::SparseBlocked`], [`Reason::AllCluttered`], [`Reason::BorderCut`],
    /// [`Reason::TwoObjects`]), grasp the best-ranked candidate anywhere in the ranking that
    /// needs no push — footprints free (GDI ≥ `clear_gdi`), the plates on steep sides around
    /// one surface (`GraspCandidate::fits_sides`, when the planner tests it), not a repeat of
    /// a grasp that just failed, its object not cut by the image border (with
    /// `pull_border_cut`), no second object between the plates (with `push_two_objects`) — and
    /// push only when there is none ([`Reason::FreeGraspFirst`]): grasping the other objects
    /// often frees the blocked one, and a push costs about 60 % of a pick's robot time. Off by
    /// default and in `improved()`: on the development heaps (seeds 101–104, Disperse+Grasp+,
    /// 2000 attempts each) it took a fifth of the pushes away, GS 96.81 → 96.63 %, MPPH
    /// 375.0 → 375.8 — the grasps it chose succeeded 86–93 % of the time (docs/EXPERIMENTS.md,
    /// session 22). False = the paper's rule, which looks at the top N only.
    #[serde(default)]
    pub free_grasp_before_push: bool,
    /// With `clear_gdi` and a pick timer ([`crate::PickerBuilder::pick_timer`]): when the
    /// rule grasps a candidate whose footprints are free (GDI ≥ `clear_gdi`), another such
    /// candidate among the top N that the robot picks at least this many seconds sooner is
    /// grasped instead (the quickest of them; repeats of a failed grasp never). Among grasps
    /// the screen finds equally free, the one nearer the arm's path costs less robot time.
    /// Setting it without `clear_gdi` is an error; without a timer every decision's trace
    /// warns (`no_pick_timer`) and the rule's choice stands. Off in every preset: in the
    /// simulator (margin 0.6 s) picks got 0.1–0.2 s shorter and Disperse+Grasp+'s grasp
    /// success fell 0.4–2.2 points over four development seeds (pooled 96.81 → 95.74 %) for
    /// one pick an hour more (docs/EXPERIMENTS.md, session 23). `None` = off (the paper's
    /// rule, which knows nothing of the robot).
    #[serde(default)]
    pub quick_margin_s: Option<f64>,
    /// With `quick_margin_s`: the quicker candidate must lie at least this far from the rule's
    /// choice (metres, camera frame) — another object, not the same one closed at another
    /// angle: grasps on the same object differ in pick time mostly by the wrist's turn, and
    /// there the ranking's choice of angle is worth more than the seconds (swaps without this
    /// distance doubled the empty closes in the simulator, docs/EXPERIMENTS.md, session 23).
    #[serde(default = "default_quick_apart")]
    pub quick_apart_m: f64,
}

fn default_quick_apart() -> f64 {
    0.05
}

fn default_pull_border_within() -> f64 {
    0.05
}

impl Default for PolicyParams {
    fn default() -> Self {
        PolicyParams {
            t_global: 2.75,
            t_local: 8.0,
            top_n: 3,
            max_consecutive_failures: 3,
            disperse: true,
            avoid_repeats: false,
            repeat_radius_m: 0.025,
            repeat_angle_deg: None,
            max_idle_pushes: 0,
            clear_gdi: None,
            sparse_needs_clear: false,
            max_consecutive_pushes: 0,
            pull_border_cut: false,
            pull_border_within_m: default_pull_border_within(),
            push_two_objects: None,
            free_grasp_before_push: false,
            quick_margin_s: None,
            quick_apart_m: default_quick_apart(),
        }
    }
}

impl PolicyParams {
    /// The improved rule of [`crate::Variant::DisperseGraspPlus`]: the paper's thresholds, plus
    /// a candidate whose finger footprints are free (GDI ≥ 99 with the fitted screen) counts as
    /// clear whatever its colour clutter, no repeat of a grasp that just failed on an unchanged
    /// scene (the same centre within 2.5 cm and the same closing axis within 30°: across the
    /// other axis it is a different grasp — slips 32 → 25 and 37 → 30 on the same heaps at
    /// seeds 0 and 2, docs/EXPERIMENTS.md), at most two consecutive pushes that move nothing
    /// and three pushes in a row, and
    /// in a sparse scene a grasp only when its footprints are free (a push otherwise), and an
    /// object the image border cuts pulled into view before a grasp within 5 cm of the border
    /// (`pull_border_cut`: GS 96.2 / 95.9 → 96.9 / 96.5 % at the development seeds 101 / 102,
    /// docs/EXPERIMENTS.md), and two objects a grasp would close on pushed apart first when
    /// more than a tenth of the surface between the plates lies on the second
    /// (`push_two_objects`: multi-picks 21 / 25 → 18 / 21 at 101 / 102; such grasps lifted two
    /// objects 29 % of the time above 0.10 and 10 % at 0.05–0.10, against 0.9 % for the
    /// others). Why:
    /// grasps chosen in sparse scenes with a blocked footprint succeeded 5 of 22 times under
    /// the paper's rule (docs/EXPERIMENTS.md); and over the logged
    /// attempts the colour-only local clutter does not predict a failure (ROC AUC 0.41–0.43,
    /// docs/EXPERIMENTS.md), while a blocked footprint is a collision by construction.
    pub fn improved() -> Self {
        PolicyParams {
            avoid_repeats: true,
            repeat_angle_deg: Some(30.0),
            max_idle_pushes: 2,
            clear_gdi: Some(99.0),
            sparse_needs_clear: true,
            max_consecutive_pushes: 3,
            pull_border_cut: true,
            push_two_objects: Some(0.10),
            ..Default::default()
        }
    }

    /// Parameters of the grasp-only variants (never push).
    pub fn grasp_only() -> Self {
        PolicyParams {
            disperse: false,
            ..Default::default()
        }
    }

    /// Checks the fields; the error names the field, like every other parameter struct of
    /// the workspace.
    pub fn validate(&self) -> Result<(), dispick_core::ParamError> {
        use dispick_core::ParamError;
        for (name, t) in [("t_global", self.t_global), ("t_local", self.t_local)] {
            if !t.is_finite() {
                return Err(ParamError::new(name, format!("must be finite, got {t}")));
            }
        }
        for (name, n) in [
            ("top_n", self.top_n),
            ("max_consecutive_failures", self.max_consecutive_failures),
        ] {
            if n == 0 {
                return Err(ParamError::new(name, "must be at least 1, got 0"));
            }
        }
        ParamError::check_non_negative("repeat_radius_m", self.repeat_radius_m)?;
        ParamError::check_non_negative("pull_border_within_m", self.pull_border_within_m)?;
        ParamError::check_non_negative("quick_apart_m", self.quick_apart_m)?;
        if let Some(a) = self.repeat_angle_deg
            && !(a.is_finite() && (0.0..=90.0).contains(&a))
        {
            return Err(ParamError::new(
                "repeat_angle_deg",
                format!("must be in [0, 90] degrees, got {a}"),
            ));
        }
        if let Some(t) = self.push_two_objects
            && !(t.is_finite() && (0.0..=1.0).contains(&t))
        {
            return Err(ParamError::new(
                "push_two_objects",
                format!("must be a share in [0, 1], got {t}"),
            ));
        }
        if let Some(m) = self.quick_margin_s
            && !(m.is_finite() && m >= 0.0)
        {
            return Err(ParamError::new(
                "quick_margin_s",
                format!("must be finite and not negative, got {m} s"),
            ));
        }
        if self.quick_margin_s.is_some() && self.clear_gdi.is_none() {
            return Err(ParamError::new(
                "quick_margin_s",
                "needs clear_gdi: the quick choice is among candidates with free footprints",
            ));
        }
        if let Some(g) = self.clear_gdi
            && !(g.is_finite() && (0.0..=100.0).contains(&g))
        {
            return Err(ParamError::new(
                "clear_gdi",
                format!("must be a percentage in [0, 100], got {g}"),
            ));
        }
        Ok(())
    }
}

/// Why the rule chose what it chose (logged in every trace).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reason {
    /// No object pixels: the workspace is empty.
    Empty,
    /// Grasp-only variant: the best candidate.
    GraspOnly,
    /// Global clutter below `t_global`: the best candidate.
    SparseScene,
    /// One of the top N is locally clear: the least cluttered of them.
    LocallyClear,
    /// Every top candidate sits in clutter: push from the best one.
    AllCluttered,
    /// Too many consecutive failed grasps: push.
    RepeatedFailures,
    /// Objects but no candidate: push from an object pixel.
    NoCandidate,
    /// Objects but no candidate and pushing is disabled: nothing to do.
    NoCandidateNoPush,
    /// Every top candidate repeats a grasp that just failed on the unchanged scene: push.
    RepeatsOnly,
    /// The last pushes moved nothing: grasp the best candidate rather than push again (or stop
    /// when there is none).
    IdlePushes,
    /// The rule chose a push but none could be planned: the best candidate instead (or stop when
    /// there is none).
    PushUnplannable,
    /// Sparse scene, but every top candidate's finger footprints touch something: push.
    SparseBlocked,
    /// The last pushes reached `max_consecutive_pushes`: grasp the best candidate (or stop
    /// when there is none).
    PushCap,
    /// The chosen grasp's object runs off the image: push it into view first
    /// (`pull_border_cut`).
    BorderCut,
    /// The chosen grasp would close on a second object: push them apart first
    /// (`push_two_objects`).
    TwoObjects,
    /// The rule chose a push, but a candidate further down the ranking needs none: grasp it
    /// first (`free_grasp_before_push`).
    FreeGraspFirst,
}

/// What the rule decided.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Choice {
    /// Grasp candidate `i` of the ranked list.
    Grasp(usize),
    /// Push from candidate `i` (`None`: from an object pixel, there is no candidate).
    Push(Option<usize>),
    /// Stop.
    Done,
}

/// What the rule sees of a decision besides the parameters.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RuleInput<'a> {
    /// Object pixels present.
    pub has_objects: bool,
    /// Number of ranked candidates.
    pub n_candidates: usize,
    /// Global clutter score (∞ when unknown).
    pub global: f64,
    /// Local clutter of the first `min(top_n, candidates)` candidates, ranking order.
    pub local: &'a [f64],
    /// GDI of the same candidates (read only with `clear_gdi`).
    pub gdi: &'a [f64],
    /// How many of the leading candidates repeat a grasp that just failed (with
    /// `avoid_repeats` they are ranked last, so they lead only when every candidate is one).
    pub leading_repeats: usize,
    /// Consecutive failed grasps.
    pub consecutive_failures: usize,
    /// Consecutive pushes that moved nothing.
    pub idle_pushes: usize,
    /// Consecutive pushes (whatever they moved).
    pub consecutive_pushes: usize,
    /// Robot seconds to pick each of the same candidates as `gdi` (NaN: unknown; empty: no
    /// pick timer; read only with `quick_margin_s`).
    pub pick_s: &'a [f64],
    /// Camera-frame grasp points of the same candidates, metres (read only with
    /// `quick_margin_s`; a candidate without one is never the quicker grasp).
    pub points_m: &'a [[f64; 3]],
}

/// The paper's rule, with the optional refinements of [`PolicyParams`] (all off by default).
/// `local` holds the local clutter of the first `min(top_n, candidates)` candidates, in ranking
/// order; `local` is only read when the clutter rule is on.
pub fn choose(
    p: &PolicyParams,
    has_objects: bool,
    n_candidates: usize,
    global: f64,
    local: &[f64],
    consecutive_failures: usize,
) -> (Choice, Reason) {
    choose_with(
        p,
        &RuleInput {
            has_objects,
            n_candidates,
            global,
            local,
            gdi: &[],
            leading_repeats: 0,
            consecutive_failures,
            idle_pushes: 0,
            consecutive_pushes: 0,
            pick_s: &[],
            points_m: &[],
        },
    )
}

/// [`choose`] with everything the refinements need.
pub fn choose_with(p: &PolicyParams, x: &RuleInput<'_>) -> (Choice, Reason) {
    match rule(p, x) {
        (
            Choice::Grasp(i),
            r @ (Reason::GraspOnly | Reason::SparseScene | Reason::LocallyClear),
        ) => (Choice::Grasp(quicker(p, x, i)), r),
        other => other,
    }
}

/// With `quick_margin_s`: the candidate to grasp instead of `i`, a free one among the top N
/// picked at least the margin sooner (the quickest), else `i`.
fn quicker(p: &PolicyParams, x: &RuleInput<'_>, i: usize) -> usize {
    let (Some(margin), Some(g)) = (p.quick_margin_s, p.clear_gdi) else {
        return i;
    };
    let n = p
        .top_n
        .min(x.n_candidates)
        .min(x.gdi.len())
        .min(x.pick_s.len())
        .min(x.points_m.len());
    let free =
        |j: usize| j < n && j >= x.leading_repeats && x.gdi[j] >= g && x.pick_s[j].is_finite();
    if !free(i) {
        return i;
    }
    let apart = |j: usize| {
        let (a, b) = (x.points_m[i], x.points_m[j]);
        let d2: f64 = (0..3).map(|k| (a[k] - b[k]).powi(2)).sum();
        d2.sqrt() >= p.quick_apart_m
    };
    (0..n)
        .filter(|&j| free(j) && apart(j) && x.pick_s[i] - x.pick_s[j] >= margin)
        .min_by(|&a, &b| x.pick_s[a].total_cmp(&x.pick_s[b]).then(a.cmp(&b)))
        .unwrap_or(i)
}

/// The rule before the quick choice.
fn rule(p: &PolicyParams, x: &RuleInput<'_>) -> (Choice, Reason) {
    if !x.has_objects {
        return (Choice::Done, Reason::Empty);
    }
    let idle = p.max_idle_pushes > 0 && x.idle_pushes >= p.max_idle_pushes;
    let capped = p.max_consecutive_pushes > 0 && x.consecutive_pushes >= p.max_consecutive_pushes;
    if x.n_candidates == 0 {
        return if p.disperse && !idle && !capped {
            (Choice::Push(None), Reason::NoCandidate)
        } else if p.disperse && !idle {
            // Pushes that move the object without ever making it graspable (to and fro along
            // an edge it lies across): stop.
            (Choice::Done, Reason::PushCap)
        } else if p.disperse {
            // Pushes that move nothing and nothing to grasp: stop instead of pushing forever.
            (Choice::Done, Reason::IdlePushes)
        } else {
            (Choice::Done, Reason::NoCandidateNoPush)
        };
    }
    if !p.disperse {
        return (Choice::Grasp(0), Reason::GraspOnly);
    }
    if idle {
        return (Choice::Grasp(0), Reason::IdlePushes);
    }
    if capped {
        return (Choice::Grasp(0), Reason::PushCap);
    }
    if x.consecutive_failures >= p.max_consecutive_failures {
        return (Choice::Push(Some(0)), Reason::RepeatedFailures);
    }
    let n = p.top_n.min(x.n_candidates);
    if p.avoid_repeats && x.leading_repeats >= n {
        return (Choice::Push(Some(0)), Reason::RepeatsOnly);
    }
    if x.global < p.t_global {
        if let (true, Some(g)) = (p.sparse_needs_clear, p.clear_gdi) {
            return match x.gdi.iter().take(n).position(|&v| v >= g) {
                Some(i) => (Choice::Grasp(i), Reason::SparseScene),
                None => (Choice::Push(Some(0)), Reason::SparseBlocked),
            };
        }
        return (Choice::Grasp(0), Reason::SparseScene);
    }
    let n = n.min(x.local.len());
    let mut best: Option<(usize, f64)> = None;
    for (i, &l) in x.local.iter().enumerate().take(n) {
        let clear_by_depth = p
            .clear_gdi
            .is_some_and(|g| x.gdi.get(i).is_some_and(|&v| v >= g));
        // A candidate clear by depth ranks before colour-clear ones (its key is −1).
        let key = if clear_by_depth { -1.0 } else { l };
        if (l < p.t_local || clear_by_depth) && best.is_none_or(|(_, b)| key < b) {
            best = Some((i, key));
        }
    }
    match best {
        Some((i, _)) => (Choice::Grasp(i), Reason::LocallyClear),
        None => (Choice::Push(Some(0)), Reason::AllCluttered),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_branch() {
        let p = PolicyParams {
            t_global: 3.0,
            t_local: 3.3,
            ..Default::default()
        };
        assert_eq!(
            choose(&p, false, 5, 9.0, &[], 0),
            (Choice::Done, Reason::Empty)
        );
        assert_eq!(
            choose(&p, true, 0, 9.0, &[], 0),
            (Choice::Push(None), Reason::NoCandidate)
        );
        assert_eq!(
            choose(&p, true, 4, 2.0, &[9.0, 9.0, 9.0], 0),
            (Choice::Grasp(0), Reason::SparseScene)
        );
        // Least cluttered of the locally clear ones; the 4th candidate is never looked at.
        assert_eq!(
            choose(&p, true, 4, 5.0, &[4.0, 3.2, 3.1, 0.1], 0),
            (Choice::Grasp(2), Reason::LocallyClear)
        );
        assert_eq!(
            choose(&p, true, 4, 5.0, &[4.0, 3.4, 3.5], 0),
            (Choice::Push(Some(0)), Reason::AllCluttered)
        );
        assert_eq!(
            choose(&p, true, 4, 2.0, &[1.0], 3),
            (Choice::Push(Some(0)), Reason::RepeatedFailures)
        );
        let g = PolicyParams::grasp_only();
        assert_eq!(
            choose(&g, true, 4, 9.0, &[9.0], 7),
            (Choice::Grasp(0), Reason::GraspOnly)
        );
        // The improved rule: a free footprint is clear whatever the colour clutter; repeats and
        // idle pushes.
        let q = PolicyParams {
            t_global: 3.0,
            t_local: 3.3,
            ..PolicyParams::improved()
        };
        let x = RuleInput {
            has_objects: true,
            n_candidates: 4,
            global: 5.0,
            local: &[4.0, 3.4, 3.5],
            gdi: &[90.0, 100.0, 80.0],
            ..Default::default()
        };
        assert_eq!(
            choose_with(&q, &x),
            (Choice::Grasp(1), Reason::LocallyClear)
        );
        let blocked = RuleInput {
            gdi: &[90.0, 95.0, 80.0],
            ..x
        };
        assert_eq!(
            choose_with(&q, &blocked),
            (Choice::Push(Some(0)), Reason::AllCluttered)
        );
        assert_eq!(
            choose_with(
                &q,
                &RuleInput {
                    idle_pushes: 2,
                    ..blocked
                }
            ),
            (Choice::Grasp(0), Reason::IdlePushes)
        );
        assert_eq!(
            choose_with(
                &q,
                &RuleInput {
                    leading_repeats: 4,
                    global: 1.0,
                    ..x
                }
            ),
            (Choice::Push(Some(0)), Reason::RepeatsOnly)
        );
        // Sparse scene: the first top candidate with free footprints, a push when none has.
        let sparse = RuleInput { global: 1.0, ..x };
        assert_eq!(
            choose_with(&q, &sparse),
            (Choice::Grasp(1), Reason::SparseScene)
        );
        assert_eq!(
            choose_with(
                &q,
                &RuleInput {
                    gdi: &[90.0, 95.0, 80.0],
                    ..sparse
                }
            ),
            (Choice::Push(Some(0)), Reason::SparseBlocked)
        );
        // The paper's rule grasps the best in a sparse scene whatever its footprints.
        assert_eq!(
            choose_with(&p, &sparse),
            (Choice::Grasp(0), Reason::SparseScene)
        );
        // After three pushes in a row, the best grasp.
        assert_eq!(
            choose_with(
                &q,
                &RuleInput {
                    consecutive_pushes: 3,
                    ..blocked
                }
            ),
            (Choice::Grasp(0), Reason::PushCap)
        );
        let nothing = RuleInput {
            n_candidates: 0,
            local: &[],
            gdi: &[],
            ..x
        };
        assert_eq!(
            choose_with(&q, &nothing),
            (Choice::Push(None), Reason::NoCandidate)
        );
        assert_eq!(
            choose_with(
                &q,
                &RuleInput {
                    idle_pushes: 2,
                    ..nothing
                }
            ),
            (Choice::Done, Reason::IdlePushes)
        );
        // Nothing to grasp after three pushes in a row that moved something: stop.
        assert_eq!(
            choose_with(
                &q,
                &RuleInput {
                    consecutive_pushes: 3,
                    ..nothing
                }
            ),
            (Choice::Done, Reason::PushCap)
        );
        // The paper's rule ignores all of it.
        assert_eq!(
            choose_with(&p, &blocked),
            (Choice::Push(Some(0)), Reason::AllCluttered)
        );
        assert_eq!(
            choose_with(
                &p,
                &RuleInput {
                    leading_repeats: 4,
                    idle_pushes: 9,
                    ..x
                }
            ),
            (Choice::Push(Some(0)), Reason::AllCluttered)
        );
        assert!(
            PolicyParams {
                clear_gdi: Some(120.0),
                ..q
            }
            .validate()
            .is_err()
        );
        assert_eq!(
            choose(&g, true, 0, 9.0, &[], 0),
            (Choice::Done, Reason::NoCandidateNoPush)
        );
    }

    #[test]
    fn the_quick_choice_takes_a_free_candidate_picked_sooner_by_the_margin() {
        let q = PolicyParams {
            clear_gdi: Some(99.0),
            quick_margin_s: Some(0.3),
            ..PolicyParams::grasp_only()
        };
        let x = RuleInput {
            has_objects: true,
            n_candidates: 5,
            global: 9.0,
            local: &[1.0, 1.0, 1.0],
            gdi: &[100.0, 99.5, 100.0],
            pick_s: &[9.4, 9.2, 9.0],
            points_m: &[
                [0.0, 0.0, 0.6],
                [0.1, 0.0, 0.6],
                [0.0, 0.1, 0.6],
                [0.1, 0.1, 0.6],
            ],
            ..Default::default()
        };
        // 0.4 s sooner: candidate 2, the quickest of those past the margin.
        assert_eq!(choose_with(&q, &x), (Choice::Grasp(2), Reason::GraspOnly));
        // The quicker grasp 3 cm from the chosen one (the same object at another angle): not
        // taken; without the distance it is.
        let near = RuleInput {
            points_m: &[[0.0, 0.0, 0.6], [0.1, 0.0, 0.6], [0.03, 0.0, 0.6]],
            pick_s: &[9.4, 9.05, 8.9],
            ..x
        };
        assert_eq!(
            choose_with(&q, &near),
            (Choice::Grasp(1), Reason::GraspOnly)
        );
        let anywhere = PolicyParams {
            quick_apart_m: 0.0,
            ..q
        };
        assert_eq!(
            choose_with(&anywhere, &near),
            (Choice::Grasp(2), Reason::GraspOnly)
        );
        assert!(
            PolicyParams {
                quick_apart_m: -0.01,
                ..q
            }
            .validate()
            .is_err()
        );
        // Only 0.2 s sooner at best: the rule's own choice.
        let close = RuleInput {
            pick_s: &[9.4, 9.2, 9.2],
            ..x
        };
        assert_eq!(
            choose_with(&q, &close),
            (Choice::Grasp(0), Reason::GraspOnly)
        );
        // Margin 0: the quickest free one.
        let any = PolicyParams {
            quick_margin_s: Some(0.0),
            ..q
        };
        assert_eq!(
            choose_with(&any, &close),
            (Choice::Grasp(1), Reason::GraspOnly)
        );
        // A blocked footprint is never the quicker grasp, nor replaced by one.
        let blocked = RuleInput {
            gdi: &[100.0, 99.5, 90.0],
            ..x
        };
        assert_eq!(
            choose_with(&q, &blocked),
            (Choice::Grasp(0), Reason::GraspOnly)
        );
        let first_blocked = RuleInput {
            gdi: &[90.0, 99.5, 100.0],
            ..x
        };
        assert_eq!(
            choose_with(&q, &first_blocked),
            (Choice::Grasp(0), Reason::GraspOnly)
        );
        // Unknown times and the fourth candidate are not looked at.
        let unknown = RuleInput {
            pick_s: &[9.4, f64::NAN, f64::NAN, 1.0],
            gdi: &[100.0, 100.0, 100.0, 100.0],
            ..x
        };
        assert_eq!(
            choose_with(&q, &unknown),
            (Choice::Grasp(0), Reason::GraspOnly)
        );
        // No timer (no times), no clear_gdi, or the option off: the rule's choice.
        let untimed = RuleInput { pick_s: &[], ..x };
        assert_eq!(
            choose_with(&q, &untimed),
            (Choice::Grasp(0), Reason::GraspOnly)
        );
        for p in [
            PolicyParams {
                clear_gdi: None,
                ..q
            },
            PolicyParams {
                quick_margin_s: None,
                ..q
            },
        ] {
            assert_eq!(choose_with(&p, &x), (Choice::Grasp(0), Reason::GraspOnly));
        }
        // The improved rule: the quick choice among the locally clear ones, and a push stays a
        // push.
        let plus = PolicyParams {
            quick_margin_s: Some(0.3),
            ..PolicyParams::improved()
        };
        assert_eq!(
            choose_with(&plus, &x),
            (Choice::Grasp(2), Reason::LocallyClear)
        );
        let sparse = RuleInput { global: 1.0, ..x };
        assert_eq!(
            choose_with(&plus, &sparse),
            (Choice::Grasp(2), Reason::SparseScene)
        );
        let all_blocked = RuleInput {
            global: 1.0,
            gdi: &[90.0, 90.0, 90.0],
            ..x
        };
        assert_eq!(
            choose_with(&plus, &all_blocked),
            (Choice::Push(Some(0)), Reason::SparseBlocked)
        );
        // A repeat of a failed grasp leading the ranking is never the quicker grasp.
        let repeats = RuleInput {
            leading_repeats: 1,
            pick_s: &[9.4, 9.45, 8.0],
            gdi: &[100.0, 100.0, 100.0],
            ..x
        };
        assert_eq!(
            choose_with(&q, &repeats),
            (Choice::Grasp(0), Reason::GraspOnly)
        );
        assert!(
            PolicyParams {
                quick_margin_s: Some(-0.1),
                ..q
            }
            .validate()
            .is_err()
        );
        assert!(
            PolicyParams {
                quick_margin_s: Some(f64::NAN),
                ..q
            }
            .validate()
            .is_err()
        );
        q.validate().unwrap();
        let e = PolicyParams {
            clear_gdi: None,
            ..q
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("needs clear_gdi"), "{e}");
    }
}
