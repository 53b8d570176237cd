#!/usr/bin/env python3
"""End-to-end check of sumo_scenarios/city_network with platoon_bridge.

SUMO leader "leader" (add_sumo_leader) + 8 followers (add_platoon, 8 m apart behind it) driven by a
simple constant-spacing controller in Python through Bridge.step, until the leader arrives. Checks:
  * no collision / teleport events, no follower lost before the leader arrives;
  * the leader drove every edge of its route (edge ends, the internal junction lanes, J2);
  * each follower's subscribed leader is its predecessor on every step (across edges, the internal
    junction lanes and the priority junction J2), and leader_gap_m equals the gap derived from the
    odometers (route position = start position + odometer) to within 1e-9 m;
  * SUMO applies the commanded speeds unchanged (speedMode 32; also above the 13.89 m/s lane limit).

    .venv/bin/python python_bridge/examples/city_check.py [step_length_s] [duration_s]

The default step is 10 ms, so that the whole route (about 146 s, 14 600 steps) runs in a few
seconds; FINDINGS.md also reports the 1 ms run (146 312 steps). Exit 0 if every check holds, 1
otherwise.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import libsumo

import platoon_bridge
from platoon_bridge import Collision

REPO = Path(__file__).resolve().parents[2]
CFG = REPO / "sumo_scenarios" / "city_network" / "city_network.sumocfg"
DT = float(sys.argv[1]) if len(sys.argv) > 1 else 0.01
T_END = float(sys.argv[2]) if len(sys.argv) > 2 else 200.0
N_F, SPACING, LEN = 8, 8.0, 4.0
GAP_DES = SPACING - LEN
GAP_TOL_M = 1e-9


def main() -> int:
    br = platoon_bridge.Bridge(str(CFG), DT, [])
    try:
        br.add_sumo_leader("leader")
        lpos = libsumo.vehicle.getLanePosition("leader")
        lv = libsumo.vehicle.getSpeed("leader")
        route: list[str] = list(libsumo.vehicle.getRoute("leader"))
        fids = [f"f{i}" for i in range(1, N_F + 1)]
        br.add_platoon("platoon_route", "platoon_car",
                       [(fid, lpos - SPACING * (i + 1), lv, 0) for i, fid in enumerate(fids)])
        speeds = [lv] * N_F
        watch = br.watch  # ["leader", f1..f8]
        s0: list[float] | None = None
        leader_mismatch: list[tuple[float, str, str, str]] = []
        max_gap_err = 0.0
        max_gap_err_where: tuple[float, str, str, str, float, float] | None = None
        max_dv = 0.0
        max_speed = 0.0
        edges_seen: list[str] = []
        collisions: list[Collision] = []
        teleports: list[str] = []
        removed: list[str] = []
        t_step: list[int] = []
        min_gap = 1e9
        clock = time.perf_counter_ns
        t = 0.0
        leader_arrived = False
        while t < T_END:
            c0 = clock()
            res = br.step(speeds, fids)
            t_step.append(clock() - c0)
            t, rows, ev = res.time_s, res.rows, res.events
            collisions += ev.collisions
            teleports += ev.teleports
            if not rows[0].present:
                leader_arrived = True
                break
            removed += ev.removed
            if s0 is None:
                s0 = [r.lane_pos_m - r.odometer_m for r in rows]
            rp = [s0[i] + r.odometer_m for i, r in enumerate(rows)]
            if rows[0].road_id not in edges_seen:
                edges_seen.append(rows[0].road_id)
            new = []
            for i, fid in enumerate(fids):
                r, p = rows[i + 1], rows[i]
                if not r.present:
                    new.append(0.0)
                    continue
                max_dv = max(max_dv, abs(r.speed_mps - speeds[i]))
                max_speed = max(max_speed, r.speed_mps)
                if r.leader_id != watch[i]:
                    leader_mismatch.append((t, fid, r.leader_id, r.road_id))
                else:
                    g_odo = rp[i] - rp[i + 1] - LEN
                    err = abs(r.leader_gap_m - g_odo)
                    min_gap = min(min_gap, r.leader_gap_m)
                    if err > max_gap_err:
                        max_gap_err = err
                        max_gap_err_where = (t, fid, r.road_id, p.road_id, r.leader_gap_m, g_odo)
                gap = r.leader_gap_m if r.leader_id else 50.0
                a = 0.8 * (gap - GAP_DES) + 1.5 * (p.speed_mps - r.speed_mps)
                a = max(-6.0, min(3.0, a))
                new.append(max(0.0, r.speed_mps + a * DT))
            speeds = new
    finally:
        br.close()
    print(f"dt={DT} ran to t={t:.3f} s; leader edges: {edges_seen}")
    print(f"events: collisions={collisions[:5]} ({len(collisions)}), teleports={teleports}, "
          f"removed before the leader arrived={removed}")
    print(f"leader-id mismatches: {len(leader_mismatch)} {leader_mismatch[:5]}")
    print(f"max |leader_gap - odometer gap| = {max_gap_err:.3e} m at {max_gap_err_where}")
    print(f"min follower gap {min_gap:.3f} m; max |v_sumo - v_set| = {max_dv:.3e} m/s; "
          f"max follower speed {max_speed:.3f} m/s")
    print(f"Bridge.step (incl. simulationStep with background traffic): median "
          f"{statistics.median(t_step) / 1e3:.1f} us over {len(t_step)} steps")

    failures: list[str] = []
    if collisions or teleports:
        failures.append(f"{len(collisions)} collision(s) {collisions[:3]}, teleports {teleports}")
    if removed:
        failures.append(f"followers left the network before the leader arrived: {removed}")
    if not leader_arrived:
        failures.append(f"the leader did not arrive within {T_END} s (pass a longer duration)")
    missing = [e for e in route if e not in edges_seen]
    if missing:
        failures.append(f"the leader never drove the route edges {missing} (route {route})")
    if not any(e.startswith(":J2_") for e in edges_seen):
        failures.append(f"the leader never crossed junction J2: {edges_seen}")
    if leader_mismatch:
        failures.append(f"{len(leader_mismatch)} steps where a follower's leader was not its "
                        f"predecessor, first {leader_mismatch[:3]}")
    if max_gap_err > GAP_TOL_M:
        failures.append(f"leader_gap_m differs from the odometer gap by {max_gap_err:.3e} m > "
                        f"{GAP_TOL_M:g} m at {max_gap_err_where}")
    if max_dv != 0.0:
        failures.append(f"SUMO changed a commanded speed by up to {max_dv:.3e} m/s")
    for f in failures:
        print(f"city_check: FAIL: {f}", file=sys.stderr)
    print(f"city_check: {'OK' if not failures else f'{len(failures)} check(s) FAILED'}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
