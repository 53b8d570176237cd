//! `platoon design --tune --search bandwidths`: a global search over the ET-ESO's bandwidths
//! (`core::bandwidth`): a grid over (omega_o, omega_c) with omega_f = 5 omega_c, then Nelder-Mead
//! (argmin) in ln(omega_o, omega_c, omega_f) from the best grid point.
//!
//! A candidate is rejected when its linearised loop at the scenario's delays is unstable at a
//! corner of the box (spectral radius >= 1; not simulated), or when its run (the scenario as
//! written, pure backend, its seed) sits on the law's force limits more than `MAX_ON_LIMIT` of
//! the steps after `[objectives] transient_s`. Cost of a simulated candidate:
//!   J = max_i RMS jerk_i / JERK_REF + on-limit share / MAX_ON_LIMIT
//!       + max(0, S/eps - 1) + max(0, E/delta - 1) + 10 [collided or failed],
//! S the settle-window max|e|, E the run's max|e| (worst follower); an unstable candidate costs
//! 1e7 + (rho - 1), more than any simulated one. Every candidate is a row of the table.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use anyhow::Context;
use argmin::core::{CostFunction, Executor};
use argmin::solver::neldermead::NelderMead;
use serde::Serialize;

use crate::core::bandwidth::{Bandwidths, DEFAULT_FILTER_RATIO};
use crate::core::law::et_eso_dsc::EtEsoDscSpec;
use crate::core::LawSpec;
use crate::design::discrete::{corners, SampledLoop};
use crate::design::response::{phase_margin, Linear};
use crate::design::DesignInput;
use crate::scenario::Scenario;
use crate::sweep::{Point, RunRow, Status};

/// The largest share of steps on the law's force limits after the transient.
pub const MAX_ON_LIMIT: f64 = 0.02;
/// ISO 15622's jerk limit, the cost's unit of RMS jerk, m/s^3.
pub const JERK_REF: f64 = 2.5;
/// The cost of an unstable candidate, plus its radius' excess: above every simulated one's.
const UNSTABLE_COST: f64 = 1e7;
const GRID_OBSERVER: [f64; 5] = [20.0, 50.0, 120.0, 300.0, 800.0];
const GRID_SURFACE: [f64; 4] = [0.5, 1.0, 2.0, 4.0];

/// The candidates of the grid, before Nelder-Mead.
pub const GRID_POINTS: u64 = (GRID_OBSERVER.len() * GRID_SURFACE.len()) as u64;

/// Why a candidate was not accepted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Accepted,
    /// The linearised loop with the delay is unstable at a corner.
    Unstable,
    /// Its run sits on the force limits more than MAX_ON_LIMIT of the time.
    OnLimits,
    /// Stable and off the limits, but delta, eps or no-collision fails.
    MissesObjectives,
}

/// One evaluated candidate: a row of the frontier.
#[derive(Clone, Debug, Serialize)]
pub struct Candidate {
    pub observer_rad_per_s: f64,
    pub surface_rad_per_s: f64,
    pub filter_rad_per_s: f64,
    /// Worst corner's spectral radius at the scenario's delays.
    pub spectral_radius: f64,
    /// At the worst corner, deg (stable candidates only).
    pub phase_margin_deg: Option<f64>,
    /// Worst follower's, when simulated.
    pub rms_jerk_mps3: Option<f64>,
    pub on_limit_share: Option<f64>,
    pub max_abs_error_m: Option<f64>,
    pub settle_max_abs_error_m: Option<f64>,
    pub status: Option<Status>,
    pub verdict: Verdict,
    pub cost: f64,
}

/// The search's result: every candidate, the best accepted one (if any) and the frontier.
#[derive(Clone, Debug, Serialize)]
pub struct BandwidthOutcome {
    pub scenario: String,
    pub candidates: Vec<Candidate>,
    /// Index into `candidates` of the lowest-cost accepted candidate.
    pub best_accepted: Option<usize>,
    /// Index of the lowest-cost candidate overall.
    pub best: usize,
    /// Indices of the simulated candidates no other beats on RMS jerk, on-limit share and
    /// settle max|e| at once, by RMS jerk.
    pub frontier: Vec<usize>,
}

