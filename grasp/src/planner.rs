//! The GDI planner: object mask, samples, k-means, candidate rectangles, scoring, ranking.

use crate::error::Result;
use crate::gdi::{
    FittedGeometry, RectGeometry, RectScore, RectScratch, RiseScratch, centre_depth,
    connected_rise, score_fitted, score_rect,
};
use crate::kmeans::{Clustering, KMeansOptions, KMeansScratch, kmeans_into};
use crate::params::{
    AngleMode, BorderCut, FittedScreen, GdiParams, GripperGeometry, Lct, Refinement, Screen,
};
use crate::segment::{NONE, Segments, add_moments};
use dispick_core::{
    GraspCandidate, GraspPlanner, Mask, Pixel, PixelRect, PlanContext, RgbdFrame, Support,
    Workspace, median_in_place,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_1_SQRT_2, FRAC_PI_2, FRAC_PI_4, PI};
use std::sync::Mutex;

/// GDI at which both finger footprints are free (percent, with rounding slack).
const FREE_GDI: f64 = 100.0 - 1e-9;
/// Tie-break indices of the finer search's rectangles start here (after every coarse one).
const REFINED_INDEX: usize = 1 << 40;
/// Index offsets of the tie-break: segment sites first (a grasp centred on the object and
/// square to it, where the screen scores it as well as a cluster's), then the clusters'
/// candidates, then the sites on segments no cluster covers, then the refined search's.
const CLUSTER_INDEX: usize = 1 << 39;
/// Tie-break offset of the sites on segments no cluster centre falls on (after the clusters'
/// candidates: they win on their scores, or when a rule puts the others late).
const UNCOVERED_INDEX: usize = CLUSTER_INDEX + (1 << 38);
/// Uncovered segments (`uncovered_sites_m2`) whose edge to the off-mask pixels around them is
/// flush with them on more than this share get no site: on the shared real frames the two
/// segments off the objects that the object masks can check ran on flush along 89 and 100 %
/// of their edge, most of the tilted M2T2 frame's along 54–100 %, and 18 of the 19 on objects
/// along 0–15 % (docs/EXPERIMENTS.md, session 15); an object lying on another has no such edge
/// at all.
const MAX_UNCOVERED_FLUSH: f64 = 0.5;
/// Step between the fingertip depths tried on rounded sides (m).
const DEEPEN_STEP_M: f64 = 0.005;
/// The deepest grasp leaves this much of the fingers above the grasped surface (m), so the
/// palm does not reach it.
const PALM_MARGIN_M: f64 = 0.005;

/// A rectangle being scored: centre (sub-pixels), closing angle, the centre's depth and the
/// fingertip depth of the first screening (camera-z, m).
#[derive(Clone, Copy, Debug)]
struct Rect {
    centre: (f64, f64),
    angle: f64,
    z_c: f32,
    z_tip: f32,
}

/// What the planner saw and decided on a frame, for pictures and debugging.
#[derive(Clone, Debug)]
pub struct GdiDiagnostics {
    /// Object pixels: valid depth, inside the workspace, more than HCT above the support.
    pub object_mask: Mask,
    /// Object pixels / workspace pixels (the input `A` of the k estimator).
    pub area_fraction: f64,
    /// The sampled object pixels that were clustered.
    pub samples: Vec<Pixel>,
    /// Cluster index of every sample.
    pub labels: Vec<usize>,
    /// Cluster centres (k-means centroids, before snapping onto the object).
    pub centroids: Vec<Pixel>,
    /// k actually used (after clamping to `k_max` and to the number of samples).
    pub k: usize,
    /// k-means inertia, pixels².
    pub inertia: f64,
    /// Median support depth over the workspace, metres (the fallback pixel scale).
    pub support_depth_m: f64,
    /// Rectangles scored.
    pub rectangles: usize,
    /// Rectangles dropped (GDI+ below the cut, no depth at the centre, no landing zone).
    pub rejected: usize,
}

/// Reusable buffers of one plan. Keep one per thread and pass it to [`GdiPlanner::plan_into`] to
/// plan without allocating beyond the output and the object mask.
#[derive(Clone, Debug, Default)]
pub struct PlanScratch {
    object_idx: Vec<u32>,
    points: Vec<[f32; 2]>,
    support_vals: Vec<f32>,
    kmeans: KMeansScratch,
    clustering: Clustering,
    moments: Vec<[f64; 6]>,
    rect: RectScratch,
    /// Cluster visiting order of a pass.
    order: Vec<usize>,
    /// The candidates found so far, in the order they were found.
    ranked: Vec<Ranked>,
    rise: RiseScratch,
    segments: Segments,
    /// Per-segment moments (`Segments::moments_into`).
    seg_moments: Vec<[f64; 6]>,
    /// Segment sites of pass 0: centre, closing angles, cluster.
    sites: Vec<Site>,
}

/// A grasp site on a depth-connected segment: its centroid, closing across its major axis and
/// along it, credited to the first cluster whose centre lies on the segment.
#[derive(Clone, Copy, Debug)]
struct Site {
    centre: (f64, f64),
    angles: [f64; 2],
    cluster: usize,
    /// On a segment that no cluster centre falls on (`uncovered_sites_m2`).
    uncovered: bool,
}

/// A candidate with what the ranking reads besides its scores.
#[derive(Clone, Debug)]
struct Ranked {
    cand: GraspCandidate,
    /// (cluster, angle) index: the last tie-break.
    index: usize,
    /// Whether the plates meet steep sides around one surface (the fitted screen's tests).
    passes: bool,
    /// How steep those sides are, capped at the screen's `min_wall_slope` (0: paper screen).
    grip: f64,
    /// Whether a face under a plate is farther from parallel to it than the screen's
    /// `max_face_skew_m`.
    skewed: bool,
    /// How far from parallel to the plates the faces they meet are (m; 0 when not measured:
    /// [`RectScore::face_skew_m`]).
    face_skew_m: f64,
}

/// The domain-independent GDI grasp planner (Pharswan et al. 2019, as improved in the paper's
/// §III-B). See the crate documentation for the pipeline.
#[derive(Debug)]
pub struct GdiPlanner {
    params: GdiParams,
    scratch: Mutex<PlanScratch>,
}

impl Clone for GdiPlanner {
    fn clone(&self) -> Self {
        GdiPlanner {
            params: self.params,
            scratch: Mutex::new(PlanScratch::default()),
        }
    }
}

impl Default for GdiPlanner {
    fn default() -> Self {
        GdiPlanner {
            params: GdiParams::default(),
            scratch: Mutex::new(PlanScratch::default()),
        }
    }
}

/// One scored rectangle (see [`GdiPlanner::score_rectangle`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RectangleScore {
    /// GDI, percent.
    pub gdi: f64,
    /// GDI+, percent.
    pub gdi_plus: f64,
    /// GDI + GDI+.
    pub score: f64,
    /// Centre depth used for the free test, metres.
    pub depth_m: f64,
    /// False when the GDI+ cut rejects the rectangle.
    pub accepted: bool,
}

impl GdiPlanner {
    /// A planner with validated parameters.
    pub fn new(params: GdiParams) -> Result<Self> {
        params.validate()?;
        Ok(GdiPlanner {
            params,
            scratch: Mutex::new(PlanScratch::default()),
        })
    }

    /// The Baseline planner ([`GdiParams::baseline`]).
    pub fn baseline() -> Self {
        GdiPlanner {
            params: GdiParams::baseline(),
            scratch: Mutex::new(PlanScratch::default()),
        }
    }

    /// The parameters.
    pub fn params(&self) -> &GdiParams {
        &self.params
    }

    /// Object pixels of a frame as this planner sees them (more than HCT above the support).
    pub fn object_mask(&self, frame: &RgbdFrame) -> Result<Mask> {
        check_depth(frame)?;
        Ok(frame.object_mask(self.params.hct_m as f32)?)
    }

    /// Candidates best first, with buffers reused from `scratch`.
    pub fn plan_into(
        &self,
        frame: &RgbdFrame,
        ctx: &PlanContext,
        scratch: &mut PlanScratch,
    ) -> Result<Vec<GraspCandidate>> {
        self.run(frame, ctx, scratch, false).map(|(c, _)| c)
    }

    /// Candidates best first plus what the planner saw (mask, samples, clusters, A).
    pub fn plan_with_diagnostics(
        &self,
        frame: &RgbdFrame,
        ctx: &PlanContext,
    ) -> Result<(Vec<GraspCandidate>, GdiDiagnostics)> {
        let mut scratch = PlanScratch::default();
        let (c, d) = self.run(frame, ctx, &mut scratch, true)?;
        let d = d.ok_or_else(|| dispick_core::ParamError::new("diagnostics", "not built"))?;
        Ok((c, d))
    }

