#!/usr/bin/env python3
"""Measure the SUMO semantics platoon_bridge relies on (numbers go to python_bridge/FINDINGS.md).

  .venv/bin/python python_bridge/examples/verify_semantics.py [collision|ballistic]

collision: follower closes in on a leader at 1 m/s relative speed (dt = 1 ms, so the gap shrinks by
           1 mm a step); prints the bumper gap at the first reported collision, for the scenario vType
           (collisionMinGapFactor 0) and with --collision.mingap-factor 1 (SUMO's usual default).
ballistic: 2000 steps with random speeds through setSpeed; compares lane position increments with
           (v_old+v)/2*dt and VAR_ACCELERATION with (v-v_old)/dt.
"""
import os
import random
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(REPO, "python_bridge"))
import platoon_bridge  # noqa: E402

CFG = os.path.join(REPO, "sumo_scenarios", "paper_straight", "paper_straight.sumocfg")
DT = 0.001


def collision(extra, min_gap=None):
    import libsumo
    br = platoon_bridge.Bridge(CFG, DT, extra)
    vt = "platoon_car"
    if min_gap is not None:  # same type with another minGap (collisionMinGapFactor stays 0)
        vt = "mg_test"
        libsumo.vehicletype.copy("platoon_car", vt)
        libsumo.vehicletype.setMinGap(vt, min_gap)
    start_gap = 3.0 if min_gap is None else min_gap + 1.0
    br.add_platoon("platoon_route", vt, [("a", 100.0, 10.0, 0), ("b", 96.0 - start_gap, 11.0, 0)])
    prev = None
    for _ in range(5000):
        t, rows, ev = br.step([10.0, 11.0], ["a", "b"])
        gap = rows[0][3] - 4.0 - rows[1][3]  # from lane positions
        if ev["collisions"]:
            print(f"extra={extra} minGap={min_gap}: first collision reported at t={t:.3f} s with "
                  f"gap(lanepos)={gap:+.4f} m, gap(leader sub)={rows[1][9]:+.4f} m; previous step "
                  f"gap {prev:+.4f} m, no collision; {ev['collisions']}")
            break
        prev = gap
    br.close()


def ballistic():
    br = platoon_bridge.Bridge(CFG, DT, [])
    br.add_platoon("platoon_route", "platoon_car", [("a", 100.0, 10.0, 0)])
    rng = random.Random(1)
    t, rows, _ = br.step([10.0], ["a"])
    v_old, x_old = rows[0][1], rows[0][3]
    max_dx = max_da = max_dv = 0.0
    for _ in range(2000):
        v = max(0.0, v_old + rng.uniform(-0.03, 0.03))  # |a| up to 30 m/s^2
        t, rows, _ = br.step([v], ["a"])
        _, vs, a, x = rows[0][:4]
        max_dx = max(max_dx, abs((x - x_old) - (v_old + v) / 2 * DT))
        max_da = max(max_da, abs(a - (v - v_old) / DT))
        max_dv = max(max_dv, abs(vs - v))
        v_old, x_old = vs, x
    br.close()
    print(f"ballistic, 2000 steps: max |dx - (v_old+v)/2*dt| = {max_dx:.3e} m, "
          f"max |a - (v-v_old)/dt| = {max_da:.3e} m/s^2, max |v_sumo - v_set| = {max_dv:.3e} m/s")


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "all"
    if what in ("collision", "all"):
        collision([])                                          # scenario vType: factor 0, minGap 0
        collision([], min_gap=2.5)                             # factor 0, minGap 2.5
        collision(["--collision.mingap-factor", "1"], min_gap=2.5)  # SUMO's usual default factor
    if what in ("ballistic", "all"):
        ballistic()
