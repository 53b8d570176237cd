//! `platoon design --tune`: a Nelder-Mead search (argmin) over et_eso_dsc's gains for a
//! scenario's actuator, parameter box and objectives. Unlike the rest of design/, this runs
//! simulations (the pure model, through the sweep engine's `run_scenario`) and journals every
//! evaluated candidate (`journal`), so that a rerun replays the deterministic search from the
//! cache. The scenario's actuator-aware options (limits, delay, discretisation) are kept as written.
//! Each candidate is the checked scenario with the gains set (`Scenario::with_law`, which refuses
//! what the file would), and each of its runs that candidate redrawn from the run's seed and box.
//!
//! Searched: ln k1, ln k2, ln k3, ln kappa1, ln kappa2, ln l in [`GAINS`]'s ranges; h1, h2, b_hat
//! and trigger_threshold_n stay as in the scenario (h1, h2 only rescale the surfaces whose
//! bandwidths k1..kappa2 set, b_hat is the model's nominal input gain, M trades triggers against
//! observer error and is not part of the stability question).
//!
//! Cost of a candidate, from the worst max|e| E over the run and the worst settle-window max|e| S
//! over every corner run and Monte Carlo draw, and k runs that collided or failed:
//!   v = min(1e4, max(0, S/eps - 1)) + min(1e4, max(0, E/delta - 1)) + 10 k;
//!   v > 0 (infeasible): cost = 1 + v + max(0, rho - 1), rho the worst corner's spectral radius;
//!   v = 0, rho >= 1:   cost = rho - 1 (in [0, 1));
//!   v = 0, rho < 1:    cost = -(worst corner's delay margin, s).
//! The corner runs set every follower's m, c, mu, tau to the corner (degenerate bounds) and, by
//! default, the disturbance to its worst end (largest amplitudes, slowest decay, fastest sine);
//! `--corner-disturbance drawn` leaves it to the corner run's seed. The draws sample the whole box.
//! A candidate outside the ranges is clamped onto them and pays its ln-distance outside.

pub mod bandwidth;
pub mod journal;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::Context;
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::discrete::{corners, delay_margin, SampledLoop};
use super::DesignInput;
use crate::core::law::et_eso_dsc::{EtEsoDscSpec, LawActuatorSpec};
use crate::core::LawSpec;
use crate::error::InputError;
use crate::runner::RunOptions;
use crate::scenario::file::VehicleSection;
use crate::scenario::Scenario;
use crate::sweep::execute::run_scenario;
use crate::sweep::{Backend, Point, RunRow, Status};

/// One searched gain: its scenario key under `[controller]` and its range.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Gain {
    pub key: &'static str,
    pub lo: f64,
    pub hi: f64,
}

/// The searched gains, each in log space over [lo, hi].
pub const GAINS: [Gain; 6] = [
    Gain {
        key: "k1",
        lo: 0.05,
        hi: 10.0,
    },
    Gain {
        key: "k2",
        lo: 0.05,
        hi: 20.0,
    },
    Gain {
        key: "k3",
        lo: 5.0,
        hi: 5000.0,
    },
    Gain {
        key: "kappa1",
        lo: 0.002,
        hi: 1.0,
    },
    Gain {
        key: "kappa2",
        lo: 0.0005,
        hi: 0.5,
    },
    Gain {
        key: "l",
        lo: 20.0,
        hi: 10000.0,
    },
];

/// The largest excess of S/eps or E/delta the cost counts (a diverged run has no figures).
const MAX_EXCESS: f64 = 1e4;

/// The initial simplex's step from the scenario's gains, ln units (about a factor 2).
const SIMPLEX_STEP: f64 = 0.7;

/// The corner runs of a candidate: the 2^4 corners of (m, c, mu, tau).
pub const CORNERS: u64 = 16;

/// The most Monte Carlo draws per candidate: 10 000 draws see a 1-in-10 000 failure of the box,
/// and cost about 10 000 runs per candidate.
pub const MAX_MC_DRAWS: u64 = 10_000;

