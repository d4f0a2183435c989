//! PNG plots of the experiments (plotters, bitmap backend).
//!
//! Text needs a TrueType font: the first of a few common system paths (DejaVu, Liberation) or
//! `$DISPICK_FONT` is registered once; without one the plots are drawn without text and a
//! warning is printed.

use crate::error::{EvalError, Result};
use crate::protocols::{
    Experiment, SWEEP_HCT_M, SWEEP_LCT_M, SWEEP_T_GLOBAL, SWEEP_T_LOCAL, Summary, vgn_rows,
};
use crate::stats::Metrics;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

fn font_available() -> bool {
    static OK: OnceLock<bool> = OnceLock::new();
    *OK.get_or_init(|| {
        let mut paths: Vec<String> = std::env::var("DISPICK_FONT").into_iter().collect();
        paths.extend(
            [
                "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
                "/usr/share/fonts/TTF/DejaVuSans.ttf",
                "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
                "/usr/share/fonts/dejavu/DejaVuSans.ttf",
                "/System/Library/Fonts/Supplemental/Arial.ttf",
            ]
            .map(String::from),
        );
        for p in paths {
            if let Ok(bytes) = std::fs::read(&p) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        eprintln!("warning: no TrueType font found (set DISPICK_FONT): plots have no text");
        false
    })
}

fn font(size: u32) -> TextStyle<'static> {
    ("sans-serif", size).into_font().into()
}

type DrawResult<T> = Result<T>;

/// A bar series: its name and one (value, low, high) per group.
pub type BarSeries<'a> = (&'a str, Vec<(f64, f64, f64)>);

fn err<E: std::fmt::Debug>(e: E) -> EvalError {
    EvalError::Plot(format!("plot: {e:?}"))
}

/// One bar group per label; each series is a metric with a (value, lo, hi) per label.
pub fn bars(
    path: &Path,
    title: &str,
    labels: &[String],
    series: &[BarSeries<'_>],
    y_label: &str,
) -> DrawResult<()> {
    bars_with_reference(path, title, labels, series, &[], y_label)
}

/// [`bars`] plus published reference values: `reference[series][label]`, drawn as a hollow
/// black box over the bar it belongs to (a legend entry "paper" explains it). The legend sits
/// above the bars (the y range leaves room for it).
pub fn bars_with_reference(
    path: &Path,
    title: &str,
    labels: &[String],
    series: &[BarSeries<'_>],
    reference: &[Vec<Option<f64>>],
    y_label: &str,
) -> DrawResult<()> {
    let text = font_available();
    let root = BitMapBackend::new(path, (960, 540)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let n = labels.len().max(1);
    let m = series.len().max(1);
    let ymax = series
        .iter()
        .flat_map(|(_, v)| v.iter().map(|x| x.2))
        .chain(reference.iter().flatten().flatten().copied())
        .fold(0.0f64, f64::max)
        .max(1e-9)
        * 1.35;
    let mut b = ChartBuilder::on(&root);
    b.margin(20).x_label_area_size(40).y_label_area_size(60);
    if text {
        b.caption(title, font(24));
    }
    let mut chart = b
        .build_cartesian_2d(-0.5f64..n as f64 - 0.5, 0f64..ymax)
        .map_err(err)?;
    if text {
        let labels = labels.to_vec();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n)
            .x_label_formatter(&move |x| cell_label(&labels, *x))
            .y_desc(y_label)
            .label_style(font(14))
            .draw()
            .map_err(err)?;
    }
    let width = 0.8 / m as f64;
    for (j, (name, vals)) in series.iter().enumerate() {
        let colour = Palette99::pick(j).to_rgba();
        let style = colour.filled();
        let r = chart
            .draw_series(vals.iter().enumerate().map(|(i, &(v, _, _))| {
                let x0 = i as f64 - 0.4 + j as f64 * width;
                Rectangle::new([(x0, 0.0), (x0 + width * 0.9, v)], style)
            }))
            .map_err(err)?;
        if text {
            r.label(*name).legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled())
            });
        }
        chart
            .draw_series(vals.iter().enumerate().map(|(i, &(_, lo, hi))| {
                let x = i as f64 - 0.4 + j as f64 * width + width * 0.45;
                PathElement::new(vec![(x, lo), (x, hi)], BLACK.stroke_width(2))
            }))
            .map_err(err)?;
        if let Some(refs) = reference.get(j) {
            let r = chart
                .draw_series(refs.iter().enumerate().filter_map(|(i, v)| {
                    let x0 = i as f64 - 0.4 + j as f64 * width;
                    v.map(|v| {
                        Rectangle::new([(x0, 0.0), (x0 + width * 0.9, v)], BLACK.stroke_width(2))
                    })
                }))
                .map_err(err)?;
            if text && j == 0 {
                r.label("paper (outline)").legend(|(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 10, y + 5)], BLACK.stroke_width(2))
                });
            }
        }
    }
    if text {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(font(14))
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)
}

