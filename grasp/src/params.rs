//! Parameters of the GDI planner: gripper geometry, clearance thresholds, sampling, k, angles.

use dispick_core::ParamError;
use serde::{Deserialize, Serialize};

/// Parallel-jaw gripper geometry, metres. The planner converts it to pixels with the intrinsics at
/// the support depth under each candidate (never a fixed pixel size).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GripperGeometry {
    /// Maximum opening between the fingers (rectangle length L), metres.
    pub max_opening_m: f64,
    /// Extent of a finger plate across the closing axis (rectangle width W), metres.
    pub finger_width_m: f64,
    /// Thickness of a finger along the closing axis, metres.
    pub finger_thickness_m: f64,
    /// Length of the fingers below the palm, metres (the palm's height above the fingertips;
    /// used by [`Screen::Fitted`]).
    pub finger_length_m: f64,
}

impl Default for GripperGeometry {
    /// A Schunk WSG-50 with the authors' long fingers: 0.15 m opening, plates 0.02 m wide and
    /// 0.01 m thick, 0.05 m long.
    fn default() -> Self {
        GripperGeometry {
            max_opening_m: 0.15,
            finger_width_m: 0.02,
            finger_thickness_m: 0.01,
            finger_length_m: 0.05,
        }
    }
}

/// Lateral clearance threshold: the distance from the grasp centre along the closing axis beyond
/// which a rectangle cell belongs to a finger landing zone.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Lct {
    /// Image pixels (the paper's unit; only meaningful for one camera set-up).
    Pixels(f64),
    /// Metres, converted with the intrinsics at the support depth.
    Metres(f64),
}

/// How many clusters (object hypotheses) k-means looks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KPolicy {
    /// Take `PlanContext::k` (set by an `ObjectCountEstimator` upstream).
    FromContext,
    /// Always this k, whatever the context says (the Baseline uses 10).
    Fixed(usize),
}

/// Which closing angles are tried for each cluster.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AngleMode {
    /// Four angles from the cluster's second moments: across the major axis (θ_major + 90°),
    /// ±45° from it, and along the major axis.
    ClusterAxes,
    /// Six fixed angles 0°, 30°, ..., 150° (the authors' later code).
    Fixed6,
}

/// What the planner does with an object the image border or the workspace's edge cuts (its
/// depth-connected segment reaches the outermost pixel rows or columns, or its surface runs
/// on, within `segment_step_m`, past the workspace's edge): only part of it is planned on,
/// so a grasp sized and centred on that part may close on a corner or a sliver of it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BorderCut {
    /// Grasp it like any other object.
    #[default]
    Keep,
    /// Its grasps go after the others that pass the side tests with finger footprints at
    /// least as free (GDI).
    Late,
    /// No grasp on it: the frame does not show enough of it (a push may bring it into view).
    Skip,
}

/// Optional post-processing of each rectangle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Refinement {
    /// Score the rectangle as it is (the paper's GDI).
    None,
    /// The authors' later "free-space" variant: scan outward from the centre for the first fully
    /// free column on each side, require a free landing zone of at least `min_free_zone_m` beyond
    /// it, slide the centre to the middle of the object span and set the opening to fit.
    FreeSpace {
        /// Smallest free landing zone per finger, metres (authors: about 0.017 m).
        min_free_zone_m: f64,
    },
}

/// How a rectangle is screened for collisions and how wide the gripper opens.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
// The parameters stay `Copy` (a planner copies them once); a boxed variant would not be, and
// the few hundred bytes of the fitted screen are copied once per planner, never per frame.
#[allow(clippy::large_enum_variant)]
pub enum Screen {
    /// The paper's GDI: the rectangle spans the maximum opening, the finger landing zones are the
    /// cells beyond LCT from the centre, a cell is free when it lies more than HCT below the
    /// centre, and the gripper always opens fully.
    Paper,
    /// A screen that matches the gripper executing the grasp ([`FittedScreen`]): the opening is
    /// fitted to the object's extent at fingertip height, and the two finger-plate footprints
    /// (and the palm above them) are checked at that opening and at the depth the fingertips
    /// actually reach.
    Fitted(FittedScreen),
}