/// The most Nelder-Mead iterations: six gains converge (or stall) in a few hundred.
pub const MAX_ITERS: u64 = 1_000;

/// The most simulations at once: each is one pure run of a few MB; threads beyond the cores
/// only share them.
pub const MAX_JOBS: u64 = 256;

/// The most runs a search may hold (at most evaluations times runs each): every run's figures
/// stay in memory and in the journal, a few hundred bytes each, so about 3 GB at the most.
pub const MAX_RUNS: u64 = 10_000_000;

/// What a search costs, worked out before it starts: its candidate evaluations, the runs of
/// each, and how long one run takes (measured by [`probe_run_s`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Candidate evaluations a search of this length typically makes.
    pub evaluations: u64,
    /// The most it can make.
    pub most_evaluations: u64,
    /// Runs per evaluation (corners and draws).
    pub runs_each: u64,
    /// Runs at once.
    pub threads: u64,
    /// Wall time of one run, s.
    pub run_s: f64,
}

impl Estimate {
    /// A Nelder-Mead search over `dims` parameters: dims + 1 evaluations for the simplex, then
    /// per iteration a reflection and, about every other time, an expansion or a contraction
    /// (about 2), at most 2 + dims (a shrink re-evaluates every vertex but the best).
    pub fn nelder_mead(dims: u64, iters: u64, runs_each: u64, threads: u64, run_s: f64) -> Self {
        Self {
            evaluations: dims + 1 + 2 * iters,
            most_evaluations: dims + 1 + (2 + dims) * iters,
            runs_each,
            threads: threads.clamp(1, runs_each.max(1)),
            run_s,
        }
    }

    /// The most runs the search can make.
    pub fn most_runs(&self) -> u64 {
        self.most_evaluations.saturating_mul(self.runs_each)
    }

    /// The typical wall time, s: each evaluation's runs in rounds of `threads`.
    pub fn seconds(&self) -> f64 {
        let rounds = self.runs_each.div_ceil(self.threads);
        (self.evaluations * rounds) as f64 * self.run_s
    }

    /// "about N candidate evaluations (at most M) x R runs ≈ T min (one run X s, K at once)".
    pub fn line(&self) -> String {
        format!(
            "about {} candidate evaluations (at most {}) x {} runs each ≈ {:.1} min (one run {:.3} s, measured; {} at once)",
            self.evaluations,
            self.most_evaluations,
            self.runs_each,
            self.seconds() / 60.0,
            self.run_s,
            self.threads
        )
    }
}

/// The wall time of one pure run of the scenario as written at `seed` (no trace), s: the probe
/// behind [`Estimate::run_s`].
pub fn probe_run_s(s: &Scenario, seed: u64) -> anyhow::Result<f64> {
    let started = std::time::Instant::now();
    let run = RunSpec {
        label: String::new(),
        seed,
        vehicles: s.vehicles.bounds.clone(),
    };
    let row = run.simulate(s, Arc::default())?;
    anyhow::ensure!(row.is_some(), "the probe run was interrupted");
    Ok(started.elapsed().as_secs_f64())
}

/// One run of every candidate: its label in the journal, its seed and its vehicle box.
struct RunSpec {
    label: String,
    seed: u64,
    vehicles: VehicleSection,
}

impl RunSpec {
    /// Candidate `s` redrawn from this run's seed and box, run on the pure model without a
    /// trace; None when it was interrupted.
    fn simulate(&self, s: &Scenario, stop: Arc<AtomicBool>) -> anyhow::Result<Option<RunRow>> {
        let run = s.redrawn(self.seed, &self.vehicles)?;
        let point = Point {
            run: 0,
            seed: self.seed,
            settings: Vec::new(),
        };
        run_scenario(&run, &point, Backend::Pure, &RunOptions::in_memory(stop))
    }
}

