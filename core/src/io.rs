//! File loaders for colour images, depth images and frames, and the size caps they enforce.
//!
//! Every loader checks the sizes an untrusted file claims against the file's length and the caps
//! below **before** allocating for them, so a 64-byte file claiming 100000 x 100000 pixels is an
//! error naming the file, not a 40 GB allocation.

use crate::error::{Error, Result};
use image::{DynamicImage, ImageFormat, ImageReader, RgbImage};
use std::io::{Cursor, Read};
use std::path::Path;

/// Largest accepted width or height of any image (colour, depth, mask, camera.json), pixels.
pub const MAX_IMAGE_SIDE: u32 = 16_384;

/// Largest accepted number of pixels of any image (4096 x 4096 = 16.8 MP; a RealSense D435 frame
/// is 0.9 MP). The largest buffer a loader allocates is 8 bytes per pixel (a float64 `.npy`), so
/// a loader never allocates more than about 8 x 16.8 M = 134 MB for an image.
pub const MAX_IMAGE_PIXELS: u64 = 4096 * 4096;

/// Largest accepted image file (PNG or JPEG), bytes.
pub const MAX_IMAGE_FILE_BYTES: u64 = 256 << 20;

/// Largest accepted small text file (camera.json, a TOML parameter file), bytes.
pub const MAX_TEXT_FILE_BYTES: u64 = 1 << 20;

/// Checks `width` x `height` against [`MAX_IMAGE_SIDE`] and [`MAX_IMAGE_PIXELS`]; `what` names the
/// image in the message ("depth array", "colour image", ...).
pub fn check_image_size(width: u64, height: u64, what: &str) -> std::result::Result<(), String> {
    if width == 0 || height == 0 {
        return Err(format!("{what} is {width}x{height}: empty"));
    }
    let side = MAX_IMAGE_SIDE as u64;
    if width > side || height > side {
        return Err(format!(
            "{what} is {width}x{height}: each side must be at most {MAX_IMAGE_SIDE} pixels"
        ));
    }
    if width.saturating_mul(height) > MAX_IMAGE_PIXELS {
        return Err(format!(
            "{what} is {width}x{height}: at most {MAX_IMAGE_PIXELS} pixels are accepted"
        ));
    }
    Ok(())
}

/// Reads at most `cap` bytes of `path`; a longer file (or an endless one such as a device) is an
/// error naming the file. Never allocates more than `cap + 1` bytes, whatever the file claims.
pub fn read_capped(path: &Path, cap: u64, what: &str) -> Result<Vec<u8>> {
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let meta = f.metadata().map_err(|e| Error::io(path, e))?;
    if meta.is_dir() {
        return Err(Error::format(path, "is a folder, not a file"));
    }
    if meta.is_file() && meta.len() > cap {
        return Err(Error::format(
            path,
            format!(
                "{what} of {} bytes is larger than the {cap} bytes accepted",
                meta.len()
            ),
        ));
    }
    let hint = if meta.is_file() {
        meta.len().min(cap)
    } else {
        0
    };
    let mut buf = Vec::with_capacity(hint as usize);
    f.take(cap.saturating_add(1))
        .read_to_end(&mut buf)
        .map_err(|e| Error::io(path, e))?;
    if buf.len() as u64 > cap {
        return Err(Error::format(
            path,
            format!("{what} is larger than the {cap} bytes accepted"),
        ));
    }
    Ok(buf)
}

