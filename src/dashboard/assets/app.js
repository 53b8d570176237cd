// The dashboard page: live charts of the run from /events, and the gain panel that posts to /gain.
"use strict";

const TOKEN = document.querySelector('meta[name="platoon-token"]').content;
const WINDOW_S = 60;          // simulated seconds on the charts
const MAX_TRIGGERS = 20000;   // points on the trigger raster
const REDRAW_MS = 200;
const COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
  "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];

const $ = (id) => document.getElementById(id);
const fmt = (x, digits) => (x === null || x === undefined ? "–" : Number(x).toFixed(digits));

// Everything the page shows, bounded to the last WINDOW_S seconds.
const run = {
  vehicles: [],          // follower numbers in frame order
  t: [], err: [], force: [], age: [],
  trig: [],              // [time_s, follower index]
  satFrames: [], trigCount: [], revCount: [], t0: null,
  last: null, status: null, lastStep: -1,
};
const charts = {};
window.dashboard = { charts, run, frames: 0, errors: [] };
window.addEventListener("error", (e) => window.dashboard.errors.push(String(e.message)));

function color(k) { return COLORS[k % COLORS.length]; }

// A y range over the 1st to 99th percentile of what is shown, so one spike does not flatten the rest.
function robust(u) {
  const xs = u.data.slice(1).flat().filter((x) => x !== null && Number.isFinite(x)).sort((a, b) => a - b);
  if (!xs.length) return [-1, 1];
  const lo = xs[Math.floor(0.01 * (xs.length - 1))], hi = xs[Math.ceil(0.99 * (xs.length - 1))];
  const pad = 0.1 * (hi - lo) || 1;
  return [lo - pad, hi + pad];
}

function lineChart(el, title, unit, vehicles, opts) {
  opts = opts || {};
  const series = [{ label: "t (s)" }].concat(vehicles.map((v, k) => ({
    label: "follower " + v, stroke: color(k), width: 1,
  })));
  const y = opts.robust ? { range: (u) => robust(u) } : {};
  return new uPlot({
    title, width: el.clientWidth || 800, height: 190, series,
    legend: { show: !!opts.legend, live: false },
    scales: { x: { time: false }, y },
    axes: [{ label: "time (s)" }, { label: unit, space: 20, size: 60 }],
  }, [[]].concat(vehicles.map(() => [])), el);
}

function rasterChart(el, vehicles) {
  const series = [{ label: "t (s)" }].concat(vehicles.map((v, k) => ({
    label: "follower " + v, stroke: color(k), fill: color(k),
    paths: () => null, points: { show: true, size: 4, fill: color(k) },
  })));
  const opts = {
    title: "Event triggers", width: el.clientWidth || 800, height: 150, series,
    legend: { show: false },
    scales: { x: { time: false }, y: { range: [0.5, vehicles.length + 0.5] } },
    axes: [{ label: "time (s)" }, {
      label: "follower", size: 60,
      splits: () => vehicles.map((_, k) => k + 1),
      values: (u, ticks) => ticks.map((t) => vehicles[t - 1]),
    }],
  };
  return new uPlot(opts, [[]].concat(vehicles.map(() => [])), el);
}

function reset(vehicles) {
  for (const c of Object.values(charts)) c.destroy();
  run.vehicles = vehicles;
  run.t = []; run.trig = []; run.lastStep = -1;
  run.err = vehicles.map(() => []);
  run.force = vehicles.map(() => []);
  run.age = vehicles.map(() => []);
  run.satFrames = vehicles.map(() => 0);
  run.trigCount = vehicles.map(() => 0);
  run.revCount = vehicles.map(() => 0);
  run.t0 = null;
  charts.spacing = lineChart($("chart-spacing"), "Spacing error", "m", vehicles, { legend: true });
  charts.force = lineChart($("chart-force"), "Force (1st to 99th percentile)", "N", vehicles, { robust: true });
  charts.triggers = rasterChart($("chart-triggers"), vehicles);
  charts.v2v = lineChart($("chart-v2v"), "V2V age", "s", vehicles);
  fillFollowers();
}

