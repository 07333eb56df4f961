//! The PNG plots, drawn with plotters into a memory buffer and encoded with `image`. Text
//! uses the DejaVu Sans Mono font committed beside this file (no system fonts).

use std::fmt::Display;
use std::io::Cursor;
use std::sync::OnceLock;

use image::{ImageFormat, RgbImage};
use plotters::prelude::*;
use plotters::style::register_font;

use super::analysis::{error_of, pareto_front};
use super::record::CellResult;
use super::BenchError;

const FONT: &[u8] = include_bytes!("font/DejaVuSansMono.ttf");
const FAMILY: &str = "sans-serif";
const SIZE: (u32, u32) = (1200, 900);

fn plot_error(e: impl Display) -> BenchError {
    BenchError::Plot(e.to_string())
}

fn ensure_font() -> Result<(), BenchError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    ok.then_some(())
        .ok_or_else(|| BenchError::Plot("the embedded font does not parse".into()))
}

fn lattice_colour(lattice: &str) -> RGBColor {
    match lattice {
        "cc" => RGBColor(200, 40, 40),
        "bcc" => RGBColor(30, 90, 200),
        _ => RGBColor(20, 150, 60),
    }
}

/// Axis bounds in log10 units around the positive values, a little wider than their
/// range. The axes are linear in log10 (labels show 10^v): plotters' own log axes crowd
/// their labels and show none on a range within one decade.
fn log10_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| *v > 0.0 && v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v.log10()), hi.max(v.log10()))
        });
    if lo > hi {
        (-1.0, 1.0)
    } else {
        let pad = ((hi - lo) * 0.08).max(0.05);
        (lo - pad, hi + pad)
    }
}

/// The label of a log10 axis position.
fn pow10_label(v: &f64) -> String {
    let x = 10f64.powf(*v);
    if x >= 100.0 {
        format!("{x:.0}")
    } else if x >= 1.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.3}")
    }
}

fn lg(x: f64) -> f64 {
    x.log10()
}

fn encode(buf: Vec<u8>) -> Result<Vec<u8>, BenchError> {
    let img = RgbImage::from_raw(SIZE.0, SIZE.1, buf)
        .ok_or_else(|| BenchError::Plot("plot buffer of the wrong size".into()))?;
    let mut out = Cursor::new(Vec::new());
    img.write_to(&mut out, ImageFormat::Png)
        .map_err(plot_error)?;
    Ok(out.into_inner())
}

type Panel<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// One panel per signal, drawn by `draw`, as PNG bytes.
fn panels(
    signals: &[&str],
    draw: impl Fn(&Panel<'_>, &str) -> Result<(), BenchError>,
) -> Result<Vec<u8>, BenchError> {
    ensure_font()?;
    let mut buf = vec![255u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        let cols = 2;
        let rows = signals.len().div_ceil(cols).max(1);
        for (area, signal) in root.split_evenly((rows, cols)).iter().zip(signals) {
            draw(area, signal)?;
        }
        root.present().map_err(plot_error)?;
    }
    encode(buf)
}

const LATTICES: [&str; 3] = ["cc", "bcc", "fcc"];

/// Mean normal error against total run time, every cell; the Pareto front in black.
/// Filled circles: moments; triangles: gradient.
pub fn error_vs_time(rows: &[CellResult], signals: &[&str]) -> Result<Vec<u8>, BenchError> {
    // The front runs from the top left to the bottom right: below it is empty.
    let legend_at = || SeriesLabelPosition::LowerLeft;
    panels(signals, |area, signal| {
        let mine: Vec<&CellResult> = rows.iter().filter(|r| r.signal == signal).collect();
        let (x0, x1) = log10_range(mine.iter().map(|r| r.total_ms));
        let (y0, y1) = log10_range(mine.iter().filter_map(|r| error_of(r)));
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{signal}: error vs run time"), (FAMILY, 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc("total time per frame (ms): resample + surface + render")
            .y_desc("mean normal error (deg)")
            .x_label_formatter(&pow10_label)
            .y_label_formatter(&pow10_label)
            .x_labels(8)
            .y_labels(8)
            .label_style((FAMILY, 12))
            .axis_desc_style((FAMILY, 13))
            .draw()
            .map_err(plot_error)?;
        for lattice in LATTICES {
            let c = lattice_colour(lattice);
            let pts: Vec<(f64, f64, bool)> = mine
                .iter()
                .filter(|r| r.lattice == lattice)
                .filter_map(|r| Some((lg(r.total_ms), lg(error_of(r)?), r.estimator == "moments")))
                .collect();
            chart
                .draw_series(pts.iter().map(|&(x, y, moments)| {
                    if moments {
                        EmptyElement::at((x, y)) + Circle::new((0, 0), 4, c.filled())
                    } else {
                        EmptyElement::at((x, y)) + Circle::new((0, 0), 4, c.stroke_width(2))
                    }
                }))
                .map_err(plot_error)?
                .label(lattice)
                .legend(move |(x, y)| Circle::new((x, y), 4, c.filled()));
        }
        let front: Vec<(f64, f64)> = pareto_front(&mine)
            .iter()
            .filter_map(|r| Some((lg(r.total_ms), lg(error_of(r)?))))
            .collect();
        chart
            .draw_series(LineSeries::new(front, BLACK.stroke_width(2)))
            .map_err(plot_error)?
            .label("Pareto front")
            .legend(|(x, y)| PathElement::new(vec![(x - 8, y), (x + 8, y)], BLACK));
        chart
            .configure_series_labels()
            .position(legend_at())
            .label_font((FAMILY, 13))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(plot_error)
    })
}

/// Mean normal error against sample count per lattice and estimator (line tracer,
/// antialias 1): solid moments, thin gradient.
pub fn error_vs_samples(rows: &[CellResult], signals: &[&str]) -> Result<Vec<u8>, BenchError> {
    // Errors fall with the sample count: the top right is mostly empty.
    let legend_at = || SeriesLabelPosition::UpperRight;
    panels(signals, |area, signal| {
        let mine: Vec<&CellResult> = rows
            .iter()
            .filter(|r| r.signal == signal && r.tracer == "line" && r.antialias == "1")
            .collect();
        let (x0, x1) = log10_range(mine.iter().map(|r| r.samples as f64));
        let (y0, y1) = log10_range(mine.iter().filter_map(|r| error_of(r)));
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{signal}: error vs samples"), (FAMILY, 20))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc("samples on the lattice")
            .y_desc("mean normal error (deg)")
            .x_label_formatter(&pow10_label)
            .y_label_formatter(&pow10_label)
            .x_labels(8)
            .y_labels(8)
            .label_style((FAMILY, 12))
            .axis_desc_style((FAMILY, 13))
            .draw()
            .map_err(plot_error)?;
        for lattice in LATTICES {
            for (estimator, width) in [("moments", 3), ("gradient", 1)] {
                let c = lattice_colour(lattice);
                let mut pts: Vec<(f64, f64)> = mine
                    .iter()
                    .filter(|r| r.lattice == lattice && r.estimator == estimator)
                    .filter_map(|r| Some((lg(r.samples as f64), lg(error_of(r)?))))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                chart
                    .draw_series(LineSeries::new(pts.clone(), c.stroke_width(width)))
                    .map_err(plot_error)?
                    .label(format!("{lattice} {estimator}"))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x - 8, y), (x + 8, y)], c.stroke_width(width))
                    });
                chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
                    .map_err(plot_error)?;
            }
        }
        chart
            .configure_series_labels()
            .position(legend_at())
            .label_font((FAMILY, 13))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(plot_error)
    })
}