    /// Scores one rectangle centred at `center` with the closing axis along `angle_rad`, exactly as
    /// the planner scores its candidates (no refinement). `None` when the centre has no depth.
    pub fn score_rectangle(
        &self,
        frame: &RgbdFrame,
        center: Pixel,
        angle_rad: f64,
    ) -> Result<Option<RectangleScore>> {
        check_depth(frame)?;
        if !center.is_finite() || !angle_rad.is_finite() {
            return Err(dispick_core::ParamError::new(
                "center, angle_rad",
                "rectangle centre and angle must be finite",
            )
            .into());
        }
        let support = frame.support()?;
        let mut vals = Vec::new();
        let fallback = median_support(frame, support, &mut vals);
        let p = &self.params;
        let (cu, cv) = (center.u.round() as i64, center.v.round() as i64);
        let Some(z_c) = centre_depth(frame.depth(), cu, cv, p.center_depth_radius) else {
            return Ok(None);
        };
        let g = self.geometry(frame, support, cu, cv, fallback, z_c)?;
        let mut s = RectScratch::default();
        let r = score_rect(
            frame.depth(),
            center.u,
            center.v,
            angle_rad,
            z_c,
            p.hct_m as f32,
            &g,
            p.free_median_radius,
            Refinement::None,
            &mut s,
        );
        Ok(r.map(|r| RectangleScore {
            gdi: r.gdi,
            gdi_plus: r.gdi_plus,
            score: r.gdi + r.gdi_plus,
            depth_m: z_c as f64,
            accepted: r.gdi_plus >= p.gdi_plus_cut,
        }))
    }

    /// Rectangle geometry in pixels at the support depth under (u, v).
    fn geometry(
        &self,
        frame: &RgbdFrame,
        support: &Support,
        u: i64,
        v: i64,
        fallback_support: f64,
        z_c: f32,
    ) -> Result<RectGeometry> {
        let p = &self.params;
        let k = frame.intrinsics();
        let zs = if u >= 0 && v >= 0 {
            support.depth_at(u as u32, v as u32) as f64
        } else {
            f64::NAN
        };
        // The support under the centre; else the workspace median; else the centre itself.
        let zs = [zs, fallback_support, z_c as f64]
            .into_iter()
            .find(|z| z.is_finite() && *z > 0.0)
            .ok_or_else(|| {
                dispick_core::Error::MissingDepth("no support depth for the pixel scale".into())
            })?;
        let px = |m: f64| m * k.mean_focal() / zs;
        let opening_px = px(p.gripper.max_opening_m);
        let width_px = px(p.gripper.finger_width_m);
        if !(3.0..=4096.0).contains(&opening_px) {
            return Err(dispick_core::ParamError::new(
                "gripper.max_opening_m",
                format!("projects to {opening_px:.1} px at {zs:.3} m: outside 3..4096 px"),
            )
            .into());
        }
        let lct_px = match p.lct {
            Lct::Pixels(x) => x,
            Lct::Metres(m) => px(m),
        };
        let zone_px = match p.refinement {
            Refinement::None => 0.0,
            Refinement::FreeSpace { min_free_zone_m } => px(min_free_zone_m),
        };
        Ok(RectGeometry {
            len: (opening_px.round() as usize).max(3),
            wid: (width_px.round() as usize).max(1),
            opening_px,
            width_px,
            lct_px,
            strip_px: px(p.gdi_plus_half_width_m).max(0.5),
            zone_px,
        })
    }

    /// The fitted screen's geometry at the centre's depth, with the fingertip and palm depths.
    fn fitted_geometry(
        &self,
        frame: &RgbdFrame,
        support: &Support,
        u: i64,
        v: i64,
        z_c: f32,
        f: &FittedScreen,
    ) -> (FittedGeometry, f32, f32) {
        let p = &self.params;
        let gr = &p.gripper;
        let zc = z_c as f64;
        let px = |m: f64| m * frame.intrinsics().mean_focal() / zc;
        let zs = if u >= 0 && v >= 0 {
            support.depth_at(u as u32, v as u32) as f64
        } else {
            f64::NAN
        };
        let mut z_tip = zc + f.grasp_depth_m;
        if zs.is_finite() && zs > 0.0 {
            z_tip = z_tip.min(zs - f.table_clearance_m).max(zc);
        }
        let z_palm = z_tip - gr.finger_length_m;
        let max_half_px = px(0.5 * (gr.max_opening_m - f.opening_margin_m).max(0.0));
        let footprint_px = px(gr.finger_thickness_m + f.footprint_extra_m);
        let half_len = (max_half_px + footprint_px).ceil() as usize + 2;
        let plate_half_px = px(0.5 * gr.finger_width_m);
        let half_wid = (plate_half_px + px(f.footprint_side_m)).ceil().max(1.0) as usize;
        (
            FittedGeometry {
                half_len: half_len.min(4096),
                half_wid: half_wid.min(1024),
                plate_half_px,
                max_half_px,
                clearance_px: px(f.clearance_m),
                footprint_px,
                palm_half_px: px(0.5 * gr.max_opening_m + gr.finger_thickness_m),
                palm_band_px: px(f.footprint_side_m),
                strip_px: px(p.gdi_plus_half_width_m).max(0.5),
                m_per_px: zc / frame.intrinsics().mean_focal(),
                max_palm_hit: f.max_palm_hit,
                principal: (frame.intrinsics().cx, frame.intrinsics().cy),
                z_c,
                perp_search_px: px(f.centre_search_m).round().clamp(0.0, 4096.0) as usize,
                face_skew: f.max_face_skew_m > 0.0 || f.narrow_first_m > 0.0,
                split_valley_m: if f.max_split_frac < 1.0 {
                    f.max_valley_m
                } else {
                    0.0
                },
                lower_step_m: f.lower_step_m as f32,
            },
            z_tip as f32,
            z_palm as f32,
        )
    }

    /// Stacked objects: when the run at the first depth holds a lower object beyond a step
    /// down ([`FittedScreen::lower_step_m`]), the same rectangle with the fingertips
    /// `lower_margin_m` above that object's surface, if they still reach `min_grasp_depth_m`
    /// below the grasped one and the rectangle still passes the screen. Returns the score and
    /// the depth below the surface, or `None` to keep the first depth.
    fn above_lower(
        &self,
        frame: &RgbdFrame,
        at: Rect,
        f: &FittedScreen,
        fg: &FittedGeometry,
        first: &RectScore,
        scratch: &mut RectScratch,
    ) -> Option<(RectScore, Option<f64>)> {
        let lower = first.lower_m? as f64;
        let zc = at.z_c as f64;
        let z_tip = lower - f.lower_margin_m;
        if z_tip - zc < f.min_grasp_depth_m || z_tip >= at.z_tip as f64 {
            return None;
        }
        self.fitted_at(frame, at, z_tip, fg, scratch)
            .map(|r| (r, Some(z_tip - zc)))
    }

    /// The rectangle `at` screened again with the fingertips at `z_tip` (camera-z, m) and the
    /// palm a finger length above them.
    fn fitted_at(
        &self,
        frame: &RgbdFrame,
        at: Rect,
        z_tip: f64,
        fg: &FittedGeometry,
        scratch: &mut RectScratch,
    ) -> Option<RectScore> {
        let z_palm = z_tip - self.params.gripper.finger_length_m;
        let (cu, cv) = at.centre;
        score_fitted(
            frame.depth(),
            cu,
            cv,
            at.angle,
            z_tip as f32,
            z_palm as f32,
            fg,
            self.params.free_median_radius,
            scratch,
        )
    }

    /// Tries fingertip depths below `at.z_tip`, 5 mm apart, down to the screen's
    /// `max_grasp_depth_m` (and 5 mm short of the finger length; never below the support's
    /// clearance), and keeps the one whose sides are steepest where the plates meet them,
    /// among those whose footprints are at least as free as at the first depth. Returns the
    /// score and, when a deeper one was taken, its depth below the surface (nominal: the
    /// executor clamps it at the table itself, as it does the default depth).
    #[allow(clippy::too_many_arguments)]
    fn deepen(
        &self,
        frame: &RgbdFrame,
        support: &Support,
        (iu, iv): (i64, i64),
        at: Rect,
        f: &FittedScreen,
        fg: &FittedGeometry,
        first: RectScore,
        scratch: &mut RectScratch,
    ) -> (RectScore, Option<f64>) {
        let gr = &self.params.gripper;
        let deepest = f.max_grasp_depth_m.min(gr.finger_length_m - PALM_MARGIN_M);
        let zs = if iu >= 0 && iv >= 0 {
            support.depth_at(iu as u32, iv as u32) as f64
        } else {
            f64::NAN
        };
        let floor = if zs.is_finite() && zs > 0.0 {
            zs - f.table_clearance_m
        } else {
            f64::INFINITY
        };
        let zc = at.z_c as f64;
        let mut best = (first, None);
        let mut last = at.z_tip as f64;
        let mut d = f.grasp_depth_m + DEEPEN_STEP_M;
        while d <= deepest + 1e-9 {
            let z_tip = (zc + d).min(floor);
            if z_tip <= last + 1e-4 {
                break;
            }
            last = z_tip;
            if let Some(r) = self.fitted_at(frame, at, z_tip, fg, scratch)
                && r.gdi >= first.gdi
                && r.wall_slope > best.0.wall_slope
                // The run may widen as the sides curve out, but by no more than 45° sides
                // would: a wider step is a neighbour joining the run.
                && r.opening_px - first.opening_px
                    <= 2.0 * (z_tip - at.z_tip as f64) / fg.m_per_px + 1.0
            {
                best = (r, Some(d));
            }
            d += DEEPEN_STEP_M;
        }
        best
    }

