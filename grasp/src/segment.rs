//! Depth-connected segments of the object mask: which surfaces the plates of a grasp would
//! close on (one object, or two across a depth step) and which grasps lie on the same object.

use dispick_core::{DepthImage, Mask, neighbours4};

/// No segment (the pixel is not an object pixel).
/// The label of pixels outside every segment.
pub(crate) const NONE: u32 = u32::MAX;

/// Segments of one frame: a label per pixel.
#[derive(Clone, Debug, Default)]
pub(crate) struct Segments {
    labels: Vec<u32>,
    /// Per label: whether the segment reaches the image's outermost rows or columns.
    cut: Vec<bool>,
    /// Per label: the segment's edges to pixels in the workspace, off the mask, with depth,
    /// and how many of them are flush (the surface runs on within the step).
    edges: Vec<[u32; 2]>,
    stack: Vec<u32>,
    width: usize,
    height: usize,
}

impl Segments {
    /// Labels the 4-connected segments of `mask` in which neighbouring pixels differ in depth
    /// by at most `step_m` (a steep silhouette between two touching objects separates them;
    /// a flat top or a gentle slope does not). Pixels without depth belong to none. A
    /// segment is also cut
    /// ([`Segments::cut`]) where it reaches the image border or where its surface runs on,
    /// within `step_m`, into a pixel outside the workspace (`outside(index)`).
    pub(crate) fn label_in(
        &mut self,
        depth: &DepthImage,
        mask: &Mask,
        step_m: f32,
        outside: impl Fn(usize) -> bool,
    ) {
        let (w, h) = (depth.width() as usize, depth.height() as usize);
        (self.width, self.height) = (w, h);
        self.labels.clear();
        self.labels.resize(w * h, NONE);
        let z = depth.data();
        let m = mask.data();
        let mut id = 0u32;
        self.cut.clear();
        self.edges.clear();
        let on_border = |i: usize| {
            let (u, v) = (i % w, i / w);
            u == 0 || v == 0 || u + 1 == w || v + 1 == h
        };
        for seed in 0..w * h {
            if !m[seed] || self.labels[seed] != NONE || !z[seed].is_finite() {
                continue;
            }
            self.labels[seed] = id;
            self.cut.push(false);
            self.edges.push([0, 0]);
            self.stack.clear();
            self.stack.push(seed as u32);
            while let Some(i) = self.stack.pop() {
                let i = i as usize;
                if on_border(i) {
                    self.cut[id as usize] = true;
                }
                let d = z[i];
                for j in neighbours4(i, w, h) {
                    let near = (z[j] - d).abs() <= step_m;
                    if m[j] {
                        if self.labels[j] == NONE && near {
                            self.labels[j] = id;
                            self.stack.push(j as u32);
                        }
                    } else if outside(j) {
                        if near {
                            self.cut[id as usize] = true;
                        }
                    } else if z[j].is_finite() {
                        let e = &mut self.edges[id as usize];
                        e[0] += 1;
                        e[1] += u32::from(near);
                    }
                }
            }
            id += 1;
        }
    }

    /// Per segment, the pixel count and the sums Σu, Σv, Σu², Σv², Σuv over its pixels
    /// (indexed by label; after [`Segments::label_in`]).
    pub(crate) fn moments_into(&self, out: &mut Vec<[f64; 6]>) {
        out.clear();
        for (i, &l) in self.labels.iter().enumerate() {
            if l == NONE {
                continue;
            }
            let l = l as usize;
            if l >= out.len() {
                out.resize(l + 1, [0.0; 6]);
            }
            add_moments(
                &mut out[l],
                (i % self.width) as f64,
                (i / self.width) as f64,
            );
        }
    }

    /// Whether segment `l` reaches the image border (false for [`NONE`]).
    pub(crate) fn cut(&self, l: u32) -> bool {
        self.cut.get(l as usize).copied().unwrap_or(false)
    }

    /// The share of segment `l`'s edge to off-mask pixels with depth in the workspace where
    /// its surface runs on flush into them (within the step): near 1 for a patch of the
    /// support itself that the object mask holds (a warped or tilted table's far end), small
    /// for an object, whose silhouette is a depth step above what it stands on; 0 when the
    /// segment has no such edge (it lies on other segments) or for [`NONE`].
    pub(crate) fn flush_share(&self, l: u32) -> f64 {
        match self.edges.get(l as usize) {
            Some(&[n, f]) if n > 0 => f64::from(f) / f64::from(n),
            _ => 0.0,
        }
    }

