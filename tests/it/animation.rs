//! `--animate`: spacing_errors.gif from real runs of the release binary (the pure model, SUMO and
//! a fleet), decoded and checked frame by frame; a run without the flag writes none.

use crate::common;

use std::path::{Path, PathBuf};

use common::{platoon, scenario, show};
use platoon::record::animation::{FILE, FRAMES, FRAME_DELAY_MS, SIZE};

/// Rows above this hold the title (whose time changes every frame); the plot is below.
const TITLE_ROWS: usize = 40;

/// A copy of sumo_scenarios/paper_straight in `dir` (SUMO finds its network there too), with
/// eps_0_1.toml cut to `duration_s`.
fn paper(dir: &Path, duration_s: f64) -> PathBuf {
    for e in std::fs::read_dir(scenario("paper_straight")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
    }
    let path = dir.join("eps_0_1.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("duration_s = 15.0"), "fixture changed");
    let text = crate::common::cut_to(&text, duration_s);
    std::fs::write(&path, text).unwrap();
    path
}

/// `platoon <verb> <file> --out <out> --quiet --no-check <extra>`, which must complete (a
/// shortened run may miss the objectives: exit 1).
fn run(verb: &str, file: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![
        verb,
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--no-check",
    ];
    args.extend_from_slice(extra);
    let o = platoon(&args);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", show(&o));
    // The run's summary, or each platoon's in a fleet.
    let dirs = std::fs::read_dir(out).unwrap().map(|e| e.unwrap().path());
    let platoons: Vec<PathBuf> = dirs.filter(|d| d.join("summary.json").exists()).collect();
    let dirs = if platoons.is_empty() {
        vec![out.to_path_buf()]
    } else {
        platoons
    };
    for d in dirs {
        assert!(
            common::summary(&d).completed,
            "{}: {}",
            d.display(),
            show(&o)
        );
    }
}

/// One decoded frame: RGBA pixels, its size and delay (10 ms units).
struct Frame {
    rgba: Vec<u8>,
    size: (u32, u32),
    delay: u16,
}

impl Frame {
    /// The pixels below the title.
    fn plot(&self) -> &[u8] {
        &self.rgba[TITLE_ROWS * self.size.0 as usize * 4..]
    }

    /// Pixels of exactly this colour.
    fn count(&self, rgb: [u8; 3]) -> usize {
        self.rgba.chunks(4).filter(|p| p[..3] == rgb).count()
    }
}

fn frames(gif_path: &Path) -> Vec<Frame> {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let file = std::fs::File::open(gif_path).unwrap_or_else(|e| panic!("{gif_path:?}: {e}"));
    let mut d = opts.read_info(file).expect("a GIF");
    let mut out = Vec::new();
    while let Some(f) = d.read_next_frame().expect("a frame") {
        out.push(Frame {
            rgba: f.buffer.to_vec(),
            size: (u32::from(f.width), u32::from(f.height)),
            delay: f.delay,
        });
    }
    out
}

/// Every frame is full-size, shows the current errors in red and the platoon moves: the last
/// frame's plot differs from the first, and most frames' plots from the frame before.
fn check_animation(frames: &[Frame], expected: usize) {
    assert_eq!(frames.len(), expected, "frames");
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f.size, SIZE, "frame {k}");
        assert_eq!(u32::from(f.delay) * 10, FRAME_DELAY_MS, "frame {k}");
        // The red line and markers: 8 markers of radius 4 alone are > 300 pixels.
        assert!(f.count([255, 0, 0]) > 300, "frame {k} has no errors drawn");
        assert!(f.count([255, 255, 255]) < f.rgba.len() / 4, "frame {k}");
    }
    assert_ne!(frames[0].plot(), frames[expected - 1].plot());
    let changed = frames
        .windows(2)
        .filter(|w| w[0].plot() != w[1].plot())
        .count();
    assert!(
        changed * 2 > expected,
        "{changed} of {expected} frames differ from the one before"
    );
}

