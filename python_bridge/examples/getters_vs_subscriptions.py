#!/usr/bin/env python3
"""Why platoon_bridge reads watched vehicles with libsumo's getters, not vehicle subscriptions.

Inserts freeway_many's 64 platoons (576 vehicles, no background traffic) with
Bridge.add_platoons, drives them at varying speeds, and at every step checks that the bridge's
rows (getters) equal what vehicle subscriptions report (speed, acceleration, odometer, leader
and gap, bit for bit). Then prints, per vehicle and step, what each costs: simulationStep alone,
the getters the bridge calls, and the same values by subscription (reported, never asserted).
Exit 0 if every value agrees, 1 otherwise.

    .venv/bin/python python_bridge/examples/getters_vs_subscriptions.py [--steps 500]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import libsumo

import platoon_bridge

REPO = Path(__file__).resolve().parents[2]
DIR = REPO / "sumo_scenarios" / "freeway_many"
PLATOONS, SIZE, PITCH_M, DT = 64, 9, 140.0, 0.001
C = libsumo.constants
VARS = [C.VAR_SPEED, C.VAR_ACCELERATION, C.VAR_DISTANCE]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=50)
    steps = ap.parse_args().steps
    routes = Path.cwd() / "platoons_only.rou.xml"
    text = (DIR / "freeway_many.rou.xml").read_text().splitlines()
    routes.write_text("\n".join(ln for ln in text if "<vehicle " not in ln and "<flow " not in ln))
    cfg = Path.cwd() / "platoons_only.sumocfg"
    cfg.write_text((DIR / "freeway_many.sumocfg").read_text()
                   .replace("freeway_many.net.xml", str(DIR / "freeway_many.net.xml"))
                   .replace("freeway_many.rou.xml", str(routes)))
    bridge = platoon_bridge.Bridge(str(cfg), DT, [], positions=False)
    specs: list[platoon_bridge.PlatoonSpec] = []
    ids: list[str] = []
    for p in range(PLATOONS):
        lane, slot = 2 + p % 2, 31 - p // 2
        vehicles = [(f"p{p:02d}.{'leader' if i == 0 else f'f{i}'}", 100.0 + slot * PITCH_M - 8.0 * i,
                     10.0, lane) for i in range(SIZE)]
        ids += [v[0] for v in vehicles]
        specs.append(("freeway", "platoon_car", vehicles, None, []))
    bridge.add_platoons(specs)
    veh = libsumo.vehicle
    for vid in ids:
        veh.subscribe(vid, VARS)
        veh.subscribeLeader(vid, platoon_bridge.LEADER_LOOKAHEAD_M)
    mismatches = 0
    for k in range(steps):
        speeds = [10.0 + 0.5 * ((i + k) % 7) * DT for i in range(len(ids))]
        out = bridge.step(speeds, ids)
        subs = veh.getAllSubscriptionResults()
        for vid, row in zip(ids, out.rows):
            r = subs[vid]
            lid, ldist = r[C.VAR_LEADER]
            want = (r[C.VAR_SPEED], r[C.VAR_ACCELERATION], r[C.VAR_DISTANCE], lid,
                    ldist if lid else -1.0)
            got = (row.speed_mps, row.accel_mps2, row.odometer_m, row.leader_id, row.leader_gap_m)
            if want != got:
                mismatches += 1
                if mismatches <= 5:
                    print(f"step {k} {vid}: getters {got} != subscription {want}")
    cost: dict[str, float] = {}
    t0 = time.perf_counter()
    for _ in range(steps):
        libsumo.simulationStep()
        veh.getAllSubscriptionResults()
    cost["simulationStep + vehicle subscriptions"] = time.perf_counter() - t0
    for vid in ids:
        veh.unsubscribe(vid)
    t0 = time.perf_counter()
    for _ in range(steps):
        libsumo.simulationStep()
    cost["simulationStep alone"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(steps):
        bridge.step([10.0] * len(ids), ids)
    cost["Bridge.step (setSpeed, simulationStep, getters)"] = time.perf_counter() - t0
    bridge.close()
    for what, s in cost.items():
        print(f"{what}: {s / steps / len(ids) * 1e6:.2f} us per vehicle-step "
              f"({len(ids)} vehicles, {steps} steps)")
    if mismatches:
        print(f"getters_vs_subscriptions: {mismatches} rows differ")
        return 1
    print(f"getters_vs_subscriptions: {steps * len(ids)} rows agree bit for bit")
    return 0


if __name__ == "__main__":
    sys.exit(main())
