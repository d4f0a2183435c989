//! The singulating push's starts outside the workspace: only on bare support the camera sees,
//! within `outside_start_m` of the workspace, with a bare way in; the push goes toward it.

use dispick_core::{Pixel, PixelRect, PushPlanner, RgbdFrame, Workspace};
use dispick_push::{FreestPointPush, PushParams, SingulateParams, SingulatingPush};
use proptest::prelude::*;

mod common;

/// A 0.6 m top-down 240 x 180 view (1 px = 3 mm) with blocks (u0, v0, u1, v1, height m) and
/// the workspace rectangle `ws`.
fn frame(blocks: &[(u32, u32, u32, u32, f32)], ws: PixelRect) -> RgbdFrame {
    common::table_with_blocks(240, 180, 200.0, blocks)
        .with_workspace(Workspace::Rect(ws))
        .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// A box across the workspace's left edge, other boxes anywhere (a wall among them,
    /// sometimes): a plan never panics; when its start lies outside the workspace, the start is
    /// bare support within `outside_start_m` of it, between it and the object the push starts
    /// from nothing outside the workspace stands above the fingertips, and the push brings the
    /// fingers closer to the workspace.
    #[test]
    fn a_start_outside_the_workspace_is_on_bare_support_near_it_and_the_push_goes_toward_it(
        u_edge in 40u32..80,
        cut in (4u32..30, 6u32..30, 40u32..120, 8u32..40, 0.02f32..0.12),
        others in prop::collection::vec((0u32..230, 0u32..170, 4u32..50, 4u32..50, 0.01f32..0.2), 0..4),
    ) {
        let ws = PixelRect::new(u_edge, 10, 230, 170).unwrap();
        let (out, inn, v0, len, ht) = cut;
        let target = (u_edge - out.min(u_edge), v0, u_edge + inn, v0 + len, ht);
        let mut blocks = vec![target];
        blocks.extend(others.iter().map(|&(u, v, w, h, z)| (u, v, u + w, v + h, z)));
        let f = frame(&blocks, ws);
        let from = Pixel::new(u_edge as f64 + 0.5 * inn as f64, (v0 + len / 2) as f64);
        let params = SingulateParams::default();
        let plan = match SingulatingPush::new(params).unwrap().plan(&f, from) {
            Ok(p) => p,
            // Another box may cover the origin's surroundings: a typed refusal, not a panic.
            Err(_) => return Ok(()),
        };
        let (w, h) = (f.width(), f.height());
        prop_assert!(plan.length_m.is_finite() && plan.start_camera_m.z.is_finite());
        // With no direction that has both of the target's edges in reach (a target merged with a
        // large neighbour), the planner falls back on the paper's push toward the freest point,
        // whose start is its own: not what this property is about.
        let paper = FreestPointPush::new(PushParams {
            free_tolerance_m: params.free_tolerance_m,
            push_height_m: params.push_height_m,
            keep_distance_map: params.keep_distance_map,
            ..Default::default()
        })
        .unwrap()
        .plan(&f, from);
        if paper.is_ok_and(|q| q.start == plan.start && q.end == plan.end) {
            return Ok(());
        }
        let s = plan.start;
        let in_ws = |p: Pixel| p.to_index(w, h).is_some_and(|(u, v)| f.in_workspace(u, v));
        let show = format!("{:?} -> {:?}", plan.start, plan.end);
        if !in_ws(s) {
            // Past the image border: the pull into view of an object the border cuts (a
            // neighbour reaching the border merged with the target; push/tests/border.rs).
            let Some((iu, iv)) = s.to_index(w, h) else {
                return Ok(());
            };
            prop_assert!((f.depth().at(iu, iv) - 0.6).abs() <= 0.015, "{show}");
            // 0.10 m at 0.6 m and f = 200 is 33.3 px.
            let gap = (ws.u0 as f64 - s.u).max(s.u - ws.u1 as f64)
                .max(ws.v0 as f64 - s.v).max(s.v - ws.v1 as f64);
            prop_assert!(gap <= 33.4, "{show}");
            // Behind the origin along the push: the object the origin lies on (it and whatever
            // touches it behind, which the fingers push along), then, out to the start, nothing
            // the fingertips would hit outside the workspace.
            // Sampled as the planner does: whole pixels from the origin along the push line.
            let (pu, pv) = (plan.end.u - s.u, plan.end.v - s.v);
            let len = pu.hypot(pv);
            let dir = (pu / len, pv / len);
            let back_to_start = (s.u - from.u).hypot(s.v - from.v).floor() as usize;
            let height = |p: Pixel| p.to_index(w, h).map(|(iu, iv)| 0.6 - f.depth().at(iu, iv));
            let mut on_object = true;
            for t in 1..back_to_start {
                let p = Pixel::new(from.u - t as f64 * dir.0, from.v - t as f64 * dir.1);
                let z = height(p).unwrap();
                if on_object {
                    on_object = z.abs() > 0.015;
                    continue;
                }
                prop_assert!(in_ws(p) || z < 0.017, "{show}: blocked at {p:?}");
            }
            // It moves the target, toward the workspace.
            let gap = |p: Pixel| {
                let du = (ws.u0 as f64 - p.u).max(p.u - ws.u1 as f64).max(0.0);
                let dv = (ws.v0 as f64 - p.v).max(p.v - ws.v1 as f64).max(0.0);
                du.hypot(dv)
            };
            prop_assert!(plan.length_m > 0.0 && gap(plan.end) < gap(s), "{show}");
        }
    }
}
