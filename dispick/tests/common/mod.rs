//! Synthetic frames shared by the facade's integration tests.

use dispick::core::*;

/// A 160x120 top-down view of a table 0.6 m below the camera (f = 150 px) with boxes
/// `(u0, v0, u1, v1, height_m)`, coloured by `colour(u, v)`.
pub fn boxes_frame(
    boxes: &[(u32, u32, u32, u32, f32)],
    colour: impl Fn(u32, u32) -> [u8; 3],
) -> RgbdFrame {
    const W: u32 = 160;
    const H: u32 = 120;
    let k = CameraIntrinsics::new(150.0, 150.0, 79.5, 59.5, W, H).unwrap();
    let mut z = vec![0.6f32; (W * H) as usize];
    for &(u0, v0, u1, v1, t) in boxes {
        for v in v0..v1 {
            for u in u0..u1 {
                z[(v * W + u) as usize] = 0.6 - t;
            }
        }
    }
    let rgb = RgbImage::from_fn(W, H, |u, v| image::Rgb(colour(u, v)));
    RgbdFrame::new(rgb, DepthImage::from_metres(W, H, z).unwrap(), k).unwrap()
}
