//! Shared frames of the push tests.

use dispick_core::{Background, CameraIntrinsics, DepthImage, RgbImage, RgbdFrame};

/// A top-down `w` x `h` view, focal length `f` pixels, of a table 0.6 m away with blocks
/// `(u0, v0, u1, v1, height m)` (clipped to the image).
pub fn table_with_blocks(
    w: u32,
    h: u32,
    f: f64,
    blocks: &[(u32, u32, u32, u32, f32)],
) -> RgbdFrame {
    let k = CameraIntrinsics::new(f, f, 0.5 * (w - 1) as f64, 0.5 * (h - 1) as f64, w, h).unwrap();
    let mut z = vec![0.6f32; (w * h) as usize];
    for &(u0, v0, u1, v1, ht) in blocks {
        for v in v0..v1.min(h) {
            for u in u0..u1.min(w) {
                z[(v * w + u) as usize] = 0.6 - ht;
            }
        }
    }
    RgbdFrame::new(
        RgbImage::new(w, h),
        DepthImage::from_metres(w, h, z).unwrap(),
        k,
    )
    .unwrap()
    .with_background(Background::Constant(0.6))
    .unwrap()
}