    /// The label of the segment under pixel `(u, v)` ([`NONE`] off the mask).
    pub(crate) fn label_at(&self, (u, v): (i64, i64)) -> u32 {
        if u < 0 || v < 0 || u as usize >= self.width || v as usize >= self.height {
            return NONE;
        }
        self.labels[v as usize * self.width + u as usize]
    }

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

/// Adds the pixel (u, v) to the moments `e`: n, Σu, Σv, Σu², Σv², Σuv.
pub(crate) fn add_moments(e: &mut [f64; 6], u: f64, v: f64) {
    e[0] += 1.0;
    e[1] += u;
    e[2] += v;
    e[3] += u * u;
    e[4] += v * v;
    e[5] += u * v;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 0.6 m table with a 20-pixel-long bar 5 cm tall and, touching it, a block 3 cm taller;
    /// one pixel of the bar without depth.
    fn scene() -> (DepthImage, Mask) {
        let (w, h) = (60u32, 40u32);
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
        z[(15 * w + 10) as usize] = f32::NAN;
        (DepthImage::from_metres(w, h, z).unwrap(), m)
    }

    #[test]
    fn a_steep_step_separates_touching_objects() {
        let (d, m) = scene();
        let mut s = Segments::default();
        s.label_in(&d, &m, 0.004, |_| false);
        let (bar, block) = (s.label_at((12, 17)), s.label_at((33, 17)));
        assert_ne!(bar, NONE);
        assert_ne!(block, NONE);
        assert_ne!(bar, block);
        assert_eq!(s.label_at((29, 19)), bar);
        // Off the mask, outside the image and without depth: no segment.
        assert_eq!(s.label_at((2, 2)), NONE);
        assert_eq!(s.label_at((-1, 2)), NONE);
        assert_eq!(s.label_at((60, 2)), NONE);
        assert_eq!(s.label_at((10, 15)), NONE);
        // Row 17 from u = 24 to 33: six bar pixels, four block pixels.
        let row = |v: usize, u0: usize, u1: usize| (u0..u1).map(move |u| v * 60 + u);
        assert_eq!(s.second_share(row(17, 20, 30)), 0.0);
        assert!((s.second_share(row(17, 24, 34)) - 0.4).abs() < 1e-12);
        // Table pixels do not count: six of each.
        assert!((s.second_share(row(17, 24, 40)) - 0.5).abs() < 1e-12);
        // Without a step limit the two are one segment.
        s.label_in(&d, &m, 1.0, |_| false);
        assert_eq!(s.label_at((12, 17)), s.label_at((33, 17)));
        assert_eq!(s.second_share(row(17, 24, 34)), 0.0);
    }

    #[test]
    fn a_segment_is_cut_where_its_surface_runs_past_the_workspace() {
        let (d, mut m) = scene();
        let mut s = Segments::default();
        // The workspace ends at u = 33: the block's top (u 30..36) runs on past it.
        for v in 0..40 {
            for u in 33..60 {
                m.set(u, v, false);
            }
        }
        s.label_in(&d, &m, 0.004, |i| i % 60 >= 33);
        let (bar, block) = (s.label_at((12, 17)), s.label_at((31, 17)));
        assert!(!s.cut(bar), "the bar ends inside the workspace");
        assert!(s.cut(block), "the block's top runs on outside it");
        assert!(!s.cut(NONE));
        // The same block, the workspace edge beyond it: only the table lies past the edge.
        let (d, m) = scene();
        s.label_in(&d, &m, 0.004, |i| i % 60 >= 40);
        assert!(!s.cut(s.label_at((31, 17))));
        // Touching the image border cuts a segment.
        let mut z = vec![0.6f32; 60 * 40];
        let mut m = Mask::filled(60, 40, false);
        for u in 50..60u32 {
            z[20 * 60 + u as usize] = 0.55;
            m.set(u, 20, true);
        }
        let d = DepthImage::from_metres(60, 40, z).unwrap();
        s.label_in(&d, &m, 0.004, |_| false);
        assert!(s.cut(s.label_at((55, 20))));
    }
}