/// Lines: each series is (name, points (x, y)).
pub fn lines(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> DrawResult<()> {
    let text = font_available();
    let root = BitMapBackend::new(path, (900, 540)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let pts = series.iter().flat_map(|(_, p)| p.iter());
    let (mut x0, mut x1, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    let mut b = ChartBuilder::on(&root);
    b.margin(20).x_label_area_size(40).y_label_area_size(60);
    if text {
        b.caption(title, font(24));
    }
    let mut chart = b
        .build_cartesian_2d(x0..x1, 0f64..(y1 * 1.1).max(1e-9))
        .map_err(err)?;
    if text {
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(font(14))
            .draw()
            .map_err(err)?;
    }
    for (j, (name, p)) in series.iter().enumerate() {
        let colour = Palette99::pick(j).to_rgba();
        chart
            .draw_series(p.iter().map(|&q| Circle::new(q, 4, colour.filled())))
            .map_err(err)?;
        let r = chart
            .draw_series(LineSeries::new(p.iter().copied(), colour.stroke_width(2)))
            .map_err(err)?;
        if text {
            r.label(name.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2))
            });
        }
    }
    if text {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(font(14))
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)
}

/// A heat map of `values[row][col]` (rows = y values, cols = x values), with the value printed
/// in each cell.
pub fn heatmap(
    path: &Path,
    title: &str,
    xs: &[f64],
    ys: &[f64],
    values: &[Vec<f64>],
    x_label: &str,
    y_label: &str,
) -> DrawResult<()> {
    let text = font_available();
    let whole = BitMapBackend::new(path, (1000, 700)).into_drawing_area();
    whole.fill(&WHITE).map_err(err)?;
    let (root, bar_area) = whole.split_horizontally(880);
    let (nx, ny) = (xs.len().max(1), ys.len().max(1));
    let mut b = ChartBuilder::on(&root);
    b.margin(20).x_label_area_size(50).y_label_area_size(70);
    if text {
        b.caption(title, font(24));
    }
    let mut chart = b
        .build_cartesian_2d(-0.5f64..nx as f64 - 0.5, -0.5f64..ny as f64 - 0.5)
        .map_err(err)?;
    if text {
        let xs2: Vec<String> = xs.iter().map(|v| format!("{v}")).collect();
        let ys2: Vec<String> = ys.iter().map(|v| format!("{v}")).collect();
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(nx)
            .y_labels(ny)
            .x_label_formatter(&move |x| cell_label(&xs2, *x))
            .y_label_formatter(&move |y| cell_label(&ys2, *y))
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(font(14))
            .draw()
            .map_err(err)?;
    }
    let (lo, hi) = values
        .iter()
        .flatten()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let span = if hi > lo { hi - lo } else { 1.0 };
    for (r, row) in values.iter().enumerate() {
        for (c, &v) in row.iter().enumerate() {
            let colour = if v.is_finite() {
                viridis((v - lo) / span)
            } else {
                RGBColor(220, 220, 220)
            };
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [
                        (c as f64 - 0.5, r as f64 - 0.5),
                        (c as f64 + 0.5, r as f64 + 0.5),
                    ],
                    colour.filled(),
                )))
                .map_err(err)?;
            if text && v.is_finite() {
                // Dark text on the light end of the map, light text on the dark end.
                let ink = if (v - lo) / span > 0.6 {
                    &BLACK
                } else {
                    &WHITE
                };
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("{:.0}", v * 100.0),
                        (c as f64 - 0.15, r as f64 + 0.1),
                        font(16).color(ink),
                    )))
                    .map_err(err)?;
            }
        }
    }
    // The colour bar: the value scale of the map, in percent.
    let mut cb = ChartBuilder::on(&bar_area);
    cb.margin_top(60)
        .margin_bottom(70)
        .margin_right(50)
        .y_label_area_size(45);
    let mut bar = cb
        .build_cartesian_2d(0f64..1.0, 100.0 * lo..100.0 * (lo + span))
        .map_err(err)?;
    let steps = 64;
    bar.draw_series((0..steps).map(|k| {
        let (a, b) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
        Rectangle::new(
            [
                (0.0, 100.0 * (lo + a * span)),
                (1.0, 100.0 * (lo + b * span)),
            ],
            viridis(0.5 * (a + b)).filled(),
        )
    }))
    .map_err(err)?;
    if text {
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(6)
            .y_label_formatter(&|y| format!("{y:.0} %"))
            .label_style(font(12))
            .draw()
            .map_err(err)?;
    }
    whole.present().map_err(err)
}

