//! A deployment across hosts, with Linux network namespaces as the hosts: `platoon router` in one,
//! the SUMO bridge in a second, `platoon control` for followers 1-4 and 5-8 in a third and a
//! fourth, and (secured) watch_platoon.py as an observer in a fifth. Each host has one veth link to the router's namespace, on a 10.77.<k>.0/24 subnet that
//! exists only inside these namespaces; the router's namespace does not forward IP, so the Zenoh
//! router is the only way between hosts. The trace must be byte-identical to the in-process run.
//!
//! Needs root (CI runs as root): without it these tests fail. Needs the venv (`make venv`), as
//! every SUMO test does.

use crate::zenoh_support;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use zenoh_support::{certificates, finish, listening_on, root, run, tls, write_config};

/// Per process; the run itself takes a few seconds.
const LIMIT: Duration = Duration::from_secs(60);
const DURATION_S: f64 = 2.0;
/// The hosts and their router-side address: host k is 10.77.k.2, the router 10.77.k.1.
const HOSTS: [(&str, u8); 4] = [("bridge", 1), ("node-a", 2), ("node-b", 3), ("laptop", 4)];
const ROUTER_PORT: u16 = 7447;

fn require_root() {
    // SAFETY: geteuid has no preconditions.
    let uid = unsafe { libc::geteuid() };
    assert_eq!(
        uid, 0,
        "tests/it/hosts_netns.rs needs root to create network namespaces and veth links (CI runs as root); run it as root"
    );
}

fn require_venv() {
    let venv = root().join(".venv");
    assert!(
        venv.is_dir(),
        "{} missing: run `make venv` (SUMO runs through the venv's libsumo)",
        venv.display()
    );
}