/// What the command line asks of a tune.
#[derive(Clone, Debug)]
pub struct Request {
    pub scenario: PathBuf,
    pub out: PathBuf,
    /// Seeds the corner runs (their sensor noise), the Monte Carlo draws and the initial simplex.
    pub seed: Option<u64>,
    /// Nelder-Mead iterations.
    pub max_iters: u64,
    /// Monte Carlo draws per candidate (seeds seed+1 ..= seed+draws).
    pub mc_draws: u64,
    pub jobs: usize,
    pub resume: bool,
    /// How the corner runs take the disturbance box.
    pub corner_disturbance: CornerDisturbance,
}

/// How the corner runs take `[vehicles.disturbance]`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CornerDisturbance {
    /// At its worst end: largest amplitudes, slowest decay, fastest sine
    Worst,
    /// As the corner run's seed draws it from the box
    Drawn,
}

/// The worst follower's figures of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunFigures {
    /// "corner m=... c=... mu=... tau=..." or "draw seed N".
    pub label: String,
    pub seed: u64,
    pub status: Status,
    pub reason: String,
    pub max_abs_error_m: f64,
    pub settle_max_abs_error_m: f64,
    pub min_gap_m: f64,
    /// The smallest over the followers of 1 - triggers / samples.
    pub updates_saved_share: Option<f64>,
    pub delta_held: bool,
    pub eps_held: bool,
}

/// One evaluated candidate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// The gains simulated (clamped onto the ranges), in [`GAINS`] order.
    pub gains: Vec<f64>,
    pub cost: f64,
    /// Every corner run and Monte Carlo draw held delta and eps without collision.
    pub feasible: bool,
    /// The worst corner's spectral radius at the scenario's delays.
    pub spectral_radius: f64,
    /// The worst corner's delay margin, s; computed for feasible candidates and the result only.
    pub delay_margin_s: Option<f64>,
    pub corners: Vec<RunFigures>,
    pub draws: Vec<RunFigures>,
}

impl Evaluation {
    /// Every run, corners first.
    pub fn runs(&self) -> impl Iterator<Item = &RunFigures> {
        self.corners.iter().chain(&self.draws)
    }
}

/// The search problem: the scenario, its corner and draw grids, the cache and the journal.
pub struct Tuner {
    path: PathBuf,
    /// The checked scenario, drawn from the tune's seed.
    scenario: Scenario,
    seed: u64,
    mc_draws: u64,
    corner_disturbance: CornerDisturbance,
    /// Every candidate's runs: the corners, then the draws.
    runs: Vec<RunSpec>,
    pool: rayon::ThreadPool,
    cache: Mutex<journal::Cache>,
    journal: Mutex<journal::Writer>,
    stop: Arc<AtomicBool>,
    /// Evaluations done, and replayed from the journal.
    pub evaluated: AtomicU64,
    pub replayed: AtomicU64,
    best: Mutex<f64>,
    bar: indicatif::ProgressBar,
}

/// The tune's result.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    pub scenario: String,
    pub seed: u64,
    pub mc_draws: u64,
    pub corner_disturbance: CornerDisturbance,
    pub max_iters: u64,
    pub iterations: u64,
    pub evaluations: u64,
    pub replayed: u64,
    pub ranges: Vec<Gain>,
    pub start: Evaluation,
    pub best: Evaluation,
    /// The corners' delay margins of the best candidate, s (None: unstable at the scenario's delay).
    pub best_corner_margins_s: Vec<Option<f64>>,
    /// The plant's input delay, s.
    pub plant_delay_s: f64,
    pub delta_m: f64,
    pub eps_m: f64,
}

/// Checks the scenario: et_eso_dsc for every follower from `[controller]`, a virtual leader,
/// and a pure-model world (the search's runs; no manoeuvre that needs SUMO).
pub fn check_scenario(path: &Path) -> Result<(String, Scenario), InputError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| InputError::new(path, "(file)", format!("cannot read: {e}")))?;
    let s = Scenario::parse(path, &text)?;
    DesignInput::from_scenario(&s)?;
    crate::world::pure::PureWorld::new(std::slice::from_ref(&s))?;
    if !s.sections.controller_override.is_empty() {
        return Err(InputError::new(
            path,
            "controller_override",
            "--tune sets [controller]'s gains for every follower: remove the overrides",
        ));
    }
    Ok((text, s))
}