/// The viridis colour map (perceptually uniform, readable in grey and by colour-blind readers),
/// interpolated between five of its anchor colours; `t` in [0, 1].
pub fn viridis(t: f64) -> RGBColor {
    const ANCHORS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (ANCHORS.len() - 1) as f64;
    let i = (x.floor() as usize).min(ANCHORS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (ANCHORS[i], ANCHORS[i + 1]);
    let mix = |p: f64, q: f64| (p + f * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The label of the group or cell centred on integer `x` (empty between them): group i and cell
/// (c, r) are centred on integers so that the integer ticks carry their labels.
fn cell_label(vals: &[String], x: f64) -> String {
    let i = x.round();
    if i >= 0.0 && (x - i).abs() < 1e-6 {
        vals.get(i as usize).cloned().unwrap_or_default()
    } else {
        String::new()
    }
}

/// The plots of experiment `e` into `out` (a PNG per figure).
pub(crate) fn experiment_plots(e: Experiment, s: &Summary, out: &Path) -> Result<()> {
    let labels: Vec<String> = s.configs.iter().map(|c| c.config.clone()).collect();
    let tri = |f: fn(&Metrics) -> &crate::stats::Rate| -> Vec<(f64, f64, f64)> {
        s.configs
            .iter()
            .map(|c| {
                let r = f(&c.metrics);
                (100.0 * r.value, 100.0 * r.lo, 100.0 * r.hi)
            })
            .collect()
    };
    match e {
        Experiment::Table => {
            // The paper's simulation results (Table I): GS, MPC, GS_wm per variant.
            let paper = |label: &str| -> Option<[f64; 3]> {
                match label {
                    "baseline" => Some([75.2, 3.7, 71.5]),
                    "grasp-optim" => Some([77.5, 3.5, 74.0]),
                    "grasp-optim-adaptive" => Some([80.9, 1.9, 79.0]),
                    "disperse-grasp" => Some([84.2, 0.4, 83.8]),
                    _ => None,
                }
            };
            let reference: Vec<Vec<Option<f64>>> = (0..3)
                .map(|k| labels.iter().map(|l| paper(l).map(|p| p[k])).collect())
                .collect();
            bars_with_reference(
                &out.join("table1.png"),
                "Table I: GS, MPC and GS_wm (95 % CI); outlines: the paper's simulation",
                &labels,
                &[
                    ("GS %", tri(|m| &m.gs)),
                    ("MPC %", tri(|m| &m.mpc)),
                    ("GS_wm %", tri(|m| &m.gs_wm)),
                ],
                &reference,
                "percent",
            )
        }
        Experiment::Singles => bars(
            &out.join("singles.png"),
            "Isolated objects: first-grasp success (95 % CI)",
            &labels,
            &[("GS %", tri(|m| &m.gs)), ("GS_wm %", tri(|m| &m.gs_wm))],
            "percent",
        ),
        Experiment::KAblation => {
            let series = bin_series(s, |m| 100.0 * m.gs.value);
            lines(
                &out.join("fig6_k_ablation.png"),
                "Fig. 6: grasp success vs objects in scene (bin centres)",
                "objects in scene",
                "GS %",
                &series,
            )
        }
        Experiment::GdiSweep => {
            let values = grid(
                s,
                &SWEEP_LCT_M,
                &SWEEP_HCT_M,
                |x, y| format!("lct{x}-hct{y}"),
                |m| m.gs.value,
            );
            heatmap(
                &out.join("fig7_gdi_sweep.png"),
                "Fig. 7: GS % over LCT x HCT",
                &SWEEP_LCT_M,
                &SWEEP_HCT_M,
                &values,
                "LCT (m)",
                "HCT (m)",
            )
        }
        Experiment::ThresholdSweep => {
            let values = grid(
                s,
                &SWEEP_T_GLOBAL,
                &SWEEP_T_LOCAL,
                |x, y| format!("tg{x}-tl{y}"),
                |m| m.gs_wm.value,
            );
            heatmap(
                &out.join("threshold_sweep.png"),
                "Disperse+Grasp: GS_wm % over T_global x T_local",
                &SWEEP_T_GLOBAL,
                &SWEEP_T_LOCAL,
                &values,
                "T_global",
                "T_local",
            )
        }
        Experiment::ClutterEffect => {
            for (file, title, ylab, f) in [
                (
                    "fig8_local_clutter.png",
                    "Fig. 8a: mean local clutter of executed grasps",
                    "local clutter",
                    0,
                ),
                ("fig8_mpc.png", "Fig. 8b: multi-object picks", "MPC %", 1),
                ("fig8_gs.png", "Fig. 8c: grasp success", "GS %", 2),
            ] {
                let series = bin_series(s, |m| match f {
                    0 => m.mean_local_clutter.unwrap_or(0.0),
                    1 => 100.0 * m.mpc.value,
                    _ => 100.0 * m.gs.value,
                });
                lines(&out.join(file), title, "objects in scene", ylab, &series)?;
            }
            Ok(())
        }
        Experiment::Vgn => {
            let rows = vgn_rows(s);
            let labels: Vec<String> = rows.iter().map(|r| r.0.clone()).collect();
            let gsr = rows
                .iter()
                .map(|r| (r.1.0, r.1.0 - r.1.1, r.1.0 + r.1.1))
                .collect();
            let dr = rows
                .iter()
                .map(|r| (r.2.0, r.2.0 - r.2.1, r.2.0 + r.2.1))
                .collect();
            bars(
                &out.join("vgn.png"),
                "VGN protocol: GSR and DR (mean ± std over seeds)",
                &labels,
                &[("GSR %", gsr), ("DR %", dr)],
                "percent",
            )
        }
    }
}

/// `values[row][col]` of a heat map: the metric of the configuration labelled `label(xs[col],
/// ys[row])`, NaN when it did not run.
fn grid(
    s: &Summary,
    xs: &[f64],
    ys: &[f64],
    label: impl Fn(f64, f64) -> String,
    metric: impl Fn(&Metrics) -> f64,
) -> Vec<Vec<f64>> {
    ys.iter()
        .map(|&y| {
            xs.iter()
                .map(|&x| {
                    let l = label(x, y);
                    s.configs
                        .iter()
                        .find(|c| c.config == l)
                        .map_or(f64::NAN, |c| metric(&c.metrics))
                })
                .collect()
        })
        .collect()
}

/// One line per configuration: `y(metrics)` at the centre of each objects-in-scene bin that has
/// attempts.
fn bin_series(s: &Summary, y: impl Fn(&Metrics) -> f64) -> Vec<(String, Vec<(f64, f64)>)> {
    s.configs
        .iter()
        .map(|c| {
            let pts = c
                .by_objects
                .iter()
                .enumerate()
                .filter(|(_, (_, m))| m.attempts > 0)
                .map(|(b, (_, m))| (3.0 + 5.0 * b as f64, y(m)))
                .collect();
            (c.config.clone(), pts)
        })
        .collect()
}
