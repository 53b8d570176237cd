//! Helpers shared by the Zenoh tests: short scenario variants, private endpoints, children with time
//! limits, pure runs, and certificates and configurations for mTLS.
#![allow(dead_code)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose,
};
use serde_json::json;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Writes a copy of a scenario (a paper_straight file, or a path under sumo_scenarios/) with a
/// unique name (the key prefix) and a shorter run.
pub fn scenario(dir: &Path, base: &str, name: &str, duration_s: f64) -> PathBuf {
    let folder = if base.contains('/') {
        ""
    } else {
        "paper_straight"
    };
    let text = std::fs::read_to_string(root().join("sumo_scenarios").join(folder).join(base))
        .expect("read the base scenario");
    let mut out = String::new();
    for line in text.lines() {
        let l = if line.starts_with("name = ") {
            format!("name = \"{name}\"")
        } else if line.starts_with("duration_s = ") {
            format!("duration_s = {duration_s:?}")
        } else if line.starts_with("settle_window_s = ") {
            format!("settle_window_s = [0.0, {duration_s:?}]")
        } else if line.starts_with("windows_s = ") {
            "windows_s = []".to_string()
        } else {
            line.to_string()
        };
        out.push_str(&l);
        out.push('\n');
    }
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, out).expect("write the scenario");
    path
}

/// A Zenoh client session to `ep`, logged in as `login` (a per-run credential file's login).
pub fn logged_in(
    ep: &str,
    login: &platoon::transport::zenoh::credentials::Login,
) -> zenoh::Session {
    use zenoh::Wait;
    let mut c = zenoh::Config::default();
    for (k, v) in [
        ("mode", "\"client\"".to_string()),
        ("scouting/multicast/enabled", "false".into()),
        ("connect/endpoints", format!("[\"{ep}\"]")),
        ("transport/auth/usrpwd/user", format!("\"{}\"", login.user)),
        (
            "transport/auth/usrpwd/password",
            format!("\"{}\"", login.password),
        ),
    ] {
        c.insert_json5(k, &v).unwrap();
    }
    zenoh::open(c)
        .wait()
        .expect("a client with the run's login")
}

/// Widens a copy of eps_0_1.toml's eps to 2 m: its initial errors (up to 1.5 m) count on a
/// short run's settle window, and every run of it must exit 0.
pub fn widen_eps(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.contains("\neps_m = 0.1\n"), "eps_0_1.toml changed");
    std::fs::write(path, text.replacen("\neps_m = 0.1\n", "\neps_m = 2.0\n", 1)).unwrap();
}

/// Rewrites the scenario at `path` with the tables of the TOML `fragment` added or replaced.
pub fn with_tables(path: &Path, fragment: &str) {
    let mut t: toml::Table = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    t.extend(toml::from_str::<toml::Table>(fragment).expect("a TOML fragment"));
    std::fs::write(path, toml::to_string(&t).unwrap()).unwrap();
}

/// A unix-socket endpoint of its own, in the temporary directory: no port to pick, no race.
pub fn endpoint() -> String {
    static NEXT: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = std::env::temp_dir().join(format!("platoon-test-{}-{n}.sock", std::process::id()));
    format!("unixsock-stream/{}", path.display())
}

/// Reads a bridge's stderr until it reports the `proto` endpoint it listens on (port 0 resolved);
/// the rest of its stderr comes back from the handle once it exits.
pub fn listening_on(child: &mut Child, proto: &str) -> (String, std::thread::JoinHandle<String>) {
    use std::io::BufRead;
    let stderr = child.stderr.take().expect("piped stderr");
    let (tx, rx) = std::sync::mpsc::channel();
    let proto = format!("{proto}/");
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            if let Some(rest) = line.split("listening on ").nth(1) {
                let found = rest
                    .split([',', ' '])
                    .find(|e| e.starts_with(&proto))
                    .map(str::to_string);
                if let Some(e) = found {
                    let _ = tx.send(e);
                }
            }
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    let ep = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("the bridge reports where it listens");
    (ep, reader)
}
/// The built binary with `args`, stdout and stderr piped.
pub fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(args)
        .current_dir(root())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn platoon")
}

