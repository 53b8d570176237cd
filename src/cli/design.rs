//! `platoon design <scenario>`: prints Lemma 1, Theorem 1 (C1-C3) and the discrete loop's
//! conditions for a scenario's gains; exit 0 when all hold, 1 when one fails, 2 for bad input.
//! `platoon design --tune <scenario>`: searches the gains (design::tune); exit 0 when the best
//! gains hold delta and eps everywhere, 1 when they do not, 2 for bad input.

use std::fmt::Write;
use std::path::PathBuf;

use clap::Args;

use crate::design::{evaluate, tune, Condition, DesignInput, Report};
use crate::scenario::Scenario;
use crate::sweep::Status;

/// `platoon design <scenario>`.
#[derive(Args, Debug, Clone)]
pub struct DesignArgs {
    /// Scenario file (TOML) whose followers run et_eso_dsc behind a virtual leader
    pub scenario: PathBuf,
    /// Print the report as JSON (one object per condition, with the bounds behind them)
    #[arg(long, conflicts_with = "tune")]
    pub json: bool,
    /// Time constant of the first-order low-pass the noise amplification is also reported through, s
    #[arg(long, default_value_t = crate::design::DEFAULT_LOW_PASS_S, value_parser = positive_seconds)]
    pub noise_low_pass_s: f64,
    /// Search the gains k1, k2, k3, kappa1, kappa2, l for the scenario (Nelder-Mead): maximise
    /// the worst corner's delay margin while delta and eps hold at every corner and Monte Carlo draw
    #[arg(long)]
    pub tune: bool,
    /// --tune: what is searched: the six gains (Nelder-Mead), or the bandwidths (a grid refined
    /// by Nelder-Mead, rejecting unstable and on-limit candidates, comfort in the cost)
    #[arg(long, requires = "tune", value_enum, default_value_t = Search::Gains)]
    pub search: Search,
    /// --tune: output directory for tune.toml, tune.json and journal.jsonl [default: runs/tune_<scenario name>]
    #[arg(long, requires = "tune")]
    pub out: Option<PathBuf>,
    /// --tune: seed of the corner runs, the Monte Carlo draws and the initial simplex [default: the scenario's run.seed]
    #[arg(long, requires = "tune")]
    pub seed: Option<u64>,
    /// --tune: Nelder-Mead iterations, 1 to 1000 (six gains converge or stall within a few
    /// hundred; each iteration costs about 2 candidates, at most 8)
    #[arg(long, requires = "tune", default_value_t = 40,
          value_parser = clap::value_parser!(u64).range(1..=tune::MAX_ITERS))]
    pub max_iters: u64,
    /// --tune: Monte Carlo draws of the scenario's parameter box per candidate, besides the 16
    /// corners, 0 to 10000 (each draw is one more run per candidate; 10000 draws see a
    /// 1-in-10000 failure); iterations x draws is bounded too, since every run's figures are kept
    #[arg(long, requires = "tune", default_value_t = 4,
          value_parser = clap::value_parser!(u64).range(..=tune::MAX_MC_DRAWS))]
    pub mc_draws: u64,
    /// --tune: the disturbance of the corner runs: at the box's worst end, or drawn by the seed
    #[arg(long, requires = "tune", value_enum, default_value_t = tune::CornerDisturbance::Worst)]
    pub corner_disturbance: tune::CornerDisturbance,
    /// --tune: replay the journal in --out and continue the search
    #[arg(long, requires = "tune")]
    pub resume: bool,
    /// --tune: simulations at once, 1 to 256 (each holds one pure run of a few MB; more than
    /// the cores gains nothing) [default: every core]
    #[arg(long, requires = "tune",
          value_parser = clap::value_parser!(u64).range(1..=tune::MAX_JOBS))]
    pub jobs: Option<u64>,
    /// --tune: no progress display, even on a terminal
    #[arg(long, requires = "tune")]
    pub quiet: bool,
}

/// What `--tune` searches.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Search {
    /// k1, k2, k3, kappa1, kappa2, l
    Gains,
    /// observer, surface and filter bandwidths
    Bandwidths,
}

