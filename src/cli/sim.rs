//! `platoon sim`: the pure-model world with in-process controllers.

use std::io::IsTerminal;

use std::thread::JoinHandle;

use super::{RunArgs, TransportKind};
use crate::envelope::Envelope;
use crate::runner::{self, RunOptions};
use crate::scenario::{Fleet, Scenario};
use crate::transport::local::LocalTransport;
use crate::transport::zenoh::{self, NodeReport, ZenohBridge};
use crate::transport::Transport;
use crate::world::pure::PureWorld;

/// Options shared by every runner command; figures are kept on the envelope's windows too.
pub fn options(args: &RunArgs, fleet: &Fleet, envelope: Option<&Envelope>) -> RunOptions {
    RunOptions {
        out_dir: Some(super::preflight::out_dir(args, fleet)),
        trace_every: args.trace_every,
        trace_format: args.trace_format,
        stop: super::stop_flag(),
        progress: !args.quiet && std::io::stderr().is_terminal(),
        plots: !args.no_plots,
        animate: args.animate,
        windows: envelope.map(crate::envelope::windows).unwrap_or_default(),
        real_time: args.real_time,
    }
}

/// Runs the scenario or fleet in the pure model, then checks its envelope; exit 1 when either fails.
pub fn sim(args: &RunArgs) -> anyhow::Result<i32> {
    let fleet = super::load_fleet(
        &args.scenario,
        args.law.as_deref(),
        args.gain_edits.as_deref(),
        args.supervisor,
    )?;
    args.gui
        .refuse(&args.scenario, "needs SUMO: use `platoon run`")?;
    let envelope = super::preflight::check(args, &fleet, "pure")?;
    let mut world = PureWorld::new(&fleet.platoons)?;
    let default = TransportKind::Local;
    execute(args, &fleet, envelope.as_ref(), &mut world, default)
}

/// Runs every platoon of `fleet` in `world`, each behind the selected transport, then reports
/// and checks `envelope` for each.
pub fn execute(
    args: &RunArgs,
    fleet: &Fleet,
    envelope: Option<&Envelope>,
    world: &mut dyn crate::world::World,
    default: TransportKind,
) -> anyhow::Result<i32> {
    let opts = options(args, fleet, envelope);
    let mut selected = match select_transports(args, &fleet.platoons, default) {
        Ok(t) => t,
        Err(e) if e.downcast_ref::<crate::InputError>().is_some() => return Err(e),
        // A transport that never started (no controller, no bridge) is a failed run: it leaves
        // a summary that says why, from the runner as every failure does.
        Err(e) => {
            let why = format!("{e:#}");
            let mut first = Some(e);
            let unstarted = |_| {
                let e = first.take().unwrap_or_else(|| anyhow::anyhow!("{why}"));
                SelectedTransport::Unstarted(Unstarted(Some(e)))
            };
            fleet.platoons.iter().map(unstarted).collect()
        }
    };
    let dir = super::preflight::out_dir(args, fleet);
    super::out::prepare(&dir)?;
    let mut transports: Vec<&mut dyn Transport> =
        selected.iter_mut().map(SelectedTransport::as_dyn).collect();
    let results = runner::run_fleet(&fleet.platoons, world, &mut transports, &opts);
    drop(transports);
    let joined: anyhow::Result<Vec<()>> =
        selected.into_iter().map(SelectedTransport::join).collect();
    let mut results = results?;
    if fleet.is_named() {
        return super::report::finish_fleet(args, fleet, envelope, &dir, results, joined);
    }
    let result = results.remove(0).ok()?;
    joined?;
    super::report::finish(args, fleet.first(), envelope, &dir, &result)
}

/// The Zenoh transport that failed to start: its first exchange returns why.
pub struct Unstarted(Option<anyhow::Error>);

impl Transport for Unstarted {
    fn send(&mut self, _: &crate::world::Sensed) -> anyhow::Result<()> {
        Err(self
            .0
            .take()
            .unwrap_or_else(|| anyhow::anyhow!("the transport did not start")))
    }