function sameVehicles(frame) {
  return frame.followers.length === run.vehicles.length &&
    frame.followers.every((f, k) => f.vehicle === run.vehicles[k]);
}

// Drops what is older than WINDOW_S before the newest time.
function prune() {
  const newest = run.t[run.t.length - 1];
  let n = 0;
  while (n < run.t.length && run.t[n] < newest - WINDOW_S) n++;
  if (n > 0) {
    run.t.splice(0, n);
    for (const a of [run.err, run.force, run.age]) for (const s of a) s.splice(0, n);
  }
  let m = 0;
  while (m < run.trig.length && (run.trig[m][0] < newest - WINDOW_S || run.trig.length - m > MAX_TRIGGERS)) m++;
  if (m > 0) run.trig.splice(0, m);
}

function ingest(frame) {
  if (!sameVehicles(frame)) reset(frame.followers.map((f) => f.vehicle));
  if (frame.step <= run.lastStep) return;
  run.lastStep = frame.step;
  run.last = frame;
  window.dashboard.frames++;
  if (frame.time_s === null) return;
  run.t.push(frame.time_s);
  if (run.t0 === null) run.t0 = frame.time_s;
  const fresh = [];
  frame.followers.forEach((f, k) => {
    run.err[k].push(f.spacing_error_m);
    run.force[k].push(f.force_n);
    run.age[k].push(f.v2v_age_s);
    if (f.saturated) run.satFrames[k]++;
    for (const t of f.trigger_times_s || []) if (t !== null) fresh.push([t, k]);
    run.trigCount[k] += (f.trigger_times_s || []).length;
    run.revCount[k] += f.force_reversals || 0;
  });
  fresh.sort((a, b) => a[0] - b[0]);
  run.trig.push(...fresh);
  prune();
  dirty = true;
}

function rasterData() {
  const xs = run.trig.map((p) => p[0]);
  const ys = run.vehicles.map((_, k) => run.trig.map((p) => (p[1] === k ? k + 1 : null)));
  return [xs].concat(ys);
}

let dirty = false;
function redraw() {
  if (dirty && charts.spacing) {
    dirty = false;
    charts.spacing.setData([run.t].concat(run.err));
    charts.force.setData([run.t].concat(run.force));
    charts.v2v.setData([run.t].concat(run.age));
    charts.triggers.setData(rasterData());
    showRun();
    showFollowers();
  }
}
setInterval(redraw, REDRAW_MS);

function showRun() {
  const f = run.last, s = run.status;
  $("status").textContent = s ? s.state : (f ? "running" : "waiting");
  const step = f ? f.step : (s ? Math.max(s.steps_run - 1, 0) : null);
  const planned = f ? f.steps_planned : (s ? s.steps_planned : null);
  $("step").textContent = step === null ? "–" : step + " / " + planned;
  $("time").textContent = f && f.time_s !== null ? f.time_s.toFixed(2) + " s" : "–";
  $("reason").textContent = s && s.reason ? s.reason : "";
}

// Sign reversals of the force command per second since the first frame.
function reversalsPerS(k) {
  const span = run.last && run.t0 !== null ? run.last.time_s - run.t0 : 0;
  return span > 0 ? (run.revCount[k] / span).toFixed(1) : "–";
}

function showFollowers() {
  const f = run.last;
  if (!f) return;
  const rows = f.followers.map((x, k) => "<tr><td>" + x.vehicle + "</td><td>" + (x.law || "–") +
    "</td><td>" + fmt(x.spacing_error_m, 3) + "</td><td>" + fmt(x.force_n, 0) +
    "</td><td>" + fmt(x.applied_force_n, 0) + "</td><td" + (x.saturated ? ' class="sat"' : "") + ">" +
    (x.saturated ? "yes" : "no") + " (" + run.satFrames[k] + ")</td><td>" + fmt(x.v2v_age_s, 3) +
    "</td><td>" + run.trigCount[k] + "</td><td>" + reversalsPerS(k) + "</td></tr>");
  document.querySelector("#followers tbody").innerHTML = rows.join("");
}

