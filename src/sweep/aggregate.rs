//! Aggregates of a sweep, one per setting (a distinct combination of axis values): counts by
//! status, the shares of runs holding delta and eps, the spread over seeds of the worst
//! follower's max|e|, the least gap and the worst run; aggregates.csv and the terminal table.
//! Pure, except that `write_csv` writes its file.

use std::collections::btree_map::{BTreeMap, Entry};
use std::path::Path;

use anyhow::Context;

use super::{Grid, RunRow, Status};
use crate::record::comfort::Comfort;

/// The runs of one setting, each with all its followers, by run index.
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    pub settings: Vec<String>,
    pub runs: Vec<RunRow>,
}

/// The runs of `rows` grouped by setting, in `Grid::settings()` order; a setting without runs
/// yet keeps an empty group. The lines of one run (sweep.csv holds one per follower) are joined
/// into one run. A setting that is not in the grid gets a group after the grid's, so that no
/// run is lost.
pub fn groups(grid: &Grid, rows: &[RunRow]) -> Vec<Group> {
    let mut groups: Vec<Group> = grid
        .settings()
        .into_iter()
        .map(|settings| Group {
            settings,
            runs: vec![],
        })
        .collect();
    for run in join_runs(rows) {
        let k = match groups.iter().position(|g| g.settings == run.settings) {
            Some(k) => k,
            None => {
                groups.push(Group {
                    settings: run.settings.clone(),
                    runs: vec![],
                });
                groups.len() - 1
            }
        };
        groups[k].runs.push(run);
    }
    groups
}

/// One run per run index, with the followers of all its lines, by run index.
fn join_runs(rows: &[RunRow]) -> Vec<RunRow> {
    let mut runs: BTreeMap<u64, RunRow> = BTreeMap::new();
    for r in rows {
        match runs.entry(r.run) {
            Entry::Vacant(e) => {
                e.insert(r.clone());
            }
            Entry::Occupied(mut e) => e.get_mut().followers.extend(r.followers.iter().cloned()),
        }
    }
    runs.into_values().collect()
}

/// The worst follower's settle-window max|e| of a run: NaN, a missing window and a run without
/// followers' figures count as +inf.
pub fn settle_error_m(run: &RunRow) -> f64 {
    if run.followers.is_empty() {
        f64::INFINITY
    } else {
        run.worst_settle_error_m()
    }
}

/// The worst follower's whole-run max|e| of a run, with the rules of `settle_error_m`.
pub fn error_m(run: &RunRow) -> f64 {
    if run.followers.is_empty() {
        f64::INFINITY
    } else {
        run.worst_error_m()
    }
}

/// The nearest-rank `p_percent` percentile of ascending, non-empty `sorted`: the value of rank
/// ceil(p/100 * n), i.e. the smallest value with at least p % of the values at or below it.
/// Every percentile is thus a value some run reached; the median of an even count is the lower
/// of the two middle values.
pub fn percentile(sorted: &[f64], p_percent: u32) -> f64 {
    let n = sorted.len();
    let rank = (p_percent as usize * n).div_ceil(100);
    sorted[rank.clamp(1, n) - 1]
}

/// Worst, median and 95th percentile (nearest rank, see `percentile`) of a figure over runs, in its unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spread {
    pub worst: f64,
    pub median: f64,
    pub p95: f64,
}

impl Spread {
    /// The spread of `values`, NaN counting as +inf; None for no values.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Self> {
        let mut v: Vec<f64> = values
            .into_iter()
            .map(|x| if x.is_nan() { f64::INFINITY } else { x })
            .collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        Some(Self {
            worst: v[v.len() - 1],
            median: percentile(&v, 50),
            p95: percentile(&v, 95),
        })
    }
}

/// The run of a setting with the largest worst-follower settle max|e|.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorstRun {
    pub run: u64,
    pub seed: u64,
    pub settle_error_m: f64,
}

/// The figures of one setting over its runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Aggregate {
    /// One value per axis, in axis order.
    pub settings: Vec<String>,
    pub runs: usize,
    pub held: usize,
    pub violated: usize,
    pub collided: usize,
    pub failed: usize,
    /// Runs with a collision an ideal brake avoids: the law's.
    pub collided_avoidable: usize,
    /// Share (0 to 1) of runs in which every follower held delta; None without runs.
    pub delta_share: Option<f64>,
    /// Share (0 to 1) of runs in which every follower held eps; None without runs.
    pub eps_share: Option<f64>,
    /// The worst follower's settle-window max|e| over runs (`settle_error_m`).
    pub settle_error_m: Option<Spread>,
    /// The worst follower's whole-run max|e| over runs (`error_m`).
    pub error_m: Option<Spread>,
    /// The least min gap over runs and followers, NaN or a missing figure counting as -inf;
    /// None when no run has followers' figures.
    pub min_gap_m: Option<f64>,
    /// Ties go to the lowest run index.
    pub worst: Option<WorstRun>,
    /// The worst follower's comfort figures over the runs that have them, in `COMFORT` order.
    pub comfort: [Option<Spread>; 4],
}