/// Evaluates and prints the design report.
pub fn design(args: &DesignArgs) -> anyhow::Result<i32> {
    if args.tune {
        return tune(args);
    }
    let scenario = Scenario::load(&args.scenario)?;
    let input = DesignInput {
        low_pass_time_constant_s: args.noise_low_pass_s,
        ..DesignInput::from_scenario(&scenario)?
    };
    let report = evaluate(&input);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", text(&args.scenario, &input, &report));
    }
    Ok(if report.all_hold() { 0 } else { 1 })
}

fn positive_seconds(v: &str) -> Result<f64, String> {
    match v.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!("must be a positive number of seconds, got {v}")),
    }
}

/// A number to 6 significant digits, fixed or scientific by size.
fn num(x: f64) -> String {
    let a = x.abs();
    if !x.is_finite() {
        format!("{x}")
    } else if a == 0.0 || (1e-3..1e5).contains(&a) {
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        let fixed = format!("{x:.decimals$}");
        match fixed.contains('.') {
            true => fixed
                .trim_end_matches('0')
                .trim_end_matches('.')
                .to_string(),
            false => fixed,
        }
    } else {
        format!("{x:.5e}")
    }
}

/// The text report: bounds and their sources, per-follower constants, conditions, readings.
pub fn text(path: &std::path::Path, input: &DesignInput, r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "platoon design {}: {} followers, T = {} s, delta = {} m, eps = {} m\n",
        path.display(),
        input.followers.len(),
        input.control_period_s,
        input.delta,
        input.eps
    );
    s.push_str(&bounds_used(input, r));
    s.push_str(&per_follower(input, r));
    s.push_str(&conditions(input, r));
    s.push_str(&margins_and_noise(&r.discrete));
    let _ = writeln!(s, "\nReadings of the paper (typos and open choices):");
    for line in &r.readings {
        let _ = writeln!(s, "  - {line}");
    }
    s.push_str(&verdict(r));
    s
}

/// The bounds the conditions use, each with where it comes from.
fn bounds_used(input: &DesignInput, r: &Report) -> String {
    let mut s = String::new();
    let p = &input.params;
    let b0 = &r.bounds[0];
    let _ = writeln!(s, "Bounds used, and where they come from:");
    let rows = [
        (
            format!("b in [{}, {}]", num(b0.b_lo), num(b0.b_hi)),
            format!(
                "b = 1/(m tau), [vehicles] mass_kg = {:?} kg, inertial_delay_s = {:?} s (A3)",
                p.mass_kg, p.inertial_delay_s
            ),
        ),
        (
            format!("cb = {}", num(b0.cb_bar)),
            format!(
                "max{{(b_hi - b_hat)/b_hat, (b_hat - b_lo)/b_hat}}, b_hat = {} (follower 1)",
                input.followers[0].eso.b_hat
            ),
        ),
        (
            format!("sigma_1 = {} m/s^3", num(b0.sigma1)),
            "max|l1| + max|l3|, [vehicles.disturbance] (A2)".into(),
        ),
        (
            format!("sigma_2 = {} m/s^4", num(b0.sigma2)),
            "max|l1| max|l2| + max|l3| max|l4|, [vehicles.disturbance] (A2)".into(),
        ),
        (
            format!("v0bar = {} m/s", num(r.leader.v0_bar)),
            "|v_0(0)| + sum of |A| D/2 over [leader] manoeuvres (A1)".into(),
        ),
        (
            format!("u0bar = {} m/s^2", num(r.leader.u0_bar)),
            "max |a_des + tau_0 a_des'| over the run, sampled at T (A1)".into(),
        ),
        (
            format!("a0bar = {} m/s^2", num(r.leader.a0_bar)),
            "max{|a_0(0)|, u0bar}".into(),
        ),
        (
            format!(
                "c, mu, m, tau: c_hi = {}, mu_hi = {}, m_lo = {}, tau_lo = {}",
                p.air_drag_kg_per_m[1],
                p.rolling_resistance[1],
                p.mass_kg[0],
                p.inertial_delay_s[0]
            ),
            "[vehicles] bounds, worst end in each term (A3)".into(),
        ),
    ];
    for (what, from) in rows {
        let _ = writeln!(s, "  {what:<34} {from}");
    }
    s
}

