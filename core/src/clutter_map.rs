//! Per-pixel clutter maps and their global and local scores.

use crate::error::{Error, ParamError, Result};
use crate::geometry::{Pixel, PixelRect, Workspace};

/// The three feature maps Feature Congestion combines, each the size of the image.
#[derive(Clone, Debug, PartialEq)]
pub struct ClutterComponents {
    /// Colour clutter, row-major.
    pub colour: Vec<f32>,
    /// Luminance-contrast clutter, row-major.
    pub contrast: Vec<f32>,
    /// Orientation clutter, row-major.
    pub orientation: Vec<f32>,
}

/// A per-pixel clutter map with a summed-area table, so that the mean over any rectangle is O(1)
/// and over a disc O(radius).
#[derive(Clone, Debug)]
pub struct ClutterMap {
    width: u32,
    height: u32,
    data: Vec<f32>,
    /// (width+1) x (height+1) inclusive prefix sums, f64 to stay exact on large images.
    integral: Vec<f64>,
    components: Option<ClutterComponents>,
}

impl ClutterMap {
    /// A map from row-major values; every value must be finite.
    pub fn new(width: u32, height: u32, data: Vec<f32>) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(Error::EmptyImage);
        }
        if data.len() != width as usize * height as usize {
            return Err(Error::SizeMismatch(format!(
                "clutter map has {} values for {width}x{height}",
                data.len()
            )));
        }
        if let Some(i) = data.iter().position(|x| !x.is_finite()) {
            return Err(ParamError::new(
                "data",
                format!(
                    "clutter map value {} at pixel ({}, {}) is not finite",
                    data[i],
                    i % width as usize,
                    i / width as usize
                ),
            )
            .into());
        }
        let (w, h) = (width as usize, height as usize);
        let mut integral = vec![0.0f64; (w + 1) * (h + 1)];
        for y in 0..h {
            let mut row = 0.0f64;
            for x in 0..w {
                row += data[y * w + x] as f64;
                integral[(y + 1) * (w + 1) + x + 1] = integral[y * (w + 1) + x + 1] + row;
            }
        }
        Ok(ClutterMap {
            width,
            height,
            data,
            integral,
            components: None,
        })
    }

    /// Attaches the colour / contrast / orientation maps (each the map's size).
    pub fn with_components(mut self, c: ClutterComponents) -> Result<Self> {
        let n = self.data.len();
        if c.colour.len() != n || c.contrast.len() != n || c.orientation.len() != n {
            return Err(Error::SizeMismatch(
                "clutter component maps must have the map's size".into(),
            ));
        }
        self.components = Some(c);
        Ok(self)
    }

    /// The map without its component maps (three image-sized maps less to hold).
    pub fn without_components(mut self) -> Self {
        self.components = None;
        self
    }

    /// Width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Row-major values.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// The component maps, when the model provides them.
    pub fn components(&self) -> Option<&ClutterComponents> {
        self.components.as_ref()
    }

    /// Value at (u, v); `None` outside.
    pub fn get(&self, u: u32, v: u32) -> Option<f32> {
        (u < self.width && v < self.height).then(|| self.data[(v * self.width + u) as usize])
    }

    #[inline]
    fn rect_sum(&self, u0: usize, v0: usize, u1: usize, v1: usize) -> f64 {
        let w1 = self.width as usize + 1;
        self.integral[v1 * w1 + u1] - self.integral[v0 * w1 + u1] - self.integral[v1 * w1 + u0]
            + self.integral[v0 * w1 + u0]
    }

    /// Global clutter score: the plain mean of the map (the reference implementation's scalar).
    pub fn global(&self) -> f64 {
        self.rect_sum(0, 0, self.width as usize, self.height as usize)
            / (self.width as f64 * self.height as f64)
    }

    /// Mean of the map over a workspace; errors when it holds no pixel of the map.
    pub fn global_in(&self, workspace: &Workspace) -> Result<f64> {
        match workspace {
            Workspace::Rect(r) => self.mean_rect(r),
            Workspace::Mask(m) => {
                if (m.width(), m.height()) != (self.width, self.height) {
                    return Err(Error::SizeMismatch(format!(
                        "workspace mask {}x{} vs clutter map {}x{}",
                        m.width(),
                        m.height(),
                        self.width,
                        self.height
                    )));
                }
                let (mut s, mut n) = (0.0f64, 0usize);
                for (x, &b) in self.data.iter().zip(m.data()) {
                    if b {
                        s += *x as f64;
                        n += 1;
                    }
                }
                if n == 0 {
                    return Err(Error::EmptyScene("empty workspace mask".into()));
                }
                Ok(s / n as f64)
            }
        }
    }

    /// Mean over a rectangle (clipped to the map); errors when nothing is left.
    pub fn mean_rect(&self, r: &PixelRect) -> Result<f64> {
        let c = r
            .clipped(self.width, self.height)
            .ok_or_else(|| Error::EmptyScene(format!("rectangle {r:?} lies outside the map")))?;
        Ok(
            self.rect_sum(c.u0 as usize, c.v0 as usize, c.u1 as usize, c.v1 as usize)
                / c.area() as f64,
        )
    }

    /// Mean over the pixels whose centres lie within `radius_px` of `center` (clipped to the map):
    /// the local clutter score of a grasp. Errors on non-finite input or when no pixel is covered.
    pub fn local_disc(&self, center: Pixel, radius_px: f64) -> Result<f64> {
        if !center.is_finite() || !radius_px.is_finite() || radius_px < 0.0 {
            return Err(ParamError::new(
                "center, radius_px",
                format!(
                    "disc at ({}, {}) with radius {radius_px} px must be finite, radius ≥ 0",
                    center.u, center.v
                ),
            )
            .into());
        }
        let (w, h) = (self.width as i64, self.height as i64);
        let r2 = radius_px * radius_px;
        let v_lo = (center.v - radius_px).ceil().max(0.0) as i64;
        let v_hi = ((center.v + radius_px).floor() as i64).min(h - 1);
        let (mut s, mut n) = (0.0f64, 0u64);
        for v in v_lo..=v_hi {
            let dv = v as f64 - center.v;
            let half = (r2 - dv * dv).max(0.0).sqrt();
            let u0 = ((center.u - half).ceil() as i64).max(0);
            let u1 = ((center.u + half).floor() as i64).min(w - 1);
            if u1 < u0 {
                continue;
            }
            s += self.rect_sum(u0 as usize, v as usize, u1 as usize + 1, v as usize + 1);
            n += (u1 - u0 + 1) as u64;
        }
        if n == 0 {
            return Err(Error::EmptyScene(format!(
                "disc at ({:.1}, {:.1}) with radius {radius_px:.1} px covers no pixel of the map",
                center.u, center.v
            )));
        }
        Ok(s / n as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disc_and_rect_means_match_brute_force() {
        let (w, h) = (37u32, 23u32);
        let data: Vec<f32> = (0..w * h)
            .map(|i| ((i * 7919) % 101) as f32 / 10.0)
            .collect();
        let m = ClutterMap::new(w, h, data.clone()).unwrap();
        let c = Pixel::new(10.3, 5.8);
        let r = 6.5;
        let (mut s, mut n) = (0.0, 0);
        for v in 0..h {
            for u in 0..w {
                if (u as f64 - c.u).hypot(v as f64 - c.v) <= r {
                    s += data[(v * w + u) as usize] as f64;
                    n += 1;
                }
            }
        }
        assert!((m.local_disc(c, r).unwrap() - s / n as f64).abs() < 1e-9);
        let mean: f64 = data.iter().map(|&x| x as f64).sum::<f64>() / data.len() as f64;
        assert!((m.global() - mean).abs() < 1e-9);
        let rect = PixelRect::new(3, 4, 9, 20).unwrap();
        let (mut s, mut n) = (0.0, 0);
        for v in 4..20 {
            for u in 3..9 {
                s += data[(v * w + u) as usize] as f64;
                n += 1;
            }
        }
        assert!((m.mean_rect(&rect).unwrap() - s / n as f64).abs() < 1e-9);
        assert!(m.local_disc(Pixel::new(-100.0, 0.0), 2.0).is_err());
        assert!(ClutterMap::new(2, 2, vec![0.0, 1.0, f32::NAN, 0.0]).is_err());
    }
}