/// One comfort figure of a follower.
pub type ComfortFigure = fn(&Comfort) -> Option<f64>;

/// The comfort figures aggregated: their sweep.csv column and how a run's worst follower gives it.
pub const COMFORT: [(&str, ComfortFigure); 4] = [
    ("rms_jerk_mps3", |c| c.rms_jerk_mps3),
    ("max_abs_jerk_1s_mps3", |c| c.max_abs_jerk_1s_mps3),
    ("on_law_limits_share", |c| c.on_law_limits_share),
    ("force_reversals_per_s", |c| c.force_reversals_per_s),
];

/// A run's worst follower's figure `of`; None when no follower has it. NaN is the worst.
fn worst_follower(run: &RunRow, of: ComfortFigure) -> Option<f64> {
    run.followers
        .iter()
        .filter_map(|f| of(&f.comfort))
        .map(|x| if x.is_nan() { f64::INFINITY } else { x })
        .reduce(f64::max)
}

impl Aggregate {
    /// The aggregate of one group.
    pub fn of(group: &Group) -> Self {
        let runs = &group.runs;
        let count = |s: Status| runs.iter().filter(|r| r.status == s).count();
        let share = |held: fn(&RunRow) -> bool| {
            (!runs.is_empty())
                .then(|| runs.iter().filter(|r| held(r)).count() as f64 / runs.len() as f64)
        };
        let min_gap_m = runs
            .iter()
            .flat_map(|r| &r.followers)
            .map(|f| match f.min_gap_m {
                Some(g) if !g.is_nan() => g,
                _ => f64::NEG_INFINITY,
            })
            .reduce(f64::min);
        Self {
            settings: group.settings.clone(),
            runs: runs.len(),
            held: count(Status::Held),
            violated: count(Status::Violated),
            collided: count(Status::Collided),
            failed: count(Status::Failed),
            collided_avoidable: runs
                .iter()
                .filter(|r| {
                    r.followers
                        .iter()
                        .any(|f| f.collisions.is_some_and(|c| c.avoidable > 0))
                })
                .count(),
            delta_share: share(RunRow::delta_held),
            eps_share: share(RunRow::eps_held),
            settle_error_m: Spread::of(runs.iter().map(settle_error_m)),
            error_m: Spread::of(runs.iter().map(error_m)),
            min_gap_m,
            worst: worst_run(runs),
            comfort: COMFORT
                .map(|(_, of)| Spread::of(runs.iter().filter_map(|r| worst_follower(r, of)))),
        }
    }
}

/// The run with the largest settle error; `runs` are by run index, so the first of equals wins.
fn worst_run(runs: &[RunRow]) -> Option<WorstRun> {
    runs.iter()
        .map(|r| WorstRun {
            run: r.run,
            seed: r.seed,
            settle_error_m: settle_error_m(r),
        })
        .reduce(|worst, r| {
            if r.settle_error_m > worst.settle_error_m {
                r
            } else {
                worst
            }
        })
}

/// One aggregate per setting, in `Grid::settings()` order (see `groups`).
pub fn aggregate(grid: &Grid, rows: &[RunRow]) -> Vec<Aggregate> {
    groups(grid, rows).iter().map(Aggregate::of).collect()
}

/// aggregates.csv's column names, for axes `keys`.
pub fn header(keys: &[String]) -> Vec<String> {
    let mut h = keys.to_vec();
    h.extend(
        [
            "runs",
            "held",
            "violated",
            "collided",
            "failed",
            "delta_share",
            "eps_share",
            "settle_max_abs_error_m_worst",
            "settle_max_abs_error_m_median",
            "settle_max_abs_error_m_p95",
            "max_abs_error_m_worst",
            "max_abs_error_m_median",
            "max_abs_error_m_p95",
            "min_gap_m",
            "worst_run",
            "worst_seed",
            "collided_avoidable",
        ]
        .map(String::from),
    );
    for (name, _) in COMFORT {
        h.extend(["worst", "median", "p95"].map(|s| format!("{name}_{s}")));
    }
    h
}

