//! Depth images in metres.

use crate::error::{Error, ParamError, Result};
use std::path::Path;

/// Depth in metres along the camera z axis, row-major, `NaN` where depth is missing.
///
/// Construct with [`DepthImage::from_metres`] (0 and NaN mean missing; negative or infinite values
/// are rejected) or a loader whose unit is explicit: [`DepthImage::load_npy`] (values in metres)
/// and [`DepthImage::load_png_u16`] (integer units times a scale in metres per unit).
#[derive(Clone, Debug, PartialEq)]
pub struct DepthImage {
    width: u32,
    height: u32,
    data: Vec<f32>,
}

/// Statistics over the valid (non-missing) pixels of a depth image, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthStats {
    /// Number of valid pixels.
    pub valid: usize,
    /// Number of missing pixels.
    pub missing: usize,
    /// Smallest valid depth, metres.
    pub min: f32,
    /// Largest valid depth, metres.
    pub max: f32,
    /// Mean valid depth, metres.
    pub mean: f32,
    /// Median valid depth, metres.
    pub median: f32,
}

/// The RealSense convention for 16-bit depth PNGs: one unit is a millimetre.
pub const REALSENSE_METRES_PER_UNIT: f64 = 0.001;

impl DepthImage {
    /// A depth image from metres. `0` and `NaN` become missing; negative or infinite values are an
    /// [`Error::InvalidDepth`]; the length must be `width * height`.
    pub fn from_metres(width: u32, height: u32, mut data: Vec<f32>) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(Error::EmptyImage);
        }
        if data.len() != width as usize * height as usize {
            return Err(Error::SizeMismatch(format!(
                "depth data has {} values for {width}x{height}",
                data.len()
            )));
        }
        for (i, d) in data.iter_mut().enumerate() {
            if d.is_nan() || *d == 0.0 {
                *d = f32::NAN;
            } else if !d.is_finite() || *d < 0.0 {
                let (u, v) = (i % width as usize, i / width as usize);
                return Err(Error::InvalidDepth(format!(
                    "depth {d} at pixel ({u}, {v}) is neither positive metres nor 0/NaN (missing)"
                )));
            }
        }
        Ok(DepthImage {
            width,
            height,
            data,
        })
    }

    /// A constant depth image (metres).
    pub fn constant(width: u32, height: u32, depth_m: f32) -> Result<Self> {
        Self::from_metres(
            width,
            height,
            vec![depth_m; width as usize * height as usize],
        )
    }

    /// Width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Row-major depth in metres, NaN = missing.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// Depth at (u, v) in metres, NaN when missing or outside the image.
    #[inline]
    pub fn at(&self, u: u32, v: u32) -> f32 {
        if u < self.width && v < self.height {
            self.data[(v * self.width + u) as usize]
        } else {
            f32::NAN
        }
    }

    /// Depth at (u, v) in metres, `None` when missing or outside the image.
    #[inline]
    pub fn get(&self, u: u32, v: u32) -> Option<f32> {
        let d = self.at(u, v);
        (!d.is_nan()).then_some(d)
    }

    /// Depth at signed pixel coordinates, NaN outside.
    #[inline]
    pub fn at_i(&self, u: i64, v: i64) -> f32 {
        if u >= 0 && v >= 0 {
            self.at(u.min(u32::MAX as i64) as u32, v.min(u32::MAX as i64) as u32)
        } else {
            f32::NAN
        }
    }

    /// Median of the valid depths in the `(2r+1) x (2r+1)` window around (u, v), `None` if all are
    /// missing. A robust centre depth for noisy sensors.
    pub fn median_around(&self, u: u32, v: u32, r: u32) -> Option<f32> {
        let mut vals = Vec::with_capacity(((2 * r + 1) * (2 * r + 1)) as usize);
        let (u, v, r) = (u as i64, v as i64, r as i64);
        for y in v - r..=v + r {
            for x in u - r..=u + r {
                let d = self.at_i(x, y);
                if !d.is_nan() {
                    vals.push(d);
                }
            }
        }
        median_in_place(&mut vals)
    }

    /// A copy filtered with the median of the valid values in each `(2r+1) x (2r+1)` window
    /// (missing pixels with a valid neighbour are filled). Use it once on an empty-workspace
    /// capture before handing it to [`crate::Background::Image`] (r = 3, a 7x7 window, is a
    /// typical choice).
    pub fn median_filtered(&self, r: u32) -> DepthImage {
        let mut out = Vec::with_capacity(self.data.len());
        for v in 0..self.height {
            for u in 0..self.width {
                out.push(self.median_around(u, v, r).unwrap_or(f32::NAN));
            }
        }
        DepthImage {
            width: self.width,
            height: self.height,
            data: out,
        }
    }

    /// Statistics of the valid pixels; `None` when every pixel is missing.
    pub fn stats(&self) -> Option<DepthStats> {
        let mut vals: Vec<f32> = self.data.iter().copied().filter(|d| !d.is_nan()).collect();
        if vals.is_empty() {
            return None;
        }
        let valid = vals.len();
        let (mut min, mut max, mut sum) = (f32::INFINITY, f32::NEG_INFINITY, 0.0f64);
        for &d in &vals {
            min = min.min(d);
            max = max.max(d);
            sum += d as f64;
        }
        let median = median_in_place(&mut vals)?;
        Some(DepthStats {
            valid,
            missing: self.data.len() - valid,
            min,
            max,
            mean: (sum / valid as f64) as f32,
            median,
        })
    }

    /// Loads a `.npy` array of shape (height, width), float32 or float64, **in metres**
    /// (0 or NaN = missing). A uint16 array needs its unit: use [`DepthImage::load`] with a
    /// scale.
    pub fn load_npy(path: impl AsRef<Path>) -> Result<Self> {
        Self::load_npy_scaled(path, None)
    }

    /// Loads a depth file by its extension — `.npy` (float32, float64 or uint16) or a 16-bit
    /// `.png` — under the one depth-scale rule: **stored value x scale = metres**. `scale` is
    /// metres per stored unit (resolve it with [`DepthUnits::scale`]); `None` means "the format's
    /// own unit", which exists only for a float `.npy` (metres, scale 1); a uint16 `.npy` or a
    /// PNG without a scale is an error. A scale that is 0, negative or not finite is an error.
    pub fn load(path: impl AsRef<Path>, scale: Option<f64>) -> Result<Self> {
        let path = path.as_ref();
        match DepthFormat::from_path(path)? {
            DepthFormat::Npy => Self::load_npy_scaled(path, scale),
            DepthFormat::Png => {
                let s = scale.ok_or_else(|| {
                    Error::format(
                        path,
                        "a 16-bit depth PNG has no unit: give its depth scale (metres per unit, \
                         0.001 for millimetres) explicitly or as `depth_scale` in camera.json",
                    )
                })?;
                Self::load_png_u16(path, s)
            }
        }
    }

    /// Loads a `.npy` depth array, values times `scale` (metres per stored unit; `None` = 1 for a
    /// float array, required for uint16). The shape in the header is checked against the file
    /// length and [`crate::MAX_IMAGE_PIXELS`] before anything is allocated for it.
    pub fn load_npy_scaled(path: impl AsRef<Path>, scale: Option<f64>) -> Result<Self> {
        let path = path.as_ref();
        if let Some(s) = scale {
            check_depth_scale(s, "depth scale").map_err(|m| Error::format(path, m))?;
        }
        // A file larger than the largest accepted array is refused before it is read.
        let cap = (crate::npy::MAX_NPY_HEADER_BYTES as u64) + 12 + 8 * crate::io::MAX_IMAGE_PIXELS;
        let bytes = crate::io::read_capped(path, cap, ".npy depth file")?;
        Self::from_npy_bytes(&bytes, scale, path)
    }

    /// Decodes `.npy` bytes (as [`DepthImage::load_npy_scaled`]); `label` names the source in
    /// errors.
    pub fn from_npy_bytes(
        bytes: &[u8],
        scale: Option<f64>,
        label: impl AsRef<Path>,
    ) -> Result<Self> {
        let path = label.as_ref();
        let header = crate::npy::parse_header(bytes).map_err(|m| Error::format(path, m))?;
        let scale = match scale {
            Some(s) => check_depth_scale(s, "depth scale").map_err(|m| Error::format(path, m))?,
            None if header.dtype.is_float() => 1.0,
            None => {
                return Err(Error::format(
                    path,
                    "a uint16 .npy depth has no unit: give its depth scale (metres per unit) \
                     explicitly or as `depth_scale` in camera.json",
                ));
            }
        };
        let values = crate::npy::read_values(bytes, &header);
        let (h, w) = header.shape;
        let data: Vec<f32> = values.into_iter().map(|x| (x * scale) as f32).collect();
        Self::from_metres(w, h, data).map_err(|e| Error::format(path, e.to_string()))
    }

    /// Loads a 16-bit single-channel PNG whose integer value times `metres_per_unit` is the depth in
    /// metres (use [`REALSENSE_METRES_PER_UNIT`] = 0.001 for RealSense captures); 0 = missing.
    /// The image size is read from the header and checked against the caps before decoding.
    pub fn load_png_u16(path: impl AsRef<Path>, metres_per_unit: f64) -> Result<Self> {
        let path = path.as_ref();
        let bytes = crate::io::read_capped(path, crate::io::MAX_IMAGE_FILE_BYTES, "depth PNG")?;
        Self::from_png_bytes(&bytes, metres_per_unit, path)
    }

    /// Decodes 16-bit PNG bytes (as [`DepthImage::load_png_u16`]); `label` names the source in
    /// errors.
    pub fn from_png_bytes(
        bytes: &[u8],
        metres_per_unit: f64,
        label: impl AsRef<Path>,
    ) -> Result<Self> {
        let path = label.as_ref();
        if !metres_per_unit.is_finite() || metres_per_unit <= 0.0 {
            return Err(ParamError::new(
                "metres_per_unit",
                format!("depth scale {metres_per_unit} m/unit must be finite and positive"),
            )
            .into());
        }
        let img = crate::io::decode_checked(path, bytes, "depth PNG", None)?;
        let luma = match img {
            image::DynamicImage::ImageLuma16(l) => l,
            other => {
                return Err(Error::format(
                    path,
                    format!(
                        "depth PNG must be 16-bit single-channel, found {:?}",
                        other.color()
                    ),
                ));
            }
        };
        let (w, h) = luma.dimensions();
        let data = luma
            .into_raw()
            .into_iter()
            .map(|x| (x as f64 * metres_per_unit) as f32)
            .collect();
        Self::from_metres(w, h, data).map_err(|e| Error::format(path, e.to_string()))
    }

    /// Writes a 16-bit PNG with `metres_per_unit` metres per unit (missing = 0, values clamped to
    /// the 16-bit range).
    pub fn save_png_u16(&self, path: impl AsRef<Path>, metres_per_unit: f64) -> Result<()> {
        let path = path.as_ref();
        if !metres_per_unit.is_finite() || metres_per_unit <= 0.0 {
            return Err(ParamError::new(
                "metres_per_unit",
                format!("depth scale {metres_per_unit} m/unit must be finite and positive"),
            )
            .into());
        }
        let raw: Vec<u16> = self
            .data
            .iter()
            .map(|&d| {
                if d.is_nan() {
                    0
                } else {
                    (d as f64 / metres_per_unit).round().clamp(1.0, 65535.0) as u16
                }
            })
            .collect();
        let img = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(
            self.width,
            self.height,
            raw,
        )
        .ok_or_else(|| Error::SizeMismatch("depth buffer".into()))?;
        img.save(path).map_err(|e| match e {
            image::ImageError::IoError(io) => Error::io(path, io),
            other => Error::format(path, other.to_string()),
        })
    }

    /// Writes a float32 `.npy` file in metres (missing = 0, the common convention).
    pub fn save_npy(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let data: Vec<f32> = self
            .data
            .iter()
            .map(|&d| if d.is_nan() { 0.0 } else { d })
            .collect();
        let arr =
            ndarray::Array2::from_shape_vec((self.height as usize, self.width as usize), data)
                .map_err(|e| Error::SizeMismatch(e.to_string()))?;
        let f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
        ndarray_npy::WriteNpyExt::write_npy(&arr, std::io::BufWriter::new(f))
            .map_err(|e| Error::format(path, e.to_string()))
    }
}

