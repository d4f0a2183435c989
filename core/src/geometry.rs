//! Pixels, rectangles, masks and the workspace.

use crate::error::{Error, ParamError, Result};
use serde::{Deserialize, Serialize};

/// A sub-pixel image position: (u, v) = (column, row), origin top-left, pixel centres at integers.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pixel {
    /// Column, pixels.
    pub u: f64,
    /// Row, pixels.
    pub v: f64,
}

impl Pixel {
    /// A pixel position.
    pub const fn new(u: f64, v: f64) -> Self {
        Pixel { u, v }
    }

    /// Euclidean distance to another pixel, pixels.
    pub fn distance(&self, other: &Pixel) -> f64 {
        (self.u - other.u).hypot(self.v - other.v)
    }

    /// The integer pixel containing this position, if it lies inside a `width` x `height` image.
    pub fn to_index(&self, width: u32, height: u32) -> Option<(u32, u32)> {
        let u = self.u.round();
        let v = self.v.round();
        if u >= 0.0 && v >= 0.0 && u < width as f64 && v < height as f64 {
            Some((u as u32, v as u32))
        } else {
            None
        }
    }

    /// True when both coordinates are finite.
    pub fn is_finite(&self) -> bool {
        self.u.is_finite() && self.v.is_finite()
    }
}

/// A half-open pixel rectangle `[u0, u1) x [v0, v1)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PixelRect {
    /// First column inside.
    pub u0: u32,
    /// First row inside.
    pub v0: u32,
    /// First column past the right edge.
    pub u1: u32,
    /// First row past the bottom edge.
    pub v1: u32,
}

impl PixelRect {
    /// A non-empty rectangle.
    pub fn new(u0: u32, v0: u32, u1: u32, v1: u32) -> Result<Self> {
        if u1 <= u0 || v1 <= v0 {
            return Err(ParamError::new(
                "u0, v0, u1, v1",
                format!("rectangle [{u0}, {u1}) x [{v0}, {v1}) is empty"),
            )
            .into());
        }
        Ok(PixelRect { u0, v0, u1, v1 })
    }

    /// The whole `width` x `height` image.
    pub fn full(width: u32, height: u32) -> Self {
        PixelRect {
            u0: 0,
            v0: 0,
            u1: width,
            v1: height,
        }
    }

    /// Width, pixels.
    pub fn width(&self) -> u32 {
        self.u1.saturating_sub(self.u0)
    }

    /// Height, pixels.
    pub fn height(&self) -> u32 {
        self.v1.saturating_sub(self.v0)
    }

    /// Number of pixels inside.
    pub fn area(&self) -> u64 {
        self.width() as u64 * self.height() as u64
    }

    /// True when pixel (u, v) is inside.
    pub fn contains(&self, u: u32, v: u32) -> bool {
        u >= self.u0 && u < self.u1 && v >= self.v0 && v < self.v1
    }

    /// Intersection with a `width` x `height` image; `None` if empty.
    pub fn clipped(&self, width: u32, height: u32) -> Option<Self> {
        let r = PixelRect {
            u0: self.u0.min(width),
            v0: self.v0.min(height),
            u1: self.u1.min(width),
            v1: self.v1.min(height),
        };
        (r.u1 > r.u0 && r.v1 > r.v0).then_some(r)
    }
}

/// A binary image (`true` = set), row-major.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mask {
    width: u32,
    height: u32,
    data: Vec<bool>,
}

/// The 4-neighbours of pixel `i` of a row-major `width` × `height` grid that lie inside it, in
/// the order left, right, up, down: the step of every flood fill over an image.
///
/// ```
/// let n: Vec<usize> = dispick_core::neighbours4(0, 3, 2).collect();
/// assert_eq!(n, [1, 3]);
/// let n: Vec<usize> = dispick_core::neighbours4(4, 3, 2).collect();
/// assert_eq!(n, [3, 5, 1]);
/// ```
pub fn neighbours4(i: usize, width: usize, height: usize) -> impl Iterator<Item = usize> {
    let (u, v) = (i % width, i / width);
    [
        (u > 0).then(|| i - 1),
        (u + 1 < width).then(|| i + 1),
        (v > 0).then(|| i - width),
        (v + 1 < height).then(|| i + width),
    ]
    .into_iter()
    .flatten()
}

