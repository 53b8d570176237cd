//! PNG figures of a sweep: per setting, the spread over seeds of the worst follower's
//! settle-window max|e| (box plot), its median over the grid of two varied axes (heat map), and
//! the empirical CDF of the worst follower's whole-run max|e|. A non-finite value (a failed or
//! NaN run) cannot be drawn: each figure counts those in its caption.

use std::ops::Range;
use std::path::{Path, PathBuf};

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::aggregate::{self, percentile, short, Aggregate, Group};
use super::{Grid, RunRow};
use crate::record::style::{
    self, canvas, category, colour, err, legend, legend_line, Area, LINE_WIDTH, SIZE,
};

/// All figures of the sweep into `dir`, with the objectives `eps_m` (settle window) and
/// `delta_m` (whole run) as lines; returns the paths written. Without rows, writes nothing.
pub fn write_all(
    dir: &Path,
    grid: &Grid,
    rows: &[RunRow],
    eps_m: f64,
    delta_m: f64,
) -> anyhow::Result<Vec<PathBuf>> {
    if rows.is_empty() {
        return Ok(vec![]);
    }
    let groups = aggregate::groups(grid, rows);
    let labels = labels(grid, &groups);
    let mut written = vec![];
    let path = dir.join("settle_error_box.png");
    settle_error_box(&path, &groups, &labels, eps_m)?;
    written.push(path);
    if let [a, b] = varied_axes(grid)[..] {
        let path = dir.join("settle_error_heatmap.png");
        settle_error_heatmap(&path, grid, (a, b), &groups)?;
        written.push(path);
    }
    let path = dir.join("worst_error_cdf.png");
    worst_error_cdf(&path, &groups, &labels, delta_m)?;
    written.push(path);
    if rows
        .iter()
        .flat_map(|r| &r.followers)
        .any(|f| f.comfort.rms_jerk_mps3.is_some())
    {
        let path = dir.join("rms_jerk_cdf.png");
        rms_jerk_cdf(&path, &groups, &labels)?;
        written.push(path);
    }
    Ok(written)
}

/// The indices of the axes with more than one value.
fn varied_axes(grid: &Grid) -> Vec<usize> {
    (0..grid.axes.len())
        .filter(|&k| grid.axes[k].values.len() > 1)
        .collect()
}

/// Each group's label: its values on the varied axes (`k3=100, h1=2`), or "all runs".
fn labels(grid: &Grid, groups: &[Group]) -> Vec<String> {
    let keys: Vec<String> = grid.axes.iter().map(|a| a.key.clone()).collect();
    let names = aggregate::short_keys(&keys);
    let varied = varied_axes(grid);
    groups
        .iter()
        .map(|g| {
            if varied.is_empty() {
                return "all runs".to_string();
            }
            varied
                .iter()
                .map(|&k| format!("{}={}", names[k], g.settings.get(k).map_or("?", |v| v)))
                .collect::<Vec<_>>()
                .join(", ")
        })
        .collect()
}

/// The caption's note on values that could not be drawn.
fn not_drawn_note(n: usize) -> String {
    match n {
        0 => String::new(),
        1 => "; 1 run failed/NaN, not drawn".to_string(),
        n => format!("; {n} runs failed/NaN, not drawn"),
    }
}

/// A value axis: logarithmic when the values are positive and span more than a decade.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Scale {
    Linear(f64, f64),
    Log(f64, f64),
}

impl Scale {
    /// The padded scale that shows the finite `values`.
    fn fit(values: impl Iterator<Item = f64>) -> Self {
        let (lo, hi) = style::extent(values.filter(|v| v.is_finite()));
        if !lo.is_finite() {
            Scale::Linear(0.0, 1.0)
        } else if lo > 0.0 && hi / lo > 10.0 {
            Scale::Log(lo / 1.5, hi * 1.5)
        } else if hi - lo < 1e-12 {
            let pad = if hi == 0.0 { 1.0 } else { 0.1 * hi.abs() };
            Scale::Linear(lo - pad, hi + pad)
        } else {
            let pad = 0.05 * (hi - lo);
            Scale::Linear(lo - pad, hi + pad)
        }
    }