    fn run(
        &self,
        frame: &RgbdFrame,
        ctx: &PlanContext,
        s: &mut PlanScratch,
        want_diag: bool,
    ) -> Result<(Vec<GraspCandidate>, Option<GdiDiagnostics>)> {
        let p = &self.params;
        check_depth(frame)?;
        s.rect.forget_samples();
        let support = frame.support()?;
        let mask = frame.object_mask(p.hct_m as f32)?;
        let width = frame.width();

        s.object_idx.clear();
        s.object_idx.extend(
            mask.data()
                .iter()
                .enumerate()
                .filter_map(|(i, &b)| b.then_some(i as u32)),
        );
        let n_obj = s.object_idx.len();
        let area_fraction = n_obj as f64 / frame.workspace_pixel_count().max(1) as f64;
        let support_depth = median_support(frame, support, &mut s.support_vals);

        // Seeded samples: a partial Fisher-Yates shuffle of the object pixels.
        let mut rng = ChaCha8Rng::seed_from_u64(ctx.seed);
        let m = ((p.sample_fraction * n_obj as f64).round() as usize)
            .clamp(p.min_samples, p.max_samples)
            .min(n_obj);
        for i in 0..m {
            let j = rng.gen_range(i..n_obj);
            s.object_idx.swap(i, j);
        }
        s.points.clear();
        s.points.extend(
            s.object_idx[..m]
                .iter()
                .map(|&i| [(i % width) as f32, (i / width) as f32]),
        );

        let k = p.k_for(ctx.k).min(m.max(1));
        let opts = KMeansOptions {
            k,
            restarts: p.kmeans_restarts,
            max_iterations: p.kmeans_max_iterations,
            tolerance_px: p.kmeans_tolerance_px,
            seed: rng.r#gen::<u64>(),
            backend: p.kmeans_backend,
        };
        kmeans_into(&s.points, &opts, &mut s.kmeans, &mut s.clustering)?;
        let n_clusters = s.clustering.centroids.len();

        // Per-cluster sums for centroid and second moments: n, Σu, Σv, Σuu, Σvv, Σuv.
        s.moments.clear();
        s.moments.resize(n_clusters, [0.0; 6]);
        for (pt, &l) in s.points.iter().zip(&s.clustering.labels) {
            add_moments(&mut s.moments[l], pt[0] as f64, pt[1] as f64);
        }

        // The depth-connected segments, when a rule reads them; with `segment_sites`, one
        // more grasp site per segment that holds a cluster centre (`Site`).
        let fitted_screen = match &p.screen {
            Screen::Fitted(f) => Some(f),
            Screen::Paper => None,
        };
        // Labelled now when candidate generation reads them (sites, skipped cut objects),
        // else after the ranking, and only if a rule will read them there.
        let skip_cut = fitted_screen.is_some_and(|f| f.border_cut == BorderCut::Skip);
        let mut labelled = false;
        // Whether `s.seg_moments` holds this frame's segment moments.
        let mut have_moments = false;
        s.sites.clear();
        let centre_seg = fitted_screen.is_some_and(|f| f.centre_on_segment);
        let axes_seg = fitted_screen.is_some_and(|f| f.axes_on_segment)
            && p.angle_mode == AngleMode::ClusterAxes;
        if let Some(f) = fitted_screen
            && (f.segment_sites || f.uncovered_sites_m2 > 0.0 || skip_cut || centre_seg || axes_seg)
        {
            label_segments(frame, &mask, f, &mut s.segments);
            labelled = true;
            if f.segment_sites || f.uncovered_sites_m2 > 0.0 || centre_seg {
                s.segments.moments_into(&mut s.seg_moments);
                have_moments = true;
                // The segment under each cluster centre (NONE: the centre is off them all).
                let covered: Vec<(usize, u32, (f64, f64))> = (0..n_clusters)
                    .filter(|&c| s.moments[c][0] > 0.0)
                    .map(|c| {
                        let cc = cluster_centre(
                            &s.moments[c],
                            &s.points,
                            &s.clustering.labels,
                            c,
                            &mask,
                        );
                        (c, s.segments.label_at(rounded(Pixel::new(cc.0, cc.1))), cc)
                    })
                    .collect();
                let is_covered = |l: u32| covered.iter().any(|&(_, cl, _)| cl == l);
                let site_of = |l: u32, c: usize| {
                    segment_site(
                        &s.seg_moments[l as usize],
                        l,
                        &s.segments,
                        frame,
                        p.gripper.max_opening_m,
                        c,
                    )
                };
                if f.segment_sites {
                    let mut seen: Vec<u32> = Vec::new();
                    for &(c, l, _) in &covered {
                        if l == NONE || seen.contains(&l) {
                            continue;
                        }
                        seen.push(l);
                        s.sites.extend(site_of(l, c));
                    }
                }
                if f.uncovered_sites_m2 > 0.0 && !covered.is_empty() {
                    // A pixel's area at the support's depth, m².
                    let px_m = support_depth / frame.intrinsics().mean_focal();
                    // No support depth for the scale: no size to hold segments to, no sites.
                    let min_px = f.uncovered_sites_m2 / (px_m * px_m);
                    let min_px = if min_px.is_finite() {
                        min_px.max(1.0)
                    } else {
                        f64::INFINITY
                    };
                    for (l, m) in s.seg_moments.iter().enumerate() {
                        let l = l as u32;
                        // Only what stands up from its surroundings: a segment whose edge
                        // runs on flush into the pixels off the mask around it is a patch of
                        // the support the object mask holds (a warped or tilted table's far
                        // end), not an object lying on another.
                        if m[0] < min_px
                            || is_covered(l)
                            || s.segments.flush_share(l) > MAX_UNCOVERED_FLUSH
                        {
                            continue;
                        }
                        // Reported as the nearest cluster's candidate.
                        let (mu, mv) = (m[1] / m[0], m[2] / m[0]);
                        let nearest = covered
                            .iter()
                            .min_by(|a, b| {
                                let d = |x: &(usize, u32, (f64, f64))| {
                                    (x.2.0 - mu).powi(2) + (x.2.1 - mv).powi(2)
                                };
                                d(a).total_cmp(&d(b))
                            })
                            .map_or(0, |x| x.0);
                        s.sites.extend(site_of(l, nearest).map(|st| Site {
                            uncovered: true,
                            ..st
                        }));
                    }
                }
            }
        }

        let angles_fixed: [f64; 6] = std::array::from_fn(|i| i as f64 * PI / 6.0);
        let mut rectangles = 0usize;
        let mut rejected = 0usize;
        s.ranked.clear();
        let (min_wall_slope, max_valley, max_split, max_skew) = match &p.screen {
            Screen::Paper => (0.0, f64::INFINITY, 1.0, f64::INFINITY),
            Screen::Fitted(f) => (
                f.min_wall_slope,
                if f.max_valley_m > 0.0 {
                    f.max_valley_m
                } else {
                    f64::INFINITY
                },
                f.max_split_frac,
                if f.max_face_skew_m > 0.0 {
                    f.max_face_skew_m
                } else {
                    f64::INFINITY
                },
            ),
        };
        let kin = frame.intrinsics();
        let (refine_angles, refine_clusters) = match &p.screen {
            Screen::Fitted(f) => (f.refine_angles, f.refine_clusters),
            Screen::Paper => (0, 0),
        };
        let refine_angle_set: Vec<f64> = (0..refine_angles)
            .map(|i| i as f64 * PI / refine_angles as f64)
            .collect();
        for pass in 0..2 {
            // The finer search: only when the coarse one found no placement with both finger
            // footprints free among the grasps that pass the side tests.
            if pass == 1
                && (refine_angles == 0
                    || s.ranked.iter().any(|r| r.passes && r.cand.gdi >= FREE_GDI))
            {
                break;
            }
            // Pass 1 visits the clusters best coarse candidate first, at most
            // `refine_clusters` of them, and stops at the first free placement.
            s.order.clear();
            s.order.extend(0..n_clusters);
            if pass == 0 {
                s.order.extend(n_clusters..n_clusters + s.sites.len());
            }
            if pass == 1 {
                let mut best = vec![f64::NEG_INFINITY; n_clusters];
                for Ranked { cand, passes, .. } in &s.ranked {
                    let key = cand.score + if *passes { 1e3 } else { 0.0 };
                    if cand.cluster < n_clusters && key > best[cand.cluster] {
                        best[cand.cluster] = key;
                    }
                }
                s.order
                    .sort_by(|&a, &b| best[b].total_cmp(&best[a]).then(a.cmp(&b)));
                s.order.truncate(refine_clusters);
            }
            for oc in 0..s.order.len() {
                let c = s.order[oc];
                if pass == 1
                    && oc > 0
                    && s.ranked.iter().any(|r| r.passes && r.cand.gdi >= FREE_GDI)
                {
                    break;
                }
                let site = c.checked_sub(n_clusters).map(|j| (j, s.sites[j]));
                let (cu, cv, major) = match site {
                    Some((_, st)) => (st.centre.0, st.centre.1, 0.0),
                    None => {
                        if s.moments[c][0] == 0.0 {
                            continue;
                        }
                        let (cu, cv) = cluster_centre(
                            &s.moments[c],
                            &s.points,
                            &s.clustering.labels,
                            c,
                            &mask,
                        );
                        let major = if axes_seg && pass == 0 {
                            let l = s.segments.label_at(rounded(Pixel::new(cu, cv)));
                            segment_axis(&s.points, &s.clustering.labels, c, &s.segments, l)
                                .unwrap_or_else(|| major_axis(&s.moments[c]))
                        } else {
                            major_axis(&s.moments[c])
                        };
                        (cu, cv, major)
                    }
                };
                let c = site.map_or(c, |(_, st)| st.cluster);
                // Pass 1: the centre and four neighbours `refine_offset_m` away, if on the object.
                let mut centres = [(cu, cv); 5];
                let mut n_centres = 1;
                if pass == 1
                    && let Screen::Fitted(f) = &p.screen
                    && let Some(z0) =
                        centre_depth(frame.depth(), cu.round() as i64, cv.round() as i64, 0)
                {
                    let d = f.refine_offset_m * kin.mean_focal() / z0 as f64;
                    for (du, dv) in [(d, 0.0), (-d, 0.0), (0.0, d), (0.0, -d)] {
                        let (u, v) = (cu + du, cv + dv);
                        if Pixel::new(u, v)
                            .to_index(frame.width(), frame.height())
                            .is_some_and(|(iu, iv)| mask.get(iu, iv))
                        {
                            centres[n_centres] = (u, v);
                            n_centres += 1;
                        }
                    }
                }
                for (oi, &(cu0, cv0)) in centres[..n_centres].iter().enumerate() {
                    let angles: &[f64] = if let Some((_, st)) = &site {
                        &st.angles
                    } else if pass == 1 {
                        &refine_angle_set
                    } else {
                        match p.angle_mode {
                            AngleMode::Fixed6 => &angles_fixed,
                            AngleMode::ClusterAxes => &[
                                major + FRAC_PI_2,
                                major + FRAC_PI_2 - FRAC_PI_4,
                                major + FRAC_PI_2 + FRAC_PI_4,
                                major,
                            ],
                        }
                    };
                    // The centre's depth and rectangle geometry, per distinct centre pixel
                    // (every angle shares the cluster's centre unless `centre_on_segment`
                    // moves it along that angle's plates).
                    let mut at_centre: Option<((i64, i64), Option<_>)> = None;
                    for (ai, &raw_angle) in angles.iter().enumerate() {
                        rectangles += 1;
                        let angle = raw_angle.rem_euclid(PI);
                        let (cu, cv) = if centre_seg && site.is_none() {
                            on_segment_line(&s.segments, &s.seg_moments, (cu0, cv0), angle)
                        } else {
                            (cu0, cv0)
                        };
                        let (iu, iv) = (cu.round() as i64, cv.round() as i64);
                        if at_centre.as_ref().is_none_or(|(at, _)| *at != (iu, iv)) {
                            let here =
                                match centre_depth(frame.depth(), iu, iv, p.center_depth_radius) {
                                    None => None,
                                    Some(z_c) => {
                                        let g = self.geometry(
                                            frame,
                                            support,
                                            iu,
                                            iv,
                                            support_depth,
                                            z_c,
                                        )?;
                                        let fitted =
                                            match &p.screen {
                                                Screen::Paper => None,
                                                Screen::Fitted(f) => Some(self.fitted_geometry(
                                                    frame, support, iu, iv, z_c, f,
                                                )),
                                            };
                                        Some((z_c, g, fitted))
                                    }
                                };
                            at_centre = Some(((iu, iv), here));
                        }
                        let Some((_, Some((z_c, g, fitted)))) = &at_centre else {
                            rejected += 1;
                            continue;
                        };
                        let (z_c, g) = (*z_c, g);
                        let scored = match fitted {
                            None => score_rect(
                                frame.depth(),
                                cu,
                                cv,
                                angle,
                                z_c,
                                p.hct_m as f32,
                                g,
                                p.free_median_radius,
                                p.refinement,
                                &mut s.rect,
                            )
                            .map(|r| (r, None, false)),
                            Some((fg, z_tip, z_palm)) => score_fitted(
                                frame.depth(),
                                cu,
                                cv,
                                angle,
                                *z_tip,
                                *z_palm,
                                fg,
                                p.free_median_radius,
                                &mut s.rect,
                            )
                            .map(|r| {
                                let Screen::Fitted(f) = &p.screen else {
                                    return (r, None, false);
                                };
                                let at = Rect {
                                    centre: (cu, cv),
                                    angle,
                                    z_c,
                                    z_tip: *z_tip,
                                };
                                if let Some((r, d)) =
                                    self.above_lower(frame, at, f, fg, &r, &mut s.rect)
                                {
                                    (r, d, false)
                                } else if r.stepped {
                                    // A step inside the run that the fingertips cannot stop
                                    // above: deeper, the plates would close on more of what
                                    // lies past it (or enter the gap beside a neighbour).
                                    (r, None, f.thin_top_last && r.second_surface)
                                } else if r.wall_slope < f.deepen_below_slope {
                                    let (r, d) = self.deepen(
                                        frame,
                                        support,
                                        (iu, iv),
                                        at,
                                        f,
                                        fg,
                                        r,
                                        &mut s.rect,
                                    );
                                    (r, d, false)
                                } else {
                                    (r, None, false)
                                }
                            }),
                        };
                        let Some((r, deeper, thin_top)) = scored else {
                            rejected += 1;
                            continue;
                        };
                        if r.gdi_plus < p.gdi_plus_cut {
                            rejected += 1;
                            continue;
                        }
                        let (sn, cs) = angle.sin_cos();
                        let center = Pixel::new(
                            cu + r.shift_px * cs - r.shift_perp_px * sn,
                            cv + r.shift_px * sn + r.shift_perp_px * cs,
                        );
                        // Missing depth is never a grasp centre.
                        let centre_known = center
                            .to_index(frame.width(), frame.height())
                            .and_then(|(u, v)| frame.depth().get(u, v))
                            .is_some();
                        if !centre_known {
                            rejected += 1;
                            continue;
                        }
                        if skip_cut && s.segments.cut(s.segments.label_at(rounded(center))) {
                            rejected += 1;
                            continue;
                        }
                        let depth_m = z_c as f64;
                        let scale = g.opening_px / p.gripper.max_opening_m;
                        let opening_m = r.opening_m.unwrap_or(r.opening_px / scale);
                        let Ok(mut cand) = GraspCandidate::new(
                            kin,
                            center,
                            angle,
                            opening_m,
                            p.gripper.finger_width_m,
                            depth_m,
                        ) else {
                            rejected += 1;
                            continue;
                        };
                        // The rectangle as screened: its pixel sizes are the screen's (at the
                        // support depth for the paper's screen), not the centre depth's.
                        (cand.opening_px, cand.width_px) = (r.opening_px, g.width_px);
                        (cand.gdi, cand.gdi_plus, cand.score) =
                            (r.gdi, r.gdi_plus, r.gdi + r.gdi_plus);
                        (cand.cluster, cand.grasp_depth_m) = (c, deeper);
                        s.ranked.push(Ranked {
                            cand,
                            index: if let Some((j, st)) = site {
                                (if st.uncovered { UNCOVERED_INDEX } else { 0 }) + j * 2 + ai
                            } else if pass == 0 {
                                CLUSTER_INDEX + c * angles.len() + ai
                            } else {
                                REFINED_INDEX + (c * 5 + oi) * angles.len() + ai
                            },
                            passes: !thin_top
                                && r.wall_slope >= min_wall_slope
                                && r.valley_m <= max_valley
                                && (max_split >= 1.0 || r.split_frac <= max_split),
                            skewed: r.face_skew_m > max_skew,
                            face_skew_m: r.face_skew_m,
                            grip: r.wall_slope.min(min_wall_slope),
                        });
                    }
                }
            }
        }
        // Best first: grasps that meet steep sides around one surface (fitted screen); among
        // those that do not, the steeper sides (capped at `min_wall_slope`: faces further
        // inside the friction cone hold better); then score, GDI+, the shallower centre (the
        // higher object) and the lower (cluster, angle) index.
        s.ranked.sort_by(|x, y| {
            let (a, b) = (&x.cand, &y.cand);
            y.passes
                .cmp(&x.passes)
                .then(y.grip.total_cmp(&x.grip))
                .then(b.score.total_cmp(&a.score))
                .then(b.gdi_plus.total_cmp(&a.gdi_plus))
                .then(a.depth_m.total_cmp(&b.depth_m))
                .then(x.index.cmp(&y.index))
        });
        if let Screen::Fitted(f) = &p.screen {
            let rules = f.max_other_segment > 0.0
                || f.max_face_skew_m > 0.0
                || f.max_on_top > 0.0
                || f.long_axis_late > 0.0
                || f.across_axis_late > 0.0
                || f.lever_arm_late_m > 0.0
                || f.narrow_first_m > 0.0
                || f.border_cut == BorderCut::Late;
            // Every segment rule only reorders passing candidates, and only when the best one
            // passes (`segment_rules`); `passing_late` with none passing is a no-op.
            if rules && !labelled && s.ranked.first().is_some_and(|r| r.passes) {
                label_segments(frame, &mask, f, &mut s.segments);
            }
            if f.border_cut == BorderCut::Late {
                let seg = &s.segments;
                passing_late(&mut s.ranked, usize::MAX, |r| {
                    seg.cut(seg.label_at(rounded(r.cand.center)))
                });
            }
            if f.long_axis_late > 0.0 && s.ranked.first().is_some_and(|r| r.passes) {
                if !have_moments {
                    s.segments.moments_into(&mut s.seg_moments);
                }
                long_axis_late(f.long_axis_late, &mut s.ranked, &s.segments, &s.seg_moments);
                have_moments = true;
            }
            if f.narrow_first_m > 0.0 && s.ranked.first().is_some_and(|r| r.passes) {
                narrow_first(f.narrow_first_m, &mut s.ranked, &s.segments);
            }
            if f.across_axis_late > 0.0 && s.ranked.first().is_some_and(|r| r.passes) {
                if !have_moments {
                    s.segments.moments_into(&mut s.seg_moments);
                    have_moments = true;
                }
                across_axis_late(
                    f.across_axis_late,
                    &mut s.ranked,
                    &s.segments,
                    &s.seg_moments,
                );
            }
            if f.lever_arm_late_m > 0.0 && s.ranked.first().is_some_and(|r| r.passes) {
                if !have_moments {
                    s.segments.moments_into(&mut s.seg_moments);
                }
                let focal = frame.intrinsics().mean_focal();
                lever_arm_late(f, focal, &mut s.ranked, &s.segments, &s.seg_moments);
            }
            if f.max_other_segment > 0.0 || f.max_face_skew_m > 0.0 || f.max_on_top > 0.0 {
                segment_rules(frame, f, &p.gripper, &mut s.ranked, &s.segments);
            }
            if f.max_rise_m > 0.0 && f.rise_checks > 0 {
                top_of_pile_first(frame, f, p.center_depth_radius, &mut s.ranked, &mut s.rise);
            }
        }
        let fitted = matches!(p.screen, Screen::Fitted(_));
        let out: Vec<GraspCandidate> = s
            .ranked
            .drain(..)
            .map(|r| {
                let mut c = r.cand;
                c.fits_sides = fitted.then_some(r.passes);
                c
            })
            .collect();

        let diag = want_diag.then(|| GdiDiagnostics {
            object_mask: mask,
            area_fraction,
            samples: s
                .points
                .iter()
                .map(|q| Pixel::new(q[0] as f64, q[1] as f64))
                .collect(),
            labels: s.clustering.labels.clone(),
            centroids: s
                .clustering
                .centroids
                .iter()
                .map(|c| Pixel::new(c[0], c[1]))
                .collect(),
            k: n_clusters,
            inertia: s.clustering.inertia,
            support_depth_m: support_depth,
            rectangles,
            rejected,
        });
        Ok((out, diag))
    }
}