/// Shortest round-trip formatting, `inf` and `-inf` as such; empty for None.
fn number(x: Option<f64>) -> String {
    x.map_or(String::new(), |x| x.to_string())
}

impl Aggregate {
    /// The setting's line of aggregates.csv.
    pub fn record(&self) -> Vec<String> {
        let spread = |s: Option<Spread>| {
            [
                number(s.map(|s| s.worst)),
                number(s.map(|s| s.median)),
                number(s.map(|s| s.p95)),
            ]
        };
        let mut r = self.settings.clone();
        r.extend(
            [
                self.runs,
                self.held,
                self.violated,
                self.collided,
                self.failed,
            ]
            .map(|n| n.to_string()),
        );
        r.extend([number(self.delta_share), number(self.eps_share)]);
        r.extend(spread(self.settle_error_m));
        r.extend(spread(self.error_m));
        r.push(number(self.min_gap_m));
        r.push(self.worst.map_or(String::new(), |w| w.run.to_string()));
        r.push(self.worst.map_or(String::new(), |w| w.seed.to_string()));
        r.push(self.collided_avoidable.to_string());
        for s in self.comfort {
            r.extend(spread(s));
        }
        r
    }
}

/// Writes aggregates.csv at `path`: a header, then one line per setting.
pub fn write_csv(path: &Path, keys: &[String], aggs: &[Aggregate]) -> anyhow::Result<()> {
    if let Some(a) = aggs.iter().find(|a| a.settings.len() != keys.len()) {
        anyhow::bail!(
            "setting {:?} has {} values for {} axes",
            a.settings,
            a.settings.len(),
            keys.len()
        );
    }
    let mut w =
        csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
    w.write_record(header(keys))
        .and_then(|()| aggs.iter().try_for_each(|a| w.write_record(a.record())))
        .and_then(|()| w.flush().map_err(csv::Error::from))
        .with_context(|| format!("writing {}", path.display()))
}

/// The axes' names for labels: the last part of each dotted key (`k3` for `controller.k3`),
/// or the whole key where two axes share that last part.
pub fn short_keys(keys: &[String]) -> Vec<String> {
    let last = |k: &str| k.rsplit('.').next().unwrap_or(k).to_string();
    keys.iter()
        .map(|k| {
            let shared = keys.iter().filter(|o| last(o) == last(k)).count() > 1;
            if shared {
                k.clone()
            } else {
                last(k)
            }
        })
        .collect()
}

/// A figure for the table and the figures: four significant digits, or exponent form far from 1.
pub(crate) fn short(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return x.to_string();
    }
    let magnitude = x.abs().log10().floor();
    if (-3.0..4.0).contains(&magnitude) {
        format!("{x:.*}", (3.0 - magnitude) as usize)
    } else {
        format!("{x:.3e}")
    }
}

/// A plain-text table of `aggs` for the terminal, one line per setting under a two-line header,
/// axes `keys` first. A setting without runs shows 0 runs and empty figures.
pub fn table(keys: &[String], aggs: &[Aggregate]) -> String {
    let spread_cols = ["worst", "median", "p95"];
    let mut names = short_keys(keys);
    let n_keys = names.len();
    names.extend(
        [
            "runs", "held", "violated", "collided", "failed", "delta%", "eps%",
        ]
        .map(String::from),
    );
    names.extend(spread_cols.map(String::from));
    names.extend(spread_cols.map(String::from));
    names.extend(["min gap m"].map(String::from));
    names.extend(spread_cols.map(String::from));
    names.extend(["on limits%", "worst run", "law's coll."].map(String::from));
    // Titles over the columns that follow them: (title, first column, number of columns).
    let groups = [
        ("settle max|e| m", n_keys + 7, 3),
        ("max|e| m", n_keys + 10, 3),
        ("RMS jerk m/s^3", n_keys + 14, 3),
    ];
    let cells: Vec<Vec<String>> = aggs.iter().map(table_cells).collect();
    let mut widths: Vec<usize> = names.iter().map(String::len).collect();
    for row in &cells {
        for (w, c) in widths.iter_mut().zip(row) {
            *w = (*w).max(c.len());
        }
    }
    for &(title, first, span) in &groups {
        let have = widths[first..first + span].iter().sum::<usize>() + 2 * (span - 1);
        widths[first + span - 1] += title.len().saturating_sub(have);
    }
    let line = |cells: &[String]| {
        let fields: Vec<String> = cells
            .iter()
            .zip(&widths)
            .enumerate()
            .map(|(k, (c, w))| {
                if k < n_keys {
                    format!("{c:<w$}")
                } else {
                    format!("{c:>w$}")
                }
            })
            .collect();
        fields.join("  ").trim_end().to_string()
    };
    let mut title_line = String::new();
    let mut col = 0;
    for &(title, first, span) in &groups {
        let start: usize = widths[..first].iter().map(|w| w + 2).sum();
        let width = widths[first..first + span].iter().sum::<usize>() + 2 * (span - 1);
        title_line.push_str(&" ".repeat(start - col));
        title_line.push_str(&format!("{title:^width$}"));
        col = start + width;
    }
    let mut out = vec![title_line.trim_end().to_string(), line(&names)];
    out.extend(cells.iter().map(|c| line(c)));
    out.join("\n") + "\n"
}