    fn high(self) -> f64 {
        match self {
            Scale::Linear(_, hi) | Scale::Log(_, hi) => hi,
        }
    }
}

/// A box of a box plot: nearest-rank quartiles, whiskers to the most extreme values within
/// 1.5 interquartile ranges of the box (Tukey), and the values beyond them.
#[derive(Clone, Debug, PartialEq)]
struct BoxStats {
    q1_m: f64,
    median: f64,
    q3_m: f64,
    low_m: f64,
    high_m: f64,
    outliers_m: Vec<f64>,
}

/// The box of the finite `values`; None when none is finite.
fn box_stats(values: &[f64]) -> Option<BoxStats> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let (q1_m, q3_m) = (percentile(&v, 25), percentile(&v, 75));
    let reach_m = 1.5 * (q3_m - q1_m);
    let inside = |x: f64| x >= q1_m - reach_m && x <= q3_m + reach_m;
    // q1 and q3 are values inside, so both searches find one.
    let low_m = v.iter().copied().find(|&x| inside(x)).unwrap_or(q1_m);
    let high_m = v.iter().copied().rev().find(|&x| inside(x)).unwrap_or(q3_m);
    Some(BoxStats {
        q1_m,
        median: percentile(&v, 50),
        q3_m,
        low_m,
        high_m,
        outliers_m: v.into_iter().filter(|&x| !inside(x)).collect(),
    })
}

/// settle_error_box.png: one box per setting over its runs, and the eps line.
fn settle_error_box(
    path: &Path,
    groups: &[Group],
    labels: &[String],
    eps_m: f64,
) -> anyhow::Result<()> {
    let values: Vec<Vec<f64>> = groups
        .iter()
        .map(|g| g.runs.iter().map(aggregate::settle_error_m).collect())
        .collect();
    let boxes: Vec<Option<BoxStats>> = values.iter().map(|v| box_stats(v)).collect();
    let not_drawn = values.iter().flatten().filter(|x| !x.is_finite()).count();
    let caption = format!(
        "worst follower's settle-window max|e| over seeds{}",
        not_drawn_note(not_drawn)
    );
    let width = SIZE.0.max(130 * groups.len() as u32 + 200);
    let root = canvas(path, (width, SIZE.1))?;
    let x = style::categories(groups.len());
    let figure = BoxFigure {
        caption: &caption,
        labels,
        boxes: &boxes,
        eps_m,
    };
    match Scale::fit(values.iter().flatten().copied().chain([eps_m])) {
        Scale::Linear(lo, hi) => figure.draw(&root, x, lo..hi),
        Scale::Log(lo, hi) => figure.draw(&root, x, (lo..hi).log_scale()),
    }
}

/// What the box plot draws, on either y scale.
struct BoxFigure<'a> {
    caption: &'a str,
    labels: &'a [String],
    boxes: &'a [Option<BoxStats>],
    eps_m: f64,
}

impl BoxFigure<'_> {
    fn draw<Y>(&self, root: &Area, x: Range<f64>, y: Y) -> anyhow::Result<()>
    where
        Y: AsRangedCoord<Value = f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let (x_lo, x_hi) = (x.start, x.end);
        let mut chart = style::chart(root, self.caption, 80, x, y)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(self.labels.len())
            .x_label_formatter(&|v| category(self.labels, *v))
            .x_desc("setting")
            .y_desc("settle-window max|e|, worst follower (m)")
            .draw()
            .map_err(err)?;
        let eps_style = RED.stroke_width(LINE_WIDTH);
        chart
            .draw_series(LineSeries::new(
                [(x_lo, self.eps_m), (x_hi, self.eps_m)],
                eps_style,
            ))
            .map_err(err)?
            .label(format!("eps = {} m", self.eps_m))
            .legend(legend_line(eps_style));
        for (k, b) in self.boxes.iter().enumerate() {
            if let Some(b) = b {
                draw_box(&mut chart, k as f64, b, colour(k))?;
            }
        }
        legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        root.present().map_err(err)
    }
}

