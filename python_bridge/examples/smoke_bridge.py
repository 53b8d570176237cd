#!/usr/bin/env python3
"""Smoke test and micro-benchmark of platoon_bridge.Bridge on sumo_scenarios/paper_straight.

9 vehicles (front positions 100, 92, ..., 36 m; 4 m bumper gaps), constant 10 m/s, 1000 steps of 1 ms.
Checks that no event happens, that every odometer reads 10 m/s * t, that each vehicle's leader is the
one ahead at a 4 m gap, that observe() repeats the last step, and that the result types carry every
field the Rust side reads by name. Prints the median / p99 cost of Bridge.step and of
libsumo.simulationStep alone (reported, never asserted). Exit 0 if every check holds, 1 otherwise.

    .venv/bin/python python_bridge/examples/smoke_bridge.py
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path
from typing import Any

import libsumo

import platoon_bridge
from platoon_bridge import Collision, StepEvents, StepResult, VehicleRow

REPO = Path(__file__).resolve().parents[2]
CFG = REPO / "sumo_scenarios" / "paper_straight" / "paper_straight.sumocfg"
N_VEH, N_STEPS, DT, V = 9, 1000, 0.001, 10.0
SPACING_M, LENGTH_M = 8.0, 4.0
TOL_M = 1e-9
#: What src/world/sumo.rs reads by attribute name (#[derive(FromPyObject)]).
RUST_READS: dict[type, set[str]] = {
    VehicleRow: {"present", "speed_mps", "accel_mps2", "odometer_m", "leader_id", "leader_gap_m"},
    Collision: {"collider", "victim"},
    StepEvents: {"collisions", "teleports", "arrived", "removed"},
    StepResult: {"rows", "events", "cc_accel_mps2"},
}


def pct(xs: list[int], q: float) -> int:
    s = sorted(xs)
    return s[min(len(s) - 1, int(q * len(s)))]


def main() -> int:
    failures: list[str] = []
    for cls, names in RUST_READS.items():
        missing = names - set(getattr(cls, "_fields"))
        if missing:
            failures.append(f"{cls.__name__} lacks the fields the Rust side reads: {sorted(missing)}")

    ids = [f"f{i}" for i in range(N_VEH)]
    speeds = [V] * N_VEH
    t_step: list[int] = []
    t_sim: list[int] = []
    clock = time.perf_counter_ns
    orig = libsumo.simulationStep

    def timed_sim_step(*a: Any) -> None:
        t0 = clock()
        orig(*a)
        t_sim.append(clock() - t0)

    br = platoon_bridge.Bridge(str(CFG), DT, [])
    try:
        br.add_platoon("platoon_route", "platoon_car",
                       [(vid, 100.0 - SPACING_M * i, V, 0) for i, vid in enumerate(ids)])
        libsumo.simulationStep = timed_sim_step  # measure simulationStep inside Bridge.step
        try:
            for _ in range(N_STEPS):
                t0 = clock()
                res = br.step(speeds, ids)
                t_step.append(clock() - t0)
                ev = res.events
                if ev.collisions or ev.teleports or ev.removed or ev.arrived:
                    failures.append(f"unexpected events at t={res.time_s}: {ev}")
                    break
        finally:
            libsumo.simulationStep = orig
        again = br.observe()
    finally:
        br.close()

    rows = res.rows
    t_want = (N_STEPS + 1) * DT  # add_platoon's insertion step, then N_STEPS
    if abs(res.time_s - t_want) > 1e-9:
        failures.append(f"time after the run {res.time_s} s, expected {t_want} s")
    if again != res:
        failures.append(f"observe() after the last step differs from it:\n{again}\n{res}")
    if len(rows) != N_VEH or not all(r.present for r in rows):
        failures.append(f"expected {N_VEH} present rows, got {rows}")
    odo_err = max(abs(r.odometer_m - V * N_STEPS * DT) for r in rows)
    if odo_err > TOL_M:
        failures.append(f"odometer error {odo_err:.3e} m > {TOL_M:g} m")
    if rows[0].leader_id != "" or rows[0].leader_gap_m != -1.0:
        failures.append(f"the first vehicle has no leader within 200 m, got {rows[0]}")
    for ahead, r in zip(ids, rows[1:]):
        gap_err = abs(r.leader_gap_m - (SPACING_M - LENGTH_M))
        if r.leader_id != ahead or gap_err > TOL_M:
            failures.append(f"expected leader {ahead} at {SPACING_M - LENGTH_M} m, got {r}")
    if any(r.speed_mps != V or r.accel_mps2 != 0.0 for r in rows):
        failures.append(f"speeds or accelerations differ from {V} m/s, 0 m/s^2: {rows}")

    overhead = [a - b for a, b in zip(t_step, t_sim)]
    us = 1e-3
    print(f"t_end={res.time_s:.3f} s, rows={len(rows)}, odometer error max={odo_err:.3e} m, "
          f"gaps={[r.leader_gap_m for r in rows]}")
    print(f"Bridge.step total   : median {statistics.median(t_step) * us:7.1f} us, "
          f"p99 {pct(t_step, .99) * us:7.1f} us")
    print(f"simulationStep alone: median {statistics.median(t_sim) * us:7.1f} us, "
          f"p99 {pct(t_sim, .99) * us:7.1f} us")
    print(f"Bridge overhead     : median {statistics.median(overhead) * us:7.1f} us, "
          f"p99 {pct(overhead, .99) * us:7.1f} us")
    for f in failures:
        print(f"smoke_bridge: FAIL: {f}", file=sys.stderr)
    print(f"smoke_bridge: {'OK' if not failures else f'{len(failures)} check(s) FAILED'}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