/// The scenario's gains in [`GAINS`] order.
fn scenario_gains(s: &Scenario) -> [f64; 6] {
    GAINS.map(|g| {
        let mut live = s.sections.controller.tunable_gains().into_iter();
        live.find_map(|(n, x)| (n.as_str() == g.key).then_some(x))
            .expect("an et_eso_dsc law: checked by check_scenario")
    })
}

/// The gains of ln-space point `x`, clamped onto the ranges, and its ln-distance outside them.
pub fn gains_of(x: &[f64]) -> (Vec<f64>, f64) {
    let mut outside = 0.0;
    let g = x
        .iter()
        .zip(GAINS)
        .map(|(&xi, g)| {
            let (lo, hi) = (g.lo.ln(), g.hi.ln());
            let c = if xi.is_nan() { lo } else { xi.clamp(lo, hi) };
            outside += (xi - c).abs();
            c.exp()
        })
        .collect();
    (g, outside)
}

/// `x` as labels and messages write it: Rust's shortest round-trip form, always with a point.
fn value(x: f64) -> String {
    format!("{x:?}")
}

/// The 16 corner runs at `seed`: every corner of (m, c, mu, tau) as a degenerate box (the mass
/// outermost, tau innermost) and, with `CornerDisturbance::Worst`, the disturbance at its worst
/// end; then the draws at seed+1 ..= seed+draws in the box `v` itself.
fn run_specs(v: &VehicleSection, how: CornerDisturbance, seed: u64, draws: u64) -> Vec<RunSpec> {
    let mut at = v.clone();
    let d = &mut at.disturbance;
    match how {
        CornerDisturbance::Worst => {
            d.decay_amplitude_mps3 = [d.decay_amplitude_mps3[1]; 2];
            d.decay_rate_per_s = [d.decay_rate_per_s[0]; 2];
            d.sine_amplitude_mps3 = [d.sine_amplitude_mps3[1]; 2];
            d.sine_freq_rad_per_s = [d.sine_freq_rad_per_s[1]; 2];
        }
        CornerDisturbance::Drawn => {}
    }
    let mut runs = Vec::with_capacity((CORNERS + draws) as usize);
    for m in v.mass_kg {
        for c in v.air_drag_kg_per_m {
            for mu in v.rolling_resistance {
                for tau in v.inertial_delay_s {
                    let vehicles = VehicleSection {
                        mass_kg: [m; 2],
                        air_drag_kg_per_m: [c; 2],
                        rolling_resistance: [mu; 2],
                        inertial_delay_s: [tau; 2],
                        ..at.clone()
                    };
                    let (m, c, mu, tau) = (value(m), value(c), value(mu), value(tau));
                    runs.push(RunSpec {
                        label: format!("corner m={m} c={c} mu={mu} tau={tau}"),
                        seed,
                        vehicles,
                    });
                }
            }
        }
    }
    runs.extend((1..=draws).map(|k| RunSpec {
        label: format!("draw seed {}", seed.wrapping_add(k)),
        seed: seed.wrapping_add(k),
        vehicles: v.clone(),
    }));
    runs
}

/// The worst follower's figures of a run.
fn figures(label: String, row: &RunRow, samples: f64) -> RunFigures {
    let f = &row.followers;
    RunFigures {
        label,
        seed: row.seed,
        status: row.status,
        reason: row.reason.clone(),
        max_abs_error_m: row.worst_error_m(),
        settle_max_abs_error_m: row.worst_settle_error_m(),
        min_gap_m: f
            .iter()
            .map(|f| f.min_gap_m.unwrap_or(f64::NEG_INFINITY))
            .fold(f64::INFINITY, f64::min),
        updates_saved_share: f
            .iter()
            .map(|f| f.triggers.map(|n| 1.0 - n as f64 / samples))
            .try_fold(f64::INFINITY, |m, x| x.map(|x| m.min(x))),
        delta_held: row.delta_held(),
        eps_held: row.eps_held(),
    }
}