    fn receive(
        &mut self,
        _: &crate::world::Sensed,
        _: &mut Vec<crate::core::Command>,
    ) -> anyhow::Result<()> {
        Err(anyhow::anyhow!("the transport did not start"))
    }

    fn stats(&self) -> crate::transport::TransportStats {
        crate::transport::TransportStats::default()
    }

    fn name(&self) -> &'static str {
        zenoh::NAME
    }
}

/// The transport a run uses, with the in-process controller thread when there is one.
pub enum SelectedTransport {
    Local(LocalTransport),
    /// A Zenoh transport that failed to start: the run fails at its first step, saying why.
    Unstarted(Unstarted),
    Zenoh {
        bridge: Box<ZenohBridge>,
        node: Option<JoinHandle<anyhow::Result<NodeReport>>>,
    },
}

impl SelectedTransport {
    /// The transport to hand to the runner.
    pub fn as_dyn(&mut self) -> &mut dyn Transport {
        match self {
            SelectedTransport::Local(t) => t,
            SelectedTransport::Unstarted(t) => t,
            SelectedTransport::Zenoh { bridge, .. } => bridge.as_mut(),
        }
    }

    /// Closes the bridge and joins the in-process controllers, returning their error if they failed.
    pub fn join(self) -> anyhow::Result<()> {
        if let SelectedTransport::Zenoh { bridge, node } = self {
            drop(bridge);
            if let Some(node) = node {
                node.join()
                    .map_err(|_| anyhow::anyhow!("the controller thread panicked"))??;
            }
        }
        Ok(())
    }
}

/// Picks each platoon's transport from --transport/--external-controllers (`default` when
/// neither is given) and, for Zenoh, waits until every controller is live.
pub fn select_transports(
    args: &RunArgs,
    platoons: &[Scenario],
    default: TransportKind,
) -> anyhow::Result<Vec<SelectedTransport>> {
    let kind = match (args.transport, args.external_controllers) {
        (Some(TransportKind::Local), true) => {
            return Err(crate::InputError::new(
                &args.scenario,
                "--external-controllers",
                "needs --transport zenoh, not local",
            )
            .into())
        }
        (_, true) => TransportKind::Zenoh,
        (Some(k), false) => k,
        (None, false) => default,
    };
    if kind == TransportKind::Local {
        let local = |s: &Scenario| {
            SelectedTransport::Local(LocalTransport::new(crate::assemble::onboard(s)))
        };
        return Ok(platoons.iter().map(local).collect());
    }
    let timeout = args.zenoh.startup_timeout()?;
    let spawned = if args.external_controllers {
        platoons
            .iter()
            .map(|s| {
                let bridge = ZenohBridge::open(&args.zenoh, s)?;
                let locators = bridge.locators();
                let reached = if locators.is_empty() {
                    format!("connected to {}", args.zenoh.connect.join(", "))
                } else {
                    format!("listening on {}", locators.join(", "))
                };
                eprintln!(
                    "platoon: bridge for {} waiting up to {:.0} s for `platoon control`, {reached}{}",
                    bridge.key_prefix(),
                    timeout.as_secs_f64(),
                    bridge
                        .credential_file()
                        .map(|f| format!(" (controllers log in with {})", f.display()))
                        .unwrap_or_default()
                );
                Ok((bridge, None))
            })
            .collect::<anyhow::Result<Vec<_>>>()?
    } else {
        let spawned = zenoh::spawn_in_process(platoons, &args.zenoh)?;
        if !args.zenoh.listen.is_empty() {
            // For observers: where to connect, port 0 resolved.
            eprintln!(
                "platoon: bridge for {} listening on {}",
                spawned[0].0.key_prefix(),
                spawned[0].0.locators().join(", ")
            );
        }
        spawned
    };
    spawned
        .into_iter()
        .map(|(mut bridge, node)| {
            bridge.wait_for_controllers(timeout)?;
            Ok(SelectedTransport::Zenoh {
                bridge: Box::new(bridge),
                node,
            })
        })
        .collect()
}
