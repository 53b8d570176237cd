//! `platoon sim`: the pure-model world with in-process controllers.

use std::io::IsTerminal;

use std::thread::JoinHandle;

use super::{RunArgs, TransportKind};
use crate::envelope::Envelope;
use crate::runner::{self, RunOptions};
use crate::scenario::Scenario;
use crate::transport::local::LocalTransport;
use crate::transport::zenoh::{self, NodeReport, ZenohBridge};
use crate::transport::Transport;
use crate::world::pure::PureWorld;

/// Where a run writes: --out, or runs/<scenario name>.
pub fn out_dir(args: &RunArgs, scenario: &Scenario) -> std::path::PathBuf {
    args.out.clone().unwrap_or_else(|| {
        let name = match &scenario.law_name {
            Some(law) => format!("{}_{law}", scenario.file.name),
            None => scenario.file.name.clone(),
        };
        std::path::Path::new("runs").join(name)
    })
}

/// Options shared by every runner command; figures are kept on the envelope's windows too.
pub fn options(args: &RunArgs, scenario: &Scenario, envelope: Option<&Envelope>) -> RunOptions {
    RunOptions {
        out_dir: Some(out_dir(args, scenario)),
        trace_every: args.trace_every,
        stop: super::stop_flag(),
        progress: !args.quiet && std::io::stderr().is_terminal(),
        plots: !args.no_plots,
        windows: envelope.map(crate::envelope::windows).unwrap_or_default(),
    }
}

/// Runs the scenario in the pure model, then checks its envelope; exit 1 when either fails.
pub fn sim(args: &RunArgs) -> anyhow::Result<i32> {
    let scenario = super::load_scenario(&args.scenario, args.law.as_deref())?;
    let envelope = super::preflight::check(args, &scenario, "pure")?;
    let mut world = PureWorld::new(&scenario)?;
    let default = TransportKind::Local;
    execute(args, &scenario, envelope.as_ref(), &mut world, default)
}

/// Runs `scenario` in `world` behind the selected transport, then reports and checks `envelope`.
pub fn execute(
    args: &RunArgs,
    scenario: &Scenario,
    envelope: Option<&Envelope>,
    world: &mut dyn crate::world::World,
    default: TransportKind,
) -> anyhow::Result<i32> {
    let opts = options(args, scenario, envelope);
    let mut transport = match select_transport(args, scenario, default) {
        Ok(t) => t,
        Err(e) if e.downcast_ref::<crate::InputError>().is_some() => return Err(e),
        // A transport that never started (no controller, no bridge) is a failed run: it leaves
        // a summary that says why, from the runner as every failure does.
        Err(e) => {
            let mut unstarted = Unstarted(Some(e));
            let ran = runner::run(scenario, world, &mut unstarted, &opts).and_then(|r| r.ok());
            return Err(ran
                .err()
                .unwrap_or_else(|| anyhow::anyhow!("the transport did not start")));
        }
    };
    let result = runner::run(scenario, world, transport.as_dyn(), &opts);
    let joined = transport.join();
    let result = result?.ok()?;
    joined?;
    super::report::finish(args, scenario, envelope, &out_dir(args, scenario), &result)
}

/// The Zenoh transport that failed to start: its first exchange returns why.
struct Unstarted(Option<anyhow::Error>);

impl Transport for Unstarted {
    fn exchange(
        &mut self,
        _: &crate::world::Sensed,
        _: &mut Vec<crate::core::Command>,
    ) -> anyhow::Result<()> {
        Err(self
            .0
            .take()
            .unwrap_or_else(|| anyhow::anyhow!("the transport did not start")))
    }

    fn stats(&self) -> crate::transport::TransportStats {
        crate::transport::TransportStats::default()
    }

    fn name(&self) -> &'static str {
        "zenoh"
    }
}

/// The transport a run uses, with the in-process controller thread when there is one.
pub enum SelectedTransport {
    Local(LocalTransport),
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

/// Picks the transport from --transport/--external-controllers (`default` when neither is given)
/// and, for Zenoh, waits until every controller is live.
pub fn select_transport(
    args: &RunArgs,
    scenario: &Scenario,
    default: TransportKind,
) -> anyhow::Result<SelectedTransport> {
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
        return Ok(SelectedTransport::Local(LocalTransport::new(
            scenario.onboard(),
        )));
    }
    let timeout = args.zenoh.startup_timeout()?;
    let (mut bridge, node) = if args.external_controllers {
        let bridge = ZenohBridge::open(&args.zenoh, scenario)?;
        eprintln!(
            "platoon: bridge for {} waiting up to {:.0} s for `platoon control`, listening on {}{}",
            bridge.key_prefix(),
            timeout.as_secs_f64(),
            bridge.locators().join(", "),
            bridge
                .credential_file()
                .map(|f| format!(" (controllers log in with {})", f.display()))
                .unwrap_or_default()
        );
        (bridge, None)
    } else {
        let (bridge, node) = zenoh::spawn_in_process(scenario, &args.zenoh)?;
        if !args.zenoh.listen.is_empty() {
            // For observers: where to connect, port 0 resolved.
            eprintln!(
                "platoon: bridge for {} listening on {}",
                bridge.key_prefix(),
                bridge.locators().join(", ")
            );
        }
        (bridge, node)
    };
    bridge.wait_for_controllers(timeout)?;
    Ok(SelectedTransport::Zenoh {
        bridge: Box::new(bridge),
        node,
    })
}