/// One box at category `x`: box, median, whiskers with caps, outliers.
fn draw_box<Y: Ranged<ValueType = f64>>(
    chart: &mut ChartContext<BitMapBackend, Cartesian2d<RangedCoordf64, Y>>,
    x: f64,
    b: &BoxStats,
    color: RGBAColor,
) -> anyhow::Result<()> {
    let (half, cap) = (0.3, 0.12);
    let line = |points: [(f64, f64); 2]| PathElement::new(points, color.stroke_width(LINE_WIDTH));
    let corners = [(x - half, b.q1_m), (x + half, b.q3_m)];
    chart
        .draw_series([
            Rectangle::new(corners, color.mix(0.25).filled()),
            Rectangle::new(corners, color.stroke_width(LINE_WIDTH)),
        ])
        .map_err(err)?;
    chart
        .draw_series([
            PathElement::new(
                [(x - half, b.median), (x + half, b.median)],
                BLACK.stroke_width(3),
            ),
            line([(x, b.q3_m), (x, b.high_m)]),
            line([(x, b.q1_m), (x, b.low_m)]),
            line([(x - cap, b.high_m), (x + cap, b.high_m)]),
            line([(x - cap, b.low_m), (x + cap, b.low_m)]),
        ])
        .map_err(err)?;
    chart
        .draw_series(
            b.outliers_m
                .iter()
                .map(|&v| Circle::new((x, v), 3, color.filled())),
        )
        .map_err(err)?;
    Ok(())
}

/// One cell of the heat map: its column and row, and its setting's aggregate.
struct Cell {
    column: usize,
    row: usize,
    agg: Aggregate,
}

/// settle_error_heatmap.png: the median worst-follower settle max|e| and the share holding eps
/// on the grid of varied axes `a` (columns) and `b` (rows), with a colour bar.
fn settle_error_heatmap(
    path: &Path,
    grid: &Grid,
    (a, b): (usize, usize),
    groups: &[Group],
) -> anyhow::Result<()> {
    let (columns, rows) = (&grid.axes[a].values, &grid.axes[b].values);
    // A group outside the grid has no cell.
    let cells: Vec<Cell> = groups
        .iter()
        .filter_map(|g| {
            Some(Cell {
                column: columns.iter().position(|v| g.settings.get(a) == Some(v))?,
                row: rows.iter().position(|v| g.settings.get(b) == Some(v))?,
                agg: Aggregate::of(g),
            })
        })
        .collect();
    let medians = || {
        cells
            .iter()
            .filter_map(|c| c.agg.settle_error_m.map(|s| s.median))
    };
    let decades = log_range(medians());
    let not_drawn = groups
        .iter()
        .flat_map(|g| &g.runs)
        .filter(|r| !aggregate::settle_error_m(r).is_finite())
        .count();
    let mut caption = "median worst-follower settle max|e| over seeds".to_string();
    if not_drawn > 0 {
        caption += &format!("; {not_drawn} failed/NaN as inf");
    }
    let root = canvas(path, SIZE)?;
    let (main, bar) = root.split_horizontally(SIZE.0 - 170);
    let names = aggregate::short_keys(&grid.axes.iter().map(|x| x.key.clone()).collect::<Vec<_>>());
    let (x, y) = (
        style::categories(columns.len()),
        style::categories(rows.len()),
    );
    let mut chart = style::chart(&main, &caption, 80, x, y)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(columns.len())
        .y_labels(rows.len())
        .x_label_formatter(&|v| category(columns, *v))
        .y_label_formatter(&|v| category(rows, *v))
        .x_desc(names[a].as_str())
        .y_desc(names[b].as_str())
        .draw()
        .map_err(err)?;
    for c in &cells {
        let (x, y) = (c.column as f64, c.row as f64);
        let median = c.agg.settle_error_m.map(|s| s.median);
        let fill = cell_color(median, decades);
        chart
            .draw_series([Rectangle::new(
                [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                fill.filled(),
            )])
            .map_err(err)?;
        let ink = if is_dark(fill) { WHITE } else { BLACK };
        let text = TextStyle::from((style::FONT, 18).into_font())
            .color(&ink)
            .pos(Pos::new(HPos::Center, VPos::Center));
        let [top, bottom] = cell_text(&c.agg);
        chart
            .draw_series([EmptyElement::at((x, y))
                + Text::new(top, (0, -11), text.clone())
                + Text::new(bottom, (0, 11), text.clone())])
            .map_err(err)?;
    }
    colour_bar(&bar, decades)?;
    root.present().map_err(err)
}

/// The log10 range of the finite positive `values` for the colour scale, at least a decade wide
/// around a single value.
fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let decades = values.filter(|v| v.is_finite() && *v > 0.0).map(f64::log10);
    let (lo, hi) = style::extent(decades);
    if !lo.is_finite() {
        (-1.0, 0.0)
    } else if hi - lo < 1e-9 {
        (lo - 0.5, hi + 0.5)
    } else {
        (lo, hi)
    }
}