/// One setting's cells of the table.
fn table_cells(a: &Aggregate) -> Vec<String> {
    let percent = |s: Option<f64>| s.map_or(String::new(), |s| format!("{:.1}", 100.0 * s));
    let spread = |s: Option<Spread>| match s {
        Some(s) => [short(s.worst), short(s.median), short(s.p95)],
        None => Default::default(),
    };
    let mut c = a.settings.clone();
    c.extend([a.runs, a.held, a.violated, a.collided, a.failed].map(|n| n.to_string()));
    c.extend([percent(a.delta_share), percent(a.eps_share)]);
    c.extend(spread(a.settle_error_m));
    c.extend(spread(a.error_m));
    c.push(a.min_gap_m.map_or(String::new(), short));
    c.extend(spread(a.comfort[0]));
    c.push(percent(a.comfort[2].map(|s| s.worst)));
    c.push(
        a.worst
            .map_or(String::new(), |w| format!("#{} seed {}", w.run, w.seed)),
    );
    c.push(a.collided_avoidable.to_string());
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::grid::parse_axis;
    use crate::sweep::FollowerRow;

    fn follower(i: u32, settle_m: f64, error_m: f64, gap_m: f64) -> FollowerRow {
        FollowerRow {
            follower: i,
            law: "et_eso_dsc".into(),
            max_abs_error_m: Some(error_m),
            window_max_abs_error_m: vec![],
            settle_max_abs_error_m: Some(settle_m),
            min_gap_m: Some(gap_m),
            max_abs_force_n: Some(100.0),
            triggers: Some(3),
            delta_held: error_m <= 1.0,
            eps_held: settle_m <= 0.1,
            comfort: Default::default(),
            drawn: Default::default(),
            collisions: None,
        }
    }

    fn run(run: u64, seed: u64, k3: &str, settle_m: &[f64]) -> RunRow {
        let followers: Vec<FollowerRow> = settle_m
            .iter()
            .enumerate()
            .map(|(i, &s)| follower(i as u32 + 1, s, 2.0 * s, 5.0 - s))
            .collect();
        let held = followers.iter().all(|f| f.delta_held && f.eps_held);
        RunRow {
            run,
            seed,
            settings: vec![k3.into()],
            status: if held { Status::Held } else { Status::Violated },
            reason: String::new(),
            followers,
        }
    }

    fn grid(seeds: u64) -> Grid {
        Grid {
            seeds: (1..=seeds).collect(),
            axes: vec![parse_axis("controller.k3=100,300").unwrap()],
        }
    }

    #[test]
    fn percentiles_are_nearest_rank() {
        let v: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(percentile(&v, 50), 10.0);
        assert_eq!(percentile(&v, 95), 19.0);
        assert_eq!(percentile(&v, 100), 20.0);
        assert_eq!(percentile(&v[..10], 95), 10.0);
        assert_eq!(percentile(&[4.0], 50), 4.0);
        let s = Spread::of([3.0, 1.0, 2.0]).unwrap();
        assert_eq!((s.worst, s.median, s.p95), (3.0, 2.0, 3.0));
        assert_eq!(Spread::of([]), None);
    }

    #[test]
    fn nan_counts_as_the_worst() {
        let mut rows: Vec<RunRow> = (0..4)
            .map(|k| run(k, k + 1, "100", &[0.01 * (k + 1) as f64, 0.001]))
            .collect();
        rows[1].followers[0].settle_max_abs_error_m = Some(f64::NAN);
        rows[1].followers[1].min_gap_m = Some(f64::NAN);
        rows[1].status = Status::Failed;
        let a = &aggregate(&grid(4), &rows)[0];
        let s = a.settle_error_m.unwrap();
        assert_eq!(
            (s.worst, s.median, s.p95),
            (f64::INFINITY, 0.01 * 3.0, f64::INFINITY)
        );
        assert_eq!(a.worst.map(|w| (w.run, w.seed)), Some((1, 2)));
        assert_eq!(a.min_gap_m, Some(f64::NEG_INFINITY));
        assert_eq!((a.held, a.failed), (3, 1));
    }

    #[test]
    fn a_run_without_figures_is_the_worst() {
        let mut rows = vec![run(0, 1, "100", &[0.5]), run(1, 2, "100", &[])];
        rows[1].status = Status::Failed;
        let a = &aggregate(&grid(2), &rows)[0];
        assert_eq!(a.worst.map(|w| w.run), Some(1));
        assert_eq!(a.settle_error_m.unwrap().worst, f64::INFINITY);
        assert_eq!(a.min_gap_m, Some(4.5));
    }

    #[test]
    fn shares_count_runs_holding_every_follower() {
        // Run 2 misses eps on one follower only; run 3 misses delta and eps.
        let rows = vec![
            run(0, 1, "100", &[0.05, 0.01]),
            run(1, 2, "100", &[0.05, 0.02]),
            run(2, 3, "100", &[0.05, 0.2]),
            run(3, 4, "100", &[0.6, 0.01]),
        ];
        let aggs = aggregate(&grid(4), &rows);
        assert_eq!(aggs[0].eps_share, Some(0.5));
        assert_eq!(aggs[0].delta_share, Some(0.75));
        assert_eq!((aggs[0].held, aggs[0].violated), (2, 2));
        assert_eq!((aggs[1].runs, aggs[1].eps_share), (0, None));
        assert_eq!(aggs[1].settings, ["300"]);
    }

    #[test]
    fn lines_of_one_run_join_and_settings_outside_the_grid_are_kept() {
        let mut a = run(4, 1, "300", &[0.05]);
        let mut b = run(4, 1, "300", &[0.3]);
        b.followers[0].follower = 2;
        a.status = Status::Violated;
        b.status = Status::Violated;
        let stray = run(9, 1, "500", &[0.01]);
        let g = groups(&grid(1), &[a, b, stray]);
        assert_eq!(g.len(), 3);
        assert_eq!((g[1].runs.len(), g[1].runs[0].followers.len()), (1, 2));
        assert_eq!(g[2].settings, ["500"]);
        let agg = Aggregate::of(&g[1]);
        assert_eq!(agg.settle_error_m.unwrap().worst, 0.3);
        assert_eq!(agg.eps_share, Some(0.0));
    }

    #[test]
    fn csv_and_table_list_every_setting() {
        let mut rows = vec![run(0, 1, "100", &[0.05]), run(1, 2, "100", &[0.1])];
        rows[1].followers[0].settle_max_abs_error_m = None;
        rows[1].followers[0].eps_held = false;
        rows[1].status = Status::Violated;
        rows[0].followers[0].comfort.rms_jerk_mps3 = Some(1.25);
        rows[1].followers[0].comfort.rms_jerk_mps3 = Some(0.5);
        let keys = vec!["controller.k3".to_string()];
        let aggs = aggregate(&grid(2), &rows);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("aggregates.csv");
        write_csv(&path, &keys, &aggs).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        assert!(lines[0].starts_with("controller.k3,runs,held,"));
        assert_eq!(
            lines[1],
            "100,2,1,1,0,0,1,0.5,inf,0.05,inf,0.2,0.1,0.2,4.9,1,2,0,1.25,0.5,1.25,,,,,,,,,"
        );
        assert_eq!(
            lines[2],
            format!("300,0,0,0,0,0{},0{}", ",".repeat(11), ",".repeat(12))
        );
        let t = table(&keys, &aggs);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 4);
        assert!(lines[0].contains("settle max|e| m"));
        assert!(lines[1].starts_with("k3   runs"), "{t}");
        assert!(
            lines[2].contains("inf") && lines[2].contains("#1 seed 2") && lines[2].ends_with(" 0"),
            "{t}"
        );
        assert!(lines[3].starts_with("300     0"), "{t}");
        assert!(write_csv(&path, &[], &aggs).is_err());
    }

    #[test]
    fn short_keys_stay_distinct() {
        let keys = ["controller.k3", "radio.loss.p", "eso.p"].map(String::from);
        assert_eq!(short_keys(&keys), ["k3", "radio.loss.p", "eso.p"]);
        assert_eq!(short(0.012345), "0.01235");
        assert_eq!(short(1234.5), "1234");
        assert_eq!(short(2.5e-5), "2.500e-5");
    }
}
