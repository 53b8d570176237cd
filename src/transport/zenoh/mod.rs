//! The Zenoh transport: the bridge publishes each step's measurements and waits for the commands;
//! controller nodes answer them, in this process or in others. The only module that imports zenoh.
//!
//! `keys` is the key space, `wire` the JSON payloads, `bridge` the world's side (a `Transport`),
//! `node` the controllers' side. Every wait here has a time limit.

pub mod acl;
pub mod bridge;
pub mod copies;
pub mod credentials;
pub mod gain_desk;
pub mod keys;
pub mod node;
pub mod refusals;
pub mod signing;
mod waits;
pub mod wire;

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use zenoh::Wait;

use acl::{Grant, Identity};
pub use bridge::ZenohBridge;
pub use keys::Keys;
pub use node::{ControllerNode, NodeReport};

/// The transport's name in summaries.
pub const NAME: &str = "zenoh";

use crate::scenario::Scenario;

/// Zenoh connection, security and lock-step settings shared by `run`, `sim --transport zenoh`, `bridge` and `control`.
#[derive(clap::Args, Debug, Clone)]
pub struct ZenohArgs {
    /// Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable) [default for the bridge: a unix socket in the private runtime dir]
    #[arg(long = "listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Zenoh endpoint to connect to, e.g. tcp/192.168.1.5:7447 (repeatable) [default for controllers: the bridge's unix socket]
    #[arg(long = "connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Zenoh configuration file (JSON5) that sets up its own authentication (mTLS or user/password) and access control
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Zenoh mode [default: peer for the bridge, client for controller processes]
    #[arg(long = "zenoh-mode", value_name = "MODE")]
    pub mode: Option<String>,
    /// Key prefix: keys are platoon/<PLATOON>/... [default: the scenario name]
    #[arg(long, value_name = "NAME")]
    pub platoon: Option<String>,
    /// The per-run credential file on a network endpoint: the bridge writes it, `control` reads it [default: <runtime dir>/<platoon>.json]
    #[arg(long, value_name = "FILE")]
    pub credentials: Option<PathBuf>,
    /// Listen or connect on a network endpoint without authentication: anyone who reaches it can command the platoon
    #[arg(long)]
    pub insecure: bool,
    /// Per-step command deadline; a command not in by then is replaced by the held previous force (held_late)
    #[arg(long, value_name = "MS", default_value_t = 1000)]
    pub deadline_ms: u64,
    /// Fail the run when one follower's command misses this many deadlines in a row (0: never)
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub max_consecutive_late: u32,
    /// How long the bridge waits for every controller's liveliness (and a node for the bridge's)
    #[arg(long, value_name = "S", default_value_t = 30.0)]
    pub startup_timeout_s: f64,
    /// How long opening a session may try to reach the --connect endpoints [default: --startup-timeout-s]
    #[arg(long, value_name = "S")]
    pub connect_timeout_s: Option<f64>,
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
            credentials: None,
            insecure: false,
            deadline_ms: 1000,
            max_consecutive_late: 3,
            startup_timeout_s: 30.0,
            connect_timeout_s: None,
            wait_for_observers: 0,
        }
    }
}

/// Which side of the link a session is, for its defaults.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// The platoon's hub: listens, routes between its clients, authenticates them and enforces the access control.
    Bridge,
    /// A client of the bridge: connects, never listens.
    Controllers,
    /// A client that watches and may change gains (`platoon dashboard`): connects, never listens.
    Operator,
    /// A Zenoh router between hosts (`platoon router`): listens, routes, and is then the hub that
    /// authenticates and controls access, so it needs --zenoh-config on a network endpoint.
    Router,
}

impl Role {
    /// Whether the session only connects to the platoon's hub.
    fn is_client(self) -> bool {
        matches!(self, Role::Controllers | Role::Operator)
    }
}

/// How a session keeps others out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Security {
    /// Unix sockets only, in a directory only this user can enter.
    Private,
    /// A network endpoint: per-run user/password logins and the platoon's access control.
    Credentials,
    /// The user's --zenoh-config sets up authentication and access control.
    UserConfig,
    /// --insecure.
    Insecure,
}