/// Moves each candidate among the first `checked` of `ranked` (best first) for which `late`
/// holds behind every other candidate that passes the side tests with finger footprints at
/// least as free (GDI): a later choice is never one more likely to land on a neighbour. The
/// order is kept otherwise.
fn passing_late(ranked: &mut Vec<Ranked>, checked: usize, late: impl FnMut(&Ranked) -> bool) {
    passing_late_within(ranked, checked, late, |_| 0);
}

/// [`passing_late`] within groups: a late candidate moves only behind candidates of its own
/// `group` (the same object: another grasp on it is the alternative, not another object).
fn passing_late_within(
    ranked: &mut Vec<Ranked>,
    checked: usize,
    mut late: impl FnMut(&Ranked) -> bool,
    mut group: impl FnMut(&Ranked) -> u32,
) {
    let n_ok = ranked.iter().take_while(|r| r.passes).count();
    let checked = n_ok.min(checked);
    let late: Vec<bool> = (0..n_ok).map(|i| i < checked && late(&ranked[i])).collect();
    if !late.contains(&true) {
        return;
    }
    let groups: Vec<u32> = ranked[..n_ok].iter().map(&mut group).collect();
    let gdi: Vec<f64> = ranked[..n_ok].iter().map(|r| r.cand.gdi).collect();
    reorder_late(ranked, &late, |i, j| {
        groups[j] == groups[i] && gdi[j] >= gdi[i]
    });
}

