//! sumo-gui, live (`platoon run --gui`) and in replay (`platoon replay`), under a virtual display
//! (Xvfb, started here): the screenshots must show the platoon in its palette colours, which they
//! do only when the vehicles are coloured and the view follows them. A --gui run's trace is the
//! same as a headless one's. Without a display, --gui is bad input.

use crate::common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

use common::{root, show};

/// A 1 s copy of paper_straight eps_0_1 (with its SUMO files) in `dir`, with a bound that the
/// unsettled start meets.
fn short_scenario(dir: &Path) -> PathBuf {
    for entry in std::fs::read_dir(root().join("sumo_scenarios/paper_straight")).unwrap() {
        let p = entry.unwrap().path();
        std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
    }
    let text = std::fs::read_to_string(dir.join("eps_0_1.toml")).unwrap();
    let edits = [
        ("duration_s = 15.0", "duration_s = 1.0"),
        ("\neps_m = 0.1\n", "\neps_m = 2.0\n"),
        (
            "settle_window_s = [12.0, 15.0]",
            "settle_window_s = [0.5, 1.0]",
        ),
        (
            "windows_s = [[0.0, 15.0], [4.0, 6.0], [6.0, 12.0], [12.0, 15.0]]",
            "windows_s = [[0.0, 1.0]]",
        ),
    ];
    let mut text = text;
    for (from, to) in edits {
        assert!(text.contains(from), "eps_0_1.toml changed: no {from:?}");
        text = text.replacen(from, to, 1);
    }
    let file = dir.join("short.toml");
    std::fs::write(&file, text).unwrap();
    file
}

/// An Xvfb server on a display it picks itself (-displayfd), killed on drop.
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    fn start() -> Self {
        let mut child = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "1280x800x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn Xvfb (make system installs it)");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .expect("Xvfb prints its display number");
        let n: u32 = line.trim().parse().expect("a display number");
        Self {
            child,
            display: format!(":{n}"),
        }
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Runs the platoon binary with `args` on `display` (None: without DISPLAY).
fn platoon_on(display: Option<&str>, args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_platoon"));
    c.args(args).current_dir(root());
    match display {
        Some(d) => c.env("DISPLAY", d),
        None => c.env_remove("DISPLAY"),
    };
    c.output().expect("spawn platoon")
}

/// Pixel counts of a screenshot: in the followers' palette (green through yellow to red), in
/// the leader's blue, and not white.
#[derive(Debug)]
struct Colours {
    followers: usize,
    leader: usize,
    not_white: usize,
}

fn colours(png_file: &Path) -> Colours {
    let decoder = png::Decoder::new(std::fs::File::open(png_file).expect("screenshot exists"));
    let mut reader = decoder.read_info().expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG frame");
    let channels = info.color_type.samples();
    assert!(channels >= 3, "{:?}: not RGB", info.color_type);
    let mut c = Colours {
        followers: 0,
        leader: 0,
        not_white: 0,
    };
    for px in buf[..info.buffer_size()].chunks(channels) {
        let (r, g, b) = (px[0] as i32, px[1] as i32, px[2] as i32);
        // platoon_bridge.gui: green (0,200,0), yellow (255,220,0), red (230,0,0) and their blends.
        if b < 60 && r.max(g) > 170 {
            c.followers += 1;
        }
        // The leader's (40,80,255), not the vType's own (0,153,255).
        if (r - 40).abs() < 30 && (g - 80).abs() < 30 && b > 220 {
            c.leader += 1;
        }
        if r.min(g).min(b) < 240 {
            c.not_white += 1;
        }
    }
    c
}

/// Asserts that the screenshot shows coloured followers and the blue leader.
fn assert_platoon_shown(shot: &Path) {
    let c = colours(shot);
    assert!(c.not_white > 1000, "{} is blank: {c:?}", shot.display());
    assert!(
        c.followers > 500 && c.leader > 50,
        "{} does not show the coloured platoon (uncoloured, or the view is elsewhere): {c:?}",
        shot.display()
    );
}