/// Reads a small UTF-8 text file (at most [`MAX_TEXT_FILE_BYTES`]).
pub fn read_text_capped(path: &Path, what: &str) -> Result<String> {
    let bytes = read_capped(path, MAX_TEXT_FILE_BYTES, what)?;
    String::from_utf8(bytes).map_err(|e| {
        Error::format(
            path,
            format!(
                "{what} is not UTF-8 text (byte {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// The dimensions of an encoded image, read from its header without decoding the pixels.
pub fn image_dimensions(path: impl AsRef<Path>) -> Result<(u32, u32)> {
    let path = path.as_ref();
    let bytes = read_capped(path, MAX_IMAGE_FILE_BYTES, "image file")?;
    let (_, w, h) = probe(path, &bytes)?;
    Ok((w, h))
}

/// Format and dimensions of encoded image bytes (header only).
fn probe(path: &Path, bytes: &[u8]) -> Result<(ImageFormat, u32, u32)> {
    let reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| Error::io(path, e))?;
    let format = reader
        .format()
        .ok_or_else(|| Error::format(path, "not a PNG or JPEG image"))?;
    let (w, h) = reader
        .into_dimensions()
        .map_err(|e| Error::format(path, format!("cannot read the image header: {e}")))?;
    Ok((format, w, h))
}

/// Largest number of bytes the deflate streams of a PNG can expand to per byte of file (the
/// deflate format's limit is about 1032:1).
const PNG_MAX_EXPANSION: u64 = 1100;

/// Decodes image bytes after checking the header: the dimensions against the caps (and against
/// `expect`, when given), and for a PNG the decoded size against what its length can hold.
pub(crate) fn decode_checked(
    path: &Path,
    bytes: &[u8],
    what: &str,
    expect: Option<(u32, u32)>,
) -> Result<DynamicImage> {
    let (format, w, h) = probe(path, bytes)?;
    check_image_size(w as u64, h as u64, what).map_err(|m| Error::format(path, m))?;
    if let Some((ew, eh)) = expect
        && (ew, eh) != (w, h)
    {
        return Err(Error::format(
            path,
            format!("{what} is {w}x{h} but the camera is {ew}x{eh}"),
        ));
    }
    // At most 8 bytes per pixel (16-bit RGBA).
    let decoded_max = w as u64 * h as u64 * 8;
    if format == ImageFormat::Png {
        // Inflated, a PNG holds at least one bit per pixel plus a filter byte per row; a file too
        // short to inflate to that is truncated or forged.
        let min_decoded = (w as u64).div_ceil(8) * h as u64 + h as u64;
        if min_decoded > PNG_MAX_EXPANSION * bytes.len() as u64 + (1 << 16) {
            return Err(Error::format(
                path,
                format!(
                    "a {}-byte PNG cannot hold {w}x{h} pixels (truncated or forged header)",
                    bytes.len()
                ),
            ));
        }
    }
    let mut reader = ImageReader::with_format(Cursor::new(bytes), format);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    limits.max_alloc = Some(decoded_max + (1 << 20));
    reader.limits(limits);
    reader.decode().map_err(|e| match e {
        image::ImageError::IoError(io) => Error::io(path, io),
        other => Error::format(path, format!("cannot decode image: {other}")),
    })
}

/// Reads and decodes an image file (caps checked before decoding).
pub(crate) fn open_image(path: &Path) -> Result<DynamicImage> {
    open_image_checked(path, "image", None)
}

/// Reads and decodes an image file, checking its header against the caps and `expect`.
pub(crate) fn open_image_checked(
    path: &Path,
    what: &str,
    expect: Option<(u32, u32)>,
) -> Result<DynamicImage> {
    let bytes = read_capped(path, MAX_IMAGE_FILE_BYTES, "image file")?;
    decode_checked(path, &bytes, what, expect)
}

/// Loads an 8-bit colour image (PNG or JPEG). Grey images become three equal channels; an alpha
/// channel is dropped; 16-bit images are reduced to 8 bits. Images larger than
/// [`MAX_IMAGE_SIDE`] / [`MAX_IMAGE_PIXELS`] or files larger than [`MAX_IMAGE_FILE_BYTES`] are
/// refused before decoding.
pub fn load_rgb(path: impl AsRef<Path>) -> Result<RgbImage> {
    load_rgb_sized(path, None)
}

/// As [`load_rgb`], refusing (before decoding) an image whose size is not `expect` = (width,
/// height), for example the size camera.json gives.
pub fn load_rgb_sized(path: impl AsRef<Path>, expect: Option<(u32, u32)>) -> Result<RgbImage> {
    let path = path.as_ref();
    let img = open_image_checked(path, "colour image", expect)?;
    Ok(img.to_rgb8())
}

/// Decodes an 8-bit colour image from encoded bytes (as [`load_rgb`]; `label` names the source in
/// errors).
pub fn decode_rgb(bytes: &[u8], label: impl AsRef<Path>) -> Result<RgbImage> {
    let img = decode_checked(label.as_ref(), bytes, "colour image", None)?;
    Ok(img.to_rgb8())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn size_caps() {
        assert!(check_image_size(640, 480, "x").is_ok());
        assert!(check_image_size(4096, 4096, "x").is_ok());
        assert!(check_image_size(0, 480, "x").is_err());
        assert!(check_image_size(16_385, 2, "x").is_err());
        let e = check_image_size(10_000, 10_000, "colour image").unwrap_err();
        assert!(e.contains("colour image is 10000x10000"), "{e}");
    }

    #[test]
    fn forged_png_header_is_refused_before_decoding() {
        // A valid 1x1 PNG whose IHDR is rewritten to claim 10000x10000 (CRC left wrong: the
        // header probe must refuse it on size or CRC, never allocate 100 M pixels).
        let mut png = Vec::new();
        RgbImage::new(1, 1)
            .write_to(&mut Cursor::new(&mut png), ImageFormat::Png)
            .unwrap();
        png[16..20].copy_from_slice(&10_000u32.to_be_bytes());
        png[20..24].copy_from_slice(&10_000u32.to_be_bytes());
        let e = decode_rgb(&png, "forged.png").unwrap_err().to_string();
        assert!(e.starts_with("forged.png:"), "{e}");
        // A 3000x3000 black PNG is a few kB: it is allowed (under the cap) and decodes.
        let mut big = Vec::new();
        RgbImage::new(3000, 3000)
            .write_to(&mut Cursor::new(&mut big), ImageFormat::Png)
            .unwrap();
        assert_eq!(decode_rgb(&big, "big.png").unwrap().width(), 3000);
        // 5000x5000 is over the pixel cap.
        let mut huge = Vec::new();
        image::GrayImage::new(5000, 5000)
            .write_to(&mut Cursor::new(&mut huge), ImageFormat::Png)
            .unwrap();
        let e = decode_rgb(&huge, "huge.png").unwrap_err().to_string();
        assert!(e.contains("5000x5000") && e.contains("at most"), "{e}");
    }

    #[test]
    fn expected_size_is_checked_before_decoding() {
        let mut png = Vec::new();
        RgbImage::new(8, 6)
            .write_to(&mut Cursor::new(&mut png), ImageFormat::Png)
            .unwrap();
        let e = decode_checked(Path::new("c.png"), &png, "colour image", Some((640, 480)))
            .unwrap_err()
            .to_string();
        assert!(e.contains("8x6 but the camera is 640x480"), "{e}");
    }

    #[test]
    fn capped_reads_refuse_endless_files() {
        let e = read_capped(Path::new("/dev/zero"), 1000, "camera.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("larger than the 1000 bytes"), "{e}");
        let e = read_capped(Path::new("/"), 1000, "x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("folder"), "{e}");
    }
}