/// Per follower, the constants on the proof's set Omega.
fn per_follower(input: &DesignInput, r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nPer follower, on the proof's set Omega (|e|, |z1|, |z2|, |eta1|, |eta2| <= delta):"
    );
    let _ = writeln!(
        s,
        "  {:>2} {:>8} {:>11} {:>11} {:>11} {:>8} {:>9} {:>11} {:>11} {:>11} {:>11} {:>11}",
        "i",
        "e(0) m",
        "u(0) N",
        "q_hat(0)",
        "e1bar",
        "vbar",
        "abar",
        "alpha3",
        "alpha4",
        "c1",
        "c2",
        "B N/s"
    );
    for (f, b) in input.followers.iter().zip(&r.bounds) {
        let _ = writeln!(
            s,
            "  {:>2} {:>8} {:>11} {:>11} {:>11} {:>8} {:>9} {:>11} {:>11} {:>11} {:>11} {:>11}",
            f.index,
            num(f.e0),
            num(f.u0),
            num(f.q_hat0),
            num(b.e1_bar),
            num(b.v_bar),
            num(b.a_bar),
            num(b.alpha3),
            num(b.alpha4),
            num(b.c1),
            num(b.c2),
            num(b.big_b)
        );
    }
    let _ = writeln!(
        s,
        "  u(0), q_hat(0): the law's first sample (s(0) = 0); e1bar from them (Lemma 1)."
    );
    s
}

/// Every condition, then how the discrete loop is linearised.
fn conditions(input: &DesignInput, r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nConditions (a per-follower condition shows its worst follower):"
    );
    let mut last: Option<&Condition> = None;
    for c in &r.conditions {
        s.push_str(&condition(c, last, input.followers.len()));
        last = Some(c);
    }
    let _ = writeln!(
        s,
        "  The discrete loop: one follower linearised at e = 0, v = v* = {} m/s (the leader's v_0(0)),\n  \
         the predecessor at v*, sigma = 0, plant RK4 at {} s over T under the held force, ESO and\n  \
         filters as src/core steps them, trigger time-triggered (every sample); stable iff radius < 1.\n  \
         The slow spacing modes sit near 1 - k T, so the radius is always close to 1 at small T;\n  \
         the largest stable T is the figure to read.",
        input.cruise_speed_mps, input.plant_step_s
    );
    s
}

/// The verdict line: every condition holds, or which fail.
fn verdict(r: &Report) -> String {
    let failed: Vec<&str> = r
        .conditions
        .iter()
        .filter(|c| !c.holds)
        .map(|c| c.name.as_str())
        .collect();
    if failed.is_empty() {
        "\nverdict: every condition holds\n".to_string()
    } else {
        format!(
            "\nverdict: {} of {} conditions fail: {}\n",
            failed.len(),
            r.conditions.len(),
            failed.join("; ")
        )
    }
}