/// Moves each late candidate among the first `late.len()` of `ranked` (the passing ones) just
/// past the last candidate `j` that is not late and that it may follow (`may_follow(i, j)`);
/// the order is kept otherwise.
fn reorder_late(
    ranked: &mut Vec<Ranked>,
    late: &[bool],
    may_follow: impl Fn(usize, usize) -> bool,
) {
    let n_ok = late.len();
    let key: Vec<f64> = (0..n_ok)
        .map(|i| {
            if !late[i] {
                return i as f64;
            }
            let last = (0..n_ok)
                .rev()
                .find(|&j| !late[j] && may_follow(i, j))
                .map_or(i, |j| j.max(i));
            last as f64 + 0.5
        })
        .collect();
    let mut order: Vec<usize> = (0..n_ok).collect();
    order.sort_by(|&a, &b| key[a].total_cmp(&key[b]).then(a.cmp(&b)));
    let rest = ranked.split_off(n_ok);
    let mut head: Vec<Option<Ranked>> = std::mem::take(ranked).into_iter().map(Some).collect();
    ranked.extend(order.into_iter().filter_map(|i| head[i].take()));
    ranked.extend(rest);
}

/// [`FittedScreen::long_axis_late`]: every passing candidate that closes within 45° of the
/// major axis of a segment at least `min_elongation` times longer than wide moves behind the
/// other passing candidates on its segment with footprints at least as free.
fn long_axis_late(
    min_elongation: f64,
    ranked: &mut Vec<Ranked>,
    segments: &Segments,
    moments: &[[f64; 6]],
) {
    segment_late(ranked, segments, moments, |r, m| {
        closes_along_long_axis(r, m, min_elongation)
    });
}

/// Every passing candidate for which `late(candidate, moments of its segment)` holds moves
/// behind the other passing candidates on its segment with footprints at least as free.
fn segment_late(
    ranked: &mut Vec<Ranked>,
    segments: &Segments,
    moments: &[[f64; 6]],
    late: impl Fn(&Ranked, &[f64; 6]) -> bool,
) {
    let label = |r: &Ranked| segments.label_at(rounded(r.cand.center));
    passing_late_within(
        ranked,
        usize::MAX,
        |r| moments.get(label(r) as usize).is_some_and(|m| late(r, m)),
        label,
    );
}

/// Whether the pixels with moments `m` are at least `min_elongation` times longer than wide
/// (the square root of the ratio of the covariance's eigenvalues; never for an empty set or
/// `min_elongation` ≤ 0).
fn elongated(m: &[f64; 6], min_elongation: f64) -> bool {
    if min_elongation <= 0.0 || m[0] < 1.0 {
        return false;
    }
    let (major, minor) = principal_variances(m);
    // Elongation² against the threshold², without a division by a zero width.
    major >= min_elongation * min_elongation * minor && major > 0.0
}

/// A grasp closing within this of a segment's minor axis closes across it
/// ([`FittedScreen::across_axis_late`]), degrees.
const ACROSS_MAX_DEG: f64 = 20.0;

/// [`FittedScreen::across_axis_late`]: every passing candidate that closes more than
/// [`ACROSS_MAX_DEG`] off the minor axis of a segment at least `min_elongation` times longer
/// than wide moves behind the other passing candidates on its segment with footprints at
/// least as free.
fn across_axis_late(
    min_elongation: f64,
    ranked: &mut Vec<Ranked>,
    segments: &Segments,
    moments: &[[f64; 6]],
) {
    segment_late(ranked, segments, moments, |r, m| {
        off_the_minor_axis(r, m, min_elongation)
    });
}

