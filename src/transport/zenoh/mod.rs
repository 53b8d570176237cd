//! The Zenoh transport: the bridge publishes each step's measurements and waits for the commands;
//! controller nodes answer them, in this process or in others. The only module that imports zenoh.
//!
//! `keys` is the key space, `wire` the JSON payloads, `bridge` the world's side (a `Transport`),
//! `node` the controllers' side. Every wait here has a time limit.

pub mod bridge;
pub mod keys;
pub mod node;
pub mod wire;

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use zenoh::Wait;

pub use bridge::ZenohBridge;
pub use keys::Keys;
pub use node::{ControllerNode, NodeReport};

use crate::scenario::Scenario;

/// The port the bridge listens on, and controllers connect to, when no endpoint is given.
pub const DEFAULT_PORT: u16 = 7447;

/// Zenoh connection and lock-step settings shared by `run`, `sim --transport zenoh`, `bridge` and `control`.
#[derive(clap::Args, Debug, Clone)]
pub struct ZenohArgs {
    /// Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable) [default for the bridge: tcp/127.0.0.1:7447]
    #[arg(long = "listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Zenoh endpoint to connect to, e.g. tcp/192.168.1.5:7447 (repeatable) [default for controllers: tcp/127.0.0.1:7447]
    #[arg(long = "connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Zenoh configuration file (JSON5); --listen/--connect/--mode still override it
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Zenoh mode: peer, client (to a router) or router
    #[arg(long = "zenoh-mode", value_name = "MODE")]
    pub mode: Option<String>,
    /// Key prefix: keys are platoon/<PLATOON>/... [default: the scenario name]
    #[arg(long, value_name = "NAME")]
    pub platoon: Option<String>,
    /// Per-step command deadline; a command not in by then is replaced by the held previous force (held_late)
    #[arg(long, value_name = "MS", default_value_t = 1000)]
    pub deadline_ms: u64,
    /// Fail the run when one follower's command misses this many deadlines in a row (0: never)
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub max_consecutive_late: u32,
    /// How long the bridge waits for every controller's liveliness (and a node for the bridge's)
    #[arg(long, value_name = "S", default_value_t = 30.0)]
    pub startup_timeout_s: f64,
    /// How long opening a session may try to reach the --connect endpoints
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub connect_timeout_s: f64,
    /// Before the first step, wait for this many observers (e.g. watch_platoon.py) to declare liveliness
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub wait_for_observers: usize,
}

impl Default for ZenohArgs {
    fn default() -> Self {
        Self {
            listen: Vec::new(),
            connect: Vec::new(),
            zenoh_config: None,
            mode: None,
            platoon: None,
            deadline_ms: 1000,
            max_consecutive_late: 3,
            startup_timeout_s: 30.0,
            connect_timeout_s: 5.0,
            wait_for_observers: 0,
        }
    }
}

/// Which side of the link a session is, for its default endpoints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Listens on tcp/127.0.0.1:7447 unless told otherwise.
    Bridge,
    /// Connects to tcp/127.0.0.1:7447 unless told otherwise.
    Controllers,
}

fn secs(s: f64, what: &str) -> anyhow::Result<Duration> {
    Duration::try_from_secs_f64(s)
        .map_err(|_| anyhow::anyhow!("{what} must be a non-negative number of seconds, not {s}"))
}

impl ZenohArgs {
    /// The platoon name: --platoon, or the scenario name.
    pub fn keys(&self, scenario: &Scenario) -> anyhow::Result<Keys> {
        Keys::new(self.platoon.as_deref().unwrap_or(&scenario.file.name))
    }

    /// --startup-timeout-s as a duration.
    pub fn startup_timeout(&self) -> anyhow::Result<Duration> {
        secs(self.startup_timeout_s, "--startup-timeout-s")
    }

    /// --deadline-ms as a duration.
    pub fn deadline(&self) -> Duration {
        Duration::from_millis(self.deadline_ms)
    }

    /// The Zenoh configuration for `role`: the file (if any), then mode, endpoints and time limits.
    ///
    /// Without a file: peer mode, multicast scouting off, a 16-batch real-time queue and the role's default endpoint.
    pub fn config(&self, role: Role) -> anyhow::Result<zenoh::Config> {
        let mut c = match &self.zenoh_config {
            Some(path) => zenoh::Config::from_file(path).map_err(|e| {
                crate::InputError::new(path, "(file)", format!("not a Zenoh configuration: {e}"))
            })?,
            None => {
                let mut c = zenoh::Config::default();
                set(&mut c, "mode", "\"peer\"")?;
                set(&mut c, "scouting/multicast/enabled", "false")?;
                // A step's messages all go at real-time priority. Zenoh's default queue (2 batches
                // of 64 KB) fills at 512 followers; a blocked put on the single worker then stalls
                // the link until Zenoh closes it. 16 batches is Zenoh's maximum, allocated lazily.
                set(&mut c, "transport/link/tx/queue/size/real_time", "16")?;
                c
            }
        };
        if let Some(mode) = &self.mode {
            anyhow::ensure!(
                ["peer", "client", "router"].contains(&mode.as_str()),
                "--zenoh-mode must be peer, client or router, not {mode:?}"
            );
            set(&mut c, "mode", &format!("\"{mode}\""))?;
        }
        let (mut listen, mut connect) = (self.listen.clone(), self.connect.clone());
        if self.zenoh_config.is_none() && listen.is_empty() && connect.is_empty() {
            let default = format!("tcp/127.0.0.1:{DEFAULT_PORT}");
            match role {
                Role::Bridge => listen.push(default),
                Role::Controllers => connect.push(default),
            }
        }
        if !listen.is_empty() {
            set(&mut c, "listen/endpoints", &serde_json::to_string(&listen)?)
                .context("--listen")?;
        } else if self.zenoh_config.is_none() {
            // Other peers (an observer, say) may still connect to us: loopback, any port.
            set(&mut c, "listen/endpoints", "[\"tcp/127.0.0.1:0\"]")?;
        }
        if !connect.is_empty() {
            set(
                &mut c,
                "connect/endpoints",
                &serde_json::to_string(&connect)?,
            )
            .context("--connect")?;
            let ms = secs(self.connect_timeout_s, "--connect-timeout-s")?.as_millis();
            set(&mut c, "connect/timeout_ms", &ms.to_string())?;
            set(&mut c, "connect/exit_on_failure", "true")?;
        }
        Ok(c)
    }

