//! Depth-connected segments of the object mask and their metric moments: where the visible
//! part of the object under a grasp has its centre, so that a grasp whose closing axis passes
//! far from it (the lift's torque turns the object out of the plates) can rank after centred
//! ones.

use dispick_core::{CameraIntrinsics, DepthImage, Mask};

/// No segment (the pixel is not an object pixel).
const NONE: u32 = u32::MAX;

/// Segments of one frame: a label per pixel and the moments of each segment.
#[derive(Clone, Debug, Default)]
pub(crate) struct Segments {
    labels: Vec<u32>,
    /// Per segment: n, Σx, Σy, Σxx, Σyy, Σxy (camera frame, metres).
    moments: Vec<[f64; 6]>,
    stack: Vec<u32>,
    width: usize,
    height: usize,
}

/// Where a segment's centre lies seen from a grasp: its distance from the closing axis and
/// the segment's half extent along the plates (√3 σ: a uniform bar's half length), metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Offset {
    pub from_axis_m: f64,
    pub half_extent_m: f64,
}

impl Segments {
    /// Labels the 4-connected segments of `mask` in which neighbouring pixels differ in depth
    /// by at most `step_m` (a steep silhouette between two touching objects separates them;
    /// a flat top or a gentle slope does not).
    pub(crate) fn label(
        &mut self,
        depth: &DepthImage,
        mask: &Mask,
        k: &CameraIntrinsics,
        step_m: f32,
    ) {
        let (w, h) = (depth.width() as usize, depth.height() as usize);
        (self.width, self.height) = (w, h);
        self.labels.clear();
        self.labels.resize(w * h, NONE);
        self.moments.clear();
        let z = depth.data();
        let m = mask.data();
        for seed in 0..w * h {
            if !m[seed] || self.labels[seed] != NONE || !z[seed].is_finite() {
                continue;
            }
            let id = self.moments.len() as u32;
            let mut acc = [0.0f64; 6];
            self.labels[seed] = id;
            self.stack.clear();
            self.stack.push(seed as u32);
            while let Some(i) = self.stack.pop() {
                let i = i as usize;
                let (u, v) = (i % w, i / w);
                let d = z[i];
                let x = (u as f64 - k.cx) * f64::from(d) / k.fx;
                let y = (v as f64 - k.cy) * f64::from(d) / k.fy;
                acc[0] += 1.0;
                acc[1] += x;
                acc[2] += y;
                acc[3] += x * x;
                acc[4] += y * y;
                acc[5] += x * y;
                let mut visit = |j: usize| {
                    if m[j] && self.labels[j] == NONE && (z[j] - d).abs() <= step_m {
                        self.labels[j] = id;
                        self.stack.push(j as u32);
                    }
                };
                if u > 0 {
                    visit(i - 1);
                }
                if u + 1 < w {
                    visit(i + 1);
                }
                if v > 0 {
                    visit(i - w);
                }
                if v + 1 < h {
                    visit(i + w);
                }
            }
            self.moments.push(acc);
        }
    }

    /// The label of the segment under pixel `(u, v)` (`u32::MAX` off the mask).
    pub(crate) fn label_at(&self, (u, v): (i64, i64)) -> u32 {
        if u < 0 || v < 0 || u as usize >= self.width || v as usize >= self.height {
            return NONE;
        }
        self.labels[v as usize * self.width + u as usize]
    }

    /// The segment under pixel `(u, v)` seen from a grasp centred at `centre` (camera frame,
    /// metres) whose plates lie along `plate_dir` (unit, camera x-y); `None` off the mask.
    pub(crate) fn offset(
        &self,
        (u, v): (i64, i64),
        centre: (f64, f64),
        plate_dir: (f64, f64),
    ) -> Option<Offset> {
        let l = self.label_at((u, v));
        let [n, sx, sy, sxx, syy, sxy] = *self.moments.get(l as usize)?;
        let (mx, my) = (sx / n, sy / n);
        let (cxx, cyy, cxy) = (sxx / n - mx * mx, syy / n - my * my, sxy / n - mx * my);
        let (a, b) = plate_dir;
        let var = (a * a * cxx + 2.0 * a * b * cxy + b * b * cyy).max(0.0);
        Some(Offset {
            from_axis_m: ((mx - centre.0) * a + (my - centre.1) * b).abs(),
            half_extent_m: 3f64.sqrt() * var.sqrt(),
        })
    }
}