/// The two depth file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DepthFormat {
    /// A `.npy` array (float32 / float64 / uint16).
    Npy,
    /// A 16-bit single-channel `.png`.
    Png,
}

impl DepthFormat {
    /// The format named by the file's extension (`.npy` or `.png`, any case).
    pub fn from_path(path: &Path) -> Result<Self> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "npy" => Ok(DepthFormat::Npy),
            "png" => Ok(DepthFormat::Png),
            _ => Err(Error::format(
                path,
                "unknown depth format: expected a .npy array or a 16-bit .png",
            )),
        }
    }
}

/// Checks a depth scale (metres per stored unit): finite and positive. `what` names its source
/// in the message. Returns the scale.
pub fn check_depth_scale(scale: f64, what: &str) -> std::result::Result<f64, String> {
    if scale.is_finite() && scale > 0.0 {
        Ok(scale)
    } else {
        Err(format!("{what} {scale} m/unit must be finite and positive"))
    }
}

/// The depth-unit fields of a `camera.json`: `depth_scale` (metres per stored unit) and
/// `depth_units` (`"m"`, `"mm"`, `"cm"`).
///
/// **The one depth-scale rule** (for `.npy` and `.png` alike): *stored value x scale = metres*,
/// and the scale is, in order of precedence,
/// 1. the one given explicitly (`--depth-scale`),
/// 2. `depth_scale` in camera.json,
/// 3. the factor of `depth_units` in camera.json (m = 1, cm = 0.01, mm = 0.001),
/// 4. the file format's own unit: metres for a float `.npy`; a uint16 `.npy` and a 16-bit PNG
///    have none, so one of the above is then required.
///
/// Every scale given anywhere must be finite and positive (0 and NaN are errors even when a
/// higher-precedence scale overrides them), and `depth_scale` and `depth_units` must agree when
/// both are present.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DepthUnits {
    /// `depth_scale`, metres per stored unit (checked finite and positive).
    pub depth_scale: Option<f64>,
    /// `depth_units` as its factor, metres per stored unit.
    pub units_factor: Option<f64>,
}

