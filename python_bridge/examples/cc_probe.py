#!/usr/bin/env python3
"""Probes of SUMO 1.28's CC car-following model behind python_bridge/CC_FINDINGS.md.

Each probe prints what it saw and checks it against what CC_FINDINGS.md states; a probe that raises
counts as failed and the next one still runs. Exit 0 if every check holds, 1 otherwise.

Run: .venv/bin/python python_bridge/examples/cc_probe.py [name ...]
(names: inputs first_step cruise clamps speedmode euler radar250 insertion vtypes order)
"""

from __future__ import annotations

import math
import os
import shutil
import sys
import tempfile
import traceback
from collections.abc import Callable, Mapping
from pathlib import Path

import libsumo

from platoon_bridge import cc

REPO = Path(__file__).resolve().parents[2]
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
FAILURES: list[str] = []


def check(ok: bool, what: str) -> None:
    """Record a finding that did not hold (printed at once and again at the end)."""
    if not ok:
        FAILURES.append(what)
        print(f"  FAIL: {what}")


def near(x: float, y: float, rel: float = 1e-5) -> bool:
    """Equal to the 6 significant digits SUMO's getParameter gives (ccsa, ccrd, ccacc)."""
    return abs(x - y) <= rel * max(1.0, abs(y))


def start(ballistic: bool = True, mingap: float = 0.0, accel: float = 100.0, decel: float = 100.0,
          extra: str = "", expect_fail: bool = False) -> str | None:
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


def pair(gap: float = 10.0, v: float = 10.0, vf: float | None = None, law: str | None = "acc",
         params: Mapping[str, float] | None = None, cruise: float = 30.0,
         lead_type: str = "platoon_car") -> None:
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


def bc(speed: float, accel: float, u: float, t: float) -> cc.Broadcast:
    return cc.Broadcast(speed_mps=speed, accel_mps2=accel, desired_accel_mps2=u, time_s=t)


def u_of(vid: str) -> float:
    """The controller acceleration u of the last step (ccsa, 6 significant digits)."""
    return cc.read(vid)["controller_accel_mps2"]


def probe_inputs() -> None:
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
        f: dict[str, float]
        if law == "acc":
            expected = "radar"
            f = {"radar": -1 / 1.2 * (10 - 10 + 0.1 * (-gap + 12 + 2)),
                 "fed": -1 / 1.2 * (10 - 12 + 0.1 * (-gap + 12 + 2))}
        elif law == "path_cacc":
            a3 = -(2 * 1 - 0.5 * 1) * 0.2
            a4 = -1 * 0.2 * 0.5
            a5 = -0.04

            def cacc(vp: float, vl: float, ap: float, al: float) -> float:
                return 0.5 * ap + 0.5 * al + a3 * (10 - vp) + a4 * (10 - vl) + a5 * (5 - gap)
            expected = "fed speeds, u"
            f = {"fed speeds, u": cacc(12, 12, 1.0, 1.0), "radar speeds, u": cacc(10, 10, 1, 1),
                 "fed speeds, accel": cacc(12, 12, 0.5, 0.5)}
        else:
            def pl(vp: float, ap: float) -> float:
                return (1 / 0.5 * (0 + 0.2 * (gap - (2 + 0.5 * 10)) + 0.7 * (vp - 10) + ap)) * DT
            expected = "radar speed, fed u"
            f = {"radar speed, fed u": pl(10, 1.0), "fed speed, fed u": pl(12, 1.0),
                 "radar speed, fed accel": pl(10, 0.5)}
        print(f"  {law:9s} SUMO u = {u!r}; candidates: " +
              ", ".join(f"{k}: {v:.6g}" for k, v in f.items()))
        matches = [k for k, v in f.items() if near(u, v)]
        check(matches == [expected], f"inputs {law}: u = {u!r} matches {matches}, expected only "
                                     f"{expected!r} = {f[expected]!r}")
        libsumo.close()