/// Parameters of [`Screen::Fitted`], metres.
///
/// Along the closing axis through the centre, the object's extent is the run of cells whose
/// surface lies above fingertip level (`z_c + grasp_depth_m`, never below the support minus
/// `table_clearance_m`). The centre slides to the middle of that run; the opening is the run
/// plus `clearance_m` on each side. Each finger footprint — the plate thickness plus
/// `footprint_extra_m` along the axis, the plate width plus `2 x footprint_side_m` across — must
/// lie below fingertip level: GDI is the free share of the two footprints. The palm, a box
/// `finger_length_m` above the fingertips spanning the maximum opening plus both plates (and
/// `footprint_side_m` around it), must clear every surface: its footprint is looked up where
/// the camera sees the palm (at the palm's depth, not the grasped surface's), outside the
/// image counts as a surface, a majority filter removes isolated noisy pixels, and more than
/// `max_palm_hit` of what is left rejects the rectangle. Missing depth is never free for a
/// finger.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FittedScreen {
    /// How far the fingertips go below the grasped surface (the executor's grasp depth).
    pub grasp_depth_m: f64,
    /// Fingertips never go lower than this above the support.
    pub table_clearance_m: f64,
    /// Gap between the object's edge and each plate when the gripper is opened.
    pub clearance_m: f64,
    /// Extra length of each footprint beyond the plate along the closing axis (the executor's
    /// extra opening plus a safety band).
    pub footprint_extra_m: f64,
    /// Safety band on each side of the plate across the closing axis.
    pub footprint_side_m: f64,
    /// Largest share of the palm footprint allowed above the palm's lowest point, after the
    /// majority filter (`free_median_radius`) that removes isolated noisy pixels. 0: any
    /// structure left under the palm rejects the rectangle (a rod three pixels wide is one).
    pub max_palm_hit: f64,
    /// The centre slides along the plates to the middle of the object's extent when both ends
    /// lie within this distance (0 = off).
    pub centre_search_m: f64,
    /// The executor opens this much wider than commanded (dispick-sim's `opening_margin_m`):
    /// an object is only grasped when the widened opening still fits the maximum opening.
    pub opening_margin_m: f64,
    /// Grasps whose plates meet the object's sides on faces flatter than this slope (rise
    /// over run of the surface just inside the object's ends; 2.0 ≈ faces within 27° of
    /// vertical, the friction cone of μ = 0.5) rank after every other grasp: the squeeze
    /// pushes such a wedge out of the fingers instead of holding it (0 = off). Among the
    /// grasps that fail the side tests, those meeting steeper sides come first (a wooden
    /// block lying on an edge, faces at 45°, behind a screwdriver handle at 57°).
    #[serde(default = "default_min_wall_slope")]
    pub min_wall_slope: f64,
    /// Grasps whose object run dips deeper than this between two higher points (two objects
    /// side by side, or a hollow the plates would close across) rank after every other grasp
    /// too (m; 0 = off).
    #[serde(default = "default_max_valley")]
    pub max_valley_m: f64,
    /// Grasps where more than this share of the plate's columns dip deeper than
    /// `max_valley_m` across the run — a gap or groove between two objects that only a few
    /// touching columns bridge, so the plates would close on both — rank after every other
    /// grasp too (1 = off).
    #[serde(default = "default_max_split_frac")]
    pub max_split_frac: f64,
    /// When no coarse rectangle has both finger footprints free (GDI 100) among the grasps
    /// that pass the side tests, every cluster is searched again at this many closing angles
    /// over 180°, around its centre and four centres `refine_offset_m` away (0 = off): thin
    /// or branched objects (a clamp, scissors) often have a free placement between the four
    /// angles of the cluster's axes.
    #[serde(default = "default_refine_angles")]
    pub refine_angles: usize,
    /// See `refine_angles` (m).
    #[serde(default = "default_refine_offset")]
    pub refine_offset_m: f64,
    /// The finer search visits at most this many clusters, best coarse candidate first, and
    /// stops at the first free placement (bounds its cost on frames where nothing is free).
    #[serde(default = "default_refine_clusters")]
    pub refine_clusters: usize,
    /// Rounded sides: when the plates would meet the object's sides on faces flatter than
    /// `deepen_below_slope` at `grasp_depth_m`, the fingertips may go deeper, in 5 mm steps up
    /// to this depth below the surface, to where the sides are steepest (a can or bottle
    /// lying down is widest at its axis, below the default fingertip level). Each depth is
    /// screened like the first (footprints, palm, opening); a deeper grasp is only taken
    /// when its footprints are at least as free. The candidate carries the chosen depth
    /// ([`dispick_core::GraspCandidate::grasp_depth_m`]). Keep it below the finger length
    /// minus a margin for the palm. Equal to `grasp_depth_m` = off.
    #[serde(default = "default_max_grasp_depth")]
    pub max_grasp_depth_m: f64,
    /// See `max_grasp_depth_m`: a wall slope below this at the default depth tries deeper
    /// ones (4 ≈ faces within 14° of vertical; 0 = never deepen). The deepest depth tried
    /// also stays 5 mm short of the gripper's finger length.
    #[serde(default = "default_deepen_below_slope")]
    pub deepen_below_slope: f64,
    /// Stacked objects: when the highest surface inside the object's run steps down by more
    /// than this between neighbouring pixels, what lies beyond the step is a lower object
    /// (a sponge resting on a box, a box on a can) that fingertips at the default depth would
    /// close on as well — a multi-pick. The fingertips then stop `lower_margin_m` above that
    /// lower surface, so the plates close on the top object alone, when they still reach
    /// `min_grasp_depth_m` below its surface; when they do not (the top object is too thin),
    /// the grasp keeps the default depth, and a grasp whose run steps down anywhere (onto a
    /// lower object, a neighbour past a groove, or a gap too narrow for a finger) is never
    /// deepened for rounded sides (m; 0 = off). Only surfaces above fingertip level count as
    /// a lower object (not the table, nor the table seen past the occlusion shadow of a
    /// top-down view).
    #[serde(default = "default_lower_step")]
    pub lower_step_m: f64,
    /// See `lower_step_m`: how far above the lower object's surface the fingertips stop (m).
    #[serde(default = "default_lower_margin")]
    pub lower_margin_m: f64,
    /// See `lower_step_m`: the shallowest grasp taken, below the grasped surface (m).
    #[serde(default = "default_min_grasp_depth")]
    pub min_grasp_depth_m: f64,
    /// See `lower_step_m`: a grasp whose plates would close on a second surface past such a
    /// step — a lower object the fingertips cannot stop above (the top one is too thin), or
    /// a neighbour of about the same height past a groove — ranks behind every grasp that
    /// passes the side tests, as one that fails them. Off by default: in the simulator it
    /// cut multi-picks by a fifth and lost as many grasps to slips and empty closes
    /// (docs/EXPERIMENTS.md), and on the top-down view of a tilted camera it held good grasps
    /// back, as it does on objects built of parts at different heights, whose own lower part
    /// is such a second surface (the shared OBJ object set, session 21). Where a double pick
    /// costs more than a failed grasp, turn it on.
    #[serde(default)]
    pub thin_top_last: bool,
    /// Top of the pile first: among the first `rise_checks` candidates that pass the side
    /// tests, those whose grasped surface is connected — without a gap down to a lower surface,
    /// within `rise_radius_m` of the centre — to a surface more than this higher go after
    /// the others that pass with finger footprints at least as free (GDI; m; 0 = off). Such a
    /// surface is most often an object resting or leaning on the target, which the lift takes
    /// along — a multi-pick — or which tips into the plates.
    /// Grasping the higher object first takes the pile apart from the top. Off by default:
    /// at 0.015 m, when it still moved such grasps behind every passing one whatever their
    /// GDI, it cut slips in the lift by a third but added as many descent collisions on
    /// neighbours, and multi-picks did not fall measurably (docs/EXPERIMENTS.md).
    #[serde(default = "default_max_rise")]
    pub max_rise_m: f64,
    /// See `max_rise_m`: how far from the centre the connected surface is followed (m).
    #[serde(default = "default_rise_radius")]
    pub rise_radius_m: f64,
    /// See `max_rise_m`: the connected surface may dip this far below the grasped one (the
    /// depth noise and a slightly curved top; m).
    #[serde(default = "default_rise_band")]
    pub rise_band_m: f64,
    /// See `max_rise_m`: how many of the best candidates are checked.
    #[serde(default = "default_rise_checks")]
    pub rise_checks: usize,
    /// The depth-connected segments of the object mask that `max_other_segment` and the
    /// face-skew rule read: neighbouring object pixels of one segment differ by at most this
    /// in depth (m): a steep silhouette between two touching objects separates them, a flat
    /// top or a gentle slope does not.
    #[serde(default = "default_segment_step")]
    pub segment_step_m: f64,
    /// Grasps where the object's face under a plate is farther than this from parallel to
    /// the plate — on one side, the rows where the plate's columns last meet the object
    /// spread over more than this along the closing axis — go after the other grasps on the
    /// same depth-connected segment (`segment_step_m`) that pass the side tests with finger
    /// footprints at least as free (GDI; m; 0 = off). A plate closing on a face at an angle
    /// (a box's corner, a bar crossed obliquely, the flank of a round object off its centre)
    /// meets it at one corner first, and the squeeze turns the object out of the plates or
    /// leaves it hanging from one edge. Off by default: on the development heaps a skew of
    /// 1 cm or more predicted most slips and empty closes, but the grasps ranked first in
    /// their place did no better (as a failed side test: slips and empty closes −35 to −55 %,
    /// descent collisions twice as many; docs/EXPERIMENTS.md, session 12).
    #[serde(default)]
    pub max_face_skew_m: f64,
    /// One object between the plates: a grasp that passes the side tests but where more
    /// than this share of the surface the plates close over (the opening by the plate
    /// width, above fingertip level) belongs to a second depth-connected segment — another
    /// object across a depth step, which the plates would close on too — goes after the
    /// others that pass with finger footprints at least as free (GDI; 0 = off). Segments:
    /// `segment_step_m`. On the development heaps (seeds 101 / 102, 2000 attempts
    /// of Grasp-optim-adaptive each) 0.15 cut multi-picks from 41 / 52 to 36 / 44 with the
    /// other causes unchanged (docs/EXPERIMENTS.md, session 12).
    #[serde(default = "default_max_other_segment")]
    pub max_other_segment: f64,
    /// Grasp sites on the object, not only on the clusters: for every depth-connected
    /// segment (`segment_step_m`) that holds a cluster centre, two more candidates at the
    /// segment's centroid, closing across its major axis and along it. k-means splits an
    /// object into pieces whenever k exceeds the objects in view (a sparse scene, a large
    /// object), and a piece's centre lies near the object's end or corner, with axes that are
    /// the piece's: the plates then close on a corner or across the rim and the object turns
    /// out of them. The new candidates pass the same screen and ranking as the others, and
    /// win score ties. Off by default: on the development heaps (seeds 101 / 102, 2000
    /// attempts of Grasp-optim-adaptive each) GS moved −1.3 / +0.3 points, within noise; a
    /// centroid site is the same on an unchanged scene, so a planner without memory repeats a
    /// failing one (docs/EXPERIMENTS.md, session 13).
    #[serde(default)]
    pub segment_sites: bool,
    /// Grasp sites on the objects k-means missed: for every depth-connected segment
    /// (`segment_step_m`) that no cluster centre falls on and that covers at least this area
    /// (m², at the support's depth), two candidates at the segment's centroid as
    /// `segment_sites` makes them (0 = off). When k is below the objects in view — the k
    /// estimate of a sparse scene is 1–2 — two overlapping objects share one cluster, whose
    /// centre lands on the lower one, and the object lying on it (a screwdriver across a
    /// sponge, scissors on a box) has no candidate; with `max_on_top` the grasp on the lower
    /// object then waits behind one on the object on top. A segment whose edge to the
    /// workspace's off-mask pixels runs on flush into them (within `segment_step_m`) along
    /// more than half of it gets no site: that is a patch of the support the object mask
    /// holds (a warped or tilted table's far end), not an object lying on another. 4 cm² by
    /// default (since session 15; with `max_on_top` 0.03): in the simulator multi-picks fell
    /// on every optimised variant at all four seeds (development heaps 101 / 102: 29 → 26 and
    /// 34 → 24 for Grasp-optim-adaptive, 30 → 23 and 36 → 22 for Disperse+Grasp+; Table I
    /// seeds 0 / 2 in docs/EXPERIMENTS.md, session 14). Without the flush test (session 14)
    /// a table patch on the shared tilted M2T2 frame got a site among the three best
    /// candidates; with it, every site on the seven shared frames with object masks lies on
    /// an object, and the simulator's heaps (top-down camera, flat table) plan as before.
    #[serde(default = "default_uncovered_sites")]
    pub uncovered_sites_m2: f64,
    /// Centre each cluster's grasp on its object along the plates: before the screen, the
    /// centre moves along the plate direction (across the closing axis) onto the line through
    /// the centroid of its depth-connected segment (`segment_step_m`), if the moved centre
    /// is still on that segment (else halfway, else not at all). The plates then close
    /// through the object's centre of mass instead of at the k-means piece's: on the
    /// development heaps a third of the executed grasps had the target's centre of mass 1 cm
    /// or more off the closing line, and they failed 8–25 % of the time against 2 % within
    /// 1 cm (ground truth, `com_offset_m` in the trial records; docs/EXPERIMENTS.md,
    /// session 14). The centring along the plates that the screen already does
    /// (`centre_search_m`) needs both ends of the run at fingertip level in reach, which a
    /// touching neighbour or a long object denies. Off by default (measured in sessions 14,
    /// 20 and 21, docs/EXPERIMENTS.md): a planner without memory repeats a centred grasp that
    /// fails (Grasp-optim-adaptive gained no GS_wm); Disperse+Grasp+, which does not, gained
    /// 0.4–1.15 points of GS on the default mix (with `thin_top_last` against the thin objects
    /// the centred plates take in) and lost 1.4–2.9 on the shared OBJ object set, whose
    /// non-convex objects put a knob or another part of the object on the centroid line. For
    /// convex objects (boxes, cans, blocks) and a rule that does not repeat a failed grasp,
    /// turn it on.
    #[serde(default)]
    pub centre_on_segment: bool,
    /// Closing angles from the object under the cluster centre: with
    /// [`AngleMode::ClusterAxes`], the axes come from the second moments of the cluster's
    /// samples on the depth-connected segment (`segment_step_m`) under its centre instead of
    /// all its samples. When k is below the number of objects in view, a cluster takes in
    /// parts of two objects and its axes are neither's: the plates then close diagonally
    /// across a box's corner and it turns out of them. Off by default: on the development
    /// heaps (seeds 101–104, Disperse+Grasp+, 2000 attempts each) GS 96.81 → 96.69 % pooled,
    /// within noise — a grasp fails no more often when k is below the object count
    /// (docs/EXPERIMENTS.md, session 22). False = the cluster's axes.
    #[serde(default)]
    pub axes_on_segment: bool,
    /// Closing across a long object before closing along it: a grasp that passes the side
    /// tests but closes within 45° of the major axis of its depth-connected segment
    /// (`segment_step_m`), when that segment is at least this many times longer than it is
    /// wide (the square root of the ratio of its second moments' eigenvalues: L / W for an
    /// L x W rectangle), goes after the other passing grasps on the same segment with finger
    /// footprints at least as free (GDI; 0 = off). The plates then meet the object's long
    /// sides, not its ends: the ends of a marker or a screwdriver are small, rounded faces
    /// far apart, the plate that touches first pushes the object along its axis, and it
    /// squirts out — the steepness tie-break prefers exactly those flat-ended grasps.
    /// 2.5 by default (session 15): on the development heaps (seeds 101 / 102, 2000 attempts
    /// of Grasp-optim-adaptive each) the large marker's failures fell from 20 / 9 to 5 / 5,
    /// empty closes 31 → 19 and 37 → 36, GS 94.7 → 95.5 and 95.1 → 95.2 % (docs/EXPERIMENTS.md,
    /// session 15). A local version (the segment's run through the centre along the closing
    /// axis against its run along the plates, meant for a clamp's spine as well) did no
    /// better: 95.2 / 95.4 %, the clamp's failures 11 / 5 against 8 / 7.
    #[serde(default = "default_long_axis_late")]
    pub long_axis_late: f64,
    /// Closing square across an elongated object: a grasp that passes the side tests but
    /// closes more than 20° off the minor axis of its depth-connected segment, when that
    /// segment is at least this many times longer than wide (as for `long_axis_late`), goes
    /// after the other passing grasps on the same segment with finger footprints at least as
    /// free (GDI; 0 = off). A diagonal cut across a lying block or can is wider than the
    /// object and its plates meet the sides at an angle: the object turns in them and slips
    /// when lifted. Off by default: at 1.3 on the development heaps (seeds 101 / 102, 2000
    /// attempts of Grasp-optim-adaptive each) GS 95.8 / 95.6 → 95.5 / 95.7 %, within noise;
    /// the lying master chef can's slips fell 9 / 10 → 7 / 7, the wood block's stayed 19 / 10
    /// → 20 / 9 (docs/EXPERIMENTS.md, session 17).
    #[serde(default)]
    pub across_axis_late: f64,
    /// Closing near the middle of an object: a grasp that passes the side tests but whose
    /// closing line passes farther than this from the centroid of its depth-connected segment
    /// (`segment_step_m`; metres at the grasp's depth) goes after the other passing grasps on
    /// the same segment whose closing line passes within it, with finger footprints at least
    /// as free (GDI; 0 = off). Once the plates hold, gravity turns the object about the
    /// closing line with that lever arm and a heavy or long object slips out. Grasps the
    /// long-axis rule puts late (closing along a long object) are neither moved nor followed.
    /// Off by default: at 0.02 on the development heaps (seeds 101–104, 2000 attempts of
    /// Grasp-optim-adaptive each) GS 95.17 → 95.34 % pooled, within noise, and the wood
    /// block's grasps stayed as far off its centre as before: most of them were the only
    /// candidate on the block, a k-means piece near its end (docs/EXPERIMENTS.md, session 16).
    #[serde(default)]
    pub lever_arm_late_m: f64,
    /// Closing across an object's narrow side: a grasp that passes the side tests goes after
    /// the passing grasps on the same depth-connected segment that open at least this much
    /// less (m), with finger footprints at least as free (GDI) and plates that meet the
    /// faces squarely (within 1 cm of parallel over the plate: a grasp across the corner
    /// of a lying can's or box's end is narrow too, and the object turns out of it; 0 = off).
    /// On a non-convex
    /// object (a clamp, scissors) the wide closings are the ones that span a gap between two
    /// of its parts — the plates close on air or on one jaw's tip — and a narrow one closes
    /// on one part. 0.02 by default (session 16): on the development heaps (seeds 101–104,
    /// 2000 attempts of Grasp-optim-adaptive each) GS 95.17 → 95.70 % pooled, higher at
    /// every seed (by 0.4–0.6 points), empty closes 124 → 104, descent collisions 79 → 65,
    /// the clamp's failures 39 → 21 and the scissors' 28 → 20, other kinds within a few;
    /// without the squareness test (seeds 101–106) 94.82 → 95.24 %, and isolated objects
    /// with k fixed (Grasp-optim) fell from 99.0 to 97.7 % on end-corner grasps
    /// (docs/EXPERIMENTS.md, session 16).
    #[serde(default = "default_narrow_first")]
    pub narrow_first_m: f64,
    /// Nothing resting on the target: a grasp that passes the side tests but where more than
    /// this share of the band around its closing line (the opening by twice `on_top_band_m`)
    /// is another depth-connected segment standing more than `on_top_rise_m` above the
    /// surface at the grasp centre — a bar lying across the grasped box, a box on its end —
    /// goes after the others that pass with finger footprints at least as free (GDI; 0 =
    /// off). Lifting an object lifts what lies on it; a taller neighbour beside the target
    /// cannot stand in this band, where the plates close. A late grasp may also go behind a
    /// passing grasp on the object standing on its target, whatever that grasp's GDI. 0.03
    /// by default (since session 15): alone (session 13), multi-picks 29 → 28 and 34 → 36
    /// on the development heaps — the object on top seldom had a candidate, since it shared
    /// the lower object's cluster; with `uncovered_sites_m2` at 4 cm², 29 → 26 and 34 → 24
    /// (docs/EXPERIMENTS.md, sessions 13 and 14).
    #[serde(default = "default_max_on_top")]
    pub max_on_top: f64,
    /// See `max_on_top` (m).
    #[serde(default = "default_on_top_rise")]
    pub on_top_rise_m: f64,
    /// See `max_on_top`: half the band's width across the closing line (m).
    #[serde(default = "default_on_top_band")]
    pub on_top_band_m: f64,
    /// Objects the image border or the workspace's edge cuts ([`BorderCut`]). `Keep` by
    /// default: on the development heaps `Late` raised empty closes (27 → 43, 47 → 57) and
    /// `Skip` left 10 % of the objects with no other change (docs/EXPERIMENTS.md, session 13);
    /// `Skip` suits a cell whose camera must see a whole object before it is grasped.
    #[serde(default)]
    pub border_cut: BorderCut,
}