impl Tuner {
    /// The tuner of `req`'s scenario, with its journal opened (replayed with `resume`).
    pub fn new(req: &Request, stop: Arc<AtomicBool>, progress: bool) -> anyhow::Result<Self> {
        let (text, scenario) = check_scenario(&req.scenario)?;
        refuse_bandwidths(&req.scenario, &text)?;
        let seed = req.seed.unwrap_or(scenario.run.seed);
        let header = journal::Header {
            scenario_fingerprint: scenario.fingerprint(),
            objectives: serde_json::to_value(&scenario.sections.objectives)?,
            seed,
            mc_draws: req.mc_draws,
            corner_disturbance: req.corner_disturbance,
            ranges: GAINS
                .iter()
                .map(|g| (g.key.to_string(), g.lo, g.hi))
                .collect(),
            program_version: env!("CARGO_PKG_VERSION").to_string(),
        };
        let (writer, cache) = journal::open(&req.out, &header, req.resume)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(req.jobs)
            .build()
            .context("starting the tune's threads")?;
        let bar = if progress {
            let b = indicatif::ProgressBar::new_spinner();
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed_precise} {spinner} {pos} candidates, {msg}",
                )
                .expect("static template"),
            );
            b.enable_steady_tick(std::time::Duration::from_millis(200));
            b
        } else {
            indicatif::ProgressBar::hidden()
        };
        let v = &scenario.vehicles.bounds;
        Ok(Self {
            path: req.scenario.clone(),
            runs: run_specs(v, req.corner_disturbance, seed, req.mc_draws),
            scenario: scenario.redrawn(seed, v)?,
            seed,
            mc_draws: req.mc_draws,
            corner_disturbance: req.corner_disturbance,
            pool,
            cache: Mutex::new(cache),
            journal: Mutex::new(writer),
            stop,
            evaluated: AtomicU64::new(0),
            replayed: AtomicU64::new(0),
            best: Mutex::new(f64::INFINITY),
            bar,
        })
    }

    /// The scenario with `gains` as `[controller]`'s, validated again: the law refuses what it
    /// would refuse in the file, and the error names the candidate.
    fn candidate_scenario(&self, gains: &[f64]) -> Result<Scenario, InputError> {
        let LawSpec::EtEsoDsc(law) = self.scenario.sections.controller else {
            unreachable!("checked by check_scenario")
        };
        let law = LawSpec::EtEsoDsc(with_gains(law, gains));
        self.scenario.with_law(law).map_err(|e| {
            let at: Vec<String> = GAINS
                .iter()
                .zip(gains)
                .map(|(g, &x)| format!("controller.{}={}", g.key, value(x)))
                .chain(std::iter::once(format!("seed {}", self.seed)))
                .collect();
            InputError {
                reason: format!("{} (with {})", e.reason, at.join(", ")),
                ..e
            }
        })
    }

    /// The sampled loop of candidate `s` and the design input it comes from.
    fn sampled_loop(s: &Scenario) -> anyhow::Result<(SampledLoop, DesignInput)> {
        let input = DesignInput::from_scenario(s)?;
        let lp = SampledLoop::of(&input, &input.followers[0]);
        Ok((lp, input))
    }

    /// The delay margin of every corner of the box, s.
    pub fn corner_margins(&self, gains: &[f64]) -> anyhow::Result<Vec<Option<f64>>> {
        let (lp, input) = Self::sampled_loop(&self.candidate_scenario(gains)?)?;
        let box_corners = corners(&input.params);
        Ok(self.pool.install(|| {
            box_corners
                .par_iter()
                .map(|p| delay_margin(&lp, p).map(|m| m.seconds))
                .collect()
        }))
    }

    /// Simulates `gains` at every corner and every draw and scores them.
    pub fn evaluate(&self, gains: Vec<f64>, outside: f64) -> anyhow::Result<Evaluation> {
        let candidate = self.candidate_scenario(&gains)?;
        let (lp, input) = Self::sampled_loop(&candidate)?;
        let box_corners = corners(&input.params);
        let samples = (self.scenario.run.duration_s / input.control_period_s).round() + 1.0;
        let (runs, radii) = self.pool.install(|| {
            let runs = self.simulate(&candidate, samples);
            let radii: Vec<f64> = box_corners.par_iter().map(|p| lp.radius(p)).collect();
            (runs, radii)
        });
        let runs = runs?;
        let rho = radii.iter().copied().fold(0.0, f64::max);
        let (cost, feasible, margin) = self.score(&gains, &runs, rho)?;
        let (corners, draws) = runs.split_at(CORNERS as usize);
        Ok(Evaluation {
            gains,
            cost: cost + outside,
            feasible,
            spectral_radius: rho,
            delay_margin_s: margin,
            corners: corners.to_vec(),
            draws: draws.to_vec(),
        })
    }

    /// Every run of candidate `s` (`samples` control samples each), on the pool's threads.
    fn simulate(&self, s: &Scenario, samples: f64) -> anyhow::Result<Vec<RunFigures>> {
        self.runs
            .par_iter()
            .with_max_len(1)
            .map(|run| {
                let row = run
                    .simulate(s, self.stop.clone())?
                    .ok_or_else(|| anyhow::anyhow!("interrupted"))?;
                Ok(figures(run.label.clone(), &row, samples))
            })
            .collect()
    }

    /// The cost of `gains` (the module's doc) from their runs and worst corner radius `rho`,
    /// whether they are feasible, and the worst corner's delay margin when it was computed.
    fn score(
        &self,
        gains: &[f64],
        runs: &[RunFigures],
        rho: f64,
    ) -> anyhow::Result<(f64, bool, Option<f64>)> {
        let o = &self.scenario.sections.objectives;
        let worst = |f: fn(&RunFigures) -> f64| runs.iter().map(f).fold(0.0, f64::max);
        let (e, s) = (
            worst(|r| r.max_abs_error_m),
            worst(|r| r.settle_max_abs_error_m),
        );
        let bad = runs
            .iter()
            .filter(|r| matches!(r.status, Status::Collided | Status::Failed))
            .count() as f64;
        let excess = |x: f64| (x - 1.0).clamp(0.0, MAX_EXCESS);
        let v = excess(s / o.eps_m) + excess(e / o.delta_m) + 10.0 * bad;
        let v = if v.is_nan() { 2.0 * MAX_EXCESS } else { v };
        if v != 0.0 {
            return Ok((1.0 + v + (rho - 1.0).max(0.0), false, None));
        }
        if rho.is_nan() || rho >= 1.0 {
            return Ok(((rho - 1.0).min(0.999), true, None));
        }
        let m = self.corner_margins(gains)?;
        let worst = m
            .iter()
            .map(|x| x.unwrap_or(0.0))
            .fold(f64::INFINITY, f64::min);
        Ok((-worst, true, Some(worst)))
    }

    /// The evaluation of ln-space point `x`: from the cache, or simulated and journalled.
    pub fn candidate(&self, x: &[f64]) -> anyhow::Result<Evaluation> {
        let key = journal::key(x);
        let cached = self.cache.lock().expect("cache").get(&key).cloned();
        let e = match cached {
            Some(e) => {
                self.replayed.fetch_add(1, Ordering::Relaxed);
                e
            }
            None => {
                if self.stop.load(Ordering::Relaxed) {
                    anyhow::bail!("interrupted");
                }
                let (gains, outside) = gains_of(x);
                let e = self.evaluate(gains, outside)?;
                self.journal.lock().expect("journal").append(x, &e)?;
                self.cache.lock().expect("cache").insert(key, e.clone());
                self.evaluated.fetch_add(1, Ordering::Relaxed);
                e
            }
        };
        let mut best = self.best.lock().expect("best");
        *best = best.min(e.cost);
        self.bar.inc(1);
        self.bar.set_message(format!(
            "best cost {:.4}, last: settle max|e| {:.3} m",
            *best,
            e.runs()
                .map(|r| r.settle_max_abs_error_m)
                .fold(0.0, f64::max)
        ));
        Ok(e)
    }

    /// The initial simplex: the scenario's gains and one vertex per gain, stepped by
    /// +-SIMPLEX_STEP times a seeded factor in [0.5, 1].
    pub fn simplex(&self) -> Vec<Vec<f64>> {
        let x0: Vec<f64> = gains_of(&scenario_gains(&self.scenario).map(f64::ln))
            .0
            .iter()
            .map(|g| g.ln())
            .collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed);
        let mut out = vec![x0.clone()];
        for (j, g) in GAINS.iter().enumerate() {
            let mut x = x0.clone();
            let step = SIMPLEX_STEP * rng.random_range(0.5..=1.0);
            // Step towards the middle of the range, so that the vertex stays inside.
            let mid = 0.5 * (g.lo.ln() + g.hi.ln());
            x[j] += if x0[j] > mid { -step } else { step };
            out.push(x);
        }
        out
    }

    /// Runs the search, then the best candidate's corner margins.
    pub fn run(self, max_iters: u64) -> anyhow::Result<Outcome> {
        let simplex = self.simplex();
        let start = self.candidate(&simplex[0])?;
        let solver = NelderMead::new(simplex).with_sd_tolerance(1e-6)?;
        let problem = Problem { tuner: &self };
        let res = Executor::new(problem, solver)
            .configure(|s| s.max_iters(max_iters))
            .run()?;
        let state = res.state();
        let x = state
            .get_best_param()
            .cloned()
            .context("the search found no candidate")?;
        let iterations = state.get_iter();
        let mut best = self.candidate(&x)?;
        let margins = self.corner_margins(&best.gains)?;
        best.delay_margin_s = worst_margin(&margins);
        self.bar.finish_and_clear();
        let (_, input) = Self::sampled_loop(&self.candidate_scenario(&best.gains)?)?;
        let o = &self.scenario.sections.objectives;
        Ok(Outcome {
            scenario: self.path.display().to_string(),
            seed: self.seed,
            mc_draws: self.mc_draws,
            corner_disturbance: self.corner_disturbance,
            max_iters,
            iterations,
            evaluations: self.evaluated.load(Ordering::Relaxed),
            replayed: self.replayed.load(Ordering::Relaxed),
            ranges: GAINS.to_vec(),
            start,
            best,
            best_corner_margins_s: margins,
            plant_delay_s: input.plant_delay_periods as f64 * input.control_period_s,
            delta_m: o.delta_m,
            eps_m: o.eps_m,
        })
    }

    /// The scenario's `[controller]` with `gains` in, as a TOML snippet.
    pub fn snippet(&self, gains: &[f64]) -> String {
        snippet(&self.scenario, gains)
    }
}

