#!/usr/bin/env python3
"""Probes of SUMO 1.28's CC car-following model behind python_bridge/CC_FINDINGS.md.

Each probe prints what it saw. Run: .venv/bin/python python_bridge/examples/cc_probe.py [name ...]
(names: inputs first_step cruise clamps speedmode euler radar250 insertion vtypes order)
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(REPO, "python_bridge"))

import libsumo  # noqa: E402
from platoon_bridge import cc  # noqa: E402

V = libsumo.vehicle
DT = 0.001
VT = """<additional>
    <vType id="cc_car" vClass="passenger" length="4.0" minGap="{mingap}" maxSpeed="50.0"
           accel="{accel}" decel="{decel}" emergencyDecel="100.0" apparentDecel="100.0"
           sigma="0.0" tau="0.001" speedFactor="1.0" speedDev="0.0" collisionMinGapFactor="0.0"
           carFollowModel="CC" lanesCount="1" tauEngine="0.5" ccAccel="1.5" ccDecel="1.5"
           kp="1.0" lambda="0.1" constSpacing="5.0" c1="0.5" xi="1.0" omegaN="0.2"
           ploegH="0.5" ploegKp="0.2" ploegKd="0.7"{extra}/>
</additional>
"""
WORK = ""


def start(ballistic=True, mingap=0.0, accel=100.0, decel=100.0, extra="", expect_fail=False):
    add = os.path.join(WORK, "cc.add.xml")
    with open(add, "w") as f:
        f.write(VT.format(mingap=mingap, accel=accel, decel=decel, extra=extra))
    cmd = ["sumo", "-c", os.path.join(WORK, "paper_straight.sumocfg"), "--additional-files", add,
           "--step-length", repr(DT), "--no-step-log", "true", "--collision.action", "warn"]
    if ballistic:
        cmd += ["--step-method.ballistic", "true"]
    try:
        libsumo.start(cmd)
    except Exception as exc:  # noqa: BLE001
        if expect_fail:
            return str(exc.args[0] if exc.args else exc)
        raise
    return None


def pair(gap=10.0, v=10.0, vf=None, law="acc", params=None, cruise=30.0, lead_type="platoon_car"):
    """Leader L (Krauss, speedMode 32, held at v) and CC follower F, bumper gap `gap`."""
    V.add("L", "platoon_route", typeID=lead_type, depart="now", departPos="200",
          departSpeed=repr(v))
    V.setSpeedMode("L", 32)
    V.add("F", "platoon_route", typeID="cc_car", depart="now", departPos=repr(196.0 - gap),
          departSpeed=repr(v if vf is None else vf))
    libsumo.simulationStep()
    V.setSpeed("L", v)
    if law:
        cc.configure("F", law, params or {}, cruise)


def bc(speed, accel, u, t):
    return cc.Broadcast(speed_mps=speed, accel_mps2=accel, desired_accel_mps2=u, time_s=t)


def u_of(vid):  # controller accel of the last step, full precision: (v' - v)/dt before the engine
    return cc.read(vid)["controller_accel_mps2"]


def probe_inputs():
    """Which inputs each law takes from the fed beacons and which from SUMO's leader."""
    print("[inputs] L at 10 m/s, F at 10 m/s, gap 10 m (minGap 0); feed ccpsa/cclsa with a fake "
          "speed 12 and accel/u 1.0; u after one step vs the formulas")
    for law, params in (("acc", {"time_gap_s": 1.2}),
                        ("path_cacc", {"c1": 0.5, "xi": 1.0, "omega_n_rad_per_s": 0.2,
                                       "desired_gap_m": 5.0}),
                        ("ploeg", {"time_gap_s": 0.5, "kp": 0.2, "kd": 0.7})):
        start()
        pair(law=law, params=params)
        fake = bc(12.0, 0.5, 1.0, 0.001)
        cc.feed("F", fake, fake)
        libsumo.simulationStep()
        u = u_of("F")
        gap = 10.0
        if law == "acc":
            f = {"radar": -1 / 1.2 * (10 - 10 + 0.1 * (-gap + 12 + 2)),
                 "fed": -1 / 1.2 * (10 - 12 + 0.1 * (-gap + 12 + 2))}
        elif law == "path_cacc":
            a3 = -(2 * 1 - 0.5 * 1) * 0.2
            a4 = -1 * 0.2 * 0.5
            a5 = -0.04

            def cacc(vp, vl, ap, al):
                return 0.5 * ap + 0.5 * al + a3 * (10 - vp) + a4 * (10 - vl) + a5 * (5 - gap)
            f = {"fed speeds, u": cacc(12, 12, 1.0, 1.0), "radar speeds, u": cacc(10, 10, 1, 1),
                 "fed speeds, accel": cacc(12, 12, 0.5, 0.5)}
        else:
            def pl(vp, ap):
                return (1 / 0.5 * (0 + 0.2 * (gap - (2 + 0.5 * 10)) + 0.7 * (vp - 10) + ap)) * DT
            f = {"radar speed, fed u": pl(10, 1.0), "fed speed, fed u": pl(12, 1.0),
                 "radar speed, fed accel": pl(10, 0.5)}
        print(f"  {law:9s} SUMO u = {u!r}; candidates: " +
              ", ".join(f"{k}: {v:.6g}" for k, v in f.items()))
        libsumo.close()


