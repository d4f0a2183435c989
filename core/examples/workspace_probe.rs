//! Detects the workspace of every frame folder given on the command line and prints what was
//! found (bin or table, walled share of the floor outline, interior size, and the share of
//! `mask.png`'s object pixels inside the interior). With `--png OUT_DIR` first, also writes a
//! picture per frame: support green, above it red, missing depth black, the interior's outline
//! white.
use dispick_core::{Mask, RgbdFrame, Workspace};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let out = if args.first().is_some_and(|a| a == "--png") && args.len() > 1 {
        let o = args[1].clone();
        args.drain(..2);
        Some(o)
    } else {
        None
    };
    for dir in args {
        let f = RgbdFrame::load_dir(&dir)?;
        let t = std::time::Instant::now();
        let d = Workspace::detect(&f)?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let objects = Mask::load_png(format!("{dir}/mask.png")).ok();
        let cover = objects.as_ref().map(|m| {
            let inside = (0..m.height())
                .flat_map(|v| (0..m.width()).map(move |u| (u, v)))
                .filter(|&(u, v)| m.get(u, v) && d.mask.get(u, v))
                .count();
            100.0 * inside as f64 / m.count().max(1) as f64
        });
        println!(
            "{dir}: {:?} walls {:.0}% of the outline, margin {:.1} px, interior {:.1}% of the \
             frame, floor {:.1}% of valid, objects inside {cover:.1?}%, {ms:.1} ms (with the plane fit)",
            d.kind,
            100.0 * d.wall_fraction,
            d.margin_px,
            100.0 * d.interior_pixels as f64 / (f.width() * f.height()) as f64,
            100.0 * d.floor_fraction
        );
        if let Some(o) = &out {
            let s = f.support()?;
            let mut img =
                image::RgbImage::from_fn(f.width(), f.height(), |u, v| match f.depth().get(u, v) {
                    None => image::Rgb([0, 0, 0]),
                    Some(z) => {
                        let hgt = s.height_above(u, v, z);
                        if hgt.abs() < 0.01 {
                            image::Rgb([0, 150, 0])
                        } else if hgt < 0.0 {
                            image::Rgb([0, 0, 200])
                        } else {
                            image::Rgb([(60.0 + 1900.0 * hgt.min(0.1)) as u8, 0, 0])
                        }
                    }
                });
            for (u, v) in d.outline() {
                img.put_pixel(u, v, image::Rgb([255, 255, 255]));
            }
            let name = std::path::Path::new(&dir)
                .file_name()
                .map_or("frame".into(), |n| n.to_string_lossy().to_string());
            img.save(format!("{o}/{name}.png"))?;
        }
    }
    Ok(())
}