/// The search over `path`'s bandwidths.
pub struct BandwidthTuner {
    path: PathBuf,
    scenario: Scenario,
    work: PathBuf,
    stop: Arc<AtomicBool>,
    candidates: std::sync::Mutex<Vec<Candidate>>,
}

impl BandwidthTuner {
    /// Runs go under `work` (removed and rewritten per candidate).
    pub fn new(path: &Path, scenario: Scenario, work: PathBuf, stop: Arc<AtomicBool>) -> Self {
        Self {
            path: path.to_path_buf(),
            scenario,
            work,
            stop,
            candidates: std::sync::Mutex::new(Vec::new()),
        }
    }

    /// The scenario's law with the gains of `bw`.
    fn law(&self, bw: &Bandwidths) -> LawSpec {
        let g = bw.gains();
        let LawSpec::EtEsoDsc(law) = self.scenario.sections.controller else {
            unreachable!("checked by check_scenario")
        };
        LawSpec::EtEsoDsc(EtEsoDscSpec {
            k1: g.k1,
            k2: g.k2,
            k3: g.k3,
            kappa1: g.kappa1,
            kappa2: g.kappa2,
            l: g.l,
            ..law
        })
    }

    /// Evaluates `bw`, appends it to the candidates and returns its cost.
    pub fn evaluate(&self, bw: Bandwidths) -> anyhow::Result<f64> {
        if self.stop.load(std::sync::atomic::Ordering::Relaxed) {
            anyhow::bail!("interrupted");
        }
        let s = self.scenario.with_law(self.law(&bw))?;
        let input = DesignInput::from_scenario(&s)?;
        let lp = SampledLoop::of(&input, &input.followers[0]);
        let (rho, worst) = corners(&input.params)
            .into_iter()
            .map(|p| (lp.radius(&p), p))
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .expect("16 corners");
        let mut c = Candidate {
            observer_rad_per_s: bw.omega_o,
            surface_rad_per_s: bw.omega_c,
            filter_rad_per_s: bw.omega_f,
            spectral_radius: rho,
            phase_margin_deg: None,
            rms_jerk_mps3: None,
            on_limit_share: None,
            max_abs_error_m: None,
            settle_max_abs_error_m: None,
            status: None,
            verdict: Verdict::Unstable,
            cost: UNSTABLE_COST + (rho - 1.0).clamp(0.0, 1e3),
        };
        if rho.is_nan() || rho >= 1.0 {
            return Ok(self.keep(c));
        }
        c.phase_margin_deg = phase_margin(&Linear::of(&lp, &worst)).degrees;
        let row = self.simulate(&s)?;
        // The run's comfort figures (record::comfort); a follower without a figure is the worst.
        let worst = |of: fn(&crate::record::comfort::Comfort) -> Option<f64>| {
            row.followers
                .iter()
                .map(|f| {
                    of(&f.comfort)
                        .filter(|x| !x.is_nan())
                        .unwrap_or(f64::INFINITY)
                })
                .fold(0.0, f64::max)
        };
        let jerk = worst(|c| c.rms_jerk_mps3);
        // A law without limits of its own is never on them.
        let on = worst(|c| c.on_law_limits_share.or(c.rms_force_n.map(|_| 0.0)));
        let o = &s.sections.objectives;
        let (e, settle) = (row.worst_error_m(), row.worst_settle_error_m());
        let excess = |x: f64| {
            if x.is_nan() {
                1e4
            } else {
                (x - 1.0).clamp(0.0, 1e4)
            }
        };
        let bad = matches!(row.status, Status::Collided | Status::Failed);
        c.cost = jerk.min(1e6) / JERK_REF
            + on / MAX_ON_LIMIT
            + excess(settle / o.eps_m)
            + excess(e / o.delta_m)
            + if bad { 10.0 } else { 0.0 };
        c.verdict = if on > MAX_ON_LIMIT {
            Verdict::OnLimits
        } else if bad || !row.delta_held() || !row.eps_held() {
            Verdict::MissesObjectives
        } else {
            Verdict::Accepted
        };
        c.rms_jerk_mps3 = Some(jerk);
        c.on_limit_share = Some(on);
        c.max_abs_error_m = Some(e);
        c.settle_max_abs_error_m = Some(settle);
        c.status = Some(row.status);
        Ok(self.keep(c))
    }

