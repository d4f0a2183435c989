//! The overlay picture of a decision: the clutter heat map blended over the colour image, the best
//! candidates' rectangles (the chosen one highlighted), the push arrow and the freest point.

use crate::font;
use dispick::DecisionTrace;
use dispick::core::{ClutterMap, Decision, GraspCandidate, Pixel, RgbImage, RgbdFrame, Workspace};
use image::Rgb;
use imageproc::drawing::{draw_filled_circle_mut, draw_hollow_circle_mut, draw_polygon_mut};
use imageproc::point::Point;

/// Colour of the chosen grasp.
pub const CHOSEN: Rgb<u8> = Rgb([40, 255, 60]);
/// Colour of the other candidates checked for local clutter (the top N).
pub const CHECKED: Rgb<u8> = Rgb([0, 220, 255]);
/// Colour of the remaining candidates.
pub const OTHER: Rgb<u8> = Rgb([235, 235, 235]);
/// Colour of the push arrow.
pub const PUSH: Rgb<u8> = Rgb([255, 40, 200]);
/// Colour of the workspace outline.
pub const WORKSPACE: Rgb<u8> = Rgb([255, 150, 40]);
/// Colour of the detected bin walls (the walled edges of the floor outline).
pub const WALL: Rgb<u8> = Rgb([255, 60, 40]);
/// Border of the virtual top-down view (tilted cameras).
pub const TOPDOWN: Rgb<u8> = Rgb([80, 220, 255]);
/// Colour of the freest point.
pub const FREEST: Rgb<u8> = Rgb([255, 235, 0]);

/// A perceptual dark-blue → teal → yellow ramp (viridis-like), `t` in [0, 1].
pub fn ramp(t: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f32;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f32;
    let mut out = [0u8; 3];
    for c in 0..3 {
        out[c] = (STOPS[i][c] + f * (STOPS[i + 1][c] - STOPS[i][c])).round() as u8;
    }
    out
}

/// The 2nd and 98th percentiles of a map (the colour scale of the heat maps); `(lo, lo + 1)` for a
/// flat map.
pub fn robust_range(values: &[f32]) -> (f32, f32) {
    let mut v: Vec<f32> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (0.0, 1.0);
    }
    v.sort_unstable_by(f32::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    let (lo, hi) = (at(0.02), at(0.98));
    if hi > lo { (lo, hi) } else { (lo, lo + 1.0) }
}

/// A heat-map picture of a row-major map (percentile-scaled ramp).
pub fn heat_image(width: u32, height: u32, values: &[f32]) -> RgbImage {
    let (lo, hi) = robust_range(values);
    RgbImage::from_fn(width, height, |u, v| {
        let x = values.get((v * width + u) as usize).copied().unwrap_or(lo);
        Rgb(ramp((x - lo) / (hi - lo)))
    })
}

/// The colour image, desaturated a little, with the clutter map blended over it.
fn background(rgb: &RgbImage, map: Option<&ClutterMap>) -> RgbImage {
    let range = map.map(|m| robust_range(m.data()));
    let mut out = rgb.clone();
    for (u, v, p) in out.enumerate_pixels_mut() {
        let [r, g, b] = p.0.map(f32::from);
        let grey = 0.299 * r + 0.587 * g + 0.114 * b;
        let base = [r, g, b].map(|c| 0.5 * c + 0.5 * grey);
        let mixed = match (map, range) {
            (Some(m), Some((lo, hi))) => {
                // Opacity grows with clutter: clear areas keep the photograph, cluttered ones glow.
                let t = ((m.get(u, v).unwrap_or(lo) - lo) / (hi - lo)).clamp(0.0, 1.0);
                let h = ramp(t).map(f32::from);
                let a = 0.2 + 0.5 * t;
                [0, 1, 2].map(|c| (1.0 - a) * base[c] + a * h[c])
            }
            _ => base,
        };
        p.0 = mixed.map(|c| c.round().clamp(0.0, 255.0) as u8);
    }
    out
}

