//! Pinhole camera intrinsics and the `camera.json` format.

use crate::error::{Error, ParamError, Result};
use crate::geometry::Pixel;
use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Pinhole intrinsics of a depth camera, in pixels.
///
/// The pixel convention is (u, v) = (column, row) with the origin at the top-left corner and
/// pixel centres at integer coordinates. The camera frame has x to the right (+u), y down (+v) and
/// z forward (depth). Every constructor validates: focal lengths finite and positive, principal
/// point finite and inside the image, size non-zero and within [`crate::MAX_IMAGE_SIDE`] and
/// [`crate::MAX_IMAGE_PIXELS`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraIntrinsics {
    /// Focal length along u, pixels.
    pub fx: f64,
    /// Focal length along v, pixels.
    pub fy: f64,
    /// Principal point u, pixels.
    pub cx: f64,
    /// Principal point v, pixels.
    pub cy: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

#[derive(Deserialize)]
struct CameraJson {
    fx: Option<f64>,
    fy: Option<f64>,
    cx: Option<f64>,
    cy: Option<f64>,
    width: Option<u32>,
    height: Option<u32>,
}

impl CameraIntrinsics {
    /// Validated intrinsics.
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64, width: u32, height: u32) -> Result<Self> {
        let k = CameraIntrinsics {
            fx,
            fy,
            cx,
            cy,
            width,
            height,
        };
        k.validate().map_err(Error::InvalidIntrinsics)?;
        Ok(k)
    }

    /// Intrinsics of an Intel RealSense D435 colour stream at 640x480 (fx = fy = 615, centred
    /// principal point), the simulator's default camera.
    pub fn realsense_d435_640x480() -> Self {
        CameraIntrinsics {
            fx: 615.0,
            fy: 615.0,
            cx: 320.0,
            cy: 240.0,
            width: 640,
            height: 480,
        }
    }

    /// Checks the invariants listed on the type; the error names the field. Constructors turn
    /// it into [`Error::InvalidIntrinsics`].
    pub fn validate(&self) -> std::result::Result<(), ParamError> {
        if self.width == 0 || self.height == 0 {
            return Err(ParamError::new(
                if self.width == 0 { "width" } else { "height" },
                format!("image size {}x{} is empty", self.width, self.height),
            ));
        }
        crate::io::check_image_size(self.width as u64, self.height as u64, "image size")
            .map_err(|m| ParamError::new("width", m))?;
        for (name, f) in [("fx", self.fx), ("fy", self.fy)] {
            ParamError::check_positive(name, f)?;
        }
        if !self.cx.is_finite() || self.cx < -0.5 || self.cx > self.width as f64 - 0.5 {
            return Err(ParamError::new(
                "cx",
                format!("{} is outside the image width {}", self.cx, self.width),
            ));
        }
        if !self.cy.is_finite() || self.cy < -0.5 || self.cy > self.height as f64 - 0.5 {
            return Err(ParamError::new(
                "cy",
                format!("{} is outside the image height {}", self.cy, self.height),
            ));
        }
        Ok(())
    }

    /// Projects a point in the camera frame (metres) to a sub-pixel position.
    ///
    /// Errors when the point is not finite or not in front of the camera (z <= 0).
    pub fn project(&self, p: &Point3<f64>) -> Result<Pixel> {
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return Err(
                ParamError::new("p", format!("cannot project non-finite point {p}")).into(),
            );
        }
        if p.z <= 0.0 {
            return Err(ParamError::new(
                "p",
                format!("cannot project a point behind the camera (z = {} m)", p.z),
            )
            .into());
        }
        Ok(Pixel::new(
            self.fx * p.x / p.z + self.cx,
            self.fy * p.y / p.z + self.cy,
        ))
    }

    /// Back-projects pixel (u, v) at camera-z `depth_m` (metres) to a point in the camera frame.
    pub fn deproject(&self, u: f64, v: f64, depth_m: f64) -> Result<Point3<f64>> {
        if !(u.is_finite() && v.is_finite()) {
            return Err(ParamError::new("u, v", format!("non-finite pixel ({u}, {v})")).into());
        }
        if !depth_m.is_finite() || depth_m <= 0.0 {
            return Err(Error::InvalidDepth(format!(
                "depth {depth_m} m at ({u}, {v}) must be finite and positive"
            )));
        }
        Ok(Point3::new(
            (u - self.cx) * depth_m / self.fx,
            (v - self.cy) * depth_m / self.fy,
            depth_m,
        ))
    }

    /// Mean focal length, pixels: the scale used for lengths whose direction in the image is not
    /// fixed (a gripper opening that can take any angle).
    pub fn mean_focal(&self) -> f64 {
        0.5 * (self.fx + self.fy)
    }

    /// Length in pixels of `len_m` metres lying in a fronto-parallel plane at depth `depth_m`.
    /// Returns NaN when `depth_m` is not positive.
    pub fn metres_to_pixels(&self, len_m: f64, depth_m: f64) -> f64 {
        if depth_m > 0.0 {
            len_m * self.mean_focal() / depth_m
        } else {
            f64::NAN
        }
    }

    /// Length in metres of `len_px` pixels in a fronto-parallel plane at depth `depth_m`.
    pub fn pixels_to_metres(&self, len_px: f64, depth_m: f64) -> f64 {
        len_px * depth_m / self.mean_focal()
    }

    /// Intrinsics of the same camera after resizing the image by `sx` horizontally and `sy`
    /// vertically (0.5 = half resolution). Uses the pixel-centre convention.
    pub fn scaled(&self, sx: f64, sy: f64) -> Result<Self> {
        if !(sx.is_finite() && sy.is_finite()) || sx <= 0.0 || sy <= 0.0 {
            return Err(ParamError::new(
                "sx, sy",
                format!("scale factors ({sx}, {sy}) must be finite and positive"),
            )
            .into());
        }
        let w = (self.width as f64 * sx).round();
        let h = (self.height as f64 * sy).round();
        if w < 1.0 || h < 1.0 || w > u32::MAX as f64 || h > u32::MAX as f64 {
            return Err(ParamError::new(
                "sx, sy",
                format!(
                    "scaling {}x{} by ({sx}, {sy}) gives an empty or huge image",
                    self.width, self.height
                ),
            )
            .into());
        }
        CameraIntrinsics::new(
            self.fx * sx,
            self.fy * sy,
            (self.cx + 0.5) * sx - 0.5,
            (self.cy + 0.5) * sy - 0.5,
            w as u32,
            h as u32,
        )
    }

    /// Parses a `camera.json` document: an object with numbers `fx`, `fy`, `cx`, `cy`, `width`,
    /// `height`; other fields are ignored.
    pub fn from_json_str(s: &str) -> Result<Self> {
        Self::parse_json(s, Path::new("<camera.json>"))
    }

    /// Reads a `camera.json` file (see [`CameraIntrinsics::from_json_str`]; at most
    /// [`crate::MAX_TEXT_FILE_BYTES`]).
    pub fn from_json_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let s = crate::io::read_text_capped(path, "camera.json")?;
        Self::parse_json(&s, path)
    }

    /// Parses camera.json text, naming `path` in errors.
    pub fn from_json_str_at(s: &str, path: impl AsRef<Path>) -> Result<Self> {
        Self::parse_json(s, path.as_ref())
    }

    fn parse_json(s: &str, path: &Path) -> Result<Self> {
        let j: CameraJson = serde_json::from_str(s)
            .map_err(|e| Error::format(path, format!("not camera JSON: {e}")))?;
        let missing = |n: &str| Error::format(path, format!("camera JSON has no numeric `{n}`"));
        let k = CameraIntrinsics {
            fx: j.fx.ok_or_else(|| missing("fx"))?,
            fy: j.fy.ok_or_else(|| missing("fy"))?,
            cx: j.cx.ok_or_else(|| missing("cx"))?,
            cy: j.cy.ok_or_else(|| missing("cy"))?,
            width: j.width.ok_or_else(|| missing("width"))?,
            height: j.height.ok_or_else(|| missing("height"))?,
        };
        k.validate()
            .map_err(|e| Error::format(path, e.to_string()))?;
        Ok(k)
    }

    /// Serialises to the `camera.json` format.
    pub fn to_json_string(&self) -> String {
        // Serialising a struct of plain numbers cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn project_deproject_round_trip() {
        let k = CameraIntrinsics::new(600.0, 610.0, 319.5, 239.5, 640, 480).unwrap();
        let p = k.deproject(100.25, 400.5, 0.73).unwrap();
        let q = k.project(&p).unwrap();
        assert!((q.u - 100.25).abs() < 1e-9 && (q.v - 400.5).abs() < 1e-9);
    }

    #[test]
    fn rejects_bad_intrinsics() {
        assert!(CameraIntrinsics::new(0.0, 1.0, 1.0, 1.0, 4, 4).is_err());
        assert!(CameraIntrinsics::new(1.0, f64::NAN, 1.0, 1.0, 4, 4).is_err());
        assert!(CameraIntrinsics::new(1.0, 1.0, 10.0, 1.0, 4, 4).is_err());
        assert!(CameraIntrinsics::new(1.0, 1.0, 1.0, 1.0, 0, 4).is_err());
    }

    #[test]
    fn json_missing_field_is_named() {
        let e = CameraIntrinsics::from_json_str(
            r#"{"fx": 1, "fy": 1, "cx": 1, "width": 4, "height": 4}"#,
        )
        .unwrap_err();
        assert!(e.to_string().contains("cy"), "{e}");
        let k = CameraIntrinsics::from_json_str(
            r#"{"fx": 500, "fy": 500, "cx": 3, "cy": 2, "width": 8, "height": 6, "source": "x"}"#,
        )
        .unwrap();
        assert_eq!(k.width, 8);
    }

    #[test]
    fn scaling_halves_focal_and_keeps_centre() {
        let k = CameraIntrinsics::realsense_d435_640x480();
        let h = k.scaled(0.5, 0.5).unwrap();
        assert_eq!((h.width, h.height), (320, 240));
        assert!((h.fx - 307.5).abs() < 1e-12);
        assert!((h.cx - 159.75).abs() < 1e-12);
        assert!(k.scaled(0.0, 1.0).is_err());
    }

    #[test]
    fn metric_conversions() {
        let k = CameraIntrinsics::realsense_d435_640x480();
        let px = k.metres_to_pixels(0.15, 0.6);
        assert!((px - 153.75).abs() < 1e-9);
        assert!((k.pixels_to_metres(px, 0.6) - 0.15).abs() < 1e-12);
    }
}