def probe_first_step() -> None:
    """Controller output before anything was fed, and the ACC standstill distance."""
    print("[first_step] configure, then step WITHOUT feeding (L and F at 10 m/s, gap 10 m)")
    for law in ("acc", "path_cacc", "ploeg"):
        start()
        pair(law=law)
        libsumo.simulationStep()
        u, v, a = u_of("F"), V.getSpeed("F"), V.getAcceleration("F")
        print(f"  {law:9s} u = {u}  v = {v!r}  a = {a!r}")
        if law == "acc":  # ccaht default 1.5 s: -1/1.5 (0 + 0.1 (-10 + 15 + 2))
            want = -1 / 1.5 * 0.1 * (-10 + 1.5 * 10 + 2)
            check(near(u, want), f"first_step acc: u = {u!r}, expected {want:.6g} at once")
        else:
            check(u == 0.0 and v == 10.0 and a == 0.0,
                  f"first_step {law}: unfed, expected u = 0, v = 10, a = 0; got {u!r}, {v!r}, {a!r}")
        libsumo.close()
    start()
    pair(law="acc", params={"time_gap_s": 1.0}, gap=12.0)
    libsumo.simulationStep()
    u = u_of("F")
    print(f"  acc h=1 v=10 gap=12: u = {u} (0 means the standstill distance is exactly 2 m"
          f" of gap-minus-minGap)")
    check(u == 0.0, f"first_step: ACC standstill distance is not 2 m: u = {u!r}")
    libsumo.close()
    start(mingap=1.5)
    pair(law="acc", params={"time_gap_s": 1.0}, gap=13.5)
    libsumo.simulationStep()
    u = u_of("F")
    ccrd = V.getParameter("F", "carFollowModel.ccrd")
    print(f"  acc h=1 v=10 bumper gap=13.5, minGap=1.5: u = {u}, ccrd = {ccrd}")
    check(u == 0.0 and ccrd == "12:0",
          f"first_step: the CC gap is not bumper gap minus minGap: u = {u!r}, ccrd = {ccrd!r}")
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
        check(False, f"first_step: setParameter before insertion refused: {exc.args[0]}")
    libsumo.simulationStep()
    ccac = V.getParameter("X", "carFollowModel.ccac")
    print(f"   after insertion ccac = {ccac}")
    check(ccac == "1", f"first_step: ccac set before insertion reads {ccac!r} after it, expected 1")
    libsumo.close()


def probe_cruise() -> None:
    """ccds caps the speed of every law (speed factor = ccds / lane limit); default 14."""
    print("[cruise] leader ramps 10 -> 20 m/s; follower's max speed over 30 s")
    # law, cruise speed (None: SUMO's default 14 m/s), and the finding: the speed range that must
    # contain the follower's maximum, and an upper bound of its minimum after 10 s
    cases: list[tuple[str, float | None, tuple[float, float], float]] = [
        ("acc", None, (13.99, 14.05), 14.0),        # capped at ccds = 14
        ("acc", 30.0, (19.0, 20.5), 20.0),          # follows the leader to 20 m/s
        ("path_cacc", None, (13.99, 14.05), 14.1),  # capped at 14
        ("path_cacc", 17.0, (16.99, 17.05), 17.1),  # capped at 17
        ("ploeg", 17.0, (17.5, 25.0), 1.0),         # overshoots 17 and oscillates down to about 0
    ]
    for law, cruise, (lo, hi), late_min_below in cases:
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
        ccds = V.getParameter("F", "carFollowModel.ccds")
        name = f"{law} ccds={'default' if cruise is None else cruise}"
        print(f"  {name:19s}: max v_F = {vmax:.6f}, min v_F after 10 s = {vmin_late:.3f}, "
              f"final gap {gap:.2f} m, ccds reads {ccds}")
        check(lo <= vmax <= hi, f"cruise {name}: max speed {vmax:.4f}, expected in [{lo}, {hi}]")
        check(vmin_late <= late_min_below,
              f"cruise {name}: min speed after 10 s {vmin_late:.4f}, expected <= {late_min_below}")
        check(cruise is not None or ccds == "14", f"cruise: default ccds reads {ccds!r}, not 14")
        libsumo.close()