    fn keep(&self, c: Candidate) -> f64 {
        let cost = c.cost;
        self.candidates.lock().expect("candidates").push(c);
        cost
    }

    /// One pure run of `s` with its trace in `work`: its row, with each follower's comfort.
    fn simulate(&self, s: &Scenario) -> anyhow::Result<RunRow> {
        let _ = std::fs::remove_dir_all(&self.work);
        std::fs::create_dir_all(&self.work)
            .with_context(|| format!("creating {}", self.work.display()))?;
        let opts = crate::runner::RunOptions {
            stop: self.stop.clone(),
            ..crate::runner::RunOptions::into_dir(&self.work)
        };
        let mut transport =
            crate::transport::local::LocalTransport::new(crate::assemble::onboard(s));
        let mut world = crate::world::pure::PureWorld::new(std::slice::from_ref(s))?;
        let result = crate::runner::run(s, &mut world, &mut transport, &opts)?;
        let point = Point {
            run: 0,
            seed: s.run.seed,
            settings: vec![],
        };
        let row = RunRow::new(
            &point,
            s,
            crate::sweep::row::Ended::Ran(&result.summary, &result.figures),
        );
        Ok(row)
    }

    /// The grid, then `max_iters` Nelder-Mead iterations from its best point.
    pub fn run(self, max_iters: u64) -> anyhow::Result<BandwidthOutcome> {
        let mut best = (f64::INFINITY, [0.0; 3]);
        for &o in &GRID_OBSERVER {
            for &c in &GRID_SURFACE {
                let bw = Bandwidths {
                    omega_o: o,
                    omega_c: c,
                    omega_f: DEFAULT_FILTER_RATIO * c,
                };
                let cost = self.evaluate(bw)?;
                if cost < best.0 {
                    best = (cost, [o.ln(), c.ln(), bw.omega_f.ln()]);
                }
            }
        }
        let x0 = best.1.to_vec();
        let simplex: Vec<Vec<f64>> = std::iter::once(x0.clone())
            .chain((0..3).map(|j| {
                let mut x = x0.clone();
                x[j] += 0.5;
                x
            }))
            .collect();
        let solver = NelderMead::new(simplex).with_sd_tolerance(1e-3)?;
        Executor::new(Problem { tuner: &self }, solver)
            .configure(|s| s.max_iters(max_iters))
            .run()?;
        let _ = std::fs::remove_dir_all(&self.work);
        let candidates = self.candidates.into_inner().expect("candidates");
        Ok(outcome(self.path.display().to_string(), candidates))
    }
}