impl Mask {
    /// A mask from row-major data; `data.len()` must be `width * height`.
    pub fn new(width: u32, height: u32, data: Vec<bool>) -> Result<Self> {
        if data.len() != width as usize * height as usize {
            return Err(Error::SizeMismatch(format!(
                "mask data has {} values for {width}x{height}",
                data.len()
            )));
        }
        Ok(Mask {
            width,
            height,
            data,
        })
    }

    /// An all-`value` mask.
    pub fn filled(width: u32, height: u32, value: bool) -> Self {
        Mask {
            width,
            height,
            data: vec![value; width as usize * height as usize],
        }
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
    pub fn data(&self) -> &[bool] {
        &self.data
    }

    /// Mutable row-major values.
    pub fn data_mut(&mut self) -> &mut [bool] {
        &mut self.data
    }

    /// Value at (u, v); `false` outside.
    pub fn get(&self, u: u32, v: u32) -> bool {
        u < self.width && v < self.height && self.data[(v * self.width + u) as usize]
    }

    /// Sets (u, v) if inside.
    pub fn set(&mut self, u: u32, v: u32, value: bool) {
        if u < self.width && v < self.height {
            self.data[(v * self.width + u) as usize] = value;
        }
    }

    /// Smallest rectangle holding every set pixel (`None` when none is set).
    pub(crate) fn bounds(&self) -> Option<PixelRect> {
        let (mut u0, mut v0, mut u1, mut v1) = (u32::MAX, u32::MAX, 0, 0);
        if self.width == 0 {
            return None;
        }
        for (v, row) in self.data.chunks_exact(self.width as usize).enumerate() {
            let Some(first) = row.iter().position(|&x| x) else {
                continue;
            };
            let last = row.iter().rposition(|&x| x).unwrap_or(first);
            u0 = u0.min(first as u32);
            u1 = u1.max(last as u32 + 1);
            v0 = v0.min(v as u32);
            v1 = v as u32 + 1;
        }
        (u1 > u0).then_some(PixelRect { u0, v0, u1, v1 })
    }

    /// Number of set pixels.
    pub fn count(&self) -> usize {
        self.data.iter().filter(|&&b| b).count()
    }

    /// Reads an 8-bit mask image (PNG): non-zero = set.
    pub fn load_png(path: impl AsRef<std::path::Path>) -> Result<Self> {
        let path = path.as_ref();
        let img = crate::io::open_image(path)?.to_luma8();
        let (w, h) = img.dimensions();
        Mask::new(w, h, img.into_raw().into_iter().map(|p| p > 0).collect())
    }
}

/// The part of the image where the robot may act.
#[derive(Clone, Debug, PartialEq)]
pub enum Workspace {
    /// A rectangle of pixels.
    Rect(PixelRect),
    /// An arbitrary mask (same size as the frame).
    Mask(Mask),
}

impl Workspace {
    /// Detects the workspace of a frame with the default parameters (see
    /// [`crate::detect_workspace`]).
    pub fn detect(frame: &crate::RgbdFrame) -> Result<crate::DetectedWorkspace> {
        crate::detect_workspace(frame, &Default::default())
    }

    /// True when pixel (u, v) is inside the workspace.
    pub fn contains(&self, u: u32, v: u32) -> bool {
        match self {
            Workspace::Rect(r) => r.contains(u, v),
            Workspace::Mask(m) => m.get(u, v),
        }
    }

    /// Number of workspace pixels inside a `width` x `height` image.
    pub fn pixel_count(&self, width: u32, height: u32) -> usize {
        match self {
            Workspace::Rect(r) => r.clipped(width, height).map_or(0, |r| r.area() as usize),
            Workspace::Mask(m) => m.count(),
        }
    }

    /// Smallest rectangle holding every workspace pixel (`None` when empty).
    pub fn bounds(&self, width: u32, height: u32) -> Option<PixelRect> {
        match self {
            Workspace::Rect(r) => r.clipped(width, height),
            Workspace::Mask(m) => m.bounds(),
        }
    }
}
