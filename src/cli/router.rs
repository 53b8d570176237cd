//! `platoon router`: a Zenoh router for a deployment across hosts, so that no zenohd is needed.
//! The bridge and the controllers connect to it; it routes between them and, being their hub,
//! authenticates them and enforces the access control of its --zenoh-config.

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Duration;

use zenoh::Wait;

use crate::transport::zenoh::ZenohArgs;

/// Arguments of `platoon router`.
#[derive(clap::Args, Debug, Clone)]
pub struct RouterArgs {
    /// Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 or tls/0.0.0.0:7447 (repeatable; required without --zenoh-config)
    #[arg(long = "listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Zenoh configuration file (JSON5) that authenticates the router's clients (mTLS or user/password) and enables access control
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Listen on a network endpoint without authentication or access control: anyone who reaches it can command the platoon
    #[arg(long)]
    pub insecure: bool,
}

/// Routes until SIGINT or SIGTERM (exit 0).
pub fn router(args: &RouterArgs) -> anyhow::Result<i32> {
    let zenoh = ZenohArgs {
        listen: args.listen.clone(),
        zenoh_config: args.zenoh_config.clone(),
        insecure: args.insecure,
        ..ZenohArgs::default()
    };
    let stop = super::stop_flag();
    let session = zenoh.open_router()?;
    let locators: Vec<String> = session
        .info()
        .locators()
        .wait()
        .iter()
        .map(|l| l.to_string())
        .collect();
    eprintln!(
        "platoon router: Zenoh session {} listening on {}{}",
        session.zid(),
        locators.join(", "),
        if args.insecure {
            " (insecure: no authentication, no access control)"
        } else {
            ""
        }
    );
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(100));
    }
    session
        .close()
        .wait()
        .map_err(|e| anyhow::anyhow!("closing the router's session: {e}"))?;
    eprintln!("platoon router: stopped");
    Ok(0)
}
