//! PNG figures in the style of the paper's Figs. 2-6.

use std::path::Path;

use plotters::prelude::*;

use super::series::PlotSeries;
use super::style::{self, canvas, colour, err, legend, legend_line, LINE_WIDTH, SIZE};

/// The padded range that shows `xs` (+-1 around a single value or none).
fn range(xs: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = style::extent(xs);
    if !lo.is_finite() || hi - lo < 1e-9 {
        (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0)
    } else {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    }
}

/// Spacing errors e_i(t) of every follower (Figs. 2, 3 and 6).
pub fn spacing_errors(series: &PlotSeries, path: &Path, title: &str) -> anyhow::Result<()> {
    let root = canvas(path, SIZE)?;
    let curves: Vec<Vec<(f64, f64)>> = series.spacing_error_m.iter().map(|d| d.points()).collect();
    let (lo, hi) = range(curves.iter().flatten().map(|p| p.1));
    let x = 0.0..series.end_time_s.max(1e-3);
    let mut chart = style::chart(&root, title, 70, x, lo..hi)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("spacing error e_i (m)")
        .draw()
        .map_err(err)?;
    for (i, pts) in curves.into_iter().enumerate() {
        let line = colour(i).stroke_width(LINE_WIDTH);
        chart
            .draw_series(LineSeries::new(pts, line))
            .map_err(err)?
            .label(format!("e_{}", i + 1))
            .legend(legend_line(line));
    }
    legend(&mut chart, SeriesLabelPosition::MiddleRight)?;
    root.present().map_err(err)
}

/// One panel of `actuation`: every follower's series of `of` against time.
fn panel(
    area: &style::Area,
    series: &PlotSeries,
    of: &[super::series::Decimated],
    title: &str,
    y_desc: &str,
) -> anyhow::Result<()> {
    let curves: Vec<Vec<(f64, f64)>> = of.iter().map(|d| d.points()).collect();
    let (lo, hi) = range(curves.iter().flatten().map(|p| p.1));
    let x = 0.0..series.end_time_s.max(1e-3);
    let mut chart = style::chart(area, title, 70, x, lo..hi)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_desc)
        .draw()
        .map_err(err)?;
    for (i, pts) in curves.into_iter().enumerate() {
        let line = colour(i).stroke_width(1);
        chart
            .draw_series(LineSeries::new(pts, line))
            .map_err(err)?
            .label(format!("{}", i + 1))
            .legend(legend_line(line));
    }
    legend(&mut chart, SeriesLabelPosition::MiddleRight)
}

/// What each follower asks of its car, beside its spacing error: e_i, the applied force and the
/// acceleration over time, one panel each (each bucket's extremes drawn, so chattering shows).
pub fn actuation(series: &PlotSeries, path: &Path) -> anyhow::Result<()> {
    let root = canvas(path, (SIZE.0, SIZE.1 * 2))?;
    let areas = root.split_evenly((3, 1));
    panel(
        &areas[0],
        series,
        &series.spacing_error_m,
        "spacing errors",
        "e_i (m)",
    )?;
    panel(
        &areas[1],
        series,
        &series.applied_force_n,
        "applied force",
        "force (N)",
    )?;
    panel(
        &areas[2],
        series,
        &series.accel_mps2,
        "acceleration",
        "a_i (m/s^2)",
    )?;
    root.present().map_err(err)
}

/// True and estimated unmodelled dynamics q, q_hat for the two featured followers (Fig. 4).
pub fn unmodelled(series: &PlotSeries, path: &Path) -> anyhow::Result<()> {
    let root = canvas(path, (SIZE.0, SIZE.1 * 3 / 2))?;
    let t_end = series.end_time_s.max(1e-3);
    for (k, area) in root.split_evenly((2, 1)).iter().enumerate() {
        let i = series.featured[k];
        // The first 50 ms hold the start-up peak; the paper's scale shows the rest.
        let after = |pts: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
            pts.into_iter().filter(|p| p.0 >= 0.05).collect()
        };
        let (q, q_hat) = (
            after(series.q_mps3[k].points()),
            after(series.q_hat_mps3[k].points()),
        );
        let (lo, hi) = range(q.iter().chain(&q_hat).map(|p| p.1));
        let mut chart = ChartBuilder::on(area)
            .caption(format!("follower {i}: q and q_hat"), (style::FONT, 22))
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_end, lo..hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("m/s^3")
            .draw()
            .map_err(err)?;
        for (label, pts, color) in [("q (true)", q, BLUE), ("q_hat (ESO)", q_hat, RED)] {
            let pts = pts.into_iter().map(|(t, v)| (t, v.clamp(lo, hi)));
            let line = color.stroke_width(LINE_WIDTH);
            chart
                .draw_series(LineSeries::new(pts, line))
                .map_err(err)?
                .label(label)
                .legend(legend_line(line));
        }
        legend(&mut chart, SeriesLabelPosition::MiddleRight)?;
    }
    root.present().map_err(err)
}

