//! Fleets: several platoons in one world (sumo_scenarios/freeway_many). Each platoon of a fleet
//! runs as it would alone, on every transport; the shipped 64-platoon freeway holds its envelope
//! in SUMO; bad fleet files are refused before anything is written; --real-time paces a run.

use crate::common;

use std::path::{Path, PathBuf};

use common::{expect_bad_input, platoon, scenario, show};

/// Copies the files of sumo_scenarios/`folder` into `dir`.
fn copy_folder(folder: &str, dir: &Path) {
    for e in std::fs::read_dir(scenario(folder)).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
    }
}

/// A fleet file `body` named `file` beside a copy of sumo_scenarios/`folder` in `dir`.
fn fleet_beside(folder: &str, dir: &Path, file: &str, body: &str) -> PathBuf {
    copy_folder(folder, dir);
    let path = dir.join(file);
    std::fs::write(&path, body).unwrap();
    path
}

/// A copy of sumo_scenarios/freeway_many in `dir`, `duration_s` long (settle window: its last
/// second, eps 2 m: the 1.5 m initial errors do not settle in a few seconds), with the fleet cut
/// to its first `platoons` platoons in `fleet.toml`.
fn freeway(dir: &Path, platoons: usize, duration_s: f64) -> PathBuf {
    copy_folder("freeway_many", dir);
    let base = dir.join("platoon.toml");
    let mut t: toml::Table = std::fs::read_to_string(&base).unwrap().parse().unwrap();
    t["run"]["duration_s"] = duration_s.into();
    let from_s = (duration_s - 1.0).max(0.0);
    let settle = toml::Value::Array(vec![from_s.into(), duration_s.into()]);
    t["objectives"]["settle_window_s"] = settle.clone();
    t["objectives"]["windows_s"] = toml::Value::Array(vec![settle]);
    t["objectives"]["eps_m"] = 2.0.into();
    std::fs::write(&base, toml::to_string(&t).unwrap()).unwrap();
    let mut f: toml::Table = std::fs::read_to_string(dir.join("freeway_many.toml"))
        .unwrap()
        .parse()
        .unwrap();
    f["platoons"].as_array_mut().unwrap().truncate(platoons);
    let path = dir.join("fleet.toml");
    std::fs::write(&path, toml::to_string(&f).unwrap()).unwrap();
    path
}

/// Platoon `name` of the fleet file at `fleet` as a lone scenario file: the base with its
/// entry's tables merged by hand, key by key (its departure is the fleet's, not the scenario's).
fn lone(fleet: &Path, name: &str) -> PathBuf {
    let dir = fleet.parent().unwrap();
    let f: toml::Table = std::fs::read_to_string(fleet).unwrap().parse().unwrap();
    let entry = f["platoons"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"].as_str() == Some(name))
        .unwrap();
    let base = dir.join(f["scenario"].as_str().unwrap());
    let mut t: toml::Table = std::fs::read_to_string(base).unwrap().parse().unwrap();
    for (table, keys) in entry.as_table().unwrap() {
        let Some(keys) = keys.as_table() else {
            continue;
        };
        for (k, v) in keys {
            let base = t[table.as_str()].as_table_mut().unwrap();
            base.insert(k.clone(), v.clone());
        }
    }
    t["name"] = name.into();
    let path = dir.join(format!("lone_{name}.toml"));
    std::fs::write(&path, toml::to_string(&t).unwrap()).unwrap();
    path
}

/// `platoon <verb> <file> --out <out>` without figures, progress or check.
fn launch(verb: &str, file: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        verb,
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-plots",
        "--quiet",
        "--no-check",
    ];
    args.extend_from_slice(extra);
    platoon(&args)
}

/// `launch`, which must exit 0.
fn run(verb: &str, file: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let o = launch(verb, file, out, extra);
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    o
}

fn trace(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join("trace.csv")).unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
}

