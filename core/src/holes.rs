//! Depth holes on the colour side: the colour of pixels without depth replaced by that of the
//! nearest pixel with depth, for the clutter map.
//!
//! Sensors that register colour to depth (structured light such as the PhoXi, or colour aligned
//! to a depth camera) leave the colour black or stale where the depth is missing; the edges of
//! those patches are strong contrast and orientation features and would read as clutter. The
//! grasp and push side never fill holes: there missing depth stays unknown (never free space,
//! never a grasp centre).

use crate::depth::DepthImage;
use crate::error::{Error, Result};
use crate::geometry::neighbours4;
use image::RgbImage;
use std::collections::VecDeque;

/// A copy of `rgb` where every pixel without depth takes the colour of the nearest pixel with
/// depth (4-connected breadth-first order, so city-block nearest; ties go to the first source
/// reached in row-major order, which makes the result deterministic). Returns the copy and the
/// number of filled pixels; a frame without any valid depth is returned unchanged.
pub fn fill_colour_holes(rgb: &RgbImage, depth: &DepthImage) -> Result<(RgbImage, usize)> {
    let (w, h) = rgb.dimensions();
    if (w, h) != (depth.width(), depth.height()) {
        return Err(Error::SizeMismatch(format!(
            "colour is {w}x{h} but depth is {}x{}",
            depth.width(),
            depth.height()
        )));
    }
    let d = depth.data();
    let mut out = rgb.clone();
    let mut done: Vec<bool> = d.iter().map(|z| !z.is_nan()).collect();
    let mut queue: VecDeque<u32> = (0..w * h).filter(|&i| done[i as usize]).collect();
    if queue.is_empty() {
        return Ok((out, 0));
    }
    let mut filled = 0usize;
    while let Some(i) = queue.pop_front() {
        let c = *out.get_pixel(i % w, i / w);
        for j in neighbours4(i as usize, w as usize, h as usize) {
            if !done[j] {
                done[j] = true;
                let j = j as u32;
                out.put_pixel(j % w, j / w, c);
                filled += 1;
                queue.push_back(j);
            }
        }
    }
    Ok((out, filled))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holes_take_the_nearest_valid_colour() {
        let (w, h) = (8u32, 4u32);
        let mut z = vec![0.6f32; (w * h) as usize];
        for v in 0..h {
            for u in 3..6 {
                z[(v * w + u) as usize] = f32::NAN;
            }
        }
        let rgb = RgbImage::from_fn(w, h, |u, _| {
            if u < 3 {
                image::Rgb([200, 0, 0])
            } else if u < 6 {
                image::Rgb([0, 0, 0])
            } else {
                image::Rgb([0, 0, 200])
            }
        });
        let depth = DepthImage::from_metres(w, h, z).unwrap();
        let (f, n) = fill_colour_holes(&rgb, &depth).unwrap();
        assert_eq!(n, 12);
        for v in 0..h {
            assert_eq!(f.get_pixel(3, v).0, [200, 0, 0]);
            assert_eq!(f.get_pixel(5, v).0, [0, 0, 200]);
            assert_eq!(f.get_pixel(0, v).0, [200, 0, 0]);
        }
        let none = DepthImage::from_metres(w, h, vec![f32::NAN; (w * h) as usize]).unwrap();
        assert_eq!(fill_colour_holes(&rgb, &none).unwrap().1, 0);
    }
}