/// Per follower with distinct gains, the worst corner's phase margin and noise amplification.
fn margins_and_noise(d: &crate::design::corners::DiscreteReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nPhase margin (loop broken at the plant input, at the scenario's delays) and noise\n\
         amplification (RMS force from white sensor noise of std {:?} per sample, through the\n\
         linearised loop; raw, and through a first-order low-pass of {} s on every channel),\n\
         worst corner:",
        d.noise_std, d.low_pass_time_constant_s
    );
    let mut followers: Vec<usize> = d.corners.iter().map(|c| c.follower).collect();
    followers.dedup();
    let channels = |n: &crate::design::response::NoiseAmplification| {
        n.per_channel_n
            .iter()
            .map(|(c, x)| format!("{c} {}", num(*x)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for i in followers {
        let of = || d.corners.iter().filter(move |c| c.follower == i);
        let pm = of()
            .filter_map(|c| c.phase_margin.degrees.map(|p| (p, c)))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let pm = pm.map_or("no gain crossover".to_string(), |(p, c)| {
            format!(
                "{} deg at {} rad/s (m = {} kg, tau = {} s)",
                num(p),
                num(c.phase_margin.crossover_rad_per_s.unwrap_or(f64::NAN)),
                c.mass_kg,
                c.inertial_delay_s
            )
        });
        let worst = |f: fn(
            &crate::design::corners::CornerRadius,
        ) -> &crate::design::response::NoiseAmplification| {
            of().map(f)
                .max_by(|a, b| a.total_n.total_cmp(&b.total_n))
                .cloned()
        };
        let _ = writeln!(s, "  follower {i}: phase margin {pm}");
        if let (Some(raw), Some(lp)) = (worst(|c| &c.noise_raw), worst(|c| &c.noise_low_pass)) {
            let _ = writeln!(
                s,
                "    noise RMS force raw {} N ({}); low-pass {} N ({})",
                num(raw.total_n),
                channels(&raw),
                num(lp.total_n),
                channels(&lp)
            );
        }
    }
    s
}

/// A condition's number; n/a where it has none (NaN).
fn shown(x: f64) -> String {
    if x.is_nan() {
        "n/a".into()
    } else {
        num(x)
    }
}

/// One condition: a line with the verdict, value and margin; then what it requires and where the
/// numbers come from, unless the previous condition said the same.
fn condition(c: &Condition, last: Option<&Condition>, n: usize) -> String {
    let mut s = String::new();
    let who = match c.follower {
        Some(i) if !c.per_follower_margin.is_empty() => format!("  (worst: follower {i} of {n})"),
        Some(i) if n > 1 => format!("  (follower {i})"),
        _ => String::new(),
    };
    let _ = writeln!(
        s,
        "  {:<5} {:<58} value {:>11}  margin {:>11}{who}",
        if c.holds { "holds" } else { "FAILS" },
        c.name,
        shown(c.value),
        shown(c.margin)
    );
    if last.is_none_or(|l| l.requires != c.requires) {
        let _ = writeln!(s, "{:8}requires: {}", "", c.requires);
    }
    if last.is_none_or(|l| l.note != c.note) {
        let _ = writeln!(s, "{:8}from: {}", "", c.note);
    }
    s
}

/// `platoon design --tune`: every check, the estimate, then the search into a prepared --out.
fn tune(args: &DesignArgs) -> anyhow::Result<i32> {
    use std::io::IsTerminal;
    let (_, scenario) = tune::check_scenario(&args.scenario)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| std::path::Path::new("runs").join(format!("tune_{}", scenario.name)));
    super::out::check_out(&out, "--out")?;
    let journal = out.join(tune::journal::FILE);
    if args.resume && !journal.is_file() {
        let why = format!("no journal to resume: {} does not exist", journal.display());
        return Err(crate::InputError::new(&journal, "--resume", why).into());
    }
    let seed = args.seed.unwrap_or(scenario.run.seed);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = args.jobs.map_or(cores, |n| n as usize);
    let estimate = estimate(args, &scenario, seed, jobs.min(cores))?;
    eprintln!("platoon: design --tune: {}", estimate.line());
    if !args.resume {
        super::out::prepare(&out)?;
    }
    if args.search == Search::Bandwidths {
        return tune_bandwidths(args, scenario, &out);
    }
    let req = tune::Request {
        scenario: args.scenario.clone(),
        out: out.clone(),
        seed: args.seed,
        max_iters: args.max_iters,
        mc_draws: args.mc_draws,
        jobs,
        resume: args.resume,
        corner_disturbance: args.corner_disturbance,
    };
    let progress = !args.quiet && std::io::stderr().is_terminal();
    let started = std::time::Instant::now();
    let tuner = tune::Tuner::new(&req, super::stop_flag(), progress)?;
    let snippet_of = |g: &[f64]| tune::snippet(&scenario, g);
    let outcome = match tuner.run(args.max_iters) {
        Ok(o) => o,
        Err(e) if e.to_string().contains("interrupted") => {
            eprintln!(
                "platoon: tune interrupted; the journal is in {}: rerun with --resume to continue",
                out.display()
            );
            return Ok(1);
        }
        Err(e) => return Err(e),
    };
    let snippet = snippet_of(&outcome.best.gains);
    tune::write_atomic(
        &out.join("tune.toml"),
        tune_header(&outcome, &snippet).as_bytes(),
    )?;
    let mut json = serde_json::to_string_pretty(&outcome)?;
    json.push('\n');
    tune::write_atomic(&out.join("tune.json"), json.as_bytes())?;
    print!("{}", tune_text(&outcome));
    println!(
        "wall time {:.1} s; wrote {}, {} and {}",
        started.elapsed().as_secs_f64(),
        out.join("tune.toml").display(),
        out.join("tune.json").display(),
        out.join(tune::journal::FILE).display()
    );
    Ok(if outcome.best.feasible { 0 } else { 1 })
}

/// The search's cost from one measured run: its evaluations, and the runs each makes on
/// `threads`; refused (exit 2) when it would hold more than `tune::MAX_RUNS` runs.
fn estimate(
    args: &DesignArgs,
    scenario: &Scenario,
    seed: u64,
    threads: usize,
) -> anyhow::Result<tune::Estimate> {
    // The bandwidth search runs its grid first, one run a candidate, then Nelder-Mead.
    let (dims, grid, runs_each, threads) = match args.search {
        Search::Gains => (6, 0, tune::CORNERS + args.mc_draws, threads as u64),
        Search::Bandwidths => (3, tune::bandwidth::GRID_POINTS, 1, 1),
    };
    let probe = |run_s| {
        let e = tune::Estimate::nelder_mead(dims, args.max_iters, runs_each, threads, run_s);
        tune::Estimate {
            evaluations: e.evaluations + grid,
            most_evaluations: e.most_evaluations + grid,
            ..e
        }
    };
    let most = probe(0.0).most_runs();
    if most > tune::MAX_RUNS {
        return Err(crate::InputError::new(
            std::path::Path::new("(command line)"),
            "--max-iters, --mc-draws",
            format!(
                "{} iterations x ({} corners + {} draws) can make {most} runs, more than the {} a search holds (every run's figures stay in memory and in the journal): lower --max-iters or --mc-draws",
                args.max_iters,
                tune::CORNERS,
                args.mc_draws,
                tune::MAX_RUNS
            ),
        )
        .into());
    }
    Ok(probe(tune::probe_run_s(scenario, seed)?))
}

/// tune.toml: a comment with the verdict, then the `[controller]` snippet.
fn tune_header(o: &tune::Outcome, snippet: &str) -> String {
    format!(
        "# platoon design --tune {} (seed {}, {} iterations, {} Monte Carlo draws, corner disturbance {:?})\n\
         # {}\n{snippet}",
        o.scenario,
        o.seed,
        o.max_iters,
        o.mc_draws,
        format!("{:?}", o.corner_disturbance).to_lowercase(),
        if o.best.feasible {
            "delta, eps and no collision hold at every corner and draw".to_string()
        } else {
            format!(
                "NOT met at every corner and draw: worst settle max|e| {} m (eps {} m), worst max|e| {} m (delta {} m)",
                num(worst(&o.best, |r| r.settle_max_abs_error_m)),
                o.eps_m,
                num(worst(&o.best, |r| r.max_abs_error_m)),
                o.delta_m
            )
        }
    )
}

fn worst(e: &tune::Evaluation, f: fn(&tune::RunFigures) -> f64) -> f64 {
    e.runs().map(f).fold(0.0, f64::max)
}

/// The tune's text report: gains, margins, figures per corner, Monte Carlo shares, verdict.
fn tune_text(o: &tune::Outcome) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "platoon design --tune {}: seed {}, {} of {} iterations, {} candidates simulated, {} from the journal",
        o.scenario, o.seed, o.iterations, o.max_iters, o.evaluations, o.replayed
    );
    let _ = writeln!(
        s,
        "objectives: delta = {} m, eps = {} m; plant input delay {} s\n",
        o.delta_m, o.eps_m, o.plant_delay_s
    );
    let _ = writeln!(
        s,
        "  {:<8} {:>12} {:>12}   searched range (log)",
        "gain", "start", "found"
    );
    for (k, g) in o.ranges.iter().enumerate() {
        let _ = writeln!(
            s,
            "  {:<8} {:>12} {:>12}   [{}, {}]",
            g.key,
            num(o.start.gains[k]),
            num(o.best.gains[k]),
            g.lo,
            g.hi
        );
    }
    for (name, e) in [("start", &o.start), ("found", &o.best)] {
        s.push_str(&tune_evaluation(name, e));
    }
    s.push_str(&tune_runs(o));
    s.push_str(&monte_carlo(&o.best));
    let _ = writeln!(
        s,
        "\nverdict: {}",
        if o.best.feasible {
            "the found gains hold delta and eps with no collision at every corner and draw"
                .to_string()
        } else {
            "no gain set found holds eps (or delta) at every corner and draw; the best figures are above"
                .to_string()
        }
    );
    s
}