def probe_clamps() -> None:
    """vType accel/decel bound the engine output; accel also bounds u (maxNextSpeed)."""
    print("[clamps] vType accel=2.6 decel=4.5; PATH CACC follower fed a huge u")
    start(accel=2.6, decel=4.5)
    pair(law="path_cacc")
    for k in range(3000):
        t = libsumo.simulation.getTime()
        b = bc(10.0, 0.0, 50.0, t)
        cc.feed("F", b, b)
        libsumo.simulationStep()
        u, a = u_of("F"), V.getAcceleration("F")
        if k in (0, 1, 2, 1000, 2999):
            print(f"  step {k}: u={u} a={a:.6f}")
        check(u <= 2.6 and a <= 2.6 + 1e-12, f"clamps: accel 2.6 exceeded at step {k}: u={u}, a={a}")
    check(a > 2.5, f"clamps: the engine should approach accel 2.6 after 3 s, a = {a}")
    libsumo.close()
    start(accel=2.6, decel=4.5)
    pair(law="path_cacc")
    a_min = 0.0
    for k in range(3000):
        t = libsumo.simulation.getTime()
        b = bc(10.0, 0.0, -50.0, t)
        cc.feed("F", b, b)
        libsumo.simulationStep()
        u, a = u_of("F"), V.getAcceleration("F")
        a_min = min(a_min, a)
        if k in (0, 1, 2, 1000, 2999):
            print(f"  fed u=-50 step {k}: u={u} a={a:.6f}")
    check(abs(a_min + 4.5) < 1e-9, f"clamps: decel 4.5 should bound the engine, min a = {a_min}")
    check(V.getSpeed("F") == 0.0, f"clamps: the car should have stopped, v = {V.getSpeed('F')}")
    libsumo.close()
    start(accel=100, decel=100)
    pair(law="path_cacc")
    V.setParameter("F", "carFollowModel.ccumax", "0.3")
    V.setParameter("F", "carFollowModel.ccumin", "-0.2")
    b = bc(10.0, 0.0, 50.0, 0.001)
    cc.feed("F", b, b)
    libsumo.simulationStep()
    u, a = u_of("F"), V.getAcceleration("F")
    print(f"  ccumax=0.3, fed u=50: u={u} a={a!r} (alpha*0.3 = {DT / 0.501 * 0.3!r})")
    check(u == 0.3 and abs(a - DT / 0.501 * 0.3) < 1e-11,
          f"clamps: ccumax 0.3 should bound u, then a = alpha*u; got u={u}, a={a!r}")
    libsumo.close()


def probe_speedmode() -> None:
    """Does setSpeedMode / setSpeed change a CC vehicle?"""
    print("[speedmode] ACC follower, gap 10 m; 2000 steps; speed of F with different modes")
    out: dict[int | str | None, tuple[float, float]] = {}
    for mode in (None, 0, 31, 32, "setSpeed"):
        start()
        pair(law="acc", params={"time_gap_s": 1.2})
        if mode == "setSpeed":
            V.setSpeed("F", 5.0)
        elif isinstance(mode, int):
            V.setSpeedMode("F", mode)
        for k in range(2000):
            libsumo.simulationStep()
        out[mode] = (V.getSpeed("F"), V.getLanePosition("F"))
        libsumo.close()
    for m, r in out.items():
        print(f"  mode {m!s:8s}: v={r[0]!r} pos={r[1]!r}")
    check(out[0] == out[None] and out[31] == out[None] and out[32] == out[None],
          f"speedmode: speed modes changed a CC vehicle's run: {out}")
    check(out["setSpeed"][0] == 5.0, f"speedmode: setSpeed(5) did not override the CC law: {out}")


def probe_euler() -> None:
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
        err = worst_b if ball else worst
        check(err < 1e-12, f"euler: ballistic={ball}: the position update is off by {err:.2e} m")
        libsumo.close()


def probe_radar250() -> None:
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
    u = u_of("F")
    print(f"  gap 296 m: u={u} (cruise: min(1.5, 1*(30-10)) = 1.5); ccrd="
          f"{V.getParameter('F', 'carFollowModel.ccrd')}")
    check(u == 1.5, f"radar250: beyond 250 m ACC should cruise at ccAccel 1.5, u = {u}")
    libsumo.close()
    start()
    pair(law="acc", params={"time_gap_s": 1.2}, gap=100.0)
    libsumo.simulationStep()
    u = u_of("F")
    print(f"  gap 100 m: u={u} (ACC {-1 / 1.2 * 0.1 * (-100 + 12 + 2):.6g} vs CC 1.5: "
          f"the smaller wins)")
    check(u == 1.5, f"radar250: at 100 m the smaller of ACC and cruise (1.5) should win, u = {u}")
    libsumo.close()
    start()
    pair(law="path_cacc", gap=100.0)
    b = bc(10, 0, 0, 0.001)
    cc.feed("F", b, b)
    libsumo.simulationStep()
    u = u_of("F")
    print(f"  PATH CACC gap 100 m (desired 5): u={u} (no cruise switch: -0.04*(5-100) = 3.8)")
    check(near(u, 3.8), f"radar250: PATH CACC should not switch to cruise, u = {u}, expected 3.8")
    libsumo.close()


def probe_insertion() -> None:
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
    present = sorted(V.getIDList())
    print(f"  K1@200, C1@195.5 (gap 0.5 m, 13 m/s behind 10 m/s), K2@190: in network "
          f"{present}, pending {libsumo.simulation.getPendingVehicles()}")
    check(present == ["C1", "K1", "K2"], f"insertion: expected C1, K1 and K2 inserted, got {present}")
    cc.configure("C1", "acc", {"time_gap_s": 1.2}, 30.0)
    for v in ("K1", "K2"):
        V.setSpeed(v, 10)
    coll = 0
    for k in range(3000):
        libsumo.simulationStep()
        coll += libsumo.simulation.getCollidingVehiclesNumber()
    gap = V.getLanePosition("K1") - 4 - V.getLanePosition("C1")
    print(f"  after 3 s: C1 v={V.getSpeed('C1'):.4f}, gap to K1 {gap:.4f} m, collisions {coll}, "
          f"leader of C1 {V.getLeader('C1', 100)}")
    check(coll > 0 and gap < 0.0,
          f"insertion: the unsafe CC insertion should end in a collision, gap {gap}, {coll} reports")
    libsumo.close()