fn ip(args: &[&str]) {
    let out = Command::new("ip")
        .args(args)
        .output()
        .expect("run ip (iproute2)");
    assert!(
        out.status.success(),
        "ip {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The router's namespace and one namespace per host; on drop, kills what runs in them and deletes them.
struct Net {
    router: String,
    hosts: Vec<String>,
}

impl Net {
    fn new(tag: &str) -> Net {
        let name = |role: &str| format!("platoon-{}-{tag}-{role}", std::process::id());
        let net = Net {
            router: name("router"),
            hosts: HOSTS.iter().map(|(h, _)| name(h)).collect(),
        };
        // Left over from a killed run of this very process id: start clean.
        net.remove();
        for ns in net.all() {
            ip(&["netns", "add", ns]);
            ip(&["-n", ns, "link", "set", "lo", "up"]);
        }
        for ((_, k), host) in HOSTS.iter().zip(&net.hosts) {
            let side = format!("h{k}");
            ip(&[
                "-n",
                &net.router,
                "link",
                "add",
                &side,
                "type",
                "veth",
                "peer",
                "name",
                "eth0",
                "netns",
                host,
            ]);
            ip(&[
                "-n",
                &net.router,
                "addr",
                "add",
                &format!("10.77.{k}.1/24"),
                "dev",
                &side,
            ]);
            ip(&[
                "-n",
                host,
                "addr",
                "add",
                &format!("10.77.{k}.2/24"),
                "dev",
                "eth0",
            ]);
            ip(&["-n", &net.router, "link", "set", &side, "up"]);
            ip(&["-n", host, "link", "set", "eth0", "up"]);
        }
        let forward = Command::new("ip")
            .args([
                "netns",
                "exec",
                &net.router,
                "cat",
                "/proc/sys/net/ipv4/ip_forward",
            ])
            .output()
            .expect("read ip_forward");
        assert_eq!(
            String::from_utf8_lossy(&forward.stdout).trim(),
            "0",
            "the router's namespace must not forward IP between hosts"
        );
        net
    }

    fn all(&self) -> impl Iterator<Item = &String> {
        std::iter::once(&self.router).chain(&self.hosts)
    }

    fn host(&self, name: &str) -> &str {
        let k = HOSTS.iter().position(|(h, _)| *h == name).expect("a host");
        &self.hosts[k]
    }

    /// `platoon args...` inside namespace `ns`, stdout and stderr piped.
    fn spawn(&self, ns: &str, args: &[&str]) -> Child {
        Command::new("ip")
            .args(["netns", "exec", ns, env!("CARGO_BIN_EXE_platoon")])
            .args(args)
            .current_dir(root())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn platoon in a namespace")
    }

    fn remove(&self) {
        for ns in self.all() {
            if !Path::new("/run/netns").join(ns).exists() {
                continue;
            }
            // Only processes inside our own namespaces, by pid.
            if let Ok(out) = Command::new("ip").args(["netns", "pids", ns]).output() {
                for pid in String::from_utf8_lossy(&out.stdout).split_whitespace() {
                    if let Ok(pid) = pid.parse::<libc::pid_t>() {
                        // SAFETY: kill has no memory preconditions.
                        unsafe { libc::kill(pid, libc::SIGKILL) };
                    }
                }
            }
            let _ = Command::new("ip").args(["netns", "del", ns]).status();
        }
    }
}

impl Drop for Net {
    fn drop(&mut self) {
        self.remove();
    }
}

/// The router's endpoint as host `k` reaches it.
fn router_endpoint(proto: &str, k: u8) -> String {
    format!("{proto}/10.77.{k}.1:{ROUTER_PORT}")
}

/// A shortened copy of paper_straight eps_0_1 (with its SUMO files) named `name`.
fn short_scenario(dir: &Path, name: &str) -> PathBuf {
    let copy = dir.join("scenario");
    std::fs::create_dir(&copy).unwrap();
    for entry in std::fs::read_dir(root().join("sumo_scenarios/paper_straight")).unwrap() {
        let p = entry.unwrap().path();
        std::fs::copy(&p, copy.join(p.file_name().unwrap())).unwrap();
    }
    // zenoh_support::scenario reads the original and writes next to the copied SUMO files.
    let path = zenoh_support::scenario(&copy, "eps_0_1.toml", name, DURATION_S);
    // The initial errors (up to 1.5 m) have not settled within 2 s: a bound the short run meets,
    // so that every run here must exit 0.
    zenoh_support::widen_eps(&path);
    path
}

/// The `access_control` object `platoon zenoh-acl <scenario> args...` prints.
fn zenoh_acl(scenario: &str, args: &[&str]) -> serde_json::Value {
    let r = run(&[&["zenoh-acl", scenario][..], args].concat(), LIMIT);
    assert!(r.status.success(), "zenoh-acl: {}", r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).expect("zenoh-acl prints JSON");
    v["access_control"].clone()
}

/// How the hosts authenticate.
#[derive(Clone, Copy, PartialEq)]
enum Security {
    /// Plain TCP, --insecure everywhere.
    None,
    /// Mutual TLS with one certificate per host, and the router's access control by certificate name.
    MtlsAcl,
}

/// Per host: the extra arguments (`--insecure` or `--zenoh-config FILE`) and the protocol.
struct Setup {
    proto: &'static str,
    args: Vec<(String, Vec<String>)>,
}

impl Setup {
    fn of(&self, who: &str) -> Vec<&str> {
        let (_, a) = self.args.iter().find(|(w, _)| w == who).expect("a role");
        a.iter().map(String::as_str).collect()
    }
}

fn setup(security: Security, dir: &Path, scenario: &str) -> Setup {
    let insecure = |who: &str| (who.to_string(), vec!["--insecure".to_string()]);
    if security == Security::None {
        return Setup {
            proto: "tcp",
            args: ["router", "bridge", "node-a", "node-b"]
                .map(insecure)
                .to_vec(),
        };
    }
    let sans: Vec<String> = HOSTS.iter().map(|(_, k)| format!("10.77.{k}.1")).collect();
    let sans: Vec<&str> = sans.iter().map(String::as_str).collect();
    certificates(
        dir,
        &["router", "bridge", "node-a", "node-b", "laptop"],
        &sans,
    );
    // The router is the hub: it admits the bridge's measurements, each host's followers only, and
    // the laptop's subscriptions.
    let router_acl = zenoh_acl(
        scenario,
        &[
            "--bridge",
            "bridge",
            "--controller",
            "node-a=1,2,3,4",
            "--controller",
            "node-b=5,6,7,8",
            "--observer",
            "laptop",
        ],
    );
    // The bridge, a client of the router, takes from it what controllers and observers may send.
    let bridge_acl = zenoh_acl(scenario, &["--router", "router"]);
    let config = |who: &str, mode: &str, acl: Option<&serde_json::Value>| {
        let mut c = serde_json::json!({
            "mode": mode,
            "scouting": {"multicast": {"enabled": false}},
            "transport": {"link": {"tls": tls(dir, who)}},
        });
        if let Some(acl) = acl {
            c["access_control"] = acl.clone();
        }
        let path = write_config(&dir.join(format!("{who}.json5")), c);
        (
            who.to_string(),
            vec!["--zenoh-config".to_string(), path.display().to_string()],
        )
    };
    Setup {
        proto: "tls",
        args: vec![
            config("router", "router", Some(&router_acl)),
            config("bridge", "client", Some(&bridge_acl)),
            config("node-a", "client", None),
            config("node-b", "client", None),
            config("laptop", "client", None),
        ],
    }
}

fn trace(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join("trace.csv")).expect("trace.csv")
}

/// The in-process run, then the four-namespace one; asserts one trace. Returns the deployment's summary.
fn across_hosts(tag: &str, security: Security) -> String {
    require_root();
    require_venv();
    let tmp = tempfile::tempdir().unwrap();
    let name = format!("hosts_{tag}");
    let s = short_scenario(tmp.path(), &name);
    let s = s.to_str().unwrap();
    let out = |d: &str| tmp.path().join(d).to_str().unwrap().to_string();
    let quiet = ["--no-plots", "--quiet", "--no-check"];
    let local = run(
        &[
            &["run", s, "--out", &out("local"), "--transport", "local"][..],
            &quiet,
        ]
        .concat(),
        LIMIT,
    );
    assert_eq!(
        local.status.code(),
        Some(0),
        "in-process run: {}",
        local.stderr
    );

    let net = Net::new(tag);
    let setup = setup(security, tmp.path(), s);
    let proto = setup.proto;
    let router_listen: Vec<String> = HOSTS
        .iter()
        .flat_map(|(_, k)| ["--listen".to_string(), router_endpoint(proto, *k)])
        .collect();
    let router_listen: Vec<&str> = router_listen.iter().map(String::as_str).collect();
    let mut router = net.spawn(
        &net.router,
        &[&["router"][..], &router_listen, &setup.of("router")].concat(),
    );
    // Ready once it says where it listens.
    let (_, router_stderr) = listening_on(&mut router, proto);
    let wait = ["--startup-timeout-s", "30"];
    let control = |host: &str, k: u8, vehicles: &str| {
        let ep = router_endpoint(proto, k);
        net.spawn(
            net.host(host),
            &[
                &["control", s, "--vehicles", vehicles, "--connect", &ep][..],
                &wait,
                &setup.of(host),
            ]
            .concat(),
        )
    };
    // With access control: node-a's certificate also tries to serve 5-8. The router drops its
    // claims and commands; were they to arrive, the bridge would refuse the second claims on 5-8.
    let rogue = (security == Security::MtlsAcl).then(|| control("node-a", 2, "5,6,7,8"));
    let c1 = control("node-a", 2, "1,2,3,4");
    let c2 = control("node-b", 3, "5,6,7,8");
    // With TLS: an observer on a fifth host, which the bridge waits for.
    let watcher = (security == Security::MtlsAcl).then(|| {
        let ep = router_endpoint(proto, 4);
        let config = setup.of("laptop");
        Command::new("ip")
            .args(["netns", "exec", net.host("laptop")])
            .arg(root().join(".venv/bin/python"))
            .arg(root().join("python_bridge/examples/watch_platoon.py"))
            .args(["--scenario", s, "--connect", &ep, "--every", "0"])
            .args(["--timeout-s", "60", config[0], config[1]])
            .current_dir(root())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn watch_platoon.py in a namespace")
    });
    let observers = [
        "--wait-for-observers",
        if watcher.is_some() { "1" } else { "0" },
    ];
    let ep = router_endpoint(proto, 1);
    let bridge = net.spawn(
        net.host("bridge"),
        &[
            &["bridge", s, "--out", &out("hosts"), "--connect", &ep][..],
            &wait,
            &observers,
            &quiet,
            &setup.of("bridge"),
        ]
        .concat(),
    );
    let b = finish(bridge, LIMIT, "bridge");
    let r1 = finish(c1, LIMIT, "control 1-4");
    let r2 = finish(c2, LIMIT, "control 5-8");
    assert_eq!(b.status.code(), Some(0), "bridge: {}", b.stderr);
    for (r, what) in [(&r1, "control 1-4"), (&r2, "control 5-8")] {
        assert!(r.status.success(), "{what}: {}", r.stderr);
        assert!(r.stdout.contains("run finished"), "{what}: {}", r.stdout);
    }
    if let Some(rogue) = rogue {
        let r = finish(rogue, LIMIT, "node-a's control of 5-8");
        assert!(r.status.success(), "node-a's control of 5-8: {}", r.stderr);
        // The router's access control gives node-a no read of followers 5-8's measurements
        // (nor their claims or command keys): it hears nothing to answer, and the run went on
        // with the real controllers (its trace is checked below).
        let sent: u64 = r
            .stdout
            .split("run finished: ")
            .nth(1)
            .and_then(|rest| rest.split(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("node-a's control of 5-8: {}", r.stdout));
        assert_eq!(sent, 0, "node-a's control of 5-8: {}", r.stdout);
    }
    if let Some(watcher) = watcher {
        let w = finish(watcher, LIMIT, "watch_platoon.py");
        assert!(
            w.status.success(),
            "watch_platoon.py: {}{}",
            w.stdout,
            w.stderr
        );
        for part in ["status=finished", "incomplete=0", "undecodable=0"] {
            assert!(w.stdout.contains(part), "watch_platoon.py: {}", w.stdout);
        }
    }

    // SAFETY: kill has no memory preconditions; the router is our child, not yet reaped.
    unsafe { libc::kill(router.id() as libc::pid_t, libc::SIGTERM) };
    let mut r = finish(router, Duration::from_secs(10), "router after SIGTERM");
    r.stderr = router_stderr.join().unwrap();
    assert_eq!(r.status.code(), Some(0), "router: {}", r.stderr);
    assert!(r.stderr.contains("platoon router: stopped"), "{}", r.stderr);

    let reference = trace(&tmp.path().join("local"));
    assert!(reference.len() > 10_000, "a short trace");
    assert!(
        reference == trace(&tmp.path().join("hosts")),
        "the trace across hosts differs from the in-process run's"
    );
    let summary = std::fs::read_to_string(tmp.path().join("hosts/summary.json")).unwrap();
    assert!(summary.contains("\"late_commands\": 0"), "{summary}");
    assert!(summary.contains("\"rejected_messages\": 0"), "{summary}");
    summary
}

#[test]
fn bridge_and_controllers_on_three_hosts_through_a_router_give_the_in_process_trace() {
    across_hosts("plain", Security::None);
}

#[test]
fn over_mtls_with_the_routers_access_control_the_trace_is_still_the_in_process_one() {
    across_hosts("mtls", Security::MtlsAcl);
}

#[test]
fn router_usage_errors_exit_2_naming_the_flag() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: [(Vec<String>, &str); 4] = [
        (
            vec!["--listen".into(), "tcp/no-such-host.invalid:7447".into()],
            "--listen",
        ),
        (
            vec!["--listen".into(), "udp/127.0.0.1:7447".into()],
            "--listen",
        ),
        (vec![], "--listen"),
        // A network endpoint with neither a securing configuration nor --insecure.
        (
            vec!["--listen".into(), "tcp/127.0.0.1:0".into()],
            "--zenoh-config",
        ),
    ];
    for (args, flag) in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let r = run(&[&["router"][..], &args].concat(), LIMIT);
        assert_eq!(r.status.code(), Some(2), "router {args:?}: {}", r.stderr);
        assert!(
            r.stderr.contains(flag),
            "router {args:?} does not name {flag}: {}",
            r.stderr
        );
    }
    // A configuration without access control is refused, as a bridge's is.
    let config = write_config(
        &tmp.path().join("open.json5"),
        serde_json::json!({"mode": "router", "listen": {"endpoints": ["tcp/127.0.0.1:0"]}}),
    );
    let r = run(
        &["router", "--zenoh-config", config.to_str().unwrap()],
        LIMIT,
    );
    assert_eq!(r.status.code(), Some(2), "{}", r.stderr);
    assert!(r.stderr.contains("access_control"), "{}", r.stderr);
}
