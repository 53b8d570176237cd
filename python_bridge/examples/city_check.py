#!/usr/bin/env python3
"""End-to-end check of sumo_scenarios/city_network with platoon_bridge.

SUMO leader "leader" (add_sumo_leader) + 8 followers (add_platoon, 8 m apart behind it) driven by a
simple constant-spacing controller in Python through Bridge.step. Checks over the whole run:
  * no collision / teleport events, no platoon vehicle lost;
  * each follower's subscribed leader is its predecessor on every step (across edges, the internal
    junction lanes and the priority junction J2), and leader_gap_m equals the gap derived from the
    odometers (route position = start position + odometer) to within tolerance;
  * SUMO applies the commanded speeds unchanged (speedMode 32; also above the 13.89 m/s lane limit).

  .venv/bin/python python_bridge/examples/city_check.py [step_length_s] [duration_s]
"""
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(REPO, "python_bridge"))
import platoon_bridge  # noqa: E402

DT = float(sys.argv[1]) if len(sys.argv) > 1 else 0.001
T_END = float(sys.argv[2]) if len(sys.argv) > 2 else 200.0
N_F, SPACING, LEN = 8, 8.0, 4.0
GAP_DES = SPACING - LEN


def main():
    cfg = os.path.join(REPO, "sumo_scenarios", "city_network", "city_network.sumocfg")
    br = platoon_bridge.Bridge(cfg, DT, [])
    br.add_sumo_leader("leader")
    import libsumo
    lpos = libsumo.vehicle.getLanePosition("leader")
    lv = libsumo.vehicle.getSpeed("leader")
    fids = [f"f{i}" for i in range(1, N_F + 1)]
    br.add_platoon("platoon_route", "platoon_car",
                   [(fid, lpos - SPACING * (i + 1), lv, 0) for i, fid in enumerate(fids)])
    speeds = [lv] * N_F
    watch = br.watch  # ["leader", f1..f8]
    s0 = None
    leader_mismatch = []
    max_gap_err, max_gap_err_where = 0.0, None
    max_dv = 0.0
    max_speed = 0.0
    edges_seen = []
    events = {"collisions": [], "teleports": [], "removed": []}
    t_step = []
    min_gap = 1e9
    clock = time.perf_counter_ns
    t = 0.0
    while t < T_END:
        c0 = clock()
        t, rows, ev = br.step(speeds, fids)
        t_step.append(clock() - c0)
        for k in events:
            events[k].extend(ev[k])
        if not rows[0][0]:
            break  # leader arrived
        if s0 is None:
            s0 = [r[3] - r[7] for r in rows]
        rp = [s0[i] + r[7] for i, r in enumerate(rows)]
        if rows[0][4] not in edges_seen:
            edges_seen.append(rows[0][4])
        new = []
        for i, fid in enumerate(fids):
            r, p = rows[i + 1], rows[i]
            if not r[0]:
                new.append(0.0)
                continue
            max_dv = max(max_dv, abs(r[1] - speeds[i]))
            max_speed = max(max_speed, r[1])
            if r[8] != watch[i]:
                leader_mismatch.append((t, fid, r[8], r[4]))
            else:
                g_odo = rp[i] - rp[i + 1] - LEN
                err = abs(r[9] - g_odo)
                min_gap = min(min_gap, r[9])
                if err > max_gap_err:
                    max_gap_err, max_gap_err_where = err, (t, fid, r[4], p[4], r[9], g_odo)
            gap = r[9] if r[8] else 50.0
            a = 0.8 * (gap - GAP_DES) + 1.5 * (p[1] - r[1])
            a = max(-6.0, min(3.0, a))
            new.append(max(0.0, r[1] + a * DT))
        speeds = new
    br.close()
    print(f"dt={DT} ran to t={t:.3f} s; leader edges: {edges_seen}")
    print(f"events: collisions={events['collisions'][:5]} ({len(events['collisions'])}), "
          f"teleports={events['teleports']}, removed={events['removed']}")
    print(f"leader-id mismatches: {len(leader_mismatch)} {leader_mismatch[:5]}")
    print(f"max |leader_gap - odometer gap| = {max_gap_err:.3e} m at {max_gap_err_where}")
    print(f"min follower gap {min_gap:.3f} m; max |v_sumo - v_set| = {max_dv:.3e} m/s; "
          f"max follower speed {max_speed:.3f} m/s")
    print(f"Bridge.step (incl. simulationStep with background traffic): median "
          f"{statistics.median(t_step)/1e3:.1f} us over {len(t_step)} steps")


if __name__ == "__main__":
    main()
