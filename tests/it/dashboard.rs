//! `platoon dashboard` against a real run (SUMO, Zenoh over TCP with the run's credentials), driven
//! in headless Chromium through the DevTools protocol: live status and charts, gain edits through
//! the panel (applied, and refused by the validator), a screenshot, and summary.json's record.

use crate::common;
use crate::zenoh_support;

use std::ffi::OsStr;
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::Child;
use std::time::{Duration, Instant};

use headless_chrome::protocol::cdp::Page::CaptureScreenshotFormatOption;
use headless_chrome::{Browser, LaunchOptions, Tab};
use platoon::core::Gain;
use zenoh_support::{listening_on, root, spawn};

/// Simulated (and, with --real-time, wall-clock) length of the run.
const DURATION_S: f64 = 15.0;
/// How long any one wait may take before the test fails.
const LIMIT: Duration = Duration::from_secs(60);

/// Kills the child when dropped (a failing test leaves no process behind).
struct Guard(Option<Child>);

impl Guard {
    fn child(&mut self) -> &mut Child {
        self.0.as_mut().expect("a child")
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// A shortened copy of paper_straight eps_0_1 with its SUMO files, named `name`.
fn short_scenario(dir: &Path, name: &str) -> PathBuf {
    let copy = dir.join("scenario");
    std::fs::create_dir(&copy).unwrap();
    for entry in std::fs::read_dir(root().join("sumo_scenarios/paper_straight")).unwrap() {
        let p = entry.unwrap().path();
        std::fs::copy(&p, copy.join(p.file_name().unwrap())).unwrap();
    }
    let path = zenoh_support::scenario(&copy, "eps_0_1.toml", name, DURATION_S);
    // The initial errors (up to 1.5 m) have not settled within a short run: a bound it meets.
    zenoh_support::widen_eps(&path);
    path
}

/// Headless Chromium with a fresh profile in `profile`, the flags this machine needs as root.
fn chromium(profile: &Path) -> Browser {
    let args: Vec<&OsStr> = [
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
    ]
    .map(OsStr::new)
    .to_vec();
    let opts = LaunchOptions::default_builder()
        .path(Some(PathBuf::from("/usr/bin/chromium")))
        .headless(true)
        .sandbox(false)
        .window_size(Some((1400, 1000)))
        .user_data_dir(Some(profile.to_path_buf()))
        .args(args)
        .idle_browser_timeout(Duration::from_secs(300))
        .build()
        .expect("launch options");
    Browser::new(opts).expect("start /usr/bin/chromium")
}

/// The JSON value of a JS expression (evaluated as `JSON.stringify(expr)`).
fn js(tab: &Tab, expr: &str) -> serde_json::Value {
    let r = tab
        .evaluate(&format!("JSON.stringify({expr})"), false)
        .unwrap_or_else(|e| panic!("evaluating {expr}: {e}"));
    match r.value {
        Some(serde_json::Value::String(s)) => serde_json::from_str(&s).unwrap(),
        other => panic!("{expr} gave {other:?}"),
    }
}

/// Waits until the JS expression is truthy; fails naming it and the page's state.
fn until(tab: &Tab, expr: &str) {
    let start = Instant::now();
    while js(tab, &format!("!!({expr})")) != serde_json::Value::Bool(true) {
        if start.elapsed() > LIMIT {
            let page = js(tab, "document.body.innerText");
            panic!(
                "waited {LIMIT:?} for {expr}; the page shows:\n{}",
                page.as_str().unwrap_or("")
            );
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The dashboard's URL, from the line it prints once it listens.
fn dashboard_url(child: &mut Child) -> String {
    let stdout = child.stdout.take().expect("piped stdout");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout)
            .lines()
            .map_while(Result::ok)
        {
            let _ = tx.send(line);
        }
    });
    let line = rx
        .recv_timeout(LIMIT)
        .expect("the dashboard prints its URL");
    let rest = line
        .strip_prefix("dashboard: ")
        .unwrap_or_else(|| panic!("not the URL line: {line}"));
    rest.split(' ').next().unwrap().to_string()
}

/// Waits for `child` to exit, at most LIMIT.
fn wait(child: &mut Child) -> std::process::ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        assert!(
            start.elapsed() < LIMIT,
            "a dashboard still runs after {LIMIT:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The first number of an element's text (e.g. the step of "120 / 8000").
fn number(tab: &Tab, id: &str) -> f64 {
    let text = js(tab, &format!("document.getElementById('{id}').textContent"));
    let text = text.as_str().unwrap().to_string();
    text.split([' ', '/'])
        .find_map(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("#{id} shows no number: {text:?}"))
}

/// Chooses follower `vehicle`'s gain `gain` in the panel, types `value` and clicks Apply.
fn edit(tab: &Tab, vehicle: usize, gain: &str, value: &str) {
    until(tab, &format!("[...document.getElementById('gain-follower').options].some(o => o.value === '{vehicle}')"));
    js(tab, &format!(
        "(() => {{ const f = document.getElementById('gain-follower'); f.value = '{vehicle}'; f.dispatchEvent(new Event('change'));
                   const g = document.getElementById('gain-name'); g.value = '{gain}'; g.dispatchEvent(new Event('change'));
                   document.getElementById('gain-value').value = '{value}'; return g.value; }})()"
    ));
    assert_eq!(
        js(tab, "document.getElementById('gain-name').value"),
        gain,
        "the panel offers no {gain}"
    );
    tab.find_element("#gain-apply").unwrap().click().unwrap();
}