/// Draws a segment `thickness` pixels wide as a filled quadrilateral.
pub fn thick_line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), thickness: f64, c: Rgb<u8>) {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = dx.hypot(dy);
    if !len.is_finite() {
        return;
    }
    let half = 0.5 * thickness.max(1.0);
    if len < 1e-6 {
        draw_filled_circle_mut(
            img,
            (a.0.round() as i32, a.1.round() as i32),
            half as i32,
            c,
        );
        return;
    }
    let (nx, ny) = (-dy / len * half, dx / len * half);
    let pts = [
        (a.0 + nx, a.1 + ny),
        (b.0 + nx, b.1 + ny),
        (b.0 - nx, b.1 - ny),
        (a.0 - nx, a.1 - ny),
    ];
    let mut poly: Vec<Point<i32>> = pts
        .iter()
        .map(|p| Point::new(p.0.round() as i32, p.1.round() as i32))
        .collect();
    poly.dedup();
    if poly.len() >= 3 && poly.first() != poly.last() {
        draw_polygon_mut(img, &poly, c);
    } else {
        imageproc::drawing::draw_line_segment_mut(
            img,
            (a.0 as f32, a.1 as f32),
            (b.0 as f32, b.1 as f32),
            c,
        );
    }
}

/// Corners of a candidate's rectangle: length `opening_px` along the closing axis, width
/// `width_px` across it, in the order (jaw 1 side a, jaw 1 side b, jaw 2 side b, jaw 2 side a).
pub fn rect_corners(c: &GraspCandidate) -> [(f64, f64); 4] {
    let (s, co) = c.angle_rad.sin_cos();
    let (hl, hw) = (0.5 * c.opening_px, 0.5 * c.width_px);
    let (ax, ay) = (co * hl, s * hl);
    let (bx, by) = (-s * hw, co * hw);
    let (u, v) = (c.center.u, c.center.v);
    [
        (u - ax - bx, v - ay - by),
        (u - ax + bx, v - ay + by),
        (u + ax + bx, v + ay + by),
        (u + ax - bx, v + ay - by),
    ]
}

/// Draws a candidate: the rectangle outline with its two jaw edges thicker.
fn draw_candidate(img: &mut RgbImage, c: &GraspCandidate, side: f64, jaw: f64, col: Rgb<u8>) {
    let k = rect_corners(c);
    thick_line(img, k[0], k[3], side, col);
    thick_line(img, k[1], k[2], side, col);
    thick_line(img, k[0], k[1], jaw, col);
    thick_line(img, k[2], k[3], jaw, col);
    draw_filled_circle_mut(
        img,
        (c.center.u.round() as i32, c.center.v.round() as i32),
        (side as i32).max(1),
        col,
    );
}

fn outlined_disc(img: &mut RgbImage, p: Pixel, r: i32, fill: Rgb<u8>) {
    let c = (p.u.round() as i32, p.v.round() as i32);
    draw_filled_circle_mut(img, c, r + 2, Rgb([0, 0, 0]));
    draw_filled_circle_mut(img, c, r, fill);
}

fn arrow(img: &mut RgbImage, a: Pixel, b: Pixel, thickness: f64, col: Rgb<u8>) {
    let (dx, dy) = (b.u - a.u, b.v - a.v);
    let len = dx.hypot(dy);
    let head = (0.25 * len)
        .clamp(4.0 * thickness, 10.0 * thickness)
        .min(len);
    let (ux, uy) = if len > 1e-9 {
        (dx / len, dy / len)
    } else {
        (1.0, 0.0)
    };
    let base = (b.u - ux * head, b.v - uy * head);
    // Dark outline first, then the colour, so the arrow reads on any background.
    for (t, c) in [(thickness + 3.0, Rgb([0, 0, 0])), (thickness, col)] {
        thick_line(img, (a.u, a.v), base, t, c);
    }
    let w = 0.6 * head;
    let tri = [
        (b.u, b.v),
        (base.0 - uy * w, base.1 + ux * w),
        (base.0 + uy * w, base.1 - ux * w),
    ];
    let poly: Vec<Point<i32>> = tri
        .iter()
        .map(|p| Point::new(p.0.round() as i32, p.1.round() as i32))
        .collect();
    if poly[0] != poly[1] && poly[1] != poly[2] && poly[0] != poly[2] {
        draw_polygon_mut(img, &poly, col);
    }
}