/// An open session and what it must keep alive.
pub struct Opened {
    pub session: zenoh::Session,
    /// The bridge's credential files, removed when dropped.
    pub issued: Option<credentials::Issued>,
    /// How long the session waits before it drops a droppable message on a congested link, µs.
    pub wait_before_drop_us: u64,
}

/// Zenoh's wait before dropping a copy, µs: 0 unless PLATOON_WAIT_BEFORE_DROP_US says (for the
/// side-by-side measurement of what Zenoh's default of 1000 µs costs).
fn wait_before_drop_default() -> u64 {
    std::env::var("PLATOON_WAIT_BEFORE_DROP_US")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

fn secs(s: f64, what: &str) -> anyhow::Result<Duration> {
    Duration::try_from_secs_f64(s)
        .map_err(|_| anyhow::anyhow!("{what} must be a non-negative number of seconds, not {s}"))
}

fn usage(key: &str, reason: String) -> anyhow::Error {
    crate::InputError::new(std::path::Path::new("(command line)"), key, reason).into()
}

/// Checks an endpoint this build can use, resolving a TCP/TLS host now: a typo is exit 2, not a timeout.
fn check_endpoint(endpoint: &str, flag: &str) -> anyhow::Result<()> {
    let (proto, address) = endpoint.split_once('/').unwrap_or(("", endpoint));
    let address = address.split('#').next().unwrap_or(address);
    match proto {
        "tcp" | "tls" => {
            use std::net::ToSocketAddrs;
            let resolved = address
                .to_socket_addrs()
                .map_err(|e| usage(flag, format!("{endpoint}: cannot resolve {address}: {e}")))?;
            if resolved.count() == 0 {
                return Err(usage(flag, format!("{endpoint}: {address} resolves to nothing")));
            }
            Ok(())
        }
        "unixsock-stream" => {
            let dir = std::path::Path::new(address).parent();
            match dir {
                Some(d) if d.as_os_str().is_empty() || d.is_dir() => Ok(()),
                _ => Err(usage(flag, format!("{endpoint}: no directory {}", dir.map_or(String::new(), |d| d.display().to_string())))),
            }
        }
        _ => Err(usage(
            flag,
            format!("{endpoint}: this build speaks tcp/HOST:PORT, tls/HOST:PORT and unixsock-stream/PATH"),
        )),
    }
}

impl ZenohArgs {
    /// The platoon name: --platoon, or the scenario name.
    pub fn keys(&self, scenario: &Scenario) -> anyhow::Result<Keys> {
        Keys::new(self.platoon.as_deref().unwrap_or(&scenario.name))
    }

    /// --startup-timeout-s as a duration.
    pub fn startup_timeout(&self) -> anyhow::Result<Duration> {
        secs(self.startup_timeout_s, "--startup-timeout-s")
    }

    /// --deadline-ms as a duration.
    pub fn deadline(&self) -> Duration {
        Duration::from_millis(self.deadline_ms)
    }

    /// The endpoints for `role`: as given, or the platoon's unix socket in the private runtime dir
    /// (a router has no platoon, so no default).
    fn endpoints(
        &self,
        role: Role,
        keys: Option<&Keys>,
    ) -> anyhow::Result<(Vec<String>, Vec<String>)> {
        let (mut listen, mut connect) = (self.listen.clone(), self.connect.clone());
        if let (None, true, true, Some(keys)) = (
            &self.zenoh_config,
            listen.is_empty(),
            connect.is_empty(),
            keys,
        ) {
            let socket = credentials::runtime_dir()?.join(format!("{}.sock", keys.name()));
            let default = format!("unixsock-stream/{}", socket.display());
            match role {
                Role::Bridge => listen.push(default),
                Role::Controllers | Role::Operator => connect.push(default),
                Role::Router => {}
            }
        }
        for e in &listen {
            check_endpoint(e, "--listen")?;
        }
        for e in &connect {
            check_endpoint(e, "--connect")?;
        }
        Ok((listen, connect))
    }

    fn security(&self, role: Role, listen: &[String], connect: &[String]) -> Security {
        let local = |e: &String| e.starts_with("unixsock-stream/");
        if self.insecure {
            Security::Insecure
        } else if self.zenoh_config.is_some() {
            Security::UserConfig
        } else if role.is_client() && self.credentials.is_some() {
            Security::Credentials
        } else if listen.iter().chain(connect).all(local) {
            Security::Private
        } else {
            Security::Credentials
        }
    }

    /// Opens a session for `role` of platoon `keys`, secured as its endpoints require.
    ///
    /// Without a file: multicast scouting off and a 16-batch real-time queue; the bridge is a
    /// peer that routes for its clients, the controller processes. (A router costs about 40 % more
    /// per lock-step exchange here.)
    pub fn open(&self, role: Role, keys: &Keys) -> anyhow::Result<Opened> {
        self.open_as(role, Some(keys))
    }

    /// Opens a router's session (`platoon router`): it serves any platoon, so it has no keys and
    /// issues no credentials; on a network endpoint its --zenoh-config must secure it, as a bridge's.
    pub fn open_router(&self) -> anyhow::Result<zenoh::Session> {
        Ok(self.open_as(Role::Router, None)?.session)
    }

    fn open_as(&self, role: Role, keys: Option<&Keys>) -> anyhow::Result<Opened> {
        let mut c = self.base_config()?;
        let wait_before_drop_us = tune_queues(&mut c)?;
        self.set_mode(&mut c, role)?;
        let (listen, connect) = self.set_endpoints(&mut c, role, keys)?;
        let issued = self.secure(&mut c, role, keys, &listen, &connect)?;
        let security = self.security(role, &listen, &connect);
        default_runtime();
        refusals::install(match role {
            Role::Router => "router",
            _ => "bridge",
        });
        refusals::begin_open();
        let session = zenoh::open(c).wait().map_err(|e| {
            let hint = open_hint(role, security, refusals::open_failure());
            anyhow::anyhow!(
                "cannot open the Zenoh session (listen {listen:?}, connect {connect:?}{}): {e}{hint}",
                self.zenoh_config
                    .as_ref()
                    .map(|p| format!(", config {}", p.display()))
                    .unwrap_or_default()
            )
        })?;
        Ok(Opened {
            session,
            issued,
            wait_before_drop_us,
        })
    }

    /// Adds authentication and access control to `c`; the bridge's credential files come back.
    fn secure(
        &self,
        c: &mut zenoh::Config,
        role: Role,
        keys: Option<&Keys>,
        listen: &[String],
        connect: &[String],
    ) -> anyhow::Result<Option<credentials::Issued>> {
        match (self.security(role, listen, connect), role) {
            (Security::Private | Security::Insecure, _)
            | (Security::UserConfig, Role::Controllers | Role::Operator) => Ok(None),
            (Security::UserConfig, Role::Bridge | Role::Router) => {
                check_user_config(
                    c,
                    self.zenoh_config
                        .as_deref()
                        .unwrap_or(std::path::Path::new("")),
                    role,
                )?;
                Ok(None)
            }
            (Security::Credentials, Role::Router) => {
                // The per-run logins belong to one platoon's bridge; a router serves any platoon.
                let network = listen
                    .iter()
                    .chain(connect)
                    .find(|e| !e.starts_with("unixsock-stream/"));
                Err(usage(
                    "--zenoh-config",
                    format!(
                        "a router on a network endpoint ({}) is secured by its configuration file: mTLS or a user/password dictionary, and access_control (see docs/src/deployment.md); or pass --insecure",
                        network.map_or("", |e| e.as_str())
                    ),
                ))
            }
            (Security::Credentials, Role::Bridge) => {
                self.issue(c, keys.context("a bridge has a platoon")?)
            }
            (Security::Credentials, Role::Controllers | Role::Operator) => {
                self.log_in(c, role, keys.context("a client has a platoon")?)?;
                Ok(None)
            }
        }
    }

    /// The --zenoh-config file's configuration, or ours: multicast scouting off, no endpoint.
    fn base_config(&self) -> anyhow::Result<zenoh::Config> {
        Ok(match &self.zenoh_config {
            Some(path) => zenoh::Config::from_file(path).map_err(|e| {
                crate::InputError::new(path, "(file)", format!("not a Zenoh configuration: {e}"))
            })?,
            None => {
                let mut c = zenoh::Config::default();
                set(&mut c, "scouting/multicast/enabled", "false")?;
                set(&mut c, "listen/endpoints", "[]")?;
                c
            }
        })
    }

    /// Sets the session's mode: --zenoh-mode, else the role's (a file without one keeps its own).
    fn set_mode(&self, c: &mut zenoh::Config, role: Role) -> anyhow::Result<()> {
        let mode = match (&self.mode, role) {
            (_, Role::Router) => Some("router"),
            (Some(m), _) => Some(m.as_str()),
            (None, _) if self.zenoh_config.is_some() => None,
            (None, Role::Bridge) => Some("peer"),
            (None, Role::Controllers | Role::Operator) => Some("client"),
        };
        if let Some(mode) = mode {
            if !["peer", "client", "router"].contains(&mode) {
                return Err(usage(
                    "--zenoh-mode",
                    format!("must be peer, client or router, not {mode:?}"),
                ));
            }
            set(c, "mode", &format!("\"{mode}\""))?;
        }
        Ok(())
    }

    /// Sets the endpoints to listen on and connect to, and returns them.
    fn set_endpoints(
        &self,
        c: &mut zenoh::Config,
        role: Role,
        keys: Option<&Keys>,
    ) -> anyhow::Result<(Vec<String>, Vec<String>)> {
        let (listen, connect) = self.endpoints(role, keys)?;
        if role.is_client() {
            // A controller or operator is only ever a client: nobody can reach it but through the bridge.
            set(c, "listen/endpoints", "[]")?;
        } else if !listen.is_empty() {
            set(c, "listen/endpoints", &serde_json::to_string(&listen)?)?;
        } else if role == Role::Router && self.zenoh_config.is_none() {
            return Err(usage(
                "--listen",
                "a router needs an endpoint to listen on, e.g. tcp/0.0.0.0:7447".into(),
            ));
        }
        if !connect.is_empty() {
            set(c, "connect/endpoints", &serde_json::to_string(&connect)?)?;
            // A node started beside its bridge waits for it as long as for its liveliness.
            let s = self.connect_timeout_s.unwrap_or(self.startup_timeout_s);
            let ms = secs(s, "--connect-timeout-s")?.as_millis();
            set(c, "connect/timeout_ms", &ms.to_string())?;
            set(c, "connect/exit_on_failure", "true")?;
        }
        Ok((listen, connect))
    }

    /// The bridge's per-run logins and their access control, set in `c`.
    fn issue(
        &self,
        c: &mut zenoh::Config,
        keys: &Keys,
    ) -> anyhow::Result<Option<credentials::Issued>> {
        let issued = credentials::Issued::create(keys.name(), self.credentials.as_deref())?;
        set(
            c,
            "transport/auth/usrpwd/dictionary_file",
            &serde_json::to_string(&issued.dictionary)?,
        )?;
        let acl = acl::access_control(
            keys,
            &[
                (
                    Identity::User(credentials::CONTROLLER_USER.into()),
                    Grant::Controller(None),
                ),
                (
                    Identity::User(credentials::OBSERVER_USER.into()),
                    Grant::Observer,
                ),
                (
                    Identity::User(credentials::OPERATOR_USER.into()),
                    Grant::Operator,
                ),
            ],
        );
        set(c, "access_control", &acl.to_string())?;
        Ok(Some(issued))
    }

    /// A client's login from its platoon's credential file, set in `c`.
    fn log_in(&self, c: &mut zenoh::Config, role: Role, keys: &Keys) -> anyhow::Result<()> {
        let found = credentials::find(keys.name(), self.credentials.as_deref())?;
        let login = match role {
            Role::Operator => found.operator,
            _ => found.controller,
        };
        set(
            c,
            "transport/auth/usrpwd/user",
            &serde_json::to_string(&login.user)?,
        )?;
        set(
            c,
            "transport/auth/usrpwd/password",
            &serde_json::to_string(&login.password)?,
        )
    }
}

/// Zenoh's real-time queue and its wait before dropping, unless a file sets them; the wait in µs.
fn tune_queues(c: &mut zenoh::Config) -> anyhow::Result<u64> {
    // A step's messages all go at real-time priority. Zenoh's default queue (2 batches of
    // 64 KB) fills at 512 followers, or behind a slow observer (seen: watch_platoon.py through
    // a router); a blocked put on the single worker then stalls every link past the deadline.
    // 16 batches is Zenoh's maximum, allocated lazily; a file that sets its own size keeps it.
    const QUEUE: &str = "transport/link/tx/queue/size/real_time";
    if c.get_json(QUEUE).ok() == zenoh::Config::default().get_json(QUEUE).ok() {
        set(c, QUEUE, "16")?;
    }
    // Only copies, live frames and gain replies are droppable. Zenoh waits this long before it
    // drops one on a congested link, in the caller's thread: the lock-step loop's, or for what
    // the hub forwards, the thread that reads the sender's link (its commands next). Not at all,
    // unless a file sets it.
    const WAIT_BEFORE_DROP: &str =
        "transport/link/tx/queue/congestion_control/drop/wait_before_drop";
    if c.get_json(WAIT_BEFORE_DROP).ok() == zenoh::Config::default().get_json(WAIT_BEFORE_DROP).ok()
    {
        set(c, WAIT_BEFORE_DROP, &wait_before_drop_default().to_string())?;
    }
    Ok(c.get_json(WAIT_BEFORE_DROP)
        .ok()
        .and_then(|j| j.trim().parse().ok())
        .unwrap_or(0))
}

/// What to add to a failed open: what Zenoh saw of the last attempt, else what it may have been.
fn open_hint(role: Role, security: Security, seen: Option<refusals::OpenFailure>) -> String {
    use refusals::OpenFailure;
    let fix = match security {
        Security::Credentials => "pass the credential file of its current run (--credentials)",
        Security::Private | Security::Insecure => {
            "it asks for a login or TLS that this session does not offer"
        }
        Security::UserConfig => "check the authentication in --zenoh-config",
    };
    match seen {
        _ if !role.is_client() => String::new(),
        Some(OpenFailure::ClosedInHandshake) => format!(
            "; the login was refused: the other side accepted the connection and closed it during the login handshake (its stderr names the reason); {fix}"
        ),
        Some(OpenFailure::NobodyListens) => {
            "; nothing listens there (connection refused): is the bridge (or router) running, and is --connect right?".into()
        }
        // Zenoh reports a refused login as a connect timeout: say what else it may be.
        Some(OpenFailure::Other(_)) | None => match security {
            Security::Credentials => format!("; if the bridge is up, it refused the login: {fix}"),
            Security::Private | Security::Insecure => {
                "; a bridge that asks for logins or TLS refuses this session".into()
            }
            Security::UserConfig => String::new(),
        },
    }
}

/// A bridge's or router's own Zenoh configuration must authenticate its peers and control their access.
fn check_user_config(c: &zenoh::Config, path: &std::path::Path, role: Role) -> anyhow::Result<()> {
    let get = |key: &str| c.get_json(key).unwrap_or_default();
    let who = if role == Role::Router {
        "router"
    } else {
        "bridge"
    };
    let refuse = |key: &str, reason: &str| -> anyhow::Error {
        crate::InputError::new(path, key, format!("{reason}; or pass --insecure")).into()
    };
    if get("access_control/enabled") != "true" {
        return Err(refuse(
            "access_control/enabled",
            &format!(
                "the {who}'s configuration must enable access control (see docs/src/deployment.md)"
            ),
        ));
    }
    let mtls = get("transport/link/tls/enable_mtls") == "true";
    let usrpwd = !matches!(
        get("transport/auth/usrpwd/dictionary_file").as_str(),
        "" | "null"
    );
    if !mtls && !usrpwd {
        return Err(refuse(
            "transport/link/tls/enable_mtls",
            &format!("the {who}'s configuration must authenticate its peers: mTLS or a user/password dictionary"),
        ));
    }
    Ok(())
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

/// Turns a Zenoh error into one that says what was being done.
fn zerr(what: &str) -> impl FnOnce(zenoh::Error) -> anyhow::Error + '_ {
    move |e| anyhow::anyhow!("{what}: {e}")
}

fn set(c: &mut zenoh::Config, key: &str, json5: &str) -> anyhow::Result<()> {
    c.insert_json5(key, json5)
        .map_err(|e| anyhow::anyhow!("Zenoh configuration {key} = {json5}: {e}"))
}

/// A controller node serving on its own thread.
pub type NodeThread = std::thread::JoinHandle<anyhow::Result<NodeReport>>;

/// The default single-command set-up: each platoon's bridge and controller node in this process.
///
/// Every platoon's bridge is on one session, which listens on a unix socket in a private
/// temporary directory (and on `args.listen`, for observers). Each platoon's controller node has a
/// session of its own that connects to it (one shared node session lost liveliness tokens with 32
/// platoons or more, seen with Zenoh 1.10), and serves every follower with a controller of ours on
/// its own thread until its run status says finished or failed (no node when every follower is
/// driven inside the world).
pub fn spawn_in_process(
    platoons: &[Scenario],
    args: &ZenohArgs,
) -> anyhow::Result<Vec<(ZenohBridge, Option<NodeThread>)>> {
    let first = platoons.first().context("no platoon to serve")?;
    let private = tempfile::Builder::new()
        .prefix("platoon-")
        .tempdir()
        .context("creating a private directory for the in-process socket")?;
    let socket = format!(
        "unixsock-stream/{}",
        private.path().join("zenoh.sock").display()
    );
    let mut bridge_args = args.clone();
    bridge_args.listen.push(socket.clone());
    let opened = bridge_args.open(Role::Bridge, &bridge_args.keys(first)?)?;
    let (session, opened_wait) = (opened.session.clone(), opened.wait_before_drop_us);
    let mut bridges = vec![ZenohBridge::on(opened, &bridge_args, first)?];
    for s in &platoons[1..] {
        let shared = Opened {
            session: session.clone(),
            issued: None,
            wait_before_drop_us: opened_wait,
        };
        bridges.push(ZenohBridge::on(shared, &bridge_args, s)?);
    }
    // The node logs in as a controller whenever the bridge asks its clients to.
    // A peer, not a client: the only node, so nothing needs routing through the bridge, and a
    // peer-to-peer exchange is about 30 % faster than through a client.
    let node_args = ZenohArgs {
        listen: Vec::new(),
        connect: vec![socket],
        mode: Some("peer".into()),
        credentials: bridges[0].credential_file().map(Path::to_path_buf),
        ..args.clone()
    };
    bridges[0].keep(private);
    let mut out = Vec::with_capacity(platoons.len());
    for (bridge, s) in bridges.into_iter().zip(platoons) {
        let hosted = crate::assemble::controllers(s);
        let vehicles: Vec<usize> = (1..=hosted.len())
            .filter(|i| hosted[i - 1].is_some())
            .collect();
        if vehicles.is_empty() {
            out.push((bridge, None));
            continue;
        }
        let node = ControllerNode::open(&node_args, s, &vehicles)?;
        let handle = std::thread::Builder::new()
            .name("zenoh-controllers".into())
            .spawn(move || node.serve(Arc::new(AtomicBool::new(false))))
            .context("starting the controller thread")?;
        out.push((bridge, Some(handle)));
    }
    Ok(out)
}