// Gain panel: followers whose law has live gains, and those gains.
function tunable() {
  return run.last ? run.last.followers.filter((f) => f.gains && Object.keys(f.gains).length) : [];
}

function fillFollowers() {
  const sel = $("gain-follower"), keep = sel.value;
  const opts = [["all", "all"]].concat(tunable().map((f) => [String(f.vehicle), "follower " + f.vehicle]));
  sel.innerHTML = opts.map(([v, l]) => '<option value="' + v + '">' + l + "</option>").join("");
  if (opts.some(([v]) => v === keep)) sel.value = keep;
  fillGains();
}

function chosen() {
  const v = $("gain-follower").value;
  return tunable().filter((f) => v === "all" || String(f.vehicle) === v);
}

function fillGains() {
  const sel = $("gain-name"), keep = sel.value;
  const names = [...new Set(chosen().flatMap((f) => Object.keys(f.gains)))].sort();
  sel.innerHTML = names.map((n) => '<option value="' + n + '">' + n + "</option>").join("");
  if (names.includes(keep)) sel.value = keep;
  fillValue();
}

function fillValue() {
  const f = chosen().find((x) => $("gain-name").value in x.gains);
  if (f) $("gain-value").value = f.gains[$("gain-name").value];
}

$("gain-follower").addEventListener("change", fillGains);
$("gain-name").addEventListener("change", fillValue);

function addReply(cls, text) {
  const li = document.createElement("li");
  li.className = cls;
  li.textContent = text;
  $("gain-replies").prepend(li);
  while ($("gain-replies").children.length > 100) $("gain-replies").lastChild.remove();
}

function showReply(r) {
  const what = "follower " + r.vehicle + ": " + (r.gain === null ? "request" : r.gain + " = " + r.value);
  if (r.accepted) addReply("accepted", what + " applied at step " + r.step);
  else addReply("refused", what + " refused" + (r.step === null ? "" : " at step " + r.step) + ": " + r.reason);
}

$("gain-panel").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  $("gain-error").textContent = "";
  const gain = $("gain-name").value, value = Number($("gain-value").value);
  const targets = chosen().filter((f) => gain in f.gains);
  if (!gain || !targets.length) { $("gain-error").textContent = "no follower has a live gain to edit yet"; return; }
  for (const f of targets) {
    const r = await fetch("/gain", {
      method: "POST",
      headers: { "Content-Type": "application/json", "X-Platoon-Token": TOKEN },
      body: JSON.stringify({ vehicle: f.vehicle, gain, value }),
    });
    if (r.status !== 202) {
      const body = await r.json().catch(() => ({ error: r.statusText }));
      $("gain-error").textContent = "follower " + f.vehicle + ": " + body.error;
    }
  }
});

// The event stream: the kept frames first, then each message as it comes.
const source = new EventSource("/events");
source.addEventListener("open", () => { $("conn").textContent = "connected"; });
source.addEventListener("error", () => { $("conn").textContent = "reconnecting"; });
source.addEventListener("frames", (e) => {
  run.vehicles = [];
  $("gain-replies").innerHTML = "";
  for (const f of JSON.parse(e.data)) ingest(f);
  fillFollowers();
  redraw();
});
source.addEventListener("frame", (e) => {
  const f = JSON.parse(e.data);
  const known = tunable().length;
  ingest(f);
  if (tunable().length !== known) fillFollowers();
});
source.addEventListener("status", (e) => { run.status = JSON.parse(e.data); showRun(); });
source.addEventListener("reply", (e) => showReply(JSON.parse(e.data)));
// Frames the dashboard's Zenoh session missed (dropped while it lagged; the run never waits).
source.addEventListener("gaps", (e) => {
  const g = JSON.parse(e.data);
  $("missed-frames").textContent = g.missed_frames + " in " + g.gaps + " gap(s), last between steps " + g.last_gap_steps.join(" and ");
});
source.addEventListener("lagged", (e) => { $("conn").textContent = "connected (skipped " + e.data + " messages)"; });