fn default_narrow_first() -> f64 {
    0.02
}

fn default_long_axis_late() -> f64 {
    2.5
}

fn default_uncovered_sites() -> f64 {
    0.0004
}

fn default_max_on_top() -> f64 {
    0.03
}

fn default_on_top_rise() -> f64 {
    0.005
}

fn default_on_top_band() -> f64 {
    0.03
}

fn default_max_other_segment() -> f64 {
    0.15
}

fn default_segment_step() -> f64 {
    0.003
}

fn default_max_rise() -> f64 {
    0.0
}

fn default_rise_radius() -> f64 {
    0.10
}

fn default_rise_band() -> f64 {
    0.005
}

fn default_rise_checks() -> usize {
    12
}

fn default_lower_step() -> f64 {
    0.008
}

fn default_lower_margin() -> f64 {
    0.004
}

fn default_min_grasp_depth() -> f64 {
    0.008
}

fn default_max_grasp_depth() -> f64 {
    0.045
}

fn default_deepen_below_slope() -> f64 {
    4.0
}

fn default_refine_clusters() -> usize {
    3
}

fn default_refine_angles() -> usize {
    12
}

fn default_refine_offset() -> f64 {
    0.01
}

fn default_max_split_frac() -> f64 {
    0.5
}

fn default_max_valley() -> f64 {
    0.005
}