/// The smallest corner margin; None when a corner is unstable at the scenario's delay.
fn worst_margin(m: &[Option<f64>]) -> Option<f64> {
    m.iter().try_fold(f64::INFINITY, |w, x| x.map(|x| w.min(x)))
}

/// `law` with `gains` (in [`GAINS`] order) as its k1, k2, k3, kappa1, kappa2 and l.
fn with_gains(law: EtEsoDscSpec, gains: &[f64]) -> EtEsoDscSpec {
    EtEsoDscSpec {
        k1: gains[0],
        k2: gains[1],
        k3: gains[2],
        kappa1: gains[3],
        kappa2: gains[4],
        l: gains[5],
        ..law
    }
}

/// A scenario that gives `[controller]` as bandwidths is refused: the search sets the full
/// gains, which the file may not give beside bandwidths (`--search bandwidths` searches those).
fn refuse_bandwidths(path: &Path, text: &str) -> Result<(), InputError> {
    let t: toml::Table = text.parse().unwrap_or_default();
    let given = t
        .get("controller")
        .and_then(|c| c.get("bandwidths"))
        .is_some();
    if given {
        return Err(InputError::new(
            path,
            "controller.bandwidths",
            "--tune searches the full gains (k1, k2, k3, kappa1, kappa2, l): give them instead \
             of bandwidths, or search the bandwidths with --search bandwidths",
        ));
    }
    Ok(())
}

