//! The reference's scaled "CIELab" (spec §2), reproduced with its float32 steps.

/// sRGB → XYZ matrix of the port (6 digits).
const M: [[f64; 3]; 3] = [
    [0.412453, 0.357580, 0.180423],
    [0.212671, 0.715160, 0.072169],
    [0.019334, 0.119193, 0.950227],
];
/// White point of the port, applied to XYZ in [0, 1] (scale slip and Zn typo included).
const WHITE: [f64; 3] = [95.047, 100.000, 108.833];

/// Linearised channel value for every 8-bit code, computed in `f32` as numpy does.
pub(crate) fn linear_lut() -> [f32; 256] {
    let mut lut = [0f32; 256];
    for (c, v) in lut.iter_mut().enumerate() {
        let x = c as f32 / 255f32;
        *v = if x >= 0.04045f32 {
            ((x + 0.055f32) / 1.055f32).powf(2.4f32)
        } else {
            x / 12.92f32
        };
    }
    lut
}

#[inline]
fn f(t: f64) -> f64 {
    if t >= F_THRESHOLD {
        t.powf(1.0 / 3.0)
    } else {
        7.787 * t + 16.0 / 116.0
    }
}

/// Scaled-Lab of one pixel from its three linearised channels, each rounded to `f32`.
#[inline]
pub(crate) fn lab(lut: &[f32; 256], r: u8, g: u8, b: u8) -> [f32; 3] {
    let c = [
        f64::from(lut[r as usize]),
        f64::from(lut[g as usize]),
        f64::from(lut[b as usize]),
    ];
    let xyz: [f64; 3] =
        std::array::from_fn(|i| (M[i][0] * c[0] + M[i][1] * c[1] + M[i][2] * c[2]) / WHITE[i]);
    let (fx, fy, fz) = (f(xyz[0]), f(xyz[1]), f(xyz[2]));
    [
        (116.0 * fy - 16.0) as f32,
        (500.0 * (fx - fy)) as f32,
        (200.0 * (fy - fz)) as f32,
    ]
}

/// Threshold of the cube-root branch of `f` (spec §2 step 5).
const F_THRESHOLD: f64 = 0.008856;

/// Per-code products `M[i][j] · lin(code)` for channel `j` (the same f64 products [`lab`]
/// forms), so a pixel's XYZ is three table reads and two additions per component.
pub(crate) struct LabTables {
    lut: [f32; 256],
    prod: [[[f64; 3]; 256]; 3],
}

impl LabTables {
    /// Tables of the port's conversion.
    pub(crate) fn new() -> Self {
        let lut = linear_lut();
        let mut prod = [[[0f64; 3]; 256]; 3];
        for (j, pj) in prod.iter_mut().enumerate() {
            for (code, e) in pj.iter_mut().enumerate() {
                let c = f64::from(lut[code]);
                *e = [M[0][j] * c, M[1][j] * c, M[2][j] * c];
            }
        }
        LabTables { lut, prod }
    }

    /// [`lab`] of one pixel, bit for bit: the linear branch of `f` inline, the rare cube-root
    /// branch (near-white components) through [`lab`] itself.
    #[cfg(test)]
    pub(crate) fn lab(&self, r: u8, g: u8, b: u8) -> [f32; 3] {
        let (pr, pg, pb) = (
            &self.prod[0][r as usize],
            &self.prod[1][g as usize],
            &self.prod[2][b as usize],
        );
        let xyz: [f64; 3] = std::array::from_fn(|i| (pr[i] + pg[i] + pb[i]) / WHITE[i]);
        if xyz[0] >= F_THRESHOLD || xyz[1] >= F_THRESHOLD || xyz[2] >= F_THRESHOLD {
            return lab(&self.lut, r, g, b);
        }
        let f = |t: f64| 7.787 * t + 16.0 / 116.0;
        let (fx, fy, fz) = (f(xyz[0]), f(xyz[1]), f(xyz[2]));
        [
            (116.0 * fy - 16.0) as f32,
            (500.0 * (fx - fy)) as f32,
            (200.0 * (fy - fz)) as f32,
        ]
    }
}

