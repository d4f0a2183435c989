//! PNG plots of the experiments (plotters, bitmap backend).
//!
//! Text needs a TrueType font: the first of a few common system paths (DejaVu, Liberation) or
//! `$DISPICK_FONT` is registered once; without one the plots are drawn without text and a
//! warning is printed.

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

type DrawResult<T> = Result<T, String>;

/// A bar series: its name and one (value, low, high) per group.
pub type BarSeries<'a> = (&'a str, Vec<(f64, f64, f64)>);

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("plot: {e:?}")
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