/// The best candidates and the frontier of `candidates`.
pub fn outcome(scenario: String, candidates: Vec<Candidate>) -> BandwidthOutcome {
    let by_cost = |want: &dyn Fn(&Candidate) -> bool| {
        (0..candidates.len())
            .filter(|&k| want(&candidates[k]))
            .min_by(|&a, &b| candidates[a].cost.total_cmp(&candidates[b].cost))
    };
    let best_accepted = by_cost(&|c| c.verdict == Verdict::Accepted);
    let best = by_cost(&|_| true).unwrap_or(0);
    let key = |c: &Candidate| {
        [
            c.rms_jerk_mps3.unwrap_or(f64::INFINITY),
            c.on_limit_share.unwrap_or(f64::INFINITY),
            c.settle_max_abs_error_m.unwrap_or(f64::INFINITY),
        ]
    };
    let mut frontier: Vec<usize> = (0..candidates.len())
        .filter(|&k| candidates[k].rms_jerk_mps3.is_some())
        .filter(|&k| {
            let me = key(&candidates[k]);
            !candidates.iter().any(|o| {
                let them = key(o);
                them.iter().zip(&me).all(|(t, m)| t <= m) && them != me
            })
        })
        .collect();
    frontier.sort_by(|&a, &b| key(&candidates[a])[0].total_cmp(&key(&candidates[b])[0]));
    frontier.dedup_by(|a, b| key(&candidates[*a]) == key(&candidates[*b]));
    BandwidthOutcome {
        scenario,
        candidates,
        best_accepted,
        best,
        frontier,
    }
}

struct Problem<'a> {
    tuner: &'a BandwidthTuner,
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        let [o, c, f] = [x[0], x[1], x[2]].map(|v| v.clamp(-5.0, 12.0).exp());
        self.tuner.evaluate(Bandwidths {
            omega_o: o,
            omega_c: c,
            omega_f: f,
        })
    }
}

/// The frontier table, one line per candidate of `rows`.
pub fn table(o: &BandwidthOutcome, rows: &[usize]) -> String {
    use std::fmt::Write;
    let mut s = String::from(
        "  omega_o  omega_c  omega_f   radius   PM deg  RMS jerk  on-limit  max|e| m  settle m  verdict\n",
    );
    let opt = |x: Option<f64>, p: usize| x.map_or("-".to_string(), |x| format!("{x:.p$}"));
    for &k in rows {
        let c = &o.candidates[k];
        let _ = writeln!(
            s,
            "  {:>7.2} {:>8.3} {:>8.3} {:>8.5} {:>8} {:>9} {:>9} {:>9} {:>9}  {:?}",
            c.observer_rad_per_s,
            c.surface_rad_per_s,
            c.filter_rad_per_s,
            c.spectral_radius,
            opt(c.phase_margin_deg, 1),
            opt(c.rms_jerk_mps3, 2),
            opt(c.on_limit_share.map(|x| 100.0 * x), 1),
            opt(c.max_abs_error_m, 3),
            opt(c.settle_max_abs_error_m, 3),
            c.verdict
        );
    }
    s
}

/// Writes bandwidth_tune.json and frontier.csv into `out`.
pub fn write(out: &Path, o: &BandwidthOutcome) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    super::write_atomic(
        &out.join("bandwidth_tune.json"),
        serde_json::to_string_pretty(o)?.as_bytes(),
    )?;
    let mut w = csv::Writer::from_path(out.join("frontier.csv"))?;
    for &k in &o.frontier {
        w.serialize(&o.candidates[k])?;
    }
    w.flush()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unstable_candidate_is_rejected_without_a_run() {
        // 50 ms of input delay: surfaces at 20 rad/s and the observer at 2000 rad/s diverge.
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("sumo_scenarios/real_car/delay_050ms.toml");
        let s = Scenario::load(&path).unwrap();
        let work = std::env::temp_dir().join(format!("bw_tune_test_{}", std::process::id()));
        let t = BandwidthTuner::new(&path, s, work, Arc::default());
        let cost = t
            .evaluate(Bandwidths {
                omega_o: 2000.0,
                omega_c: 20.0,
                omega_f: 100.0,
            })
            .unwrap();
        let c = t.candidates.into_inner().unwrap();
        assert_eq!(c[0].verdict, Verdict::Unstable, "{:?}", c[0]);
        assert!(c[0].spectral_radius >= 1.0);
        assert!(
            c[0].rms_jerk_mps3.is_none(),
            "an unstable candidate was simulated"
        );
        assert!(cost >= UNSTABLE_COST);
        let o = outcome("s".into(), c);
        assert_eq!(o.best_accepted, None);
        assert!(o.frontier.is_empty());
    }
}