fn fleet_summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// Each platoon's trace in a 3-platoon fleet (two on one lane, one beside them, background
/// traffic on the other lanes) equals its trace when it runs alone: no platoon sees another's
/// data, and namespacing changes no figure.
fn each_platoon_runs_as_it_would_alone(verb: &str, extra: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    let fleet = freeway(tmp.path(), 3, 2.0);
    let out = tmp.path().join("fleet");
    run(verb, &fleet, &out, extra);
    let s = fleet_summary(&out);
    assert_eq!(s["platoons"], 3, "{s}");
    assert_eq!(s["followers"], 24, "{s}");
    assert_eq!(s["ok"], true, "{s}");
    for name in ["p00", "p01", "p02"] {
        let alone = tmp.path().join(format!("alone_{name}"));
        run(verb, &lone(&fleet, name), &alone, extra);
        assert!(
            trace(&out.join(name)) == trace(&alone),
            "{verb}: platoon {name}'s trace differs from its lone run"
        );
        let p: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(name).join("summary.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(p["scenario"], name);
    }
}

#[test]
fn each_platoon_of_a_fleet_runs_as_it_would_alone_in_the_pure_model() {
    each_platoon_runs_as_it_would_alone("sim", &[]);
}

#[test]
fn each_platoon_of_a_fleet_runs_as_it_would_alone_in_sumo() {
    each_platoon_runs_as_it_would_alone("run", &["--transport", "local"]);
}

/// Sets platoon `name` of the fleet file at `fleet` to depart at `depart_s`, running until the
/// world's end (`end_s`), with `objectives` (a TOML inline table) on its own clock.
fn depart_later(fleet: &Path, name: &str, depart_s: f64, end_s: f64, objectives: &str) {
    let mut f: toml::Table = std::fs::read_to_string(fleet).unwrap().parse().unwrap();
    let entry = f["platoons"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|p| p["name"].as_str() == Some(name))
        .unwrap();
    let entry = entry.as_table_mut().unwrap();
    entry.insert("depart_s".into(), depart_s.into());
    entry["run"]
        .as_table_mut()
        .unwrap()
        .insert("duration_s".into(), (end_s - depart_s).into());
    let o: toml::Table = format!("o = {objectives}").parse().unwrap();
    entry.insert("objectives".into(), o["o"].clone());
    std::fs::write(fleet, toml::to_string(&f).unwrap()).unwrap();
}

/// SUMO's own record of when each vehicle departed (tripinfo-output), s.
fn sumo_departures(tripinfo: &Path) -> Vec<(String, f64)> {
    let text = std::fs::read_to_string(tripinfo).unwrap();
    text.split("<tripinfo ")
        .skip(1)
        .map(|t| {
            let attr = |a: &str| {
                let at = t
                    .find(&format!(" {a}=\""))
                    .unwrap_or_else(|| panic!("{a}: {t}"));
                let rest = &t[at + a.len() + 3..];
                rest[..rest.find('"').unwrap()].to_string()
            };
            let id = t[t.find("id=\"").unwrap() + 4..].split('"').next().unwrap();
            (id.to_string(), attr("depart").parse().unwrap())
        })
        .collect()
}

/// A platoon that departs at 1 s of a 2 s world: SUMO's tripinfo says its vehicles entered then
/// (the other platoon's at 0 s), its trace is its lone run's byte for byte (its steps, times and
/// windows count from its departure), and the summaries say when it departed.
fn a_later_platoon_runs_as_it_would_alone(verb: &str, extra: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    let fleet = freeway(tmp.path(), 2, 2.0);
    depart_later(
        &fleet,
        "p01",
        1.0,
        2.0,
        "{ settle_window_s = [0.0, 1.0], windows_s = [[0.0, 1.0]] }",
    );
    let alone = tmp.path().join("alone");
    run(verb, &lone(&fleet, "p01"), &alone, extra);
    let tripinfo = tmp.path().join("tripinfo.xml");
    let mut f: toml::Table = std::fs::read_to_string(&fleet).unwrap().parse().unwrap();
    let args = ["--tripinfo-output", tripinfo.to_str().unwrap()];
    let args = [&args[..], &["--tripinfo-output.write-unfinished", "true"]].concat();
    f["platoons"][0]["sumo"]
        .as_table_mut()
        .unwrap()
        .insert("extra_args".into(), args.into());
    std::fs::write(&fleet, toml::to_string(&f).unwrap()).unwrap();
    let out = tmp.path().join("fleet");
    run(verb, &fleet, &out, extra);
    assert!(
        trace(&out.join("p01")) == trace(&alone),
        "{verb}: the later platoon's trace differs from its lone run"
    );
    let s = fleet_summary(&out);
    assert_eq!(s["steps_recorded"], 2001, "{s}");
    assert_eq!(s["per_platoon"][1]["depart_s"], 1.0, "{s}");
    assert_eq!(s["ok"], true, "{s}");
    let p = fleet_summary(&out.join("p01"));
    assert_eq!(p["departure"]["step"], 1000, "{p}");
    assert_eq!(p["steps_recorded"], 1001, "{p}");
    assert!(fleet_summary(&out.join("p00")).get("departure").is_none());
    // An envelope bounds every platoon on its own clock: a window past the later one's end is refused.
    let o = platoon(&["envelope", "record", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    let o = platoon(&[
        "envelope",
        "record",
        out.to_str().unwrap(),
        "--window",
        "1.5,2",
    ]);
    expect_bad_input(
        &o,
        &[
            "p01",
            "--window",
            "[1.5, 2] s has no sample",
            "departure at 1 s",
        ],
    );
    if verb == "run" {
        let departed: Vec<_> = sumo_departures(&tripinfo)
            .into_iter()
            .filter(|(id, _)| id.starts_with("p0"))
            .collect();
        assert_eq!(departed.len(), 18, "{departed:?}");
        for (id, t) in departed {
            let due = if id.starts_with("p01.") { 1.0 } else { 0.0 };
            assert_eq!(t, due, "SUMO says {id} departed at {t} s");
        }
    }
}

#[test]
fn a_platoon_that_departs_later_runs_as_it_would_alone_in_the_pure_model() {
    a_later_platoon_runs_as_it_would_alone("sim", &[]);
}

#[test]
fn a_platoon_that_departs_later_enters_sumo_then_and_runs_as_it_would_alone() {
    a_later_platoon_runs_as_it_would_alone("run", &["--transport", "local"]);
}

/// A platoon whose place is still taken when it departs fails the run, naming the vehicles in
/// the way; the platoons' summaries say why, and the one that never departed shows no figures.
#[test]
fn a_departure_onto_an_occupied_lane_fails_the_run_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let fleet = freeway(tmp.path(), 2, 2.0);
    let objectives = "{ settle_window_s = [0.0, 1.0], windows_s = [] }";
    depart_later(&fleet, "p01", 1.0, 2.0, objectives);
    let mut f: toml::Table = std::fs::read_to_string(&fleet).unwrap().parse().unwrap();
    f["platoons"][1]["sumo"]["lane"] = f["platoons"][0]["sumo"]["lane"].clone();
    std::fs::write(&fleet, toml::to_string(&f).unwrap()).unwrap();
    let out = tmp.path().join("out");
    let o = launch("run", &fleet, &out, &["--transport", "local"]);
    assert_eq!(o.status.code(), Some(1), "{}", show(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("platoon p01 departing at 1 s") && err.contains("occupied there by p00."),
        "{err}"
    );
    let p = fleet_summary(&out.join("p01"));
    assert_eq!(p["steps_recorded"], 0, "{p}");
    assert!(p["failure"].as_str().unwrap().contains("occupied"), "{p}");
    let row = String::from_utf8_lossy(&o.stdout)
        .lines()
        .find(|l| l.starts_with("p01 "))
        .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
        .unwrap_or_default();
    assert_eq!(row, "p01 8 - - - NO -", "{}", show(&o));
}

/// Manoeuvres run on the platoon's own clock: a platoon that enters 10 s after the first, in
/// SUMO with traffic, completes the same join, in the same time from its start_s.
#[test]
fn a_platoon_that_departs_later_completes_its_join() {
    let tmp = tempfile::tempdir().unwrap();
    let fleet = fleet_beside(
        "manoeuvres",
        tmp.path(),
        "fleet_join.toml",
        "name = \"fleet_join\"\nscenario = \"join.toml\"\n\
         [[platoons]]\nname = \"a\"\nsumo = { position_offset_m = 300.0 }\n\
         [[platoons]]\nname = \"b\"\ndepart_s = 10.0\nrun = { duration_s = 40.0 }\n\
         objectives = { settle_window_s = [35.0, 40.0], windows_s = [[0.0, 40.0], [35.0, 40.0]] }\n",
    );
    let out = tmp.path().join("out");
    run("run", &fleet, &out, &["--transport", "local"]);
    let join = |p: &str| {
        let s = fleet_summary(&out.join(p));
        assert_eq!(s["ok"], true, "{p}: {s}");
        assert_eq!(s["collisions"].as_array().unwrap().len(), 0, "{p}: {s}");
        let m = &s["manoeuvres"][0];
        assert_eq!(m["completed"], true, "{p}: {m}");
        m["time_to_complete_s"].as_f64().unwrap()
    };
    let (a, b) = (join("a"), join("b"));
    assert!((a - b).abs() < 0.01, "join took {a} s in a, {b} s in b");
}

/// A platoon on SUMO's own CC model (Ploeg) that departs at 2 s, on the lane of another: its CC
/// law is selected once it is in, and its trace is its lone run's.
#[test]
fn a_platoon_on_sumos_cc_model_that_departs_later_runs_as_it_would_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let fleet = fleet_beside(
        "cc_crosscheck",
        tmp.path(),
        "cc_fleet.toml",
        "name = \"cc_fleet\"\nscenario = \"cc_crosscheck.toml\"\n\
         [[platoons]]\nname = \"a\"\nsumo = { position_offset_m = 400.0 }\n\
         run = { duration_s = 4.0 }\n\
         objectives = { settle_window_s = [1.0, 2.0], windows_s = [[0.0, 2.0]] }\n\
         [[platoons]]\nname = \"b\"\ndepart_s = 2.0\nrun = { duration_s = 2.0 }\n\
         objectives = { settle_window_s = [1.0, 2.0], windows_s = [[0.0, 2.0]] }\n",
    );
    let law = ["--law", "sumo_cc_ploeg", "--transport", "local"];
    let (out, alone) = (tmp.path().join("out"), tmp.path().join("alone"));
    run("run", &fleet, &out, &law);
    run("run", &lone(&fleet, "b"), &alone, &law);
    assert!(
        trace(&out.join("b")) == trace(&alone),
        "the later CC platoon's trace differs from its lone run"
    );
}

/// With a platoon that departs half-way, too.
#[test]
fn a_fleet_gives_the_same_traces_over_zenoh_as_in_process() {
    let tmp = tempfile::tempdir().unwrap();
    let fleet = freeway(tmp.path(), 4, 1.0);
    let objectives = "{ settle_window_s = [0.0, 0.5], windows_s = [] }";
    depart_later(&fleet, "p03", 0.5, 1.0, objectives);
    let (local, zenoh) = (tmp.path().join("local"), tmp.path().join("zenoh"));
    run("run", &fleet, &local, &["--transport", "local"]);
    run("run", &fleet, &zenoh, &[]);
    assert_eq!(fleet_summary(&zenoh)["transport"], "zenoh");
    for name in ["p00", "p01", "p02", "p03"] {
        assert!(
            trace(&local.join(name)) == trace(&zenoh.join(name)),
            "platoon {name}: the Zenoh trace differs from the in-process one"
        );
    }
}

/// Runs the shipped fleet `rel` in SUMO (full summaries, every 1000th step traced): every
/// platoon holds the envelope beside it, without a collision. Returns the fleet's summary.
fn shipped_fleet_holds_its_envelope(rel: &str, out: &Path) -> serde_json::Value {
    let o = platoon(&[
        "run",
        scenario(rel).to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-plots",
        "--quiet",
        "--transport",
        "local",
        "--trace-every",
        "1000",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    let s = fleet_summary(out);
    for l in s["per_platoon"].as_array().unwrap() {
        assert_eq!(l["envelope_held"], true, "{l}");
        assert_eq!(l["collisions"], 0, "{l}");
        let dir = out.join(l["platoon"].as_str().unwrap());
        assert!(dir.join("check.json").is_file() && dir.join("trace.csv").is_file());
    }
    s
}

/// The shipped fleet, whole: 64 platoons of 8 followers among background traffic, checked
/// against freeway_many.envelope.toml platoon by platoon.
#[test]
fn freeway_many_holds_its_envelope_in_sumo() {
    let tmp = tempfile::tempdir().unwrap();
    let s = shipped_fleet_holds_its_envelope(
        "freeway_many/freeway_many.toml",
        &tmp.path().join("freeway"),
    );
    assert_eq!(
        (s["platoons"].as_u64(), s["followers"].as_u64()),
        (Some(64), Some(512))
    );
    assert_eq!(s["steps_recorded"], 15001, "{s}");
    assert_eq!(s["per_platoon"].as_array().unwrap().len(), 64);
}

/// The shipped departures: six platoons entering at one place, two every 10 s, each on its own
/// clock, hold the envelope recorded from the pure model, in SUMO with traffic.
#[test]
fn freeway_departures_holds_its_envelope_in_sumo() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("departures");
    let s = shipped_fleet_holds_its_envelope("freeway_many/freeway_departures.toml", &out);
    assert_eq!(s["steps_recorded"], 35001, "{s}");
    let lines = s["per_platoon"].as_array().unwrap();
    let departs: Vec<f64> = lines
        .iter()
        .map(|l| l["depart_s"].as_f64().unwrap())
        .collect();
    assert_eq!(departs, [0.0, 0.0, 10.0, 10.0, 20.0, 20.0]);
    for (l, depart_s) in lines.iter().zip(departs) {
        let p = fleet_summary(&out.join(l["platoon"].as_str().unwrap()));
        let steps = 35001 - (depart_s * 1000.0) as u64;
        assert_eq!(p["steps_recorded"], steps, "{p}");
    }
}

/// Writes a fleet file over the freeway copy's base and returns its path.
fn fleet_file(dir: &Path, body: &str) -> PathBuf {
    let path = dir.join("bad.toml");
    std::fs::write(&path, body).unwrap();
    path
}

#[test]
fn bad_fleet_files_are_refused_naming_the_platoon_and_key_before_anything_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    freeway(tmp.path(), 2, 2.0);
    let two = |a: &str, b: &str| {
        format!(
            "name = \"f\"\nscenario = \"platoon.toml\"\n[[platoons]]\nname = \"a\"\n{a}\n[[platoons]]\nname = \"b\"\n{b}\n"
        )
    };
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            two("", "").replace("name = \"b\"", "name = \"a\""),
            vec!["platoons[2].name", "\"a\""],
        ),
        (
            two("", "controller = { k3 = -5.0 }"),
            vec!["platoons[2] (b): controller.k3", "positive"],
        ),
        (
            two("", "run = { control_period_s = 0.0005 }"),
            vec!["platoons[2] (b): run.control_period_s", "shares one world"],
        ),
        (
            two(
                "",
                "run = { duration_s = 1.0 }\nobjectives = { settle_window_s = [0.0, 1.0], windows_s = [] }",
            ),
            vec!["platoons[2] (b): run.duration_s"],
        ),
        (
            two("", "run = { duration_s = 1.0 }"),
            vec![
                "platoons[2] (b): objectives.settle_window_s",
                "is not in the run, [0, 1] s",
            ],
        ),
        (
            two("", "").replace("name = \"b\"", "name = \"b/c\""),
            vec!["platoons[2].name", "letters"],
        ),
        (
            two("", "").replace("scenario = \"platoon.toml\"", "scenario = \"missing.toml\""),
            vec!["scenario", "missing.toml"],
        ),
        (
            two("", "").replace("scenario =", "seed = 3\nscenario ="),
            vec!["seed", "unknown key"],
        ),
        (
            two("", "") + "seed = 3\n",
            vec!["platoons[2] (b)", "unknown field `seed`"],
        ),
        (
            "name = \"f\"\nscenario = \"platoon.toml\"\nplatoons = []\n".into(),
            vec!["platoons", "non-empty"],
        ),
        (two("", "depart_s = -1.0"), vec!["platoons[2].depart_s", ">= 0"]),
        (two("", "depart_s = \"soon\""), vec!["platoons[2].depart_s", "number"]),
        (
            two("", "depart_s = 0.0005"),
            vec!["platoons[2].depart_s", "whole number of control periods"],
        ),
        (
            two("", "depart_s = 1.0"),
            vec![
                "platoons[2] (b): run.duration_s",
                "ends with the first platoon at 2 s",
                "run.duration_s to 1 s",
            ],
        ),
        (
            two(
                "depart_s = 1.0\nrun = { duration_s = 1.0 }\nobjectives = { settle_window_s = [0.0, 1.0], windows_s = [] }",
                "",
            ),
            vec!["platoons[1].depart_s", "departs at 0 s"],
        ),
        (
            two(
                "",
                "depart_s = 1.0\nrun = { duration_s = 1.0 }\nobjectives = { settle_window_s = [0.0, 1.0], windows_s = [] }\nleader = { kind = \"sumo\", vehicle_id = \"bg0\" }",
            ),
            vec!["platoons[2].depart_s", "SUMO vehicle"],
        ),
    ];
    for (body, names) in cases {
        let path = fleet_file(tmp.path(), &body);
        let out = tmp.path().join("never");
        let o = platoon(&[
            "sim",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        expect_bad_input(&o, &names);
        assert!(!out.exists(), "{body}: wrote {}", out.display());
    }
    // What a fleet cannot do yet is refused by name, too.
    let path = fleet_file(tmp.path(), &two("", ""));
    let out = tmp.path().join("never");
    let o = platoon(&[
        "run",
        path.to_str().unwrap(),
        "--external-controllers",
        "--out",
        out.to_str().unwrap(),
    ]);
    expect_bad_input(&o, &["--external-controllers", "fleet of 2 platoons"]);
    let o = platoon(&[
        "sweep",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    expect_bad_input(&o, &["platoons", "fleet file"]);
    assert!(!out.exists());
}

#[test]
fn a_platoon_entry_replaces_a_law_of_another_kind_and_merges_the_rest() {
    let tmp = tempfile::tempdir().unwrap();
    freeway(tmp.path(), 1, 1.0);
    let path = fleet_file(
        tmp.path(),
        "name = \"f\"\nscenario = \"platoon.toml\"\n\
         [[platoons]]\nname = \"eso\"\ncontroller = { k3 = 250.0 }\n\
         [[platoons]]\nname = \"acc\"\nsumo = { lane = 3 }\n\
         controller = { kind = \"acc\", time_gap_s = 0.5, lambda_per_s = 0.4, standstill_gap_m = 4.0 }\n",
    );
    let out = tmp.path().join("out");
    let o = launch("sim", &path, &out, &[]);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", show(&o));
    let law = |p: &str| {
        let s: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(p).join("summary.json")).unwrap(),
        )
        .unwrap();
        s["followers"][0]["law"].as_str().unwrap().to_string()
    };
    assert_eq!(law("eso"), "et_eso_dsc");
    assert_eq!(law("acc"), "acc");
}

/// --real-time paces the run at wall-clock speed and reports how it kept up.
#[test]
fn real_time_paces_the_run_and_reports_overruns() {
    let tmp = tempfile::tempdir().unwrap();
    freeway(tmp.path(), 1, 1.0);
    let base = tmp.path().join("platoon.toml");
    let out = tmp.path().join("rt");
    let started = std::time::Instant::now();
    run("sim", &base, &out, &["--real-time"]);
    let wall_s = started.elapsed().as_secs_f64();
    // 1 s simulated cannot finish sooner than 1 s of wall clock when paced (the pure run alone
    // takes about 0.02 s).
    assert!(wall_s >= 1.0, "a paced 1 s run took {wall_s} s");
    let s = common::summary(&out);
    let rt = s.real_time.expect("summary.json has real_time");
    assert_eq!(rt.control_period_s, 0.001);
    assert!(rt.overruns <= 1001 && rt.worst_step_ms > 0.0, "{rt:?}");
    let unpaced = tmp.path().join("unpaced");
    run("sim", &base, &unpaced, &[]);
    assert!(common::summary(&unpaced).real_time.is_none());
    assert!(trace(&out) == trace(&unpaced), "pacing changed the trace");
}

/// An observer on the fleet's socket sees every platoon under its own keys, platoon/<p>/...
#[test]
fn an_observer_sees_each_platoon_under_its_own_keys() {
    use zenoh::Wait;
    let tmp = tempfile::tempdir().unwrap();
    let fleet = freeway(tmp.path(), 2, 0.2);
    let socket = format!("unixsock-stream/{}", tmp.path().join("obs.sock").display());
    let out = tmp.path().join("out");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args([
            "run",
            fleet.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--no-plots", "--quiet", "--no-check", "--listen", &socket])
        .args(["--wait-for-observers", "1", "--startup-timeout-s", "30"])
        .spawn()
        .unwrap();
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"client\"").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    c.insert_json5("connect/endpoints", &format!("[\"{socket}\"]"))
        .unwrap();
    c.insert_json5("connect/timeout_ms", "20000").unwrap();
    c.insert_json5("connect/exit_on_failure", "true").unwrap();
    let session = zenoh::open(c).wait().unwrap();
    let seen = std::sync::Arc::new(std::sync::Mutex::new(std::collections::BTreeSet::new()));
    let s2 = seen.clone();
    let _sub = session
        .declare_subscriber("platoon/**")
        .callback(move |s| {
            s2.lock().unwrap().insert(s.key_expr().as_str().to_string());
        })
        .wait()
        .unwrap();
    let _tokens: Vec<_> = ["p00", "p01"]
        .iter()
        .map(|p| {
            let key = format!("platoon/{p}/observer/test");
            session.liveliness().declare_token(key).wait().unwrap()
        })
        .collect();
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    let seen = seen.lock().unwrap();
    for p in ["p00", "p01"] {
        for key in [
            "1/measurement",
            "8/measurement",
            "1/command",
            "8/command",
            "status",
        ] {
            let k = format!("platoon/{p}/{key}");
            assert!(seen.contains(&k), "never saw {k}: {seen:?}");
        }
    }
    assert!(
        seen.iter()
            .all(|k| k.starts_with("platoon/p00/") || k.starts_with("platoon/p01/")),
        "a key outside the platoons' namespaces: {seen:?}"
    );
    // Per-run credentials cover one platoon: a fleet on a network endpoint needs a config.
    let o = platoon(&[
        "run",
        fleet.to_str().unwrap(),
        "--listen",
        "tcp/127.0.0.1:0",
        "--out",
        out.to_str().unwrap(),
    ]);
    expect_bad_input(&o, &["--listen", "--zenoh-config"]);
}