/// Renders the overlay of `decision` on `frame` with the best `top` candidates.
pub fn render(
    frame: &RgbdFrame,
    decision: &Decision,
    trace: &DecisionTrace,
    top: usize,
) -> RgbImage {
    // On a top-down view the clutter map is the view's (another image): not blended.
    let same_size = |m: &&ClutterMap| m.width() == frame.width() && m.height() == frame.height();
    let mut img = background(frame.rgb(), trace.clutter_map.as_deref().filter(same_size));
    // Line widths scale with the image (1-2 px at 640x480, more on large frames).
    let s = (frame.width().max(frame.height()) as f64 / 640.0).max(0.75);
    if let Some(Workspace::Rect(r)) = frame.workspace() {
        let (u0, v0, u1, v1) = (
            r.u0 as f64,
            r.v0 as f64,
            r.u1 as f64 - 1.0,
            r.v1 as f64 - 1.0,
        );
        for (a, b) in [
            ((u0, v0), (u1, v0)),
            ((u1, v0), (u1, v1)),
            ((u1, v1), (u0, v1)),
            ((u0, v1), (u0, v0)),
        ] {
            thick_line(&mut img, a, b, s, WORKSPACE);
        }
    }
    if let Some(d) = &trace.workspace {
        // The interior's outline, and the floor hull's walled edges (a wall rises behind them).
        for (u, v) in d.outline() {
            img.put_pixel(u, v, WORKSPACE);
        }
        let n = d.floor_hull.len();
        for (i, &walled) in d.walled_edges.iter().enumerate() {
            if walled && n > 1 {
                let (a, b) = (d.floor_hull[i], d.floor_hull[(i + 1) % n]);
                thick_line(&mut img, (a[0], a[1]), (b[0], b[1]), 2.0 * s, WALL);
            }
        }
    }
    if let Some(t) = &trace.topdown {
        // The virtual top-down view's border at the support (planned on that view).
        let n = t.outline_px.len();
        for i in 0..n {
            let (a, b) = (t.outline_px[i], t.outline_px[(i + 1) % n]);
            thick_line(&mut img, (a[0], a[1]), (b[0], b[1]), 1.5 * s, TOPDOWN);
        }
    }
    let n_checked = trace.local_clutter.len();
    let shown = top.min(trace.candidates.len());
    // Worst first, so better candidates are drawn on top.
    for i in (0..shown).rev() {
        if Some(i) == trace.chosen {
            continue;
        }
        let c = &trace.candidates[i];
        // A dark underlay keeps the outlines readable on bright surfaces.
        if i < n_checked {
            draw_candidate(&mut img, c, 3.5 * s, 4.5 * s, Rgb([0, 0, 0]));
            draw_candidate(&mut img, c, 1.5 * s, 2.5 * s, CHECKED);
        } else {
            draw_candidate(&mut img, c, 3.0 * s, 3.5 * s, Rgb([0, 0, 0]));
            draw_candidate(&mut img, c, 1.0 * s, 1.5 * s, OTHER);
        }
    }
    if let Some(i) = trace.chosen
        && let Some(c) = trace.candidates.get(i)
    {
        let col = match decision {
            Decision::Push(_) => PUSH,
            _ => CHOSEN,
        };
        draw_candidate(&mut img, c, 6.0 * s, 9.0 * s, Rgb([0, 0, 0]));
        draw_candidate(&mut img, c, 3.0 * s, 5.0 * s, col);
    }
    if let Decision::Push(p) = decision {
        arrow(&mut img, p.start, p.end, 3.0 * s, PUSH);
        outlined_disc(&mut img, p.start, (3.0 * s).round() as i32, PUSH);
        // The freest point on top: a ring around the arrow tip, so both stay visible.
        let r = (9.0 * s).round() as i32;
        let f = (p.freest.u.round() as i32, p.freest.v.round() as i32);
        for (dr, c) in [
            (-1, Rgb([0, 0, 0])),
            (0, FREEST),
            (1, FREEST),
            (2, Rgb([0, 0, 0])),
        ] {
            draw_hollow_circle_mut(&mut img, f, r + dr, c);
        }
        outlined_disc(&mut img, p.freest, (2.0 * s).round() as i32, FREEST);
    }
    caption(&mut img, decision, trace);
    img
}