def probe_first_step():
    """Controller output before anything was fed, and the ACC standstill distance."""
    print("[first_step] configure, then step WITHOUT feeding (L and F at 10 m/s, gap 10 m)")
    for law in ("acc", "path_cacc", "ploeg"):
        start()
        pair(law=law)
        libsumo.simulationStep()
        print(f"  {law:9s} u = {u_of('F')}  v = {V.getSpeed('F')!r}  a = {V.getAcceleration('F')!r}")
        libsumo.close()
    start()
    pair(law="acc", params={"time_gap_s": 1.0}, gap=12.0)
    libsumo.simulationStep()
    print(f"  acc h=1 v=10 gap=12: u = {u_of('F')} (0 means the standstill distance is exactly 2 m"
          f" of gap-minus-minGap)")
    libsumo.close()
    start(mingap=1.5)
    pair(law="acc", params={"time_gap_s": 1.0}, gap=13.5)
    libsumo.simulationStep()
    print(f"  acc h=1 v=10 bumper gap=13.5, minGap=1.5: u = {u_of('F')}, ccrd = "
          f"{V.getParameter('F', 'carFollowModel.ccrd')}")
    libsumo.close()
    print("  insertion step itself: F appears with v = departSpeed, a = 0; configure before "
          "the vehicle is in the network:")
    start()
    V.add("X", "platoon_route", typeID="cc_car", depart="now", departPos="10", departSpeed="10")
    try:
        V.setParameter("X", "carFollowModel.ccac", "1")
        print("   setParameter before insertion: accepted")
    except libsumo.TraCIException as exc:
        print(f"   setParameter before insertion: {exc.args[0]}")
    libsumo.simulationStep()
    print(f"   after insertion ccac = {V.getParameter('X', 'carFollowModel.ccac')}")
    libsumo.close()


def probe_cruise():
    """ccds caps the speed of every law (speed factor = ccds / lane limit); default 14."""
    print("[cruise] leader ramps 10 -> 20 m/s; follower's max speed over 30 s")
    for law, params, cruise in (("acc", {"time_gap_s": 1.2}, None), ("acc", {"time_gap_s": 1.2}, 30),
                                ("path_cacc", {}, None), ("path_cacc", {}, 17.0),
                                ("ploeg", {}, 17.0)):
        start()
        V.add("L", "platoon_route", typeID="platoon_car", depart="now", departPos="200",
              departSpeed="10")
        V.setSpeedMode("L", 32)
        V.add("F", "platoon_route", typeID="cc_car", depart="now", departPos="180",
              departSpeed="10")
        libsumo.simulationStep()
        V.setParameter("F", "carFollowModel.ccac", str(cc.LAWS[law]))
        if cruise is not None:
            V.setParameter("F", "carFollowModel.ccds", repr(float(cruise)))
        vmax = 0.0
        vmin_late = 1e9
        for k in range(30000):
            t = libsumo.simulation.getTime()
            vl = min(20.0, 10.0 + t)
            V.setSpeed("L", vl)
            b = bc(V.getSpeed("L"), V.getAcceleration("L"), V.getAcceleration("L"), t)
            cc.feed("F", b, b)
            libsumo.simulationStep()
            vmax = max(vmax, V.getSpeed("F"))
            if k >= 10000:
                vmin_late = min(vmin_late, V.getSpeed("F"))
        gap = V.getLanePosition("L") - 4 - V.getLanePosition("F")
        print(f"  {law:9s} ccds={'default' if cruise is None else cruise}: max v_F = {vmax:.6f}, "
              f"min v_F after 10 s = {vmin_late:.3f}, final gap {gap:.2f} m, ccds reads {V.getParameter('F', 'carFollowModel.ccds')}")
        libsumo.close()