fn default_min_wall_slope() -> f64 {
    2.0
}

impl Default for FittedScreen {
    /// The simulator's gripper (docs/SIMULATION.md): 0.03 m grasp depth, 3 mm table clearance;
    /// 8 mm clearance and a 10 mm footprint extension (the executor opens 5 mm wider per side);
    /// 3 mm side band, around the palm too; nothing under the palm after the majority filter
    /// (the filter, not a share, absorbs depth noise); centring along the plates within
    /// 0.12 m; a grasp whose plates would close on a second depth-connected segment (more
    /// than 15 % of the closed-over surface) after the others.
    fn default() -> Self {
        FittedScreen {
            grasp_depth_m: 0.03,
            table_clearance_m: 0.003,
            clearance_m: 0.008,
            footprint_extra_m: 0.01,
            footprint_side_m: 0.003,
            max_palm_hit: 0.0,
            centre_search_m: 0.12,
            opening_margin_m: 0.01,
            min_wall_slope: default_min_wall_slope(),
            max_valley_m: default_max_valley(),
            max_split_frac: default_max_split_frac(),
            refine_angles: default_refine_angles(),
            refine_offset_m: default_refine_offset(),
            refine_clusters: default_refine_clusters(),
            max_grasp_depth_m: default_max_grasp_depth(),
            deepen_below_slope: default_deepen_below_slope(),
            lower_step_m: default_lower_step(),
            lower_margin_m: default_lower_margin(),
            min_grasp_depth_m: default_min_grasp_depth(),
            thin_top_last: false,
            max_rise_m: default_max_rise(),
            rise_radius_m: default_rise_radius(),
            rise_band_m: default_rise_band(),
            rise_checks: default_rise_checks(),
            segment_step_m: default_segment_step(),
            max_face_skew_m: 0.0,
            max_other_segment: default_max_other_segment(),
            segment_sites: false,
            uncovered_sites_m2: default_uncovered_sites(),
            centre_on_segment: false,
            axes_on_segment: false,
            max_on_top: default_max_on_top(),
            long_axis_late: default_long_axis_late(),
            across_axis_late: 0.0,
            lever_arm_late_m: 0.0,
            narrow_first_m: default_narrow_first(),
            on_top_rise_m: default_on_top_rise(),
            on_top_band_m: default_on_top_band(),
            border_cut: BorderCut::Keep,
        }
    }
}

