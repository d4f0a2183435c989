//! # dispick-cli
//!
//! The `dispick` command-line tool, and the functions behind it so that tests and other programs
//! can call them:
//!
//! - [`cli`]: the argument parser and dispatch of the binary;
//! - [`plan`]: `dispick plan` — one grasp / push / done decision on an RGB-D frame (a folder like
//!   `../shared/data/rgbd/<scene>/`, or `--color --depth --camera`), printed as a JSON document,
//!   with an optional overlay picture ([`overlay`]);
//! - [`clutter_cmd`]: `dispick clutter` — the Feature Congestion map of a colour image;
//! - [`demo`]: `dispick demo` — one simulated heap, a picture per step;
//! - [`experiment`]: `dispick experiment`, `dispick merge`, `dispick fit-k` — the options and
//!   files of the paper's experiments and the VGN protocol, which `dispick-eval` runs;
//! - [`font`]: a 5x7 bitmap font for the overlay captions;
//! - [`output`]: all-or-nothing file output (temporary file + rename, symbolic links followed,
//!   devices and FIFOs written into, outputs that are inputs refused);
//! - [`limits`]: the documented bounds of option and parameter-file values;
//! - [`errors`]: one-line errors naming the file, exit code 2 on bad input.
//!
//! ```
//! use dispick::{Picker, Variant, core::*};
//! use dispick_cli::plan::plan_document;
//!
//! let (w, h) = (160u32, 120u32);
//! let k = CameraIntrinsics::new(150.0, 150.0, 79.5, 59.5, w, h)?;
//! let mut z = vec![0.6f32; (w * h) as usize];
//! for v in 40..80 { for u in 70..90 { z[(v * w + u) as usize] = 0.55; } }
//! let rgb = RgbImage::from_fn(w, h, |u, v| image::Rgb([(u * 3) as u8, (v * 2) as u8, 90]));
//! let frame = RgbdFrame::new(rgb, DepthImage::from_metres(w, h, z)?, k)?
//!     .with_background(Background::Constant(0.6))?;
//! let mut picker = Picker::variant(Variant::DisperseGrasp, 7)?;
//! let (decision, trace) = picker.decide_traced(&frame)?;
//! let doc = plan_document(&decision, &trace, Variant::DisperseGrasp, &frame, 0.0);
//! assert_eq!(doc["decision"], decision.kind());
//! assert!(doc["timing_ms"]["total"].as_f64().unwrap() > 0.0);
//! let picture = dispick_cli::overlay::render(&frame, &decision, &trace, 10);
//! assert_eq!(picture.dimensions(), (w, h));
//! # Ok::<(), dispick::core::Error>(())
//! ```
//!
//! Not for: driving a robot or a camera; the library API of the algorithms is the `dispick`
//! facade crate.

pub mod cli;
pub mod clutter_cmd;
pub mod demo;
pub mod errors;
pub mod experiment;
pub mod font;
pub mod limits;
pub mod output;
pub mod overlay;
pub mod plan;