/// [`LabTables::lab`] of every pixel of interleaved RGB `rgb`, widened to f64, into `l`, `a`,
/// `b`: in blocks of 64 pixels, the table sums first (scalar), then the divisions and the
/// linear branch as straight-line loops the compiler vectorises, then the rare cube-root
/// pixels again through [`lab`].  Bit-identical to the per-pixel form.
#[inline(always)]
pub(crate) fn lab_rows(t: &LabTables, rgb: &[u8], l: &mut [f64], a: &mut [f64], b: &mut [f64]) {
    const N: usize = 64;
    let n = rgb.len() / 3;
    let mut xyz = [[0f64; N]; 3];
    let mut i0 = 0;
    while i0 < n {
        let m = N.min(n - i0);
        let px = &rgb[3 * i0..3 * (i0 + m)];
        for (k, p) in px.chunks_exact(3).enumerate() {
            let (pr, pg, pb) = (
                &t.prod[0][p[0] as usize],
                &t.prod[1][p[1] as usize],
                &t.prod[2][p[2] as usize],
            );
            for c in 0..3 {
                xyz[c][k] = pr[c] + pg[c] + pb[c];
            }
        }
        let mut any = false;
        for c in 0..3 {
            for v in xyz[c][..m].iter_mut() {
                *v /= WHITE[c];
                any |= *v >= F_THRESHOLD;
            }
        }
        let f = |t: f64| 7.787 * t + 16.0 / 116.0;
        let (ld, ad, bd) = (&mut l[i0..i0 + m], &mut a[i0..i0 + m], &mut b[i0..i0 + m]);
        for k in 0..m {
            let (fx, fy, fz) = (f(xyz[0][k]), f(xyz[1][k]), f(xyz[2][k]));
            ld[k] = f64::from((116.0 * fy - 16.0) as f32);
            ad[k] = f64::from((500.0 * (fx - fy)) as f32);
            bd[k] = f64::from((200.0 * (fy - fz)) as f32);
        }
        if any {
            for k in 0..m {
                if xyz[0][k] >= F_THRESHOLD || xyz[1][k] >= F_THRESHOLD || xyz[2][k] >= F_THRESHOLD
                {
                    let p = &px[3 * k..3 * k + 3];
                    let v = lab(&t.lut, p[0], p[1], p[2]);
                    (ld[k], ad[k], bd[k]) = (f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
                }
            }
        }
        i0 += m;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grey_and_white_match_the_spec() {
        let lut = linear_lut();
        let g = lab(&lut, 128, 128, 128);
        assert!((f64::from(g[0]) - 1.94985).abs() < 1e-5, "{g:?}");
        let w = lab(&lut, 255, 255, 255);
        assert!((f64::from(w[0]) - 8.99144).abs() < 1e-5);
        assert!((f64::from(w[1]) + 5.3e-4).abs() < 1e-5);
        assert!((f64::from(w[2]) + 5.6e-3).abs() < 1e-4);
    }

    #[test]
    fn tables_match_the_direct_conversion_on_every_colour() {
        let lut = linear_lut();
        let t = LabTables::new();
        for r in (0..=255u8).step_by(3).chain([254, 255]) {
            for g in 0..=255u8 {
                for b in (0..=255u8).step_by(5).chain([254, 255]) {
                    let (x, y) = (t.lab(r, g, b), lab(&lut, r, g, b));
                    assert_eq!(x.map(f32::to_bits), y.map(f32::to_bits), "{r} {g} {b}");
                }
                // The block form on the row of every g (256 pixels: 4 blocks).
                let rgb: Vec<u8> = (0..=255u8).flat_map(|g| [r, g, 255 - g]).collect();
                let (mut l, mut a, mut bb) = (vec![0.0; 256], vec![0.0; 256], vec![0.0; 256]);
                lab_rows(&t, &rgb, &mut l, &mut a, &mut bb);
                for g in 0..=255u8 {
                    let y = lab(&lut, r, g, 255 - g).map(f64::from);
                    let i = g as usize;
                    assert_eq!([l[i], a[i], bb[i]].map(f64::to_bits), y.map(f64::to_bits));
                }
            }
        }
    }
}
