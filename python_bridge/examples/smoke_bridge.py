#!/usr/bin/env python3
"""Smoke test / micro-benchmark of platoon_bridge.Bridge on sumo_scenarios/paper_straight.

9 vehicles (front positions 100, 92, ..., 36 m; 4 m gaps), constant 10 m/s, 1000 steps of 1 ms.
Prints the median / p99 cost of Bridge.step and of libsumo.simulationStep alone, and checks that the
odometer matches 10 m/s * t. Run with the venv interpreter:  .venv/bin/python python_bridge/examples/smoke_bridge.py
"""
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(REPO, "python_bridge"))

import libsumo  # noqa: E402
import platoon_bridge  # noqa: E402

N_VEH, N_STEPS, DT, V = 9, 1000, 0.001, 10.0


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def main():
    cfg = os.path.join(REPO, "sumo_scenarios", "paper_straight", "paper_straight.sumocfg")
    br = platoon_bridge.Bridge(cfg, DT, [])
    ids = [f"f{i}" for i in range(N_VEH)]
    br.add_platoon("platoon_route", "platoon_car", [(vid, 100.0 - 8.0 * i, V, 0) for i, vid in enumerate(ids)])
    speeds = [V] * N_VEH
    t_step, t_sim = [], []
    clock = time.perf_counter_ns
    orig = libsumo.simulationStep

    def timed_sim_step(*a):
        t0 = clock()
        orig(*a)
        t_sim.append(clock() - t0)

    libsumo.simulationStep = timed_sim_step  # measure simulationStep inside Bridge.step
    try:
        for _ in range(N_STEPS):
            t0 = clock()
            t, rows, ev = br.step(speeds, ids)
            t_step.append(clock() - t0)
            if ev["collisions"] or ev["teleports"] or ev["removed"]:
                raise SystemExit(f"unexpected events at t={t}: {ev}")
    finally:
        libsumo.simulationStep = orig
    overhead = [a - b for a, b in zip(t_step, t_sim)]
    odo_err = max(abs(r[7] - V * N_STEPS * DT) for r in rows)
    gaps = [r[9] for r in rows]
    br.close()
    us = 1e-3
    print(f"t_end={t:.3f} s, rows={len(rows)}, odometer error max={odo_err:.3e} m, gaps={gaps}")
    print(f"Bridge.step total   : median {statistics.median(t_step)*us:7.1f} us, p99 {pct(t_step, .99)*us:7.1f} us")
    print(f"simulationStep alone: median {statistics.median(t_sim)*us:7.1f} us, p99 {pct(t_sim, .99)*us:7.1f} us")
    print(f"Bridge overhead     : median {statistics.median(overhead)*us:7.1f} us, p99 {pct(overhead, .99)*us:7.1f} us")


if __name__ == "__main__":
    main()