/// `[controller]` and `[controller.actuator]` of `s` with `gains` set.
pub fn snippet(s: &Scenario, gains: &[f64]) -> String {
    let LawSpec::EtEsoDsc(law) = s.sections.controller else {
        unreachable!("checked by check_scenario")
    };
    let section = LawSpec::EtEsoDsc(EtEsoDscSpec {
        actuator: law.actuator.or(Some(LawActuatorSpec {
            max_traction_n: None,
            max_braking_n: None,
            max_traction_accel_mps2: None,
            max_braking_accel_mps2: None,
            input_delay_s: 0.0,
            predictor: false,
        })),
        ..with_gains(law, gains)
    });
    #[derive(Serialize)]
    struct Doc {
        controller: LawSpec,
    }
    toml::to_string(&Doc {
        controller: section,
    })
    .expect("a controller serialises")
}

struct Problem<'a> {
    tuner: &'a Tuner,
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        Ok(self.tuner.candidate(x)?.cost)
    }
}

/// Writes `bytes` to `path` through a temporary file in the same directory, renamed into place.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    use std::io::Write;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut tmp = tempfile::NamedTempFile::new_in(dir)
        .with_context(|| format!("creating a file in {}", dir.display()))?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gains_are_clamped_onto_their_ranges_and_pay_the_distance() {
        let inside: Vec<f64> = [0.8, 1.5, 300.0, 0.05, 0.01, 1200.0].map(f64::ln).to_vec();
        let (g, outside) = gains_of(&inside);
        assert_eq!(outside, 0.0);
        for (a, b) in g.iter().zip([0.8, 1.5, 300.0, 0.05, 0.01, 1200.0]) {
            assert!((a / b - 1.0).abs() < 1e-12, "{a} vs {b}");
        }
        let mut far = inside.clone();
        far[2] = 10000f64.ln() + 1.0;
        let (g, outside) = gains_of(&far);
        assert!((g[2] - 5000.0).abs() < 1e-9);
        assert!((outside - (1.0 + 2f64.ln())).abs() < 1e-12, "{outside}");
    }

    #[test]
    fn values_round_trip_through_toml_as_floats() {
        for x in [0.8, 300.0, 1.0 / 3.0, 1e-4, 12345.678901234567] {
            let v: toml_edit::Value = value(x).parse().unwrap();
            assert_eq!(v.as_float(), Some(x), "{}", value(x));
        }
    }

    #[test]
    fn the_estimate_counts_nelder_mead_evaluations_in_rounds_of_threads() {
        let e = Estimate::nelder_mead(6, 40, CORNERS + 4, 2, 0.1);
        assert_eq!((e.evaluations, e.most_evaluations), (87, 327));
        assert_eq!(e.most_runs(), 327 * 20);
        assert!((e.seconds() - 87.0 * 10.0 * 0.1).abs() < 1e-9);
        assert_eq!(Estimate::nelder_mead(3, 1, 1, 8, 1.0).threads, 1);
    }

    #[test]
    fn the_worst_margin_is_none_when_a_corner_is_unstable() {
        assert_eq!(worst_margin(&[Some(0.2), Some(0.1)]), Some(0.1));
        assert_eq!(worst_margin(&[Some(0.2), None]), None);
    }
}