/// The reply lines shown in the panel, newest first.
fn replies(tab: &Tab) -> Vec<String> {
    let v = js(
        tab,
        "[...document.querySelectorAll('#gain-replies li')].map(l => l.textContent)",
    );
    serde_json::from_value(v).unwrap()
}

/// Pixels of the PNG inside the CSS-pixel rectangle `r` (x, y, w, h) that are not the white
/// background, and how many distinct colours they have.
fn drawn(png_bytes: &[u8], r: [f64; 4], scale: f64) -> (usize, usize) {
    let decoder = png::Decoder::new(std::io::Cursor::new(png_bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let (w, h) = (info.width as usize, info.height as usize);
    let px = |v: f64| (v * scale).round().max(0.0) as usize;
    let mut count = 0;
    let mut colours = std::collections::BTreeSet::new();
    for y in px(r[1])..px(r[1] + r[3]).min(h) {
        for x in px(r[0])..px(r[0] + r[2]).min(w) {
            let p = &buf[(y * w + x) * channels..][..3];
            if p != [255, 255, 255] {
                count += 1;
                colours.insert([p[0] / 32, p[1] / 32, p[2] / 32]);
            }
        }
    }
    (count, colours.len())
}

#[test]
fn the_dashboard_shows_a_live_run_and_edits_its_gains_in_chromium() {
    let tmp = tempfile::tempdir().unwrap();
    let name = format!("dashboard_{}", std::process::id());
    let scenario = short_scenario(tmp.path(), &name);
    let out = tmp.path().join("out");
    let credentials = tmp.path().join("credentials.json");
    let browser = chromium(&tmp.path().join("chromium"));
    let tab = browser.new_tab().unwrap();

    let mut run = Guard(Some(spawn(&[
        "run",
        scenario.to_str().unwrap(),
        "--real-time",
        "--listen",
        "tcp/127.0.0.1:0",
        "--credentials",
        credentials.to_str().unwrap(),
        "--wait-for-observers",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--no-plots",
        "--quiet",
        "--no-check",
    ])));
    let (endpoint, run_stderr) = listening_on(run.child(), "tcp");
    let mut dashboard = Guard(Some(spawn(&[
        "dashboard",
        "--connect",
        &endpoint,
        "--platoon",
        &name,
        "--credentials",
        credentials.to_str().unwrap(),
        "--http",
        "127.0.0.1:0",
    ])));
    let url = dashboard_url(dashboard.child());
    // A second one finds the platoon's name in the scenario and exits when the run is done.
    let mut second = Guard(Some(spawn(&[
        "dashboard",
        "--connect",
        &endpoint,
        "--scenario",
        scenario.to_str().unwrap(),
        "--credentials",
        credentials.to_str().unwrap(),
        "--http",
        "127.0.0.1:0",
        "--exit-when-done",
    ])));
    assert!(dashboard_url(second.child()).starts_with("http://127.0.0.1:"));
    tab.navigate_to(&url)
        .unwrap()
        .wait_until_navigated()
        .unwrap();

    // Live: the step and time shown advance while the run goes on.
    until(&tab, "window.dashboard && dashboard.frames > 0");
    assert_eq!(
        js(&tab, "document.getElementById('status').textContent"),
        "running"
    );
    let (step, time_s) = (number(&tab, "step"), number(&tab, "time"));
    until(
        &tab,
        &format!("parseFloat(document.getElementById('step').textContent) > {step}"),
    );
    assert!(
        number(&tab, "time") > time_s,
        "the time shown did not advance"
    );

    // A post without the page's token is refused.
    let forbidden = tab
        .evaluate(
            "fetch('/gain', {method: 'POST', headers: {'Content-Type': 'application/json'}, body: JSON.stringify({vehicle: 3, gain: 'k3', value: 1})}).then(r => r.status)",
            true,
        )
        .unwrap()
        .value;
    assert_eq!(forbidden, Some(serde_json::json!(403)));

    // A valid k3 for follower 3 is applied from a step the reply names.
    edit(&tab, 3, "k3", "400");
    until(
        &tab,
        "document.getElementById('gain-replies').textContent.includes('applied at step')",
    );
    let applied = replies(&tab)[0].clone();
    assert!(
        applied.starts_with("follower 3: k3 = 400 applied at step "),
        "{applied}"
    );
    let at_step: u64 = applied.rsplit(' ').next().unwrap().parse().unwrap();
    // An out-of-bounds k3 is refused, naming the validator's bound.
    edit(&tab, 3, "k3", "2500");
    until(
        &tab,
        "document.getElementById('gain-replies').textContent.includes('refused')",
    );
    let refused = replies(&tab)[0].clone();
    assert!(
        refused.starts_with("follower 3: k3 = 2500 refused"),
        "{refused}"
    );
    assert!(refused.contains("k3*T must be < 2"), "{refused}");

    // Each chart holds data for every follower.
    until(&tab, "dashboard.charts.spacing.data[0].length > 50");
    for chart in ["spacing", "force"] {
        let counts = js(
            &tab,
            &format!(
                "dashboard.charts.{chart}.data.slice(1).map(s => s.filter(x => x !== null).length)"
            ),
        );
        let counts: Vec<usize> = serde_json::from_value(counts).unwrap();
        assert_eq!(counts.len(), 8, "{chart}: {counts:?}");
        assert!(counts.iter().all(|&n| n > 50), "{chart} series: {counts:?}");
    }
    until(&tab, "dashboard.charts.triggers.data[0].length > 0");

    // The screenshot shows the charts: lines of several colours on the white page.
    let shot = tab
        .capture_screenshot(CaptureScreenshotFormatOption::Png, None, None, true)
        .unwrap();
    if let Some(path) = std::env::var_os("PLATOON_DASHBOARD_SCREENSHOT") {
        std::fs::write(path, &shot).unwrap();
    }
    let rect: [f64; 4] = serde_json::from_value(js(
        &tab,
        "(r => [r.x, r.y, r.width, r.height])(document.getElementById('chart-spacing').getBoundingClientRect())",
    ))
    .unwrap();
    let scale = js(&tab, "window.devicePixelRatio").as_f64().unwrap();
    let (ink, colours) = drawn(&shot, rect, scale);
    let area = rect[2] * rect[3] * scale * scale;
    assert!(
        ink as f64 > 0.02 * area,
        "the spacing chart is nearly blank: {ink} of {area} pixels drawn"
    );
    assert!(
        colours >= 6,
        "the spacing chart has {colours} colours: not the followers' lines"
    );

    // The run ends; the dashboard stays up and shows the final state.
    let finished = zenoh_support::finish(
        run.0.take().unwrap(),
        Duration::from_secs(120),
        "platoon run",
    );
    let run_err = run_stderr.join().unwrap_or_default();
    let failure = std::fs::read_to_string(out.join("summary.json")).unwrap_or_default();
    assert!(
        finished.status.success(),
        "platoon run: {:?}\n{run_err}\n{}\n{failure}",
        finished.status,
        finished.stdout
    );
    until(
        &tab,
        "document.getElementById('status').textContent === 'finished'",
    );
    assert!(
        dashboard.child().try_wait().unwrap().is_none(),
        "the dashboard exited with the run"
    );
    // Keeping up, it missed no frame (a lagging one would show how many, from the step numbers).
    assert_eq!(
        js(&tab, "document.getElementById('missed-frames').textContent"),
        "0"
    );

    // summary.json records both edits, the taken one at the step the page showed.
    let edits = common::summary(&out).gain_edits;
    let taken = edits
        .iter()
        .find(|e| e.accepted)
        .unwrap_or_else(|| panic!("no taken edit: {edits:?}"));
    assert_eq!(
        (taken.follower, taken.gain, taken.value, taken.step),
        (3, Gain::K3, 400.0, at_step)
    );
    let refused = edits
        .iter()
        .find(|e| !e.accepted)
        .unwrap_or_else(|| panic!("no refused edit: {edits:?}"));
    assert_eq!(
        (refused.follower, refused.gain, refused.value),
        (3, Gain::K3, 2500.0)
    );
    assert!(
        refused
            .reason
            .as_deref()
            .unwrap_or("")
            .contains("k3*T must be < 2"),
        "{refused:?}"
    );

    let done = wait(second.child());
    assert!(
        done.success(),
        "the --exit-when-done dashboard exited with {done:?}"
    );

    // SIGTERM (as Ctrl-C) stops the dashboard cleanly.
    let pid = dashboard.child().id() as libc::pid_t;
    unsafe { libc::kill(pid, libc::SIGTERM) };
    let stopped = wait(dashboard.child());
    assert!(stopped.success(), "the dashboard stopped with {stopped:?}");
}

#[test]
fn bad_dashboard_flags_exit_2_naming_the_flag() {
    let o = common::platoon(&["dashboard", "--connect", "tcp/127.0.0.1:1"]);
    common::expect_bad_input(&o, &["--platoon"]);
    let o = common::platoon(&["dashboard", "--platoon", "p", "--http", "localhost"]);
    common::expect_bad_input(&o, &["--http"]);
    let o = common::platoon(&[
        "dashboard",
        "--platoon",
        "a/b",
        "--insecure",
        "--connect",
        "tcp/127.0.0.1:1",
    ]);
    common::expect_bad_input(&o, &["--platoon", "a/b"]);
    let o = common::platoon(&[
        "dashboard",
        "--platoon",
        "p",
        "--connect",
        "udp/127.0.0.1:1",
    ]);
    common::expect_bad_input(&o, &["--connect", "udp/127.0.0.1:1"]);
    let o = common::platoon(&["dashboard", "--scenario", "no/such.toml"]);
    common::expect_bad_input(&o, &["no/such.toml"]);
}