def probe_clamps():
    """vType accel/decel bound the engine output; accel also bounds u (maxNextSpeed)."""
    print("[clamps] vType accel=2.6 decel=4.5; PATH CACC follower fed a huge u")
    start(accel=2.6, decel=4.5)
    pair(law="path_cacc")
    for k in range(3000):
        t = libsumo.simulation.getTime()
        b = bc(10.0, 0.0, 50.0, t)
        cc.feed("F", b, b)
        libsumo.simulationStep()
        if k in (0, 1, 2, 1000, 2999):
            print(f"  step {k}: u={u_of('F')} a={V.getAcceleration('F'):.6f}")
    libsumo.close()
    start(accel=2.6, decel=4.5)
    pair(law="path_cacc")
    for k in range(3000):
        t = libsumo.simulation.getTime()
        b = bc(10.0, 0.0, -50.0, t)
        cc.feed("F", b, b)
        libsumo.simulationStep()
        if k in (0, 1, 2, 1000, 2999):
            print(f"  fed u=-50 step {k}: u={u_of('F')} a={V.getAcceleration('F'):.6f}")
    libsumo.close()
    start(accel=100, decel=100)
    pair(law="path_cacc")
    V.setParameter("F", "carFollowModel.ccumax", "0.3")
    V.setParameter("F", "carFollowModel.ccumin", "-0.2")
    b = bc(10.0, 0.0, 50.0, 0.001)
    cc.feed("F", b, b)
    libsumo.simulationStep()
    print(f"  ccumax=0.3, fed u=50: u={u_of('F')} a={V.getAcceleration('F')!r} "
          f"(alpha*0.3 = {DT / 0.501 * 0.3!r})")
    libsumo.close()


def probe_speedmode():
    """Does setSpeedMode / setSpeed change a CC vehicle?"""
    print("[speedmode] ACC follower, gap 10 m; 2000 steps; speed of F with different modes")
    out = {}
    for mode in (None, 0, 31, 32, "setSpeed"):
        start()
        pair(law="acc", params={"time_gap_s": 1.2})
        if mode == "setSpeed":
            V.setSpeed("F", 5.0)
        elif mode is not None:
            V.setSpeedMode("F", mode)
        for k in range(2000):
            libsumo.simulationStep()
        out[mode] = (V.getSpeed("F"), V.getLanePosition("F"))
        libsumo.close()
    for m, r in out.items():
        print(f"  mode {m!s:8s}: v={r[0]!r} pos={r[1]!r}")


def probe_euler():
    print("[euler] same ACC run, ballistic vs Euler; position update check")
    for ball in (True, False):
        start(ballistic=ball)
        pair(law="acc", params={"time_gap_s": 1.2})
        worst = 0.0
        worst_b = 0.0
        for k in range(2000):
            x0, v0 = V.getLanePosition("F"), V.getSpeed("F")
            libsumo.simulationStep()
            x1, v1 = V.getLanePosition("F"), V.getSpeed("F")
            worst = max(worst, abs((x1 - x0) - v1 * DT))
            worst_b = max(worst_b, abs((x1 - x0) - (v0 + v1) / 2 * DT))
        print(f"  ballistic={ball}: v_F(2 s)={V.getSpeed('F')!r}; max|dx - v'dt|={worst:.2e}, "
              f"max|dx - (v+v')/2 dt|={worst_b:.2e}")
        libsumo.close()


def probe_radar250():
    print("[radar250] ACC with the leader beyond 250 m runs the cruise controller")
    start()
    V.add("L", "platoon_route", typeID="platoon_car", depart="now", departPos="600",
          departSpeed="10")
    V.setSpeedMode("L", 32)
    V.add("F", "platoon_route", typeID="cc_car", depart="now", departPos="300", departSpeed="10")
    libsumo.simulationStep()
    V.setSpeed("L", 10)
    cc.configure("F", "acc", {"time_gap_s": 1.2}, 30.0)
    libsumo.simulationStep()
    print(f"  gap 296 m: u={u_of('F')} (cruise: min(1.5, 1*(30-10)) = 1.5); ccrd="
          f"{V.getParameter('F', 'carFollowModel.ccrd')}")
    libsumo.close()
    start()
    pair(law="acc", params={"time_gap_s": 1.2}, gap=100.0)
    libsumo.simulationStep()
    print(f"  gap 100 m: u={u_of('F')} (ACC {-1 / 1.2 * 0.1 * (-100 + 12 + 2):.6g} vs CC 1.5: "
          f"the smaller wins)")
    libsumo.close()
    start()
    pair(law="path_cacc", gap=100.0)
    b = bc(10, 0, 0, 0.001)
    cc.feed("F", b, b)
    libsumo.simulationStep()
    print(f"  PATH CACC gap 100 m (desired 5): u={u_of('F')} (no cruise switch: "
          f"-0.04*(5-100) = 3.8)")
    libsumo.close()