/// Candidate `name`'s cost and margin, and its worst figures over every run.
fn tune_evaluation(name: &str, e: &tune::Evaluation) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n{name}: cost {}, worst corner spectral radius {}, delay margin {}",
        num(e.cost),
        num(e.spectral_radius),
        e.delay_margin_s.map_or(
            "none (unstable at the scenario's delay)".to_string(),
            |m| format!("{} s", num(m))
        )
    );
    let _ = writeln!(
        s,
        "  worst over {} corners and {} draws: max|e| {} m, settle max|e| {} m, least gap {} m, \
         {} collided or failed, least updates saved {}",
        e.corners.len(),
        e.draws.len(),
        num(worst(e, |r| r.max_abs_error_m)),
        num(worst(e, |r| r.settle_max_abs_error_m)),
        num(e.runs().map(|r| r.min_gap_m).fold(f64::INFINITY, f64::min)),
        e.runs()
            .filter(|r| matches!(r.status, Status::Collided | Status::Failed))
            .count(),
        e.runs()
            .filter_map(|r| r.updates_saved_share)
            .fold(f64::INFINITY, f64::min)
    );
    s
}

/// The found gains' figures per run (worst follower), with each corner's delay margin.
fn tune_runs(o: &tune::Outcome) -> String {
    let mut s = String::new();
    let b = &o.best;
    let _ = writeln!(
        s,
        "\nfound, per run (worst follower):\n  {:<44} {:>9} {:>10} {:>9} {:>9} {:>6} {:>6} {:>10} {:>10}",
        "run", "status", "max|e| m", "settle m", "gap m", "delta", "eps", "saved", "margin s"
    );
    for (k, r) in b.runs().enumerate() {
        let margin = match (k < b.corners.len(), o.best_corner_margins_s.get(k)) {
            (true, Some(Some(m))) => num(*m),
            (true, _) => "unstable".into(),
            _ => String::new(),
        };
        let _ = writeln!(
            s,
            "  {:<44} {:>9} {:>10} {:>9} {:>9} {:>6} {:>6} {:>10} {:>10}",
            r.label,
            r.status.as_str(),
            num(r.max_abs_error_m),
            num(r.settle_max_abs_error_m),
            num(r.min_gap_m),
            r.delta_held,
            r.eps_held,
            r.updates_saved_share.map_or("n/a".into(), num),
            margin
        );
    }
    s
}