    /// Opens a session for `role`, with an error that names the endpoints when it fails.
    pub fn open(&self, role: Role) -> anyhow::Result<zenoh::Session> {
        let config = self.config(role)?;
        default_runtime();
        zenoh::open(config).wait().map_err(|e| {
            anyhow::anyhow!(
                "cannot open the Zenoh session (listen {:?}, connect {:?}{}): {e}",
                self.listen,
                self.connect,
                self.zenoh_config
                    .as_ref()
                    .map(|p| format!(", config {}", p.display()))
                    .unwrap_or_default()
            )
        })
    }
}

/// Zenoh's thread layout when the user has not chosen one with ZENOH_RUNTIME: every runtime handed
/// over to one single-worker runtime. A lock-step exchange is a chain of small hops (publish, receive,
/// step, answer, receive); on one worker they follow each other without waking another (halted) core.
/// Measured on 2 cores: the paper run over Zenoh in one process took 1.8 s this way, 2.6 to 4.7 s with
/// Zenoh's default layout.
pub const DEFAULT_ZENOH_RUNTIME: &str = "(app: (worker_threads: 1), rx: (handover: app), tx: (handover: app), net: (handover: app), acc: (handover: app))";

fn default_runtime() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        if std::env::var_os("ZENOH_RUNTIME").is_none_or(|v| v.is_empty()) {
            // Before the first session: Zenoh reads the variable once, when its runtimes start.
            std::env::set_var("ZENOH_RUNTIME", DEFAULT_ZENOH_RUNTIME);
        }
    });
}

fn set(c: &mut zenoh::Config, key: &str, json5: &str) -> anyhow::Result<()> {
    c.insert_json5(key, json5)
        .map_err(|e| anyhow::anyhow!("Zenoh configuration {key} = {json5}: {e}"))
}

/// A loopback TCP port that was free a moment ago (the OS's pick for port 0).
pub fn free_loopback_port() -> anyhow::Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0").context("finding a free loopback port")?;
    Ok(l.local_addr()?.port())
}

/// The default single-command set-up: two sessions in one process, peer mode on loopback, multicast scouting off.
///
/// The bridge listens on `args.listen` (default: a free loopback port), the controller node connects
/// to it and serves every follower with a controller of ours on its own thread until the run status
/// says finished or failed (no node when every follower is driven inside the world).
pub fn spawn_in_process(
    scenario: &Scenario,
    args: &ZenohArgs,
) -> anyhow::Result<(
    ZenohBridge,
    Option<std::thread::JoinHandle<anyhow::Result<NodeReport>>>,
)> {
    let mut bridge_args = args.clone();
    let mut node_args = args.clone();
    node_args.listen.clear();
    node_args.connect.clear();
    if args.zenoh_config.is_none() {
        if bridge_args.listen.is_empty() {
            bridge_args.listen = vec!["tcp/127.0.0.1:0".into()];
        }
        for e in &mut bridge_args.listen {
            // The node must know the port it connects to: choose it now.
            if let Some(host) = e.strip_prefix("tcp/").and_then(|r| r.strip_suffix(":0")) {
                *e = format!("tcp/{host}:{}", free_loopback_port()?);
            }
        }
        node_args.connect = bridge_args.listen.iter().map(|e| loopback_of(e)).collect();
        node_args.mode = None;
    }
    let bridge = ZenohBridge::open(&bridge_args, scenario)?;
    let hosted = scenario.controllers();
    let vehicles: Vec<usize> = (1..=hosted.len())
        .filter(|i| hosted[i - 1].is_some())
        .collect();
    if vehicles.is_empty() {
        return Ok((bridge, None));
    }
    let node = ControllerNode::open(&node_args, scenario, &vehicles)?;
    let handle = std::thread::Builder::new()
        .name("zenoh-controllers".into())
        .spawn(move || node.serve(Arc::new(AtomicBool::new(false))))
        .context("starting the controller thread")?;
    Ok((bridge, Some(handle)))
}

/// Where a same-host client reaches a listening endpoint (0.0.0.0 and [::] become loopback).
fn loopback_of(endpoint: &str) -> String {
    endpoint
        .replacen("/0.0.0.0:", "/127.0.0.1:", 1)
        .replacen("/[::]:", "/[::1]:", 1)
}