impl FittedScreen {
    /// Checks every field; names are those seen from [`GdiParams`] (`screen.clearance_m`).
    fn validate(&self) -> std::result::Result<(), ParamError> {
        for (n, v) in [
            ("screen.grasp_depth_m", self.grasp_depth_m),
            ("screen.table_clearance_m", self.table_clearance_m),
            ("screen.clearance_m", self.clearance_m),
            ("screen.footprint_extra_m", self.footprint_extra_m),
            ("screen.footprint_side_m", self.footprint_side_m),
            ("screen.centre_search_m", self.centre_search_m),
            ("screen.opening_margin_m", self.opening_margin_m),
            ("screen.max_valley_m", self.max_valley_m),
            ("screen.refine_offset_m", self.refine_offset_m),
            ("screen.max_grasp_depth_m", self.max_grasp_depth_m),
            ("screen.lower_step_m", self.lower_step_m),
            ("screen.lower_margin_m", self.lower_margin_m),
            ("screen.min_grasp_depth_m", self.min_grasp_depth_m),
            ("screen.max_rise_m", self.max_rise_m),
            ("screen.rise_radius_m", self.rise_radius_m),
            ("screen.rise_band_m", self.rise_band_m),
            ("screen.segment_step_m", self.segment_step_m),
            ("screen.max_face_skew_m", self.max_face_skew_m),
            ("screen.on_top_rise_m", self.on_top_rise_m),
            ("screen.on_top_band_m", self.on_top_band_m),
            ("screen.uncovered_sites_m2", self.uncovered_sites_m2),
            ("screen.lever_arm_late_m", self.lever_arm_late_m),
            ("screen.narrow_first_m", self.narrow_first_m),
        ] {
            if !(v.is_finite() && (0.0..=0.5).contains(&v)) {
                return Err(ParamError::new(
                    n,
                    format!("must be finite and in [0, 0.5] m, got {v}"),
                ));
            }
        }
        for (n, v) in [
            ("screen.long_axis_late", self.long_axis_late),
            ("screen.across_axis_late", self.across_axis_late),
        ] {
            if !(v.is_finite() && (0.0..=100.0).contains(&v)) {
                return Err(ParamError::new(
                    n,
                    format!("must be finite and in [0, 100] (an elongation), got {v}"),
                ));
            }
        }
        if self.rise_checks > 1000 {
            return Err(ParamError::new(
                "screen.rise_checks",
                format!("must be at most 1000, got {}", self.rise_checks),
            ));
        }
        if self.refine_angles > 360 {
            return Err(ParamError::new(
                "screen.refine_angles",
                format!("must be at most 360, got {}", self.refine_angles),
            ));
        }
        for (n, v) in [
            ("screen.min_wall_slope", self.min_wall_slope),
            ("screen.deepen_below_slope", self.deepen_below_slope),
        ] {
            if !(v.is_finite() && (0.0..=100.0).contains(&v)) {
                return Err(ParamError::new(
                    n,
                    format!("must be finite and in [0, 100], got {v}"),
                ));
            }
        }
        if self.max_grasp_depth_m < self.grasp_depth_m {
            return Err(ParamError::new(
                "screen.max_grasp_depth_m",
                format!(
                    "must be at least screen.grasp_depth_m = {}, got {}",
                    self.grasp_depth_m, self.max_grasp_depth_m
                ),
            ));
        }
        for (n, v) in [
            ("screen.max_split_frac", self.max_split_frac),
            ("screen.max_palm_hit", self.max_palm_hit),
            ("screen.max_other_segment", self.max_other_segment),
            ("screen.max_on_top", self.max_on_top),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(ParamError::new(
                    n,
                    format!("must be a fraction in [0, 1], got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// Which k-means implementation clusters the samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KMeansBackend {
    /// This crate's seeded k-means++ and Lloyd iterations on 2-D points (the fast path; see the
    /// README for why it exists).
    Native,
    /// `linfa-clustering` 0.8 (k-means++, same restarts, seeded with ChaCha8). Slower; kept as an
    /// option and as the test oracle of the native backend.
    Linfa,
}

/// Everything the GDI planner needs besides the frame. Validate once with
/// [`GdiParams::validate`] (the planner does it on construction).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GdiParams {
    /// Gripper geometry, metres.
    pub gripper: GripperGeometry,
    /// Lateral clearance threshold (distance from the centre to the finger landing zones).
    pub lct: Lct,
    /// Height clearance threshold, metres: object pixels are more than this above the support,
    /// and a rectangle cell is free when it lies more than this below the grasp centre.
    pub hct_m: f64,
    /// Half-width of the GDI+ strip along the closing axis, metres.
    pub gdi_plus_half_width_m: f64,
    /// Candidates whose GDI+ (centre fill, percent) is below this are rejected.
    pub gdi_plus_cut: f64,
    /// Share of the object pixels sampled for clustering (0, 1].
    pub sample_fraction: f64,
    /// Least number of samples (capped by the number of object pixels).
    pub min_samples: usize,
    /// Most samples (bounds the k-means cost on frames full of objects).
    pub max_samples: usize,
    /// How k is chosen.
    pub k_policy: KPolicy,
    /// Upper bound of k whatever the policy says (k is also clamped to the number of samples).
    pub k_max: usize,
    /// k-means restarts (the best inertia wins).
    pub kmeans_restarts: usize,
    /// Largest number of Lloyd iterations per restart.
    pub kmeans_max_iterations: usize,
    /// Stop a restart when no centroid moves more than this, pixels.
    pub kmeans_tolerance_px: f64,
    /// k-means implementation.
    pub kmeans_backend: KMeansBackend,
    /// Candidate closing angles.
    pub angle_mode: AngleMode,
    /// Optional free-space refinement (with [`Screen::Paper`] only).
    pub refinement: Refinement,
    /// Collision screen and opening.
    pub screen: Screen,
    /// Radius of the centre-depth window (the median of the valid depths of the
    /// `(2r+1) x (2r+1)` window; 1 = 3x3, 0 = the single centre pixel as the authors did).
    pub center_depth_radius: u32,
    /// Radius of the median filter of the free map (2 = 5x5, 0 = off).
    pub free_median_radius: u32,
}

impl Default for GdiParams {
    /// The optimised planner: the Baseline's metric thresholds (until the simulator sweep of
    /// `ALGORITHMS.md` §6 fits LCT and HCT), k taken from the context (the k estimator), angles
    /// from the cluster axes.
    fn default() -> Self {
        GdiParams {
            k_policy: KPolicy::FromContext,
            angle_mode: AngleMode::ClusterAxes,
            ..GdiParams::baseline()
        }
    }
}

impl GdiParams {
    /// The authors' values (spec §2.4) made metric: their 320x240 camera at about 0.54 m had a
    /// focal length of about 302 px, so LCT 18 px = 0.032 m and T3 8 px = 0.0143 m; HCT 0.02 m;
    /// fixed k = 10; the six fixed angles their code uses; no refinement.
    pub fn baseline() -> Self {
        GdiParams {
            gripper: GripperGeometry::default(),
            lct: Lct::Metres(0.032),
            hct_m: 0.02,
            gdi_plus_half_width_m: 0.0143,
            gdi_plus_cut: 20.0,
            sample_fraction: 0.10,
            min_samples: 300,
            max_samples: 1000,
            k_policy: KPolicy::Fixed(10),
            k_max: 50,
            kmeans_restarts: 3,
            kmeans_max_iterations: 30,
            kmeans_tolerance_px: 0.1,
            kmeans_backend: KMeansBackend::Native,
            angle_mode: AngleMode::Fixed6,
            refinement: Refinement::None,
            screen: Screen::Paper,
            center_depth_radius: 1,
            free_median_radius: 2,
        }
    }

    /// Checks every field; the planner calls it once on construction. The error names the
    /// field (`gripper.max_opening_m`, `screen.clearance_m`, `lct`, ...).
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        let bad = |name: &str, reason: String| Err(ParamError::new(name, reason));
        let pos = ParamError::check_positive;
        let g = &self.gripper;
        pos("gripper.max_opening_m", g.max_opening_m)?;
        pos("gripper.finger_width_m", g.finger_width_m)?;
        pos("gripper.finger_thickness_m", g.finger_thickness_m)?;
        pos("gripper.finger_length_m", g.finger_length_m)?;
        if let Screen::Fitted(f) = &self.screen {
            f.validate()?;
            if self.refinement != Refinement::None {
                return bad(
                    "refinement",
                    "the free-space refinement applies to the paper's screen only".into(),
                );
            }
        }
        if g.max_opening_m > 2.0 {
            return bad(
                "gripper.max_opening_m",
                format!("{} m is not a parallel-jaw gripper", g.max_opening_m),
            );
        }
        let lct_ok = match self.lct {
            Lct::Pixels(p) => p.is_finite() && p >= 0.0,
            Lct::Metres(m) => m.is_finite() && m >= 0.0 && m < 0.5 * g.max_opening_m,
        };
        if !lct_ok {
            return bad(
                "lct",
                format!(
                    "must be finite, non-negative and (in metres) below half the opening, got {:?}",
                    self.lct
                ),
            );
        }
        ParamError::check_non_negative("hct_m", self.hct_m)?;
        pos("gdi_plus_half_width_m", self.gdi_plus_half_width_m)?;
        if !self.gdi_plus_cut.is_finite() || !(0.0..=100.0).contains(&self.gdi_plus_cut) {
            return bad(
                "gdi_plus_cut",
                format!(
                    "must be a percentage in [0, 100], got {}",
                    self.gdi_plus_cut
                ),
            );
        }
        if !self.sample_fraction.is_finite()
            || self.sample_fraction <= 0.0
            || self.sample_fraction > 1.0
        {
            return bad(
                "sample_fraction",
                format!("must be in (0, 1], got {}", self.sample_fraction),
            );
        }
        if self.min_samples == 0 || self.max_samples < self.min_samples {
            return bad(
                if self.min_samples == 0 {
                    "min_samples"
                } else {
                    "max_samples"
                },
                format!(
                    "need 1 <= min_samples ({}) <= max_samples ({})",
                    self.min_samples, self.max_samples
                ),
            );
        }
        if let KPolicy::Fixed(0) = self.k_policy {
            return bad("k_policy", "fixed k must be at least 1".into());
        }
        for (n, v) in [
            ("k_max", self.k_max),
            ("kmeans_restarts", self.kmeans_restarts),
            ("kmeans_max_iterations", self.kmeans_max_iterations),
        ] {
            if v == 0 {
                return bad(n, "must be at least 1, got 0".into());
            }
        }
        ParamError::check_non_negative("kmeans_tolerance_px", self.kmeans_tolerance_px)?;
        if let Refinement::FreeSpace { min_free_zone_m } = self.refinement {
            pos("refinement.min_free_zone_m", min_free_zone_m)?;
        }
        for (n, r) in [
            ("center_depth_radius", self.center_depth_radius),
            ("free_median_radius", self.free_median_radius),
        ] {
            if r > 8 {
                return bad(n, format!("must be at most 8 px, got {r}"));
            }
        }
        Ok(())
    }

    /// k for a plan: the policy's value, clamped to [1, k_max].
    pub fn k_for(&self, context_k: usize) -> usize {
        let k = match self.k_policy {
            KPolicy::FromContext => context_k,
            KPolicy::Fixed(k) => k,
        };
        k.clamp(1, self.k_max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_roundtrip() {
        for p in [GdiParams::default(), GdiParams::baseline()] {
            p.validate().unwrap();
            let s = serde_json::to_string(&p).unwrap();
            let q: GdiParams = serde_json::from_str(&s).unwrap();
            assert_eq!(p, q);
        }
        // Missing fields take the defaults.
        let q: GdiParams = serde_json::from_str(r#"{"hct_m": 0.03}"#).unwrap();
        assert_eq!(q.hct_m, 0.03);
        assert_eq!(q.gripper, GripperGeometry::default());
    }

    #[test]
    fn bad_values_are_rejected() {
        let b = GdiParams::baseline();
        let cases = [
            GdiParams {
                hct_m: f64::NAN,
                ..b
            },
            GdiParams { hct_m: -0.1, ..b },
            GdiParams {
                lct: Lct::Metres(0.2),
                ..b
            },
            GdiParams {
                lct: Lct::Pixels(-1.0),
                ..b
            },
            GdiParams {
                sample_fraction: 0.0,
                ..b
            },
            GdiParams {
                min_samples: 0,
                ..b
            },
            GdiParams {
                k_policy: KPolicy::Fixed(0),
                ..b
            },
            GdiParams {
                gdi_plus_cut: 120.0,
                ..b
            },
            GdiParams {
                refinement: Refinement::FreeSpace {
                    min_free_zone_m: -1.0,
                },
                ..b
            },
            GdiParams {
                gripper: GripperGeometry {
                    max_opening_m: 0.0,
                    ..b.gripper
                },
                ..b
            },
        ];
        for c in cases {
            assert!(c.validate().is_err(), "{c:?}");
        }
    }

    #[test]
    fn k_is_clamped() {
        let p = GdiParams::default();
        assert_eq!(p.k_for(0), 1);
        assert_eq!(p.k_for(7), 7);
        assert_eq!(p.k_for(1000), p.k_max);
        assert_eq!(GdiParams::baseline().k_for(3), 10);
    }
}