def probe_vtypes() -> None:
    print("[vtypes] which vType attributes SUMO accepts")
    cases = {
        "no lanesCount": VT.replace(' lanesCount="1"', ""),
        "accHeadwayTime": VT.replace('lanesCount="1"', 'lanesCount="1" accHeadwayTime="1.2"'),
        "ccLambda": VT.replace('lanesCount="1"', 'lanesCount="1" ccLambda="0.2"'),
        "constSpacing/kp/lambda/ploeg*/tauEngine (as in our snippet)": VT,
    }
    accepted: dict[str, bool] = {}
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
            accepted[name] = "F" in V.getIDList()
            print(f"  {name}: accepted, F in network: {accepted[name]}")
        except Exception as exc:  # noqa: BLE001
            accepted[name] = False
            print(f"  {name}: REFUSED: {exc.args[0] if exc.args else exc}")
        try:
            libsumo.close()
        except Exception:  # noqa: BLE001
            pass
    check(accepted == {name: name != "no lanesCount" for name in cases},
          f"vtypes: expected only the vType without lanesCount refused, got {accepted}")


def probe_order() -> None:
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
    a5 = -0.25
    u = u_of("F")
    print(f"  gains after ccac: u={u} (expected a5*(5-10) = {a5 * (5 - 10):.6g})")
    check(near(u, a5 * (5 - 10)), f"order: gains set after ccac did not act: u = {u}")
    V.setParameter("F", "carFollowModel.ccxi", "0.5")
    libsumo.simulationStep()
    u = u_of("F")
    print(f"  xi=0.5: u={u}, v={V.getSpeed('F')} (sqrt(xi^2-1) is NaN)")
    check(u == 1e6, f"order: xi < 1 should drive u to ccumax 1e6 (NaN inside SUMO), u = {u}")
    libsumo.close()
    start()
    pair(law=None)
    refusals: list[tuple[str, Callable[[], None], str]] = [
        ("cc.configure(xi=0.5)", lambda: cc.configure("F", "path_cacc", {"xi": 0.5}, 30), "xi"),
        ("cc.configure(acc, lambda 0.3)",
         lambda: cc.configure("F", "acc", {"lambda_per_s": 0.3}, 30), "lambda_per_s"),
        ("cc.configure(ploeg, kp nan)",
         lambda: cc.configure("F", "ploeg", {"kp": math.nan}, 30), "kp"),
        ("cc.configure(Krauss vehicle)", lambda: cc.configure("L", "ploeg", {}, 30), "ccac"),
    ]
    for name, call, key in refusals:
        try:
            call()
            check(False, f"order: {name} was accepted, expected a ValueError")
        except ValueError as exc:
            print(f"  {name}: ValueError: {exc}")
            check(str(exc).startswith(key), f"order: {name}: the error should name {key!r}: {exc}")
    libsumo.close()


PROBES: dict[str, Callable[[], None]] = {
    "inputs": probe_inputs, "first_step": probe_first_step, "cruise": probe_cruise,
    "clamps": probe_clamps, "speedmode": probe_speedmode, "euler": probe_euler,
    "radar250": probe_radar250, "insertion": probe_insertion, "vtypes": probe_vtypes,
    "order": probe_order,
}


def main() -> int:
    global WORK
    names = sys.argv[1:] or list(PROBES)
    unknown = [n for n in names if n not in PROBES]
    if unknown:
        print(f"cc_probe: unknown probe(s) {unknown} (known: {' '.join(PROBES)})", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="cc_probe_") as tmp:
        WORK = os.path.join(tmp, "paper_straight")
        shutil.copytree(REPO / "sumo_scenarios" / "paper_straight", WORK)
        for n in names:
            try:
                PROBES[n]()
            except Exception:  # noqa: BLE001 - report it, close SUMO, run the next probe
                check(False, f"probe {n} raised:\n{traceback.format_exc()}")
                try:
                    libsumo.close()
                except Exception:  # noqa: BLE001 - not running
                    pass
    for f in FAILURES:
        print(f"cc_probe: FAIL: {f}", file=sys.stderr)
    print(f"cc_probe: {'OK' if not FAILURES else f'{len(FAILURES)} check(s) FAILED'}")
    return 1 if FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