/// Whether `r` closes more than [`ACROSS_MAX_DEG`] off the minor axis of its segment (moments
/// `m`), that segment being at least `min_elongation` times longer than wide
/// ([`across_axis_late`]).
fn off_the_minor_axis(r: &Ranked, m: &[f64; 6], min_elongation: f64) -> bool {
    // More than ACROSS_MAX_DEG off the minor axis: within 90° − ACROSS_MAX_DEG of the major.
    elongated(m, min_elongation)
        && (r.cand.angle_rad - major_axis(m)).cos().abs() > ACROSS_MAX_DEG.to_radians().sin()
}

/// Whether `r` closes within 45° of the major axis of its segment (moments `m`), that
/// segment being at least `min_elongation` times longer than wide ([`long_axis_late`]).
fn closes_along_long_axis(r: &Ranked, m: &[f64; 6], min_elongation: f64) -> bool {
    elongated(m, min_elongation) && (r.cand.angle_rad - major_axis(m)).cos().abs() > FRAC_1_SQRT_2
}

/// The distance (m, at the grasp's depth) from the centroid of the pixels with moments `m`
/// to `r`'s closing line, the line through its centre along its closing axis.
fn lever_arm_m(r: &Ranked, m: &[f64; 6], focal: f64) -> f64 {
    let c = &r.cand;
    let (du, dv) = (m[1] / m[0] - c.center.u, m[2] / m[0] - c.center.v);
    let (sn, cs) = c.angle_rad.sin_cos();
    (cs * dv - sn * du).abs() * c.depth_m / focal
}

/// [`FittedScreen::lever_arm_late_m`]: every passing candidate whose closing line passes
/// farther than the threshold from its segment's centroid moves behind the passing
/// candidates on its segment that pass within it with footprints at least as free; grasps
/// along a long object's axis (`long_axis_late`) are neither moved nor followed.
fn lever_arm_late(
    f: &FittedScreen,
    focal: f64,
    ranked: &mut Vec<Ranked>,
    segments: &Segments,
    moments: &[[f64; 6]],
) {
    let label = passing_labels(ranked, segments);
    let n_ok = label.len();
    let seg = |i: usize| moments.get(label[i] as usize).filter(|m| m[0] >= 1.0);
    let along: Vec<bool> = (0..n_ok)
        .map(|i| seg(i).is_some_and(|m| closes_along_long_axis(&ranked[i], m, f.long_axis_late)))
        .collect();
    let late: Vec<bool> = (0..n_ok)
        .map(|i| {
            !along[i]
                && seg(i).is_some_and(|m| lever_arm_m(&ranked[i], m, focal) > f.lever_arm_late_m)
        })
        .collect();
    if !late.contains(&true) {
        return;
    }
    let gdi: Vec<f64> = ranked[..n_ok].iter().map(|r| r.cand.gdi).collect();
    reorder_late(ranked, &late, |i, j| {
        label[j] == label[i] && !along[j] && gdi[j] >= gdi[i]
    });
}

/// The segment under the centre of each of the leading passing candidates of `ranked` (one
/// label per passing candidate, in rank order).
fn passing_labels(ranked: &[Ranked], segments: &Segments) -> Vec<u32> {
    ranked
        .iter()
        .take_while(|r| r.passes)
        .map(|r| segments.label_at(rounded(r.cand.center)))
        .collect()
}

/// How far from parallel to the plates (m, [`RectScore::face_skew_m`]) the faces of a
/// narrower grasp may be for [`narrow_first`] to prefer it: beyond this the grasp is narrow
/// because it cuts across a corner (the end of a lying can or box), not because the object is
/// narrow there. 1 cm over a 2 cm plate is a face 27° off the plate.
const NARROW_MAX_SKEW_M: f64 = 0.01;

/// [`FittedScreen::narrow_first_m`]: every passing candidate moves behind the passing
/// candidates on its segment that open at least `by` less with footprints at least as free
/// and plates that meet the faces squarely (`NARROW_MAX_SKEW_M`).
fn narrow_first(by: f64, ranked: &mut Vec<Ranked>, segments: &Segments) {
    let label = passing_labels(ranked, segments);
    let n_ok = label.len();
    let open: Vec<f64> = ranked[..n_ok].iter().map(|r| r.cand.opening_m).collect();
    let gdi: Vec<f64> = ranked[..n_ok].iter().map(|r| r.cand.gdi).collect();
    let square: Vec<bool> = ranked[..n_ok]
        .iter()
        .map(|r| r.face_skew_m <= NARROW_MAX_SKEW_M)
        .collect();
    let narrower = |i: usize, j: usize| {
        label[j] == label[i]
            && label[i] != NONE
            && square[j]
            && open[j] + by <= open[i]
            && gdi[j] >= gdi[i]
    };
    let late: Vec<bool> = (0..n_ok)
        .map(|i| (0..n_ok).any(|j| narrower(i, j)))
        .collect();
    if !late.contains(&true) {
        return;
    }
    reorder_late(ranked, &late, narrower);
}

/// The ranking `ranked` (best first) with the top of the pile first
/// ([`FittedScreen::max_rise_m`]): of the first `rise_checks` candidates that pass the side
/// tests, those with a higher surface connected to theirs move behind the other candidates
/// that pass with finger footprints at least as free ([`passing_late`]); the order is kept
/// otherwise.
fn top_of_pile_first(
    frame: &RgbdFrame,
    f: &FittedScreen,
    centre_radius: u32,
    ranked: &mut Vec<Ranked>,
    s: &mut RiseScratch,
) {
    let focal = frame.intrinsics().mean_focal();
    passing_late(ranked, f.rise_checks, |Ranked { cand: c, .. }| {
        let radius = (f.rise_radius_m * focal / c.depth_m).round().max(0.0) as usize;
        let at = (c.center.u.round() as i64, c.center.v.round() as i64);
        // The surface under the centre itself (it may have slid off the cluster's).
        let z_s =
            centre_depth(frame.depth(), at.0, at.1, centre_radius).unwrap_or(c.depth_m as f32);
        let rise = connected_rise(frame.depth(), at, z_s, f.rise_band_m as f32, radius, s);
        f64::from(rise) > f.max_rise_m
    });
}

/// The ranking `ranked` (best first) after the rules that read the depth-connected segments
/// of the object mask: first, a candidate that passes the side tests but meets a face at an
/// angle ([`FittedScreen::max_face_skew_m`]) moves behind the other passing candidates on its
/// own segment with footprints at least as free; then, every passing candidate whose plates
/// would close on more than one segment ([`FittedScreen::max_other_segment`]) moves behind
/// the others that pass with footprints at least as free. The order is kept otherwise.
fn segment_rules(
    frame: &RgbdFrame,
    f: &FittedScreen,
    gripper: &GripperGeometry,
    ranked: &mut Vec<Ranked>,
    segments: &Segments,
) {
    if !ranked.first().is_some_and(|r| r.passes) {
        return;
    }
    let k = frame.intrinsics();
    if f.max_face_skew_m > 0.0 {
        passing_late_within(
            ranked,
            usize::MAX,
            |r| r.skewed,
            |r| segments.label_at(rounded(r.cand.center)),
        );
    }
    if f.max_other_segment > 0.0 {
        let depth = frame.depth();
        let (w, h) = (i64::from(frame.width()), i64::from(frame.height()));
        for r in ranked.iter_mut().take_while(|r| r.passes) {
            let c = &r.cand;
            // The region the plates close over: the opening by the plate width, where a
            // surface lies above fingertip level.
            let z_tip = (c.depth_m + c.grasp_depth_m.unwrap_or(f.grasp_depth_m)) as f32;
            let px_per_m = k.mean_focal() / c.depth_m;
            let nt = (0.5 * c.opening_m * px_per_m).round() as i64;
            let nw = (0.5 * gripper.finger_width_m * px_per_m).round() as i64;
            let px = band_pixels(c, nt, nw, (w, h))
                .filter(|&(u, v)| depth.at_i(u, v) < z_tip)
                .map(|(u, v)| (v * w + u) as usize);
            r.cand.second_object_share = Some(segments.second_share(px));
        }
        passing_late(ranked, usize::MAX, |r| {
            r.cand
                .second_object_share
                .is_some_and(|s| s > f.max_other_segment)
        });
    }
    if f.max_on_top > 0.0 {
        on_top_late(frame, f, ranked, segments);
    }
}

/// Labels the depth-connected segments of `mask` (`FittedScreen::segment_step_m`), cut where
/// they run on past the workspace's edge.
fn label_segments(frame: &RgbdFrame, mask: &Mask, f: &FittedScreen, segments: &mut Segments) {
    let w = frame.width() as usize;
    let outside = |i: usize| !frame.in_workspace((i % w) as u32, (i / w) as u32);
    segments.label_in(frame.depth(), mask, f.segment_step_m as f32, outside);
}