#[test]
fn sim_animate_writes_a_gif_of_evenly_spread_frames_even_without_plots() {
    let tmp = tempfile::tempdir().unwrap();
    let sc = paper(tmp.path(), 3.0);
    let out = tmp.path().join("out");
    run("sim", &sc, &out, &["--animate", "--no-plots"]);
    let gif = out.join(FILE);
    let bytes = std::fs::metadata(&gif).unwrap().len();
    assert!(bytes < 600_000, "{bytes} bytes");
    check_animation(&frames(&gif), FRAMES);
    assert!(!out.join("spacing_errors.png").exists(), "--no-plots");
}

#[test]
fn a_run_shorter_than_the_animation_gets_one_frame_per_step() {
    let tmp = tempfile::tempdir().unwrap();
    // 0.05 s at 1 ms: steps 0..=50.
    let sc = paper(tmp.path(), 0.05);
    let out = tmp.path().join("out");
    run("sim", &sc, &out, &["--animate"]);
    assert_eq!(frames(&out.join(FILE)).len(), 51);
}

#[test]
fn a_run_without_animate_writes_no_gif() {
    let tmp = tempfile::tempdir().unwrap();
    let sc = paper(tmp.path(), 0.5);
    let out = tmp.path().join("out");
    run("sim", &sc, &out, &[]);
    assert!(
        out.join("spacing_errors.png").exists(),
        "the figures are drawn"
    );
    assert!(!out.join(FILE).exists());
}

#[test]
fn run_animate_in_sumo_writes_the_gif() {
    let tmp = tempfile::tempdir().unwrap();
    let sc = paper(tmp.path(), 2.0);
    let out = tmp.path().join("out");
    run("run", &sc, &out, &["--animate", "--no-plots"]);
    let s = common::summary(&out);
    assert_eq!(s.backend, "sumo");
    check_animation(&frames(&out.join(FILE)), FRAMES);
}

#[test]
fn each_platoon_of_a_fleet_gets_its_own_gif() {
    let tmp = tempfile::tempdir().unwrap();
    for e in std::fs::read_dir(scenario("freeway_many")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, tmp.path().join(p.file_name().unwrap())).unwrap();
    }
    let mut f: toml::Table = std::fs::read_to_string(tmp.path().join("freeway_many.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let platoons = f["platoons"].as_array_mut().unwrap();
    platoons.truncate(2);
    let names: Vec<String> = platoons
        .iter()
        .map(|p| p["name"].as_str().unwrap().to_string())
        .collect();
    let fleet = tmp.path().join("fleet.toml");
    std::fs::write(&fleet, toml::to_string(&f).unwrap()).unwrap();
    let base = tmp.path().join("platoon.toml");
    let mut t: toml::Table = std::fs::read_to_string(&base).unwrap().parse().unwrap();
    // As tests/it/fleet.rs cuts it: the settle window is the last second, with room for the start.
    t["run"]["duration_s"] = 2.0.into();
    let settle = toml::Value::Array(vec![1.0.into(), 2.0.into()]);
    t["objectives"]["settle_window_s"] = settle.clone();
    t["objectives"]["windows_s"] = toml::Value::Array(vec![settle]);
    t["objectives"]["eps_m"] = 2.0.into();
    std::fs::write(&base, toml::to_string(&t).unwrap()).unwrap();
    let out = tmp.path().join("out");
    run("sim", &fleet, &out, &["--animate", "--no-plots"]);
    let gifs: Vec<Vec<Frame>> = names
        .iter()
        .map(|n| frames(&out.join(n).join(FILE)))
        .collect();
    for g in &gifs {
        assert_eq!(g.len(), FRAMES);
        assert!(g
            .iter()
            .all(|f| f.size == SIZE && f.count([255, 0, 0]) > 300));
    }
    assert!(!out.join(FILE).exists(), "no GIF for the fleet as a whole");
}

#[test]
fn a_gif_that_cannot_be_written_fails_the_run_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let sc = paper(tmp.path(), 2.0);
    let out = tmp.path().join("out");
    // A directory where the GIF goes, put there while the run is on (it lasts 2 s of wall time).
    let args = [
        "sim",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--no-check",
        "--animate",
        "--real-time",
    ];
    let o = crate::common::run_with_folder_in_the_way(&args, &out, FILE);
    assert!(!o.status.success(), "{}", show(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&format!("writing {}", out.join(FILE).display())),
        "{err}"
    );
    let part = out.join(FILE).with_extension("gif.part");
    assert!(!part.exists(), "nothing half-written");
}