impl Segments {
    /// Over the pixels `px` (row-major indices; object pixels only count), the share of them
    /// in the second-largest segment: 0 when they all belong to one.
    pub(crate) fn second_share(&self, px: impl Iterator<Item = usize>) -> f64 {
        let mut counts: Vec<(u32, u32)> = Vec::new();
        let mut total = 0u32;
        for i in px {
            let Some(&l) = self.labels.get(i) else {
                continue;
            };
            if l == NONE {
                continue;
            }
            total += 1;
            match counts.iter_mut().find(|c| c.0 == l) {
                Some(c) => c.1 += 1,
                None => counts.push((l, 1)),
            }
        }
        if counts.len() < 2 {
            return 0.0;
        }
        counts.sort_unstable_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        f64::from(counts[1].1) / f64::from(total)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 0.6 m table with a 20-pixel-long bar 5 cm tall and, touching it, a block 3 cm taller.
    fn scene() -> (DepthImage, Mask, CameraIntrinsics) {
        let (w, h) = (60u32, 40u32);
        let k = CameraIntrinsics::new(100.0, 100.0, 29.5, 19.5, w, h).unwrap();
        let mut z = vec![0.6f32; (w * h) as usize];
        let mut m = Mask::filled(w, h, false);
        for v in 15..20 {
            for u in 10..30 {
                z[(v * w + u) as usize] = 0.55;
                m.set(u, v, true);
            }
            for u in 30..36 {
                z[(v * w + u) as usize] = 0.52;
                m.set(u, v, true);
            }
        }
        (DepthImage::from_metres(w, h, z).unwrap(), m, k)
    }

    #[test]
    fn a_steep_step_separates_touching_objects_and_the_centre_is_the_bars() {
        let (d, m, k) = scene();
        let mut s = Segments::default();
        s.label(&d, &m, &k, 0.004);
        // The bar's centre: u = 19.5, at 0.55 m: x = (19.5 - 29.5) * 0.55 / 100.
        let xc = (19.5 - 29.5) * 0.55 / 100.0;
        let yc = (17.0 - 19.5) * 0.55 / 100.0;
        // Plates along v (closing along u) through the bar's centre: on the axis.
        let o = s.offset((19, 17), (xc, yc), (0.0, 1.0)).unwrap();
        assert!(o.from_axis_m < 1e-6, "{o:?}");
        // Plates along u through the bar's centre column: the centre 0 m off the axis as
        // well, and the half extent is half the bar's 20 pixels (uniform: √3 σ).
        let o = s.offset((19, 17), (xc, yc), (1.0, 0.0)).unwrap();
        assert!(o.from_axis_m < 1e-6, "{o:?}");
        assert!(
            (o.half_extent_m - 10.0 * 0.55 / 100.0).abs() < 2e-4,
            "{o:?}"
        );
        // A grasp near the bar's end, plates along u: the centre is 7 pixels off its axis,
        // not pulled towards the taller block beside it.
        let o = s
            .offset((12, 17), ((12.5 - 29.5) * 0.55 / 100.0, yc), (1.0, 0.0))
            .unwrap();
        assert!((o.from_axis_m - 7.0 * 0.55 / 100.0).abs() < 1e-6, "{o:?}");
        // Without a step limit the two merge and the centre moves toward the block.
        s.label(&d, &m, &k, 1.0);
        let o2 = s
            .offset((12, 17), ((12.5 - 29.5) * 0.55 / 100.0, yc), (1.0, 0.0))
            .unwrap();
        assert!(o2.from_axis_m > o.from_axis_m + 0.01, "{o2:?}");
        // The bar's and the block's pixels: the block is the second segment.
        s.label(&d, &m, &k, 0.004);
        let row = |v: usize, u0: usize, u1: usize| (u0..u1).map(move |u| v * 60 + u);
        assert_eq!(s.second_share(row(17, 20, 30)), 0.0);
        assert!((s.second_share(row(17, 24, 34)) - 0.4).abs() < 1e-12);
        // Off the mask: no segment.
        assert_eq!(s.offset((2, 2), (0.0, 0.0), (1.0, 0.0)), None);
        assert_eq!(s.offset((-1, 2), (0.0, 0.0), (1.0, 0.0)), None);
    }
}
