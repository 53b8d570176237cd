//! The look every PNG figure shares (a run's, a comparison's, a sweep's): pixel size, fonts,
//! margins, line widths, colours, the legend, and the chart frame. No figure of its own.

use std::ops::Range;
use std::path::Path;

use anyhow::anyhow;
use plotters::coord::ranged1d::AsRangedCoord;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Pixel size of a figure.
pub const SIZE: (u32, u32) = (1000, 600);
/// The font family of every text.
pub const FONT: &str = "sans-serif";
/// A figure's caption.
pub const CAPTION: (&str, u32) = (FONT, 24);
/// Space around a chart, in pixels.
pub const MARGIN: u32 = 15;
/// Height of the x axis' labels, in pixels.
pub const X_LABEL_AREA: u32 = 40;
/// Stroke width of a curve, in pixels.
pub const LINE_WIDTH: u32 = 2;

/// A drawing area of a PNG figure.
pub type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// A chart on `x` and `y`, framed in the figures' style.
pub type Chart<'a, 'b, X, Y> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<<X as AsRangedCoord>::CoordDescType, <Y as AsRangedCoord>::CoordDescType>,
>;

/// A plotting error as this program reports it.
pub fn err(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow!("plotting: {e}")
}

/// A white figure of `size` pixels at `path`.
pub fn canvas(path: &Path, size: (u32, u32)) -> anyhow::Result<Area<'_>> {
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    Ok(root)
}

/// A chart on `area` under `caption`, with `y_label_area` pixels for the y axis' labels.
pub fn chart<'a, 'b, X: AsRangedCoord, Y: AsRangedCoord>(
    area: &'a Area<'b>,
    caption: &str,
    y_label_area: u32,
    x: X,
    y: Y,
) -> anyhow::Result<Chart<'a, 'b, X, Y>> {
    ChartBuilder::on(area)
        .caption(caption, CAPTION)
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(y_label_area)
        .build_cartesian_2d(x, y)
        .map_err(err)
}

/// The colour of the `k`-th curve.
pub fn colour(k: usize) -> RGBAColor {
    Palette99::pick(k).to_rgba()
}

/// A curve's legend entry: a short line in its style.
pub fn legend_line(style: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style)
}

/// Draws the legend of `chart`'s labelled series at `position`, on a pale box.
pub fn legend<'a, 'b: 'a, C: CoordTranslate>(
    chart: &mut ChartContext<'a, BitMapBackend<'b>, C>,
    position: SeriesLabelPosition,
) -> anyhow::Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(err)
}

/// The label of tick `v` on an axis of categories `names`: the `v`-th name; a tick between
/// two categories stays unlabelled.
pub fn category(names: &[String], v: f64) -> String {
    let k = v.round();
    match names.get(k as usize) {
        Some(name) if (v - k).abs() < 1e-6 && k >= 0.0 => name.clone(),
        _ => String::new(),
    }
}

/// The smallest and largest of `values` (infinite, lowest above highest, when there are none).
pub fn extent(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

/// The x range of categories `0..n`, half a category beyond each end.
pub fn categories(n: usize) -> Range<f64> {
    -0.5..n as f64 - 0.5
}