def probe_insertion():
    print("[insertion] CC vehicles among speed-controlled Krauss vehicles")
    start()
    V.add("K1", "platoon_route", typeID="platoon_car", depart="now", departPos="200",
          departSpeed="10")
    V.add("C1", "platoon_route", typeID="cc_car", depart="now", departPos="195.5",
          departSpeed="13")
    V.add("K2", "platoon_route", typeID="platoon_car", depart="now", departPos="190",
          departSpeed="10")
    for v in ("K1", "K2"):
        V.setSpeedMode(v, 32)
    libsumo.simulationStep()
    print(f"  K1@200, C1@195.5 (gap 0.5 m, 13 m/s behind 10 m/s), K2@190: in network "
          f"{sorted(V.getIDList())}, pending {libsumo.simulation.getPendingVehicles()}")
    cc.configure("C1", "acc", {"time_gap_s": 1.2}, 30.0)
    for v in ("K1", "K2"):
        V.setSpeed(v, 10)
    coll = 0
    for k in range(3000):
        libsumo.simulationStep()
        coll += libsumo.simulation.getCollidingVehiclesNumber()
    print(f"  after 3 s: C1 v={V.getSpeed('C1'):.4f}, gap to K1 "
          f"{V.getLanePosition('K1') - 4 - V.getLanePosition('C1'):.4f} m, collisions {coll}, "
          f"leader of C1 {V.getLeader('C1', 100)}")
    libsumo.close()


def probe_vtypes():
    print("[vtypes] which vType attributes SUMO accepts")
    for extra, mg in (("", 0.0),):
        pass
    cases = {
        "no lanesCount": VT.replace(' lanesCount="1"', ""),
        "accHeadwayTime": VT.replace('lanesCount="1"', 'lanesCount="1" accHeadwayTime="1.2"'),
        "ccLambda": VT.replace('lanesCount="1"', 'lanesCount="1" ccLambda="0.2"'),
        "constSpacing/kp/lambda/ploeg*/tauEngine (as in our snippet)": VT,
    }
    for name, text in cases.items():
        add = os.path.join(WORK, "cc.add.xml")
        with open(add, "w") as f:
            f.write(text.format(mingap=0, accel=100, decel=100, extra=""))
        cmd = ["sumo", "-c", os.path.join(WORK, "paper_straight.sumocfg"), "--additional-files",
               add, "--step-length", "0.001", "--no-step-log", "true"]
        try:
            libsumo.start(cmd)
            V.add("F", "platoon_route", typeID="cc_car", depart="now", departPos="50",
                  departSpeed="10")
            libsumo.simulationStep()
            print(f"  {name}: accepted, F in network: {'F' in V.getIDList()}")
        except Exception as exc:  # noqa: BLE001
            print(f"  {name}: REFUSED: {exc.args[0] if exc.args else exc}")
        try:
            libsumo.close()
        except Exception:  # noqa: BLE001
            pass


def probe_order():
    print("[order] does the order of setParameter calls matter? CACC gains set after ccac, and "
          "xi < 1")
    start()
    pair(law=None)
    V.setParameter("F", "carFollowModel.ccac", "2")
    V.setParameter("F", "carFollowModel.ccxi", "2.0")
    V.setParameter("F", "carFollowModel.ccon", "0.5")
    V.setParameter("F", "carFollowModel.ccc1", "0.5")
    V.setParameter("F", "carFollowModel.ccsp", "5")
    b = bc(10, 0, 0, 0.001)
    cc.feed("F", b, b)
    libsumo.simulationStep()
    import math
    a5 = -0.25
    print(f"  gains after ccac: u={u_of('F')} (expected a5*(5-10) = {a5 * (5 - 10):.6g})")
    V.setParameter("F", "carFollowModel.ccxi", "0.5")
    libsumo.simulationStep()
    print(f"  xi=0.5: u={u_of('F')}, v={V.getSpeed('F')} (sqrt(xi^2-1) is NaN)")
    libsumo.close()
    start()
    pair(law=None)
    try:
        cc.configure("F", "path_cacc", {"xi": 0.5}, 30)
    except ValueError as exc:
        print(f"  cc.configure(xi=0.5): ValueError: {exc}")
    try:
        cc.configure("F", "acc", {"lambda_per_s": 0.3}, 30)
    except ValueError as exc:
        print(f"  cc.configure(acc, lambda 0.3): ValueError: {exc}")
    try:
        cc.configure("F", "ploeg", {"kp": float("nan")}, 30)
    except ValueError as exc:
        print(f"  cc.configure(ploeg, kp nan): ValueError: {exc}")
    try:
        cc.configure("L", "ploeg", {}, 30)
    except ValueError as exc:
        print(f"  cc.configure(Krauss vehicle): ValueError: {exc}")
    libsumo.close()


PROBES = {n[6:]: f for n, f in globals().items() if n.startswith("probe_")}


def main() -> int:
    global WORK
    names = sys.argv[1:] or list(PROBES)
    with tempfile.TemporaryDirectory(prefix="cc_probe_") as tmp:
        WORK = os.path.join(tmp, "paper_straight")
        shutil.copytree(os.path.join(REPO, "sumo_scenarios", "paper_straight"), WORK)
        for n in names:
            PROBES[n]()
    return 0


if __name__ == "__main__":
    sys.exit(main())