/// Triggering instants of each follower's ESO (Fig. 5), one tick per bucket that triggered.
pub fn triggers(series: &PlotSeries, path: &Path) -> anyhow::Result<()> {
    let root = canvas(path, SIZE)?;
    let n = series.triggered.len();
    let (x, y) = (0.0..series.end_time_s.max(1e-3), 0.5..n as f64 + 0.5);
    let mut chart = style::chart(&root, "ESO triggering instants", 60, x, y)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("follower")
        .y_labels(n.min(20))
        .draw()
        .map_err(err)?;
    for (i, d) in series.triggered.iter().enumerate() {
        let color = colour(i);
        let y = (i + 1) as f64;
        let ticks = d.points().into_iter().filter(|p| p.1 > 0.5).map(|p| p.0);
        chart
            .draw_series(ticks.map(|t| PathElement::new([(t, y - 0.3), (t, y + 0.3)], color)))
            .map_err(err)?;
    }
    root.present().map_err(err)
}

/// All figures of a run into `dir`.
pub fn write_all(series: &PlotSeries, dir: &Path, title: &str) -> anyhow::Result<()> {
    spacing_errors(series, &dir.join("spacing_errors.png"), title)?;
    actuation(series, &dir.join("actuation.png"))?;
    if series.has_eso {
        unmodelled(series, &dir.join("unmodelled_dynamics.png"))?;
        triggers(series, &dir.join("triggers.png"))?;
    }
    Ok(())
}

/// One labelled curve of a chart drawn by `curves`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// How `curves` draws its chart.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CurveChart<'a> {
    pub title: &'a str,
    pub x_desc: &'a str,
    pub y_desc: &'a str,
    /// Also mark every point (for curves over few points, such as follower indices).
    pub markers: bool,
    /// Integer tick labels on x (follower indices).
    pub integer_x: bool,
    /// Logarithmic y axis; points with y <= 0 are left out.
    pub log_y: bool,
    /// Fit the y range to the points with x >= this value and clip the others to it.
    pub fit_y_from_x: Option<f64>,
    /// Categorical x: point x = k is labelled with the k-th name (empty for a numeric x axis).
    pub x_categories: &'a [String],
}

/// Labelled curves on shared axes, one colour each, with a legend; non-finite points are not drawn.
pub fn curves(path: &Path, chart: &CurveChart, curves: &[Curve]) -> anyhow::Result<()> {
    let drawn: Vec<Vec<(f64, f64)>> = curves
        .iter()
        .map(|c| {
            c.points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite() && (!chart.log_y || *y > 0.0))
                .collect()
        })
        .collect();
    let all = || drawn.iter().flatten();
    let x = if chart.x_categories.is_empty() {
        let (lo, hi) = range(all().map(|p| p.0));
        lo..hi
    } else {
        style::categories(chart.x_categories.len())
    };
    let fitted = all().filter(|p| chart.fit_y_from_x.is_none_or(|x0| p.0 >= x0));
    let root = canvas(path, SIZE)?;
    if chart.log_y {
        let (lo, hi) = style::extent(fitted.map(|p| p.1));
        let (lo, hi) = if lo.is_finite() {
            (lo / 1.5, hi * 1.5)
        } else {
            (0.1, 10.0)
        };
        let y = (lo..hi).log_scale();
        draw_curves(&root, chart, curves, &drawn, x, y, (lo, hi))
    } else {
        let (lo, hi) = range(fitted.map(|p| p.1));
        draw_curves(&root, chart, curves, &drawn, x, lo..hi, (lo, hi))
    }
}

fn draw_curves<Y>(
    root: &style::Area,
    chart: &CurveChart,
    curves: &[Curve],
    drawn: &[Vec<(f64, f64)>],
    x: std::ops::Range<f64>,
    y: Y,
    clip: (f64, f64),
) -> anyhow::Result<()>
where
    Y: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    Y::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
{
    let mut c = style::chart(root, chart.title, 80, x, y)?;
    let integer = |v: &f64| format!("{v:.0}");
    let category = |v: &f64| style::category(chart.x_categories, *v);
    let mut mesh = c.configure_mesh();
    mesh.x_desc(chart.x_desc).y_desc(chart.y_desc);
    if !chart.x_categories.is_empty() {
        mesh.x_labels(chart.x_categories.len())
            .x_label_formatter(&category);
    } else if chart.integer_x {
        mesh.x_labels(drawn.iter().map(Vec::len).max().unwrap_or(1))
            .x_label_formatter(&integer);
    }
    mesh.draw().map_err(err)?;
    for (i, (curve, pts)) in curves.iter().zip(drawn).enumerate() {
        let color = colour(i);
        let line = color.stroke_width(LINE_WIDTH);
        let clipped: Vec<(f64, f64)> = pts
            .iter()
            .map(|&(x, y)| (x, y.clamp(clip.0, clip.1)))
            .collect();
        c.draw_series(LineSeries::new(clipped.clone(), line))
            .map_err(err)?
            .label(curve.label.as_str())
            .legend(legend_line(line));
        if chart.markers {
            c.draw_series(clipped.iter().map(|&p| Circle::new(p, 4, color.filled())))
                .map_err(err)?;
        }
    }
    legend(&mut c, SeriesLabelPosition::MiddleRight)?;
    root.present().map_err(err)
}