/// The shares of the Monte Carlo draws that held delta, eps and no collision; none without draws.
fn monte_carlo(b: &tune::Evaluation) -> String {
    let mut s = String::new();
    if !b.draws.is_empty() {
        let n = b.draws.len() as f64;
        let share =
            |f: fn(&tune::RunFigures) -> bool| b.draws.iter().filter(|r| f(r)).count() as f64 / n;
        let _ = writeln!(
            s,
            "\nMonte Carlo ({} draws): delta held {:.0} %, eps held {:.0} %, no collision {:.0} %",
            b.draws.len(),
            100.0 * share(|r| r.delta_held),
            100.0 * share(|r| r.eps_held),
            100.0 * share(|r| !matches!(r.status, Status::Collided | Status::Failed))
        );
    }
    s
}

/// `platoon design --tune --search bandwidths`.
fn tune_bandwidths(
    args: &DesignArgs,
    scenario: Scenario,
    out: &std::path::Path,
) -> anyhow::Result<i32> {
    use tune::bandwidth::{table, write, BandwidthTuner};
    let work = out.join("work");
    let tuner = BandwidthTuner::new(&args.scenario, scenario, work, super::stop_flag());
    let o = tuner.run(args.max_iters)?;
    write(out, &o)?;
    let all: Vec<usize> = (0..o.candidates.len()).collect();
    println!(
        "platoon design --tune --search bandwidths {}: {} candidates\n{}",
        args.scenario.display(),
        o.candidates.len(),
        table(&o, &all)
    );
    println!(
        "frontier (RMS jerk, on-limit share, settle max|e|: none beats these on all three):\n{}",
        table(&o, &o.frontier)
    );
    match o.best_accepted {
        Some(k) => println!("best accepted:\n{}", table(&o, &[k])),
        None => println!(
            "no candidate is stable with the delay, off the force limits (<= {} %) and within delta and eps; best by cost:\n{}",
            100.0 * tune::bandwidth::MAX_ON_LIMIT,
            table(&o, &[o.best])
        ),
    }
    println!(
        "wrote {} and {}",
        out.join("bandwidth_tune.json").display(),
        out.join("frontier.csv").display()
    );
    Ok(if o.best_accepted.is_some() { 0 } else { 1 })
}