/// The colour of a cell: viridis on log10 of the median over `decades`; grey for an infinite
/// median (most runs failed), white for no runs.
fn cell_color(median: Option<f64>, (lo, hi): (f64, f64)) -> RGBColor {
    match median {
        None => WHITE,
        Some(m) if !m.is_finite() => RGBColor(150, 150, 150),
        Some(m) if m <= 0.0 => ViridisRGB::get_color(0.0),
        Some(m) => ViridisRGB::get_color(((m.log10() - lo) / (hi - lo)).clamp(0.0, 1.0)),
    }
}

/// Whether white text reads better than black on `c` (luma below half).
fn is_dark(c: RGBColor) -> bool {
    let luma = 0.299 * f64::from(c.0) + 0.587 * f64::from(c.1) + 0.114 * f64::from(c.2);
    luma < 128.0
}

/// A cell's two lines: the median in m and the share holding eps.
fn cell_text(agg: &Aggregate) -> [String; 2] {
    match (agg.settle_error_m, agg.eps_share) {
        (Some(s), Some(eps)) => [
            format!("{} m", short(s.median)),
            format!("eps {:.1}%", 100.0 * eps),
        ],
        _ => ["no runs".to_string(), String::new()],
    }
}

/// The colour bar of the heat map: viridis over `decades` (log10 m), labelled in m.
fn colour_bar(area: &Area, (lo, hi): (f64, f64)) -> anyhow::Result<()> {
    let mut chart = ChartBuilder::on(area)
        .caption("median (m)", (style::FONT, 18))
        .margin(style::MARGIN)
        .margin_top(25)
        .x_label_area_size(style::X_LABEL_AREA)
        .right_y_label_area_size(80)
        .build_cartesian_2d(0.0..1.0, (10f64.powf(lo)..10f64.powf(hi)).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(0)
        .label_style((style::FONT, 14))
        .draw()
        .map_err(err)?;
    let steps = 64;
    chart
        .draw_series((0..steps).map(|k| {
            let at = |k: usize| 10f64.powf(lo + (hi - lo) * k as f64 / steps as f64);
            let h = (k as f64 + 0.5) / steps as f64;
            Rectangle::new(
                [(0.0, at(k)), (1.0, at(k + 1))],
                ViridisRGB::get_color(h).filled(),
            )
        }))
        .map_err(err)?;
    Ok(())
}

/// The steps of the empirical CDF of `values` up to `x_end`: every run counts in the total,
/// but only finite values are drawn, so failed runs keep the curve below 1.
fn cdf_steps(values: &[f64], x_end: f64) -> Vec<(f64, f64)> {
    let n = values.len() as f64;
    let mut finite: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    finite.sort_by(f64::total_cmp);
    let mut steps = Vec::with_capacity(2 * finite.len() + 1);
    for (k, &x) in finite.iter().enumerate() {
        steps.push((x, k as f64 / n));
        steps.push((x, (k + 1) as f64 / n));
    }
    if let Some(&(_, share)) = steps.last() {
        steps.push((x_end, share));
    }
    steps
}

/// worst_error_cdf.png: per setting, the share of runs whose worst-follower max|e| is at most x,
/// and the delta line.
fn worst_error_cdf(
    path: &Path,
    groups: &[Group],
    labels: &[String],
    delta_m: f64,
) -> anyhow::Result<()> {
    let values: Vec<Vec<f64>> = groups
        .iter()
        .map(|g| g.runs.iter().map(aggregate::error_m).collect())
        .collect();
    let mark = (delta_m, format!("delta = {delta_m} m"));
    let what = ("max|e|", "max|e| over the run, worst follower (m)");
    cdf(path, &values, labels, what, mark)
}

/// ISO 15622's bound on the jerk averaged over 1 s, m/s^3: the reference line of `rms_jerk_cdf`.
const ISO_JERK_MPS3: f64 = 2.5;

/// rms_jerk_cdf.png: per setting, the share of runs whose worst follower's RMS jerk after the
/// transient is at most x; a run without the figure (failed) counts but is not drawn.
fn rms_jerk_cdf(path: &Path, groups: &[Group], labels: &[String]) -> anyhow::Result<()> {
    let values: Vec<Vec<f64>> = groups
        .iter()
        .map(|g| {
            g.runs
                .iter()
                .map(|r| {
                    let worst = r.followers.iter().map(|f| f.comfort.rms_jerk_mps3);
                    worst
                        .map(|x| x.filter(|x| !x.is_nan()).unwrap_or(f64::INFINITY))
                        .reduce(f64::max)
                        .unwrap_or(f64::INFINITY)
                })
                .collect()
        })
        .collect();
    let mark = (ISO_JERK_MPS3, "2.5 m/s^3 (ISO 15622, over 1 s)".into());
    let what = (
        "RMS jerk",
        "RMS jerk after the transient, worst follower (m/s^3)",
    );
    cdf(path, &values, labels, what, mark)
}

/// The CDF figure of `values` per setting: `what` = (the figure's name, the x axis), with a
/// vertical reference line `mark` = (x, label).
fn cdf(
    path: &Path,
    values: &[Vec<f64>],
    labels: &[String],
    what: (&str, &str),
    mark: (f64, String),
) -> anyhow::Result<()> {
    let not_drawn = values.iter().flatten().filter(|x| !x.is_finite()).count();
    let mut caption = format!(
        "CDF over seeds of the worst follower's {}{}",
        what.0,
        not_drawn_note(not_drawn)
    );
    if not_drawn > 0 {
        caption += " (curves stay below 1)";
    }
    let scale = Scale::fit(values.iter().flatten().copied().chain([mark.0]));
    let curves: Vec<Vec<(f64, f64)>> = values.iter().map(|v| cdf_steps(v, scale.high())).collect();
    let root = canvas(path, SIZE)?;
    let figure = CdfFigure {
        caption: &caption,
        x_desc: what.1,
        labels,
        curves: &curves,
        mark,
    };
    match scale {
        Scale::Linear(lo, hi) => figure.draw(&root, lo..hi),
        Scale::Log(lo, hi) => figure.draw(&root, (lo..hi).log_scale()),
    }
}

/// What the CDF figure draws, on either x scale.
struct CdfFigure<'a> {
    caption: &'a str,
    x_desc: &'a str,
    labels: &'a [String],
    curves: &'a [Vec<(f64, f64)>],
    /// A vertical reference line: its x and label.
    mark: (f64, String),
}

