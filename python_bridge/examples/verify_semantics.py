#!/usr/bin/env python3
"""Check the SUMO semantics platoon_bridge relies on (the numbers are in python_bridge/FINDINGS.md).

    .venv/bin/python python_bridge/examples/verify_semantics.py [collision|ballistic]

collision: a follower closes in on a leader at 0.1 m/s relative speed (dt = 1 ms, so the gap
           shrinks by 0.1 mm a step). SUMO must report the first collision on the first step with
           gap < minGap * collisionMinGapFactor - 0.001 m (the gaps pass the threshold half a step
           off it, so float rounding cannot decide the step), naming the follower as collider, and
           the subscribed leader gap must equal the gap from lane positions. Three cases: the
           scenario vType (factor 0, minGap 0), factor 0 with minGap 2.5 m, and
           --collision.mingap-factor 1 (SUMO's usual default) with minGap 2.5 m.
ballistic: 2000 steps with random speeds through setSpeed; lane position increments must equal
           (v_old + v)/2 * dt, VAR_ACCELERATION (v - v_old)/dt and the speed the one that was set.

Exit 0 if every check holds, 1 otherwise (each failure is printed).
"""

from __future__ import annotations

import random
import sys
from pathlib import Path

import libsumo

import platoon_bridge

REPO = Path(__file__).resolve().parents[2]
CFG = str(REPO / "sumo_scenarios" / "paper_straight" / "paper_straight.sumocfg")
DT = 0.001
LENGTH_M = 4.0
#: SUMO's NUMERICAL_EPS in the collision test gap < minGap * factor - eps.
COLLISION_EPS_M = 0.001
TOL = 1e-9
V_LEADER, V_FOLLOWER = 10.0, 10.1
CLOSING_M_PER_STEP = (V_FOLLOWER - V_LEADER) * DT


def collision(extra: list[str], factor: float, min_gap: float | None = None) -> list[str]:
    """Failures of one closing-in run (empty if SUMO behaved as FINDINGS.md says)."""
    vt = "platoon_car"
    label = f"extra={extra} minGap={min_gap if min_gap is not None else 0.0}"
    threshold = (min_gap or 0.0) * factor - COLLISION_EPS_M
    # about 5 cm before the threshold, no closer than minGap (else the bridge refuses the insertion),
    # and half a step off it, so no step lands on it
    start_gap = max(min_gap or 0.0, threshold) + 0.05 + CLOSING_M_PER_STEP / 2
    max_steps = int((start_gap - threshold) / CLOSING_M_PER_STEP) + 100
    with platoon_bridge.Bridge(CFG, DT, extra) as br:
        if min_gap is not None:  # same type with another minGap (collisionMinGapFactor stays 0)
            vt = "mg_test"
            libsumo.vehicletype.copy("platoon_car", vt)
            libsumo.vehicletype.setMinGap(vt, min_gap)
        br.add_platoon("platoon_route", vt,
                       [("a", 100.0, V_LEADER, 0),
                        ("b", 100.0 - LENGTH_M - start_gap, V_FOLLOWER, 0)])
        prev = start_gap
        for _ in range(max_steps):
            res = br.step([V_LEADER, V_FOLLOWER], ["a", "b"])
            a, b = res.rows
            gap = a.lane_pos_m - LENGTH_M - b.lane_pos_m  # from lane positions
            if res.events.collisions:
                print(f"{label}: first collision reported at t={res.time_s:.3f} s with "
                      f"gap(lanepos)={gap:+.5f} m, gap(leader sub)={b.leader_gap_m:+.5f} m; previous "
                      f"step gap {prev:+.5f} m, no collision; {res.events.collisions}")
                bad = []
                first_below = threshold - CLOSING_M_PER_STEP - TOL < gap < threshold - TOL
                if not (first_below and prev >= threshold - TOL):
                    bad.append(f"{label}: collision reported at gap {gap:+.6f} m (previous step "
                               f"{prev:+.6f} m), expected the first step below {threshold:+.4f} m")
                c = res.events.collisions[0]
                if (c.collider, c.victim) != ("b", "a"):
                    bad.append(f"{label}: expected collider b, victim a, got {c}")
                if b.leader_id != "a" or abs(b.leader_gap_m - gap) > TOL:
                    bad.append(f"{label}: leader subscription {b.leader_id!r} at "
                               f"{b.leader_gap_m:+.6f} m, lane positions give a at {gap:+.6f} m")
                return bad
            prev = gap
    return [f"{label}: no collision reported within {max_steps} steps (last gap {prev:+.4f} m)"]


def ballistic() -> list[str]:
    """Failures of the ballistic-update check."""
    with platoon_bridge.Bridge(CFG, DT, []) as br:
        br.add_platoon("platoon_route", "platoon_car", [("a", 100.0, 10.0, 0)])
        rng = random.Random(1)
        row = br.step([10.0], ["a"]).rows[0]
        v_old, x_old = row.speed_mps, row.lane_pos_m
        max_dx = max_da = max_dv = 0.0
        for _ in range(2000):
            v = max(0.0, v_old + rng.uniform(-0.03, 0.03))  # |a| up to 30 m/s^2
            row = br.step([v], ["a"]).rows[0]
            max_dx = max(max_dx, abs((row.lane_pos_m - x_old) - (v_old + v) / 2 * DT))
            max_da = max(max_da, abs(row.accel_mps2 - (v - v_old) / DT))
            max_dv = max(max_dv, abs(row.speed_mps - v))
            v_old, x_old = row.speed_mps, row.lane_pos_m
    print(f"ballistic, 2000 steps: max |dx - (v_old+v)/2*dt| = {max_dx:.3e} m, "
          f"max |a - (v-v_old)/dt| = {max_da:.3e} m/s^2, max |v_sumo - v_set| = {max_dv:.3e} m/s")
    bad = []
    if max_dx > 1e-12:
        bad.append(f"ballistic: position increments differ from (v_old+v)/2*dt by {max_dx:.3e} m")
    if max_da > TOL:
        bad.append(f"ballistic: VAR_ACCELERATION differs from (v-v_old)/dt by {max_da:.3e} m/s^2")
    if max_dv != 0.0:
        bad.append(f"ballistic: SUMO's speed differs from the speed set by {max_dv:.3e} m/s")
    return bad


def main() -> int:
    what = sys.argv[1] if len(sys.argv) > 1 else "all"
    if what not in ("collision", "ballistic", "all"):
        print(f"verify_semantics: unknown check {what!r} (collision, ballistic or all)",
              file=sys.stderr)
        return 2
    failures: list[str] = []
    if what in ("collision", "all"):
        failures += collision([], 0.0)                          # scenario vType: factor 0, minGap 0
        failures += collision([], 0.0, min_gap=2.5)             # factor 0, minGap 2.5
        failures += collision(["--collision.mingap-factor", "1"], 1.0, min_gap=2.5)  # SUMO's usual
    if what in ("ballistic", "all"):
        failures += ballistic()
    for f in failures:
        print(f"verify_semantics: FAIL: {f}", file=sys.stderr)
    print(f"verify_semantics: {'OK' if not failures else f'{len(failures)} check(s) FAILED'}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