/// The two caption lines: the decision with its reason and scores, and the colour legend.
fn caption(img: &mut RgbImage, decision: &Decision, trace: &DecisionTrace) {
    let reason = serde_json::to_value(trace.reason)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default();
    let mut line = format!("{} ({reason})", decision.kind());
    if let Some(g) = trace.global_clutter {
        line += &format!("  GLOBAL {g:.2}");
    }
    if !trace.local_clutter.is_empty() {
        let l: Vec<String> = trace
            .local_clutter
            .iter()
            .map(|x| format!("{x:.2}"))
            .collect();
        line += &format!("  LOCAL {}", l.join(" "));
    }
    line += &format!("  K {}", trace.k);
    let legend: [(&str, Rgb<u8>); 7] = [
        ("CHOSEN  ", CHOSEN),
        ("TOP-N  ", CHECKED),
        ("OTHERS  ", OTHER),
        ("PUSH  ", PUSH),
        ("FREEST  ", FREEST),
        ("WORKSPACE  ", WORKSPACE),
        ("WALL", WALL),
    ];
    let legend_len: String = legend.iter().map(|(t, _)| *t).collect();
    let w = img.width();
    let longest = font::text_width(&line, 1).max(font::text_width(&legend_len, 1));
    let scale = (1..=3u32)
        .rev()
        .find(|&k| longest * k + 8 <= w)
        .unwrap_or(1);
    let row = (font::GLYPH.1 + 3) * scale;
    let banner = (2 * row + 3 * scale).min(img.height());
    for v in 0..banner {
        for u in 0..w {
            let p = img.get_pixel_mut(u, v);
            p.0 = p.0.map(|c| (c as f32 * 0.3) as u8);
        }
    }
    let (x, y0) = (4i64, 2 * scale as i64);
    font::draw_text(img, x, y0, scale, &line, Rgb([255, 255, 255]));
    let mut cx = x;
    for (t, c) in legend {
        font::draw_text(img, cx, y0 + row as i64, scale, t, c);
        cx += font::text_width(t, scale) as i64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_ends_and_ranges() {
        assert_eq!(ramp(0.0), [68, 1, 84]);
        assert_eq!(ramp(1.0), [253, 231, 37]);
        assert_eq!(ramp(f32::NAN), ramp(0.0));
        assert_eq!(robust_range(&[2.0; 10]), (2.0, 3.0));
        let v: Vec<f32> = (0..=100).map(|i| i as f32).collect();
        assert_eq!(robust_range(&v), (2.0, 98.0));
    }

    #[test]
    fn corners_span_opening_and_width() {
        let k = dispick::core::CameraIntrinsics::new(300.0, 300.0, 50.0, 40.0, 100, 80).unwrap();
        let mut c = GraspCandidate::new(
            &k,
            Pixel::new(50.0, 40.0),
            std::f64::consts::FRAC_PI_2,
            0.05,
            0.02,
            0.5,
        )
        .unwrap();
        (c.opening_px, c.width_px) = (30.0, 10.0);
        let k = rect_corners(&c);
        let d = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1);
        assert!((d(k[0], k[3]) - 30.0).abs() < 1e-9 && (d(k[0], k[1]) - 10.0).abs() < 1e-9);
        // Closing axis along +v: the jaws sit above and below the centre.
        assert!((k[0].1 - 25.0).abs() < 1e-9 && (k[3].1 - 55.0).abs() < 1e-9);
    }
}
