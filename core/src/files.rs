//! The files of a saved RGB-D frame: `camera.json`, a colour image and a depth file, in a folder
//! or named one by one, and the one loader that reads them into an [`RgbdFrame`].

use crate::camera::CameraIntrinsics;
use crate::depth::{DepthImage, DepthUnits};
use crate::error::{Error, Result};
use crate::frame::RgbdFrame;
use std::path::{Path, PathBuf};

/// A parsed `camera.json`: the intrinsics and the depth-unit fields, with the file's path for
/// messages.
///
/// Depth files of this camera (the frame's, or a capture of the empty workspace) are read with
/// [`CameraFile::load_depth`], under the one depth-scale rule of [`DepthUnits`] and checked
/// against the camera's image size.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraFile {
    /// The file the camera was read from.
    pub path: PathBuf,
    /// Pinhole intrinsics and image size.
    pub intrinsics: CameraIntrinsics,
    /// `depth_scale` / `depth_units` of the file.
    pub units: DepthUnits,
}

impl CameraFile {
    /// Reads a `camera.json` (at most [`crate::MAX_TEXT_FILE_BYTES`]): `fx`, `fy`, `cx`, `cy`,
    /// `width`, `height`, and optionally `depth_scale` or `depth_units`. A missing or unreadable
    /// file is [`Error::Io`], bad content [`Error::Format`]; both name the file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = crate::io::read_text_capped(path, "camera.json")?;
        Self::from_json_str(&text, path)
    }

    /// Parses `camera.json` text; `path` names it in errors (and in later size messages).
    pub fn from_json_str(text: &str, path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Ok(CameraFile {
            intrinsics: CameraIntrinsics::from_json_str_at(text, path)?,
            units: DepthUnits::from_json_str(text, path)?,
            path: path.to_path_buf(),
        })
    }

    /// The depth scale (metres per stored unit) of the rule: `explicit` when given, else the
    /// file's `depth_scale` / `depth_units`; `None` means the depth format's own unit. An explicit
    /// scale that is not finite and positive is [`Error::InvalidParameter`].
    pub fn depth_scale(&self, explicit: Option<f64>) -> Result<Option<f64>> {
        Ok(self.units.scale(explicit)?)
    }

    /// Loads a depth file of this camera (`.npy` or 16-bit `.png`, see [`DepthImage::load`]) with
    /// the scale of [`CameraFile::depth_scale`], and checks that it has the camera's size; `what`
    /// names the image in that message ("depth image", "background depth").
    ///
    /// Errors: [`Error::InvalidParameter`] for a bad `explicit` scale, [`Error::Io`] for a file
    /// that cannot be read, [`Error::Format`] naming the file for bad content, a missing unit or
    /// a size other than the camera's.
    pub fn load_depth(
        &self,
        path: impl AsRef<Path>,
        explicit_scale: Option<f64>,
        what: &str,
    ) -> Result<DepthImage> {
        let path = path.as_ref();
        let scale = self.depth_scale(explicit_scale)?;
        let depth = DepthImage::load(path, scale)?;
        let k = &self.intrinsics;
        if (depth.width(), depth.height()) != (k.width, k.height) {
            return Err(Error::format(
                path,
                format!(
                    "{what} is {}x{} but {} says {}x{}",
                    depth.width(),
                    depth.height(),
                    self.path.display(),
                    k.width,
                    k.height
                ),
            ));
        }
        Ok(depth)
    }
}

/// The three files of a saved RGB-D frame.
///
/// A frame folder holds [`CAMERA_FILE_NAME`](Self::CAMERA_FILE_NAME), the first of
/// [`COLOR_FILE_NAMES`](Self::COLOR_FILE_NAMES) present and the first of
/// [`DEPTH_FILE_NAMES`](Self::DEPTH_FILE_NAMES) present; [`FrameFiles::in_dir`] finds them,
/// [`FrameFiles::new`] names files anywhere.
///
/// ```no_run
/// use dispick_core::FrameFiles;
///
/// // color.png + depth.png in millimetres + camera.json, the scale given explicitly.
/// let frame = FrameFiles::in_dir("scene/")?.load(Some(0.001))?;
/// // The same three files named one by one.
/// let same = FrameFiles::new("scene/color.png", "scene/depth.png", "scene/camera.json")
///     .load(Some(0.001))?;
/// assert_eq!(frame.depth().data(), same.depth().data());
/// # Ok::<(), dispick_core::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrameFiles {
    /// Colour image (PNG or JPEG).
    pub color: PathBuf,
    /// Depth: a `.npy` array or a 16-bit `.png`.
    pub depth: PathBuf,
    /// `camera.json` with the intrinsics and, optionally, the depth unit.
    pub camera: PathBuf,
}