/// The in-image pixels of the band `half_len` pixels either side of `c`'s centre along its
/// closing axis and `half_wid` across it, row by row along the axis.
fn band_pixels(
    c: &GraspCandidate,
    half_len: i64,
    half_wid: i64,
    (w, h): (i64, i64),
) -> impl Iterator<Item = (i64, i64)> + '_ {
    let (sn, cs) = c.angle_rad.sin_cos();
    (-half_len..=half_len)
        .flat_map(move |t| (-half_wid..=half_wid).map(move |b| (t as f64, b as f64)))
        .filter_map(move |(t, b)| {
            let u = (c.center.u + t * cs - b * sn).round() as i64;
            let v = (c.center.v + t * sn + b * cs).round() as i64;
            ((0..w).contains(&u) && (0..h).contains(&v)).then_some((u, v))
        })
}

/// The major axis of cluster `c`'s samples on segment `l` (`None` when fewer than three lie on
/// it, or `l` is no segment).
fn segment_axis(
    points: &[[f32; 2]],
    labels: &[usize],
    c: usize,
    segments: &Segments,
    l: u32,
) -> Option<f64> {
    if l == NONE {
        return None;
    }
    let mut m = [0.0; 6];
    for (pt, &lc) in points.iter().zip(labels) {
        let (u, v) = (pt[0] as f64, pt[1] as f64);
        if lc == c && segments.label_at(rounded(Pixel::new(u, v))) == l {
            add_moments(&mut m, u, v);
        }
    }
    (m[0] >= 3.0).then(|| major_axis(&m))
}

/// The pixel holding `p` (rounded), as signed coordinates.
fn rounded(p: Pixel) -> (i64, i64) {
    (p.u.round() as i64, p.v.round() as i64)
}

/// The direction of the major axis of the pixels with moments `m` (n, Σu, Σv, Σu², Σv², Σuv;
/// radians).
fn major_axis(m: &[f64; 6]) -> f64 {
    let (mu20, mu02, mu11) = central_moments(m);
    0.5 * (2.0 * mu11).atan2(mu20 - mu02)
}

/// The variances along the major and the minor axis (the eigenvalues of the covariance, the
/// minor one clamped at 0) of the pixels with moments `m`.
fn principal_variances(m: &[f64; 6]) -> (f64, f64) {
    let (mu20, mu02, mu11) = central_moments(m);
    let half_diff = (0.25 * (mu20 - mu02).powi(2) + mu11 * mu11).sqrt();
    let mean = 0.5 * (mu20 + mu02);
    (mean + half_diff, (mean - half_diff).max(0.0))
}

/// The central second moments (μ20, μ02, μ11) of the pixels with moments `m`.
fn central_moments(m: &[f64; 6]) -> (f64, f64, f64) {
    let [cnt, su, sv, suu, svv, suv] = *m;
    let (mu, mv) = (su / cnt, sv / cnt);
    (
        suu / cnt - mu * mu,
        svv / cnt - mv * mv,
        suv / cnt - mu * mv,
    )
}

/// Cluster `c`'s grasp centre: its centroid, snapped onto the object when the centroid misses
/// it (a ring, an L, or a cluster spanning two objects) — the cluster's sample nearest to the
/// centroid. `m` holds the cluster's moments (non-empty).
fn cluster_centre(
    m: &[f64; 6],
    points: &[[f32; 2]],
    labels: &[usize],
    c: usize,
    mask: &Mask,
) -> (f64, f64) {
    let (mu, mv) = (m[1] / m[0], m[2] / m[0]);
    let on_object = Pixel::new(mu, mv)
        .to_index(mask.width(), mask.height())
        .is_some_and(|(u, v)| mask.get(u, v));
    if on_object {
        return (mu, mv);
    }
    let mut best = (f64::INFINITY, mu, mv);
    for (pt, &l) in points.iter().zip(labels) {
        if l == c {
            let d = (pt[0] as f64 - mu).powi(2) + (pt[1] as f64 - mv).powi(2);
            if d < best.0 {
                best = (d, pt[0] as f64, pt[1] as f64);
            }
        }
    }
    (best.1, best.2)
}

/// The grasp site of segment `l` (moments `m`): its centroid, if that lies on the segment,
/// closing across the major axis and along it — the grasp centred on the object with the
/// plates parallel to its long sides. None when the centroid misses the segment (an L, a
/// ring, two objects joined) or the segment is wider across its major axis than the gripper
/// opens (a box of width W has a standard deviation of W / √12 across it).
fn segment_site(
    m: &[f64; 6],
    l: u32,
    segments: &Segments,
    frame: &RgbdFrame,
    max_opening_m: f64,
    cluster: usize,
) -> Option<Site> {
    let cnt = m[0];
    if cnt < 1.0 {
        return None;
    }
    let (mu, mv) = (m[1] / cnt, m[2] / cnt);
    let (iu, iv) = rounded(Pixel::new(mu, mv));
    if segments.label_at((iu, iv)) != l {
        return None;
    }
    let z = centre_depth(frame.depth(), iu, iv, 1)?;
    let (_, minor_var) = principal_variances(m);
    let width_m = 12f64.sqrt() * minor_var.sqrt() * z as f64 / frame.intrinsics().mean_focal();
    if width_m > max_opening_m {
        return None;
    }
    let major = major_axis(m);
    Some(Site {
        centre: (mu, mv),
        angles: [major + FRAC_PI_2, major],
        cluster,
        uncovered: false,
    })
}

/// [`FittedScreen::centre_on_segment`]: `(cu, cv)` moved along the plates of a grasp closing
/// at `angle` onto the line through the centroid of its depth segment, when the moved centre
/// is still on that segment; else halfway there, if that is; else unmoved.
fn on_segment_line(
    segments: &Segments,
    moments: &[[f64; 6]],
    (cu, cv): (f64, f64),
    angle: f64,
) -> (f64, f64) {
    let l = segments.label_at(rounded(Pixel::new(cu, cv)));
    let Some(m) = moments.get(l as usize).filter(|m| m[0] >= 1.0) else {
        return (cu, cv);
    };
    let (sn, cs) = angle.sin_cos();
    let (pu, pv) = (-sn, cs);
    let t = (m[1] / m[0] - cu) * pu + (m[2] / m[0] - cv) * pv;
    for f in [1.0, 0.5] {
        let (u, v) = (cu + f * t * pu, cv + f * t * pv);
        if segments.label_at(rounded(Pixel::new(u, v))) == l {
            return (u, v);
        }
    }
    (cu, cv)
}

/// The nothing-on-top rule ([`FittedScreen::max_on_top`]): each passing candidate with
/// another segment standing on its target between the plates moves behind the passing
/// candidates that are not late and either have finger footprints at least as free (GDI) or
/// grasp one of the segments standing on it — the object on top is picked first.
fn on_top_late(frame: &RgbdFrame, f: &FittedScreen, ranked: &mut Vec<Ranked>, segments: &Segments) {
    let n_ok = ranked.iter().take_while(|r| r.passes).count();
    let k = frame.intrinsics();
    let depth = frame.depth();
    let (w, h) = (i64::from(frame.width()), i64::from(frame.height()));
    let mut on_top: Vec<Vec<u32>> = vec![Vec::new(); n_ok];
    let mut late = vec![false; n_ok];
    for (i, r) in ranked[..n_ok].iter().enumerate() {
        let c = &r.cand;
        let (cu, cv) = rounded(c.center);
        let own = segments.label_at((cu, cv));
        if own == NONE {
            continue;
        }
        // The target's own surface at the centre (`depth_m` is the highest surface the
        // plates close over, which may be what lies on the target).
        let Some(z_own) = centre_depth(depth, cu, cv, 1) else {
            continue;
        };
        let z_top = z_own - f.on_top_rise_m as f32;
        let px_per_m = k.mean_focal() / c.depth_m;
        let nt = (0.5 * c.opening_m * px_per_m).round() as i64;
        let nb = (f.on_top_band_m * px_per_m).round() as i64;
        let (mut cells, mut above) = (0usize, 0usize);
        for (u, v) in band_pixels(c, nt, nb, (w, h)) {
            cells += 1;
            let l = segments.label_at((u, v));
            if l != NONE && l != own && depth.at_i(u, v) < z_top {
                above += 1;
                if !on_top[i].contains(&l) {
                    on_top[i].push(l);
                }
            }
        }
        late[i] = cells > 0 && above as f64 > f.max_on_top * cells as f64;
    }
    if !late.contains(&true) {
        return;
    }
    let labels: Vec<u32> = ranked[..n_ok]
        .iter()
        .map(|r| segments.label_at(rounded(r.cand.center)))
        .collect();
    let gdi: Vec<f64> = ranked[..n_ok].iter().map(|r| r.cand.gdi).collect();
    reorder_late(ranked, &late, |i, j| {
        gdi[j] >= gdi[i] || on_top[i].contains(&labels[j])
    });
}

/// An all-missing depth image is an error, not an empty scene.
fn check_depth(frame: &RgbdFrame) -> Result<()> {
    if frame.depth().data().iter().all(|d| d.is_nan()) {
        return Err(dispick_core::Error::MissingDepth(
            "every depth pixel of the frame is missing".into(),
        )
        .into());
    }
    Ok(())
}