impl CdfFigure<'_> {
    fn draw<X>(&self, root: &Area, x: X) -> anyhow::Result<()>
    where
        X: AsRangedCoord<Value = f64>,
        X::CoordDescType: ValueFormatter<f64>,
    {
        let top = 1.02;
        let mut chart = style::chart(root, self.caption, 70, x, 0.0..top)?;
        chart
            .configure_mesh()
            .x_desc(self.x_desc)
            .y_desc("share of runs")
            .draw()
            .map_err(err)?;
        for (k, (label, curve)) in self.labels.iter().zip(self.curves).enumerate() {
            if curve.is_empty() {
                continue;
            }
            let line = colour(k).stroke_width(LINE_WIDTH);
            chart
                .draw_series(LineSeries::new(curve.iter().copied(), line))
                .map_err(err)?
                .label(label.as_str())
                .legend(legend_line(line));
        }
        let mark_style = BLACK.stroke_width(LINE_WIDTH);
        chart
            .draw_series(LineSeries::new(
                [(self.mark.0, 0.0), (self.mark.0, top)],
                mark_style,
            ))
            .map_err(err)?
            .label(self.mark.1.as_str())
            .legend(legend_line(mark_style));
        legend(&mut chart, SeriesLabelPosition::LowerRight)?;
        root.present().map_err(err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::grid::parse_axis;
    use crate::sweep::{FollowerRow, Status};

    fn follower(i: u32, settle_m: f64) -> FollowerRow {
        FollowerRow {
            follower: i,
            law: "et_eso_dsc".into(),
            max_abs_error_m: Some(3.0 * settle_m),
            window_max_abs_error_m: vec![],
            settle_max_abs_error_m: Some(settle_m),
            min_gap_m: Some(8.0),
            max_abs_force_n: Some(500.0),
            triggers: Some(40),
            delta_held: 3.0 * settle_m <= 0.5,
            eps_held: settle_m <= 0.05,
            comfort: Default::default(),
            drawn: Default::default(),
            collisions: None,
        }
    }

    /// Every run of `grid`, errors growing with the setting over three decades and varying with
    /// the seed; run 5 failed with NaN figures.
    fn rows(grid: &Grid) -> Vec<RunRow> {
        let n_seeds = grid.seeds.len() as u64;
        let n_settings = grid.settings().len() as f64;
        let mut rows: Vec<RunRow> = (0..grid.len())
            .map(|run| {
                let p = grid.point(run);
                let setting = (run / n_seeds) as f64;
                let settle_m = 1e-3
                    * 10f64.powf(3.0 * setting / n_settings)
                    * (1.0 + (p.seed % 7) as f64 / 3.0);
                let followers = vec![follower(1, settle_m), follower(2, settle_m / 2.0)];
                let held = followers.iter().all(|f| f.delta_held && f.eps_held);
                RunRow {
                    run,
                    seed: p.seed,
                    settings: p.settings,
                    status: if held { Status::Held } else { Status::Violated },
                    reason: String::new(),
                    followers,
                }
            })
            .collect();
        let failed = &mut rows[5];
        failed.status = Status::Failed;
        failed.reason = "follower 2's plant diverged".into();
        failed.followers[1].settle_max_abs_error_m = Some(f64::NAN);
        failed.followers[1].max_abs_error_m = Some(f64::NAN);
        rows
    }

    fn grid(axes: &[&str]) -> Grid {
        Grid {
            seeds: (1..=20).collect(),
            axes: axes.iter().map(|a| parse_axis(a).unwrap()).collect(),
        }
    }

    fn names(paths: &[PathBuf]) -> Vec<String> {
        paths
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect()
    }

    fn assert_pngs(paths: &[PathBuf]) {
        for p in paths {
            let bytes = std::fs::read(p).unwrap();
            assert!(
                bytes.len() > 1024,
                "{} has {} bytes",
                p.display(),
                bytes.len()
            );
            assert_eq!(&bytes[1..4], b"PNG", "{}", p.display());
        }
    }

    #[test]
    fn two_varied_axes_give_three_figures() {
        let g = grid(&["controller.k3=100,300,1000", "controller.h1=1,2,4"]);
        let dir = tempfile::tempdir().unwrap();
        let written = write_all(dir.path(), &g, &rows(&g), 0.05, 0.5).unwrap();
        assert_eq!(
            names(&written),
            [
                "settle_error_box.png",
                "settle_error_heatmap.png",
                "worst_error_cdf.png"
            ]
        );
        assert_pngs(&written);
    }

    #[test]
    fn one_axis_gives_no_heatmap() {
        let g = grid(&["controller.k3=100,300,1000"]);
        let dir = tempfile::tempdir().unwrap();
        let written = write_all(dir.path(), &g, &rows(&g), 0.05, 0.5).unwrap();
        assert_eq!(
            names(&written),
            ["settle_error_box.png", "worst_error_cdf.png"]
        );
        assert_pngs(&written);
        assert!(!dir.path().join("settle_error_heatmap.png").exists());
    }

    #[test]
    fn no_rows_no_figures() {
        let g = grid(&["controller.k3=100,300"]);
        let dir = tempfile::tempdir().unwrap();
        assert!(write_all(dir.path(), &g, &[], 0.05, 0.5)
            .unwrap()
            .is_empty());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn labels_name_the_varied_axes_only() {
        let g = grid(&["controller.k3=100,300", "radio.p=0.1", "controller.h1=1,2"]);
        let groups = aggregate::groups(&g, &[]);
        assert_eq!(labels(&g, &groups)[1], "k3=100, h1=2");
        let one = grid(&["radio.p=0.1"]);
        assert_eq!(labels(&one, &aggregate::groups(&one, &[])), ["all runs"]);
        assert_eq!(varied_axes(&g), [0, 2]);
    }

    #[test]
    fn boxes_have_nearest_rank_quartiles_and_tukey_whiskers() {
        let mut v: Vec<f64> = (1..=8).map(f64::from).collect();
        v.extend([100.0, f64::NAN, f64::INFINITY]);
        let b = box_stats(&v).unwrap();
        assert_eq!((b.q1_m, b.median, b.q3_m), (3.0, 5.0, 7.0));
        assert_eq!((b.low_m, b.high_m), (1.0, 8.0));
        assert_eq!(b.outliers_m, [100.0]);
        assert_eq!(box_stats(&[f64::NAN]), None);
    }

    #[test]
    fn scales_turn_logarithmic_past_a_decade() {
        assert!(matches!(
            Scale::fit([0.01, 1.0].into_iter()),
            Scale::Log(..)
        ));
        assert!(matches!(
            Scale::fit([1.0, 5.0].into_iter()),
            Scale::Linear(..)
        ));
        assert!(matches!(
            Scale::fit([0.0, 5.0].into_iter()),
            Scale::Linear(..)
        ));
        assert_eq!(Scale::fit([f64::NAN].into_iter()), Scale::Linear(0.0, 1.0));
    }

    #[test]
    fn cdf_counts_failed_runs_without_drawing_them() {
        let steps = cdf_steps(&[2.0, 1.0, f64::NAN, 3.0], 4.0);
        assert_eq!(
            steps,
            [
                (1.0, 0.0),
                (1.0, 0.25),
                (2.0, 0.25),
                (2.0, 0.5),
                (3.0, 0.5),
                (3.0, 0.75),
                (4.0, 0.75)
            ]
        );
        assert!(cdf_steps(&[f64::NAN], 1.0).is_empty());
    }
}