/// What a finished child left.
pub struct Finished {
    pub status: ExitStatus,
    pub stdout: String,
    pub stderr: String,
    pub took: Duration,
}

/// Waits for `child` at most `limit`, killing it (and failing the test) when it overruns.
pub fn finish(mut child: Child, limit: Duration, what: &str) -> Finished {
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                let _ = e.read_to_string(&mut err);
            }
            panic!("{what} still running after {limit:?}; stderr:\n{err}");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let (mut stdout, mut stderr) = (String::new(), String::new());
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut stdout)
        .unwrap();
    if let Some(mut e) = child.stderr.take() {
        e.read_to_string(&mut stderr).unwrap();
    }
    Finished {
        status,
        stdout,
        stderr,
        took: start.elapsed(),
    }
}

/// Runs the binary to completion within `limit`.
pub fn run(args: &[&str], limit: Duration) -> Finished {
    finish(spawn(args), limit, &format!("platoon {}", args.join(" ")))
}

/// Runs `s` in the pure model behind `transport`, writing `dir` (no plots, no progress bar).
pub fn run_pure(
    s: &platoon::scenario::Scenario,
    transport: &mut dyn platoon::transport::Transport,
    dir: &Path,
) -> anyhow::Result<()> {
    let opts = platoon::runner::RunOptions::into_dir(dir);
    let mut world = platoon::world::pure::PureWorld::new(std::slice::from_ref(s))?;
    platoon::runner::run(s, &mut world, transport, &opts)?
        .ok()
        .map(|_| ())
}

/// A CA and certificates signed by it, written as PEM files into `dir`: `<cn>.pem`, `<cn>.key`;
/// each certificate is valid for the names or IP addresses `sans`.
pub fn certificates(dir: &Path, names: &[&str], sans: &[&str]) {
    let ca_key = KeyPair::generate().unwrap();
    let mut ca = CertificateParams::new(Vec::<String>::new()).unwrap();
    ca.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    ca.distinguished_name
        .push(DnType::CommonName, "platoon test CA");
    ca.key_usages = vec![
        KeyUsagePurpose::KeyCertSign,
        KeyUsagePurpose::DigitalSignature,
    ];
    let ca_cert = ca.self_signed(&ca_key).unwrap();
    std::fs::write(dir.join("ca.pem"), ca_cert.pem()).unwrap();
    let issuer = Issuer::new(ca, ca_key);
    for cn in names {
        let key = KeyPair::generate().unwrap();
        let mut p =
            CertificateParams::new(sans.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap();
        p.distinguished_name.push(DnType::CommonName, *cn);
        p.extended_key_usages = vec![
            ExtendedKeyUsagePurpose::ServerAuth,
            ExtendedKeyUsagePurpose::ClientAuth,
        ];
        let cert = p.signed_by(&key, &issuer).unwrap();
        std::fs::write(dir.join(format!("{cn}.pem")), cert.pem()).unwrap();
        std::fs::write(dir.join(format!("{cn}.key")), key.serialize_pem()).unwrap();
    }
}

/// The TLS section for certificate `cn`.
pub fn tls(dir: &Path, cn: &str) -> serde_json::Value {
    let f = |name: String| dir.join(name).display().to_string();
    json!({
        "root_ca_certificate": f("ca.pem".into()),
        "listen_private_key": f(format!("{cn}.key")),
        "listen_certificate": f(format!("{cn}.pem")),
        "connect_private_key": f(format!("{cn}.key")),
        "connect_certificate": f(format!("{cn}.pem")),
        "enable_mtls": true,
        "verify_name_on_connect": true,
    })
}

/// Writes a Zenoh configuration (JSON) to `path`.
pub fn write_config(path: &Path, config: serde_json::Value) -> PathBuf {
    std::fs::write(path, serde_json::to_string_pretty(&config).unwrap()).unwrap();
    path.to_path_buf()
}