impl FrameFiles {
    /// Name of the camera file in a frame folder.
    pub const CAMERA_FILE_NAME: &'static str = "camera.json";
    /// Names of the colour image in a frame folder, in order of preference.
    pub const COLOR_FILE_NAMES: [&'static str; 3] = ["color.png", "color.jpg", "color.jpeg"];
    /// Names of the depth file in a frame folder, in order of preference.
    pub const DEPTH_FILE_NAMES: [&'static str; 2] = ["depth.npy", "depth.png"];

    /// Files named one by one (nothing is read yet).
    pub fn new(
        color: impl Into<PathBuf>,
        depth: impl Into<PathBuf>,
        camera: impl Into<PathBuf>,
    ) -> Self {
        FrameFiles {
            color: color.into(),
            depth: depth.into(),
            camera: camera.into(),
        }
    }

    /// The files of a frame folder (nothing is read yet; `camera.json` is not looked for until
    /// [`load`](Self::load)). A path that is not a folder is [`Error::Io`] (not found, or not a
    /// directory); a folder without a colour image or a depth file is [`Error::Format`] naming
    /// the folder.
    pub fn in_dir(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref();
        if !dir.is_dir() {
            let (kind, message) = if dir.exists() {
                (std::io::ErrorKind::NotADirectory, "is not a folder")
            } else {
                (std::io::ErrorKind::NotFound, "no such folder")
            };
            return Err(Error::io(dir, std::io::Error::new(kind, message)));
        }
        let first = |names: &[&str]| names.iter().map(|n| dir.join(n)).find(|p| p.exists());
        let color = first(&Self::COLOR_FILE_NAMES)
            .ok_or_else(|| Error::format(dir, "no color.png or color.jpg in the folder"))?;
        let depth = first(&Self::DEPTH_FILE_NAMES)
            .ok_or_else(|| Error::format(dir, "no depth.npy or depth.png in the folder"))?;
        Ok(FrameFiles {
            color,
            depth,
            camera: dir.join(Self::CAMERA_FILE_NAME),
        })
    }

    /// Every file a frame folder may read, present or not (the camera, each colour and each
    /// depth name): the inputs an output must not overwrite.
    pub fn candidates_in_dir(dir: impl AsRef<Path>) -> Vec<PathBuf> {
        let dir = dir.as_ref();
        std::iter::once(Self::CAMERA_FILE_NAME)
            .chain(Self::COLOR_FILE_NAMES)
            .chain(Self::DEPTH_FILE_NAMES)
            .map(|n| dir.join(n))
            .collect()
    }

    /// Reads the frame: `camera.json` ([`CameraFile::load`]), then the colour and the depth with
    /// [`load_with_camera`](Self::load_with_camera). `depth_scale` (metres per stored unit)
    /// overrides camera.json's `depth_scale` / `depth_units`, for `.npy` and `.png` alike.
    pub fn load(&self, depth_scale: Option<f64>) -> Result<RgbdFrame> {
        self.load_with_camera(&CameraFile::load(&self.camera)?, depth_scale)
    }

    /// Reads the colour and depth files with an already parsed `camera` (its intrinsics become
    /// the frame's). Sizes are checked before anything large is decoded: the explicit scale
    /// first, the colour image's header against the camera, the depth header against the file
    /// length and [`crate::MAX_IMAGE_PIXELS`], then the depth size against the camera.
    ///
    /// Errors: [`Error::InvalidParameter`] for a bad `depth_scale`; [`Error::Io`] or
    /// [`Error::Format`] naming the file that is missing, malformed, of the wrong size or (for a
    /// 16-bit PNG or a uint16 `.npy`) without a unit.
    pub fn load_with_camera(
        &self,
        camera: &CameraFile,
        depth_scale: Option<f64>,
    ) -> Result<RgbdFrame> {
        camera.depth_scale(depth_scale)?;
        let k = camera.intrinsics;
        let rgb = crate::io::load_rgb_sized(&self.color, Some((k.width, k.height)))?;
        let depth = camera.load_depth(&self.depth, depth_scale, "depth image")?;
        RgbdFrame::new(rgb, depth, k).map_err(|e| Error::format(&self.color, e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CAMERA: &str = r#"{"fx": 50, "fy": 50, "cx": 7.5, "cy": 5.5, "width": 16, "height": 12}"#;

    /// A fresh folder holding `camera` and a 16x12 colour PNG.
    fn folder(name: &str, camera: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("dispick-files-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("camera.json"), camera).unwrap();
        image::RgbImage::new(16, 12)
            .save(d.join("color.png"))
            .unwrap();
        d
    }

    #[test]
    fn a_folder_gives_its_preferred_files() {
        let d = folder("prefer", CAMERA);
        DepthImage::constant(16, 12, 0.5)
            .unwrap()
            .save_npy(d.join("depth.npy"))
            .unwrap();
        DepthImage::constant(16, 12, 0.7)
            .unwrap()
            .save_png_u16(d.join("depth.png"), 0.001)
            .unwrap();
        image::RgbImage::new(16, 12)
            .save(d.join("color.jpg"))
            .unwrap();
        let files = FrameFiles::in_dir(&d).unwrap();
        assert_eq!(
            files,
            FrameFiles::new(
                d.join("color.png"),
                d.join("depth.npy"),
                d.join("camera.json")
            )
        );
        assert_eq!(FrameFiles::candidates_in_dir(&d).len(), 6);
        assert!(FrameFiles::candidates_in_dir(&d).contains(&files.depth));
        let f = files.load(None).unwrap();
        assert_eq!(f.depth().at(3, 4), 0.5);
        std::fs::remove_dir_all(&d).ok();
    }

    #[test]
    fn missing_folders_and_files_are_typed_errors() {
        let d = folder("missing", CAMERA);
        let e = FrameFiles::in_dir(d.join("nope")).unwrap_err();
        assert!(
            matches!(&e, Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound),
            "{e}"
        );
        assert!(e.to_string().ends_with("nope: no such folder"), "{e}");
        let e = FrameFiles::in_dir(d.join("camera.json")).unwrap_err();
        assert!(e.to_string().contains("not a folder"), "{e}");
        let e = FrameFiles::in_dir(&d).unwrap_err();
        assert!(matches!(e, Error::Format { .. }), "{e}");
        assert!(e.to_string().contains("no depth.npy or depth.png"), "{e}");
        let files = FrameFiles::new(d.join("color.png"), d.join("z.npy"), d.join("camera.json"));
        let e = files.load(None).unwrap_err();
        assert!(
            matches!(&e, Error::Io { path, .. } if path.ends_with("z.npy")),
            "{e}"
        );
        let files = FrameFiles::new(d.join("color.png"), d.join("z.npy"), d.join("k.json"));
        let e = files.load(None).unwrap_err();
        assert!(
            matches!(&e, Error::Io { path, .. } if path.ends_with("k.json")),
            "{e}"
        );
        std::fs::remove_dir_all(&d).ok();
    }

    #[test]
    fn depth_size_and_scale_follow_the_camera() {
        let d = folder("scale", CAMERA);
        let files = FrameFiles::new(d.join("color.png"), d.join("d.png"), d.join("camera.json"));
        DepthImage::constant(16, 12, 0.5)
            .unwrap()
            .save_png_u16(&files.depth, 0.001)
            .unwrap();
        // A PNG has no unit of its own.
        let e = files.load(None).unwrap_err();
        assert!(matches!(&e, Error::Format { message, .. } if message.contains("has no unit")));
        assert!((files.load(Some(0.001)).unwrap().depth().at(0, 0) - 0.5).abs() < 1e-6);
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = files.load(Some(bad)).unwrap_err();
            assert!(
                matches!(&e, Error::InvalidParameter(p) if p.name == "depth_scale"),
                "{bad}: {e}"
            );
        }
        // camera.json's unit applies to a background capture too, and its size is checked.
        let mm = CAMERA.replace('}', r#", "depth_units": "mm"}"#);
        let cam = CameraFile::from_json_str(&mm, d.join("camera.json")).unwrap();
        assert_eq!(cam.depth_scale(None).unwrap(), Some(0.001));
        assert_eq!(cam.depth_scale(Some(0.01)).unwrap(), Some(0.01));
        let bg = cam
            .load_depth(&files.depth, None, "background depth")
            .unwrap();
        assert!((bg.at(5, 5) - 0.5).abs() < 1e-6);
        let small = d.join("small.npy");
        DepthImage::constant(8, 6, 0.5)
            .unwrap()
            .save_npy(&small)
            .unwrap();
        let e = cam
            .load_depth(&small, None, "background depth")
            .unwrap_err();
        let want = format!(
            "background depth is 8x6 but {} says 16x12",
            cam.path.display()
        );
        assert!(
            matches!(&e, Error::Format { path, message } if *path == small && *message == want)
        );
        let e = FrameFiles::new(&files.color, &small, &files.camera)
            .load(None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("small.npy") && e.contains("depth image is 8x6"),
            "{e}"
        );
        std::fs::remove_dir_all(&d).ok();
    }
}
