//! `platoon dashboard`: the flags; the dashboard itself is `crate::dashboard`.

use std::net::SocketAddr;
use std::path::PathBuf;

use crate::dashboard::Options;
use crate::transport::zenoh::ZenohArgs;
use crate::InputError;

/// Arguments of `platoon dashboard`.
#[derive(clap::Args, Debug, Clone)]
pub struct DashboardArgs {
    /// Zenoh endpoint of the run's bridge (or router), e.g. tcp/127.0.0.1:7447 (repeatable) [default: the platoon's unix socket]
    #[arg(long = "connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// The platoon: keys are platoon/<PLATOON>/... [default: the name of --scenario]
    #[arg(long, value_name = "NAME", required_unless_present = "scenario")]
    pub platoon: Option<String>,
    /// The scenario file the run runs, for its name
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Where to serve the page; port 0 picks a free one
    #[arg(long, value_name = "ADDR:PORT", default_value = "127.0.0.1:8088")]
    pub http: SocketAddr,
    /// The run's credential file, for a bridge on a network endpoint [default: <runtime dir>/<platoon>.json]
    #[arg(long, value_name = "FILE")]
    pub credentials: Option<PathBuf>,
    /// Zenoh configuration file (JSON5) with its own authentication, as for `platoon control`
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Connect to a network endpoint without authentication (the bridge must be --insecure too)
    #[arg(long)]
    pub insecure: bool,
    /// How long opening the session may try to reach the --connect endpoints
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub connect_timeout_s: f64,
    /// Exit once the run has finished or failed, instead of showing its final state until Ctrl-C
    #[arg(long)]
    pub exit_when_done: bool,
}

/// Resolves the platoon name and serves the dashboard.
pub fn dashboard(args: &DashboardArgs) -> anyhow::Result<i32> {
    let platoon = match (&args.platoon, &args.scenario) {
        (Some(p), _) => p.clone(),
        (None, Some(path)) => {
            let fleet = super::load_fleet(path, None, None, false)?;
            if fleet.is_named() {
                return Err(InputError::new(
                    path,
                    "platoons",
                    "a fleet has several platoons: choose one with --platoon",
                )
                .into());
            }
            fleet.first().name.clone()
        }
        (None, None) => unreachable!("clap requires --platoon or --scenario"),
    };
    let zenoh = ZenohArgs {
        connect: args.connect.clone(),
        platoon: Some(platoon.clone()),
        credentials: args.credentials.clone(),
        zenoh_config: args.zenoh_config.clone(),
        insecure: args.insecure,
        connect_timeout_s: Some(args.connect_timeout_s),
        ..ZenohArgs::default()
    };
    crate::dashboard::run(&Options {
        zenoh,
        platoon,
        http: args.http,
        exit_when_done: args.exit_when_done,
    })
}