#[test]
fn gui_run_and_replay_show_the_coloured_platoon_and_keep_the_trace() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let scenario = short_scenario(dir.path());
    let s = scenario.to_str().unwrap();
    let out = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let (headless, live, shot) = (out("headless"), out("live"), out("shot.png"));
    let common = [
        "--transport",
        "local",
        "--no-plots",
        "--quiet",
        "--no-check",
    ];

    let h = platoon_on(
        None,
        &[&["run", s, "--out", &headless][..], &common].concat(),
    );
    assert!(h.status.success(), "headless: {}", show(&h));
    let g = platoon_on(
        Some(&x.display),
        &[
            &["run", s, "--out", &live, "--gui", "--gui-speed", "0"][..],
            &["--gui-screenshot", &shot],
            &common,
        ]
        .concat(),
    );
    assert!(g.status.success(), "--gui: {}", show(&g));
    let trace = |d: &str| std::fs::read(Path::new(d).join("trace.csv")).unwrap();
    assert!(
        trace(&headless) == trace(&live),
        "the --gui run's trace.csv differs from the headless run's"
    );
    assert_platoon_shown(Path::new(&shot));

    let shot2 = out("replay.png");
    let r = platoon_on(
        Some(&x.display),
        &[
            "replay",
            &live,
            "--scenario",
            s,
            "--speed",
            "0",
            "--gui-screenshot",
            &format!("{shot2}@0.5"),
        ],
    );
    assert!(r.status.success(), "replay: {}", show(&r));
    assert_platoon_shown(Path::new(&shot2));
}

#[test]
fn gui_without_a_display_is_bad_input_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = short_scenario(dir.path());
    let s = scenario.to_str().unwrap();
    let run_dir = dir.path().join("run");
    let args = ["run", s, "--out", run_dir.to_str().unwrap(), "--gui"];
    for display in [None, Some(":9999")] {
        let o = platoon_on(display, &args);
        let why = match display {
            None => "DISPLAY is unset",
            Some(_) => "DISPLAY=:9999 is unreachable",
        };
        common::expect_bad_input(&o, &["--gui", why, "xvfb-run"]);
        assert!(!run_dir.exists(), "{display:?}: the run wrote {run_dir:?}");
    }
}

#[test]
fn replay_refuses_what_it_cannot_replay() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = short_scenario(dir.path());
    let s = scenario.to_str().unwrap();
    let pure = dir.path().join("pure");
    let o = common::run_to("sim", &scenario, &pure);
    assert!(o.status.success(), "sim: {}", show(&o));
    let replay = |d: &Path, more: &[&str]| {
        platoon_on(
            Some(":9999"),
            &[&["replay", d.to_str().unwrap()][..], more].concat(),
        )
    };
    // A pure-model run, a directory that is no run, a run without its trace.
    common::expect_bad_input(&replay(&pure, &["--scenario", s]), &["backend", "pure"]);
    common::expect_bad_input(&replay(dir.path(), &[]), &["summary.json"]);
    let sumo = dir.path().join("sumo");
    let o = platoon_on(
        None,
        &[
            "run",
            s,
            "--out",
            sumo.to_str().unwrap(),
            "--transport",
            "local",
            "--no-plots",
            "--quiet",
            "--no-check",
        ],
    );
    assert!(o.status.success(), "run: {}", show(&o));
    // Another scenario than the run's.
    let other = dir.path().join("other.toml");
    let text = std::fs::read_to_string(&scenario).unwrap();
    std::fs::write(&other, text.replacen("seed = 2024", "seed = 7", 1)).unwrap();
    let o = replay(&sumo, &["--scenario", other.to_str().unwrap()]);
    common::expect_bad_input(&o, &["scenario_fingerprint", "other.toml"]);
    // Its own scenario, but no display.
    let o = replay(&sumo, &["--scenario", s]);
    common::expect_bad_input(&o, &["platoon replay", "DISPLAY=:9999 is unreachable"]);
    std::fs::remove_file(sumo.join("trace.csv")).unwrap();
    common::expect_bad_input(
        &replay(&sumo, &["--scenario", s]),
        &["trace.csv", "missing"],
    );
}