impl DepthUnits {
    /// Reads the depth-unit fields of camera.json text (`path` names it in errors).
    pub fn from_json_str(text: &str, path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let v: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| Error::format(path, format!("not JSON: {e}")))?;
        let depth_scale = match v.get("depth_scale") {
            None | Some(serde_json::Value::Null) => None,
            Some(x) => {
                let s = x
                    .as_f64()
                    .ok_or_else(|| Error::format(path, "`depth_scale` must be a number"))?;
                Some(check_depth_scale(s, "`depth_scale`").map_err(|m| Error::format(path, m))?)
            }
        };
        let units_factor = match v.get("depth_units") {
            None | Some(serde_json::Value::Null) => None,
            Some(serde_json::Value::String(u)) => Some(match u.as_str() {
                "m" => 1.0,
                "cm" => 0.01,
                "mm" => 0.001,
                _ => {
                    return Err(Error::format(
                        path,
                        format!("`depth_units` = {u:?}: expected \"m\", \"cm\" or \"mm\""),
                    ));
                }
            }),
            Some(_) => return Err(Error::format(path, "`depth_units` must be a string")),
        };
        if let (Some(s), Some(f)) = (depth_scale, units_factor)
            && (s - f).abs() > 1e-9 * f
        {
            return Err(Error::format(
                path,
                format!("`depth_scale` = {s} m/unit contradicts `depth_units` ({f} m/unit)"),
            ));
        }
        Ok(DepthUnits {
            depth_scale,
            units_factor,
        })
    }

    /// The scale of the rule on the type: `explicit` (checked), else camera.json's. `None` means
    /// "the format's own unit" (see [`DepthImage::load`]).
    /// The error names `depth_scale`.
    pub fn scale(&self, explicit: Option<f64>) -> std::result::Result<Option<f64>, ParamError> {
        if let Some(s) = explicit {
            return check_depth_scale(s, "the depth scale")
                .map(Some)
                .map_err(|m| ParamError::new("depth_scale", m));
        }
        Ok(self.depth_scale.or(self.units_factor))
    }
}

/// Median of finite values (sorts the slice); `None` when empty. Even counts take the lower middle.
pub fn median_in_place(vals: &mut [f32]) -> Option<f32> {
    if vals.is_empty() {
        return None;
    }
    let mid = (vals.len() - 1) / 2;
    let (_, m, _) = vals.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    Some(*m)
}