/// Median support depth over (a strided subset of) the workspace; NaN when unknown.
fn median_support(frame: &RgbdFrame, support: &Support, vals: &mut Vec<f32>) -> f64 {
    vals.clear();
    let (w, h) = (frame.width(), frame.height());
    let step = ((w as usize * h as usize / 4096) as f64).sqrt().max(1.0) as usize;
    for v in (0..h).step_by(step) {
        for u in (0..w).step_by(step) {
            let z = support.depth_at(u, v);
            if z.is_finite() && z > 0.0 && frame.in_workspace(u, v) {
                vals.push(z);
            }
        }
    }
    median_in_place(vals).map_or(f64::NAN, |z| z as f64)
}

impl GraspPlanner for GdiPlanner {
    fn plan(
        &self,
        frame: &RgbdFrame,
        ctx: &PlanContext,
    ) -> dispick_core::Result<Vec<GraspCandidate>> {
        // Reuse the planner's buffers when no other thread holds them.
        match self.scratch.try_lock() {
            Ok(mut s) => Ok(self.plan_into(frame, ctx, &mut s)?),
            Err(_) => Ok(self.plan_into(frame, ctx, &mut PlanScratch::default())?),
        }
    }

    fn object_area_fraction(&self, frame: &RgbdFrame) -> dispick_core::Result<f64> {
        let n = self.object_mask(frame)?.count();
        Ok(n as f64 / frame.workspace_pixel_count().max(1) as f64)
    }
}

/// A rectangular workspace guessed from where the support itself is seen: the `quantile` ..
/// `1 - quantile` range of the columns and rows of the pixels lying within `band_m` of the
/// support. For frames that come without a workspace (a bin's walls and a robot at the image
/// edge rise above the support plane and would otherwise pass for objects). A heuristic: give the
/// real workspace when it is known.
pub fn support_footprint(frame: &RgbdFrame, band_m: f32, quantile: f64) -> Result<Workspace> {
    if !(band_m.is_finite() && band_m > 0.0 && (0.0..0.5).contains(&quantile)) {
        return Err(dispick_core::ParamError::new(
            "band_m, quantile",
            format!(
                "support band {band_m} m must be positive and the quantile {quantile} in [0, 0.5)"
            ),
        )
        .into());
    }
    check_depth(frame)?;
    let support = frame.support()?;
    let (w, h) = (frame.width(), frame.height());
    let (mut us, mut vs) = (Vec::new(), Vec::new());
    for v in 0..h {
        for u in 0..w {
            if let Some(d) = frame.depth().get(u, v)
                && frame.in_workspace(u, v)
                && support.height_above(u, v, d).abs() < band_m
            {
                us.push(u);
                vs.push(v);
            }
        }
    }
    if us.is_empty() {
        return Err(
            dispick_core::Error::MissingDepth("no pixel lies on the support".into()).into(),
        );
    }
    let q = |x: &mut Vec<u32>| {
        x.sort_unstable();
        let n = x.len() - 1;
        let lo = x[(quantile * n as f64).round() as usize];
        let hi = x[((1.0 - quantile) * n as f64).round() as usize];
        (lo, hi + 1)
    };
    let (u0, u1) = q(&mut us);
    let (v0, v1) = q(&mut vs);
    Ok(Workspace::Rect(PixelRect::new(u0, v0, u1, v1)?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use dispick_core::{CameraIntrinsics, DepthImage, RgbImage};

    /// Table at 0.6 m, a 4 cm tall box over u 100..160 and a slab resting on its right edge
    /// (6 cm above the table) over u 150..175; f = 300 px.
    fn box_and_slab() -> RgbdFrame {
        let (w, h) = (320u32, 240u32);
        let z = (0..w * h)
            .map(|i| {
                let (u, v) = (i % w, i / w);
                match (u, v) {
                    (150..175, 95..125) => 0.54,
                    (100..160, 80..140) => 0.56,
                    _ => 0.6,
                }
            })
            .collect();
        let k = CameraIntrinsics::new(300.0, 300.0, 159.5, 119.5, w, h).unwrap();
        RgbdFrame::new(
            RgbImage::new(w, h),
            DepthImage::from_metres(w, h, z).unwrap(),
            k,
        )
        .unwrap()
    }

    #[test]
    fn a_candidate_under_a_resting_object_goes_behind_the_others_that_pass() {
        let f = box_and_slab();
        let k = *f.intrinsics();
        let cand = |u: f64, depth: f64, score: f64| {
            GraspCandidate::new(&k, Pixel::new(u, 110.0), 0.0, 0.06, 0.02, depth)
                .unwrap()
                .with_score(score)
        };
        // Best first: the box (under the slab), the slab, a failing candidate, the box again.
        let ranked = || {
            [
                (cand(120.0, 0.56, 200.0), true),
                (cand(162.0, 0.54, 150.0), true),
                (cand(125.0, 0.56, 190.0), false),
                (cand(130.0, 0.56, 100.0), false),
            ]
            .into_iter()
            .enumerate()
            .map(|(index, (cand, passes))| Ranked {
                cand,
                index,
                passes,
                grip: 0.0,
                skewed: false,
                face_skew_m: 0.0,
            })
            .collect::<Vec<_>>()
        };
        let screen = FittedScreen {
            max_rise_m: 0.015,
            ..FittedScreen::default()
        };
        let order = |screen: &FittedScreen| {
            let mut r = ranked();
            top_of_pile_first(&f, screen, 1, &mut r, &mut RiseScratch::default());
            r.iter().map(|x| x.cand.score).collect::<Vec<_>>()
        };
        assert_eq!(order(&screen), [150.0, 200.0, 190.0, 100.0]);
        // Checks only the first `rise_checks` candidates.
        let one = FittedScreen {
            rise_checks: 1,
            ..screen
        };
        assert_eq!(order(&one), [150.0, 200.0, 190.0, 100.0]);
        // A smaller rise than the limit keeps the order.
        let high = FittedScreen {
            max_rise_m: 0.025,
            ..screen
        };
        assert_eq!(order(&high), [200.0, 150.0, 190.0, 100.0]);
        // Failing candidates are never moved ahead of passing ones.
        let mut r = ranked();
        r[1].passes = false;
        top_of_pile_first(&f, &screen, 1, &mut r, &mut RiseScratch::default());
        let got: Vec<f64> = r.iter().map(|x| x.cand.score).collect();
        assert_eq!(got, [200.0, 150.0, 190.0, 100.0]);
    }

    #[test]
    fn diagonal_grasps_of_an_elongated_segment_go_behind_square_ones() {
        // One segment, a box 60 px long along u and 20 px wide (rows 100..120), on the table.
        let f = box_and_slab();
        let (w, h) = (f.width(), f.height());
        let mask = Mask::new(
            w,
            h,
            (0..w * h)
                .map(|i| (40..100).contains(&(i % w)) && (100..120).contains(&(i / w)))
                .collect(),
        )
        .unwrap();
        let flat = DepthImage::from_metres(w, h, vec![0.56; (w * h) as usize]).unwrap();
        let mut segments = Segments::default();
        segments.label_in(&flat, &mask, 0.005, |_| false);
        let mut moments = Vec::new();
        segments.moments_into(&mut moments);
        let k = *f.intrinsics();
        // Best first (angles from u): 45°, 30° and 10°, then 80° (10° off the minor axis v),
        // then 90° with a lower GDI.
        let ranked = || {
            [
                (45.0, 90.0),
                (30.0, 90.0),
                (10.0, 90.0),
                (80.0, 90.0),
                (90.0, 60.0),
            ]
            .into_iter()
            .enumerate()
            .map(|(index, (deg, gdi)): (usize, (f64, f64))| {
                let mut cand = GraspCandidate::new(
                    &k,
                    Pixel::new(70.0, 110.0),
                    f64::to_radians(deg),
                    0.06,
                    0.02,
                    0.56,
                )
                .unwrap();
                cand.gdi = gdi;
                cand.score = -(index as f64);
                Ranked {
                    cand,
                    index,
                    passes: true,
                    grip: 0.0,
                    skewed: false,
                    face_skew_m: 0.0,
                }
            })
            .collect::<Vec<_>>()
        };
        let order = |e: f64| {
            let mut r = ranked();
            across_axis_late(e, &mut r, &segments, &moments);
            r.iter().map(|x| x.index).collect::<Vec<_>>()
        };
        // 45°, 30° and 10° from u are more than 20° off v, 80° and 90° within it; the ones
        // off go behind the last square one they may follow (GDI at least theirs): 80°.
        assert_eq!(order(1.3), [3, 0, 1, 2, 4]);
        // The segment is 3 times longer than wide: not at elongation 3.5; and off is off.
        assert_eq!(order(3.5), [0, 1, 2, 3, 4]);
        assert_eq!(order(0.0), [0, 1, 2, 3, 4]);
    }
}
