#!/usr/bin/env python3
"""Reproduce SUMO's CC car-following model (ACC, PATH CACC, Ploeg) step by step in plain Python.

Scenario (per law, one libsumo run each, all in this process): a copy of
sumo_scenarios/paper_straight in a temp dir plus a CC vType (written here, see CC_FINDINGS.md);
leader "L" = platoon_car (Krauss, speedMode 32, setSpeed every step: 10 m/s, ramp to 13 m/s over
t in [2, 5] s); followers "F1", "F2" = CC vehicles (minGap 1 m on purpose, to show which gap the CC
model uses), step 1 ms, ballistic, 15 s. Before every simulationStep each follower is fed
ccpsa (predecessor) and cclsa (leader) with the data measured after the previous step, exactly as
platoon_bridge.cc.feed does; u of a CC predecessor comes from its ``ccsa`` (6 significant digits).

The reference re-implementation (``Reference``) receives only the initial state and the leader's
speed profile; it prints max |speed|, |gap|, |accel| differences against SUMO's log per law and exits
1 if any exceeds TOL (1e-9). Run: .venv/bin/python python_bridge/examples/cc_reference.py [--verbose]
"""

from __future__ import annotations

import math
import os
import shutil
import sys
import tempfile
from pathlib import Path

import libsumo

from platoon_bridge import cc

REPO = str(Path(__file__).resolve().parents[2])
#: One sample of one vehicle: (lane position m, speed m/s, acceleration m/s^2).
State = tuple[float, float, float]
#: A fed beacon as the reference keeps it: (speed, accel, u).
Fed = tuple[float, float, float]

TOL = 1e-9
DT = 0.001
T_END = 15.0
V0 = 10.0
LEN = 4.0          # both vTypes
CC_MINGAP = 1.0    # follower minGap (the CC model subtracts it from the gap)
CC_TAU = 0.5       # tauEngine
CRUISE = 30.0      # ccds
CC_VTYPE = f"""<additional>
    <vType id="cc_car" vClass="passenger" length="{LEN}" minGap="{CC_MINGAP}" maxSpeed="50.0"
           accel="100.0" decel="100.0" emergencyDecel="100.0" apparentDecel="100.0"
           sigma="0.0" tau="0.001" speedFactor="1.0" speedDev="0.0" collisionMinGapFactor="0.0"
           carFollowModel="CC" lanesCount="1" tauEngine="{CC_TAU}" ccAccel="1.5" ccDecel="1.5"
           kp="1.0" lambda="0.1" constSpacing="5.0" c1="0.5" xi="1.0" omegaN="0.2"
           ploegH="0.5" ploegKp="0.2" ploegKd="0.7" color="1,0,0"/>
</additional>
"""

LAWS: dict[str, tuple[dict[str, float], tuple[float, float]]] = {
    #  law: (params, initial bumper gaps L-F1, F1-F2)
    "acc": ({"time_gap_s": 1.2, "lambda_per_s": 0.1}, (16.0, 15.0)),
    "path_cacc": ({"c1": 0.5, "xi": 1.0, "omega_n_rad_per_s": 0.2, "desired_gap_m": 5.0},
                  (6.5, 5.5)),
    "ploeg": ({"time_gap_s": 0.5, "kp": 0.2, "kd": 0.7}, (8.5, 7.5)),
}
# extra runs with ccca = 0: the controller uses the fed *measured* acceleration (full precision)
# instead of the fed controller acceleration u (6 digits via ccsa)
CCCA0 = ["path_cacc", "ploeg"]
# extra runs with SUMO's default Euler step method (x += v' dt) instead of ballistic
EULER = ["acc", "path_cacc", "ploeg"]


def leader_speed(t: float) -> float:
    """Speed the leader is set to for the step that ends at time t."""
    if t <= 2.0:
        return V0
    if t >= 5.0:
        return 13.0
    return V0 + (t - 2.0)  # 1 m/s^2 ramp


def g6(x: float) -> float:
    """What SUMO's getParameter (default C++ stringstream, precision 6) makes of a double."""
    return float("%g" % x)


# ----------------------------------------------------------------------------- the reference
class Reference:
    """Leader + CC followers, SUMO 1.28's update order (see CC_FINDINGS.md, 'per-step update')."""

    def __init__(self, law: str, params: dict[str, float], xs: list[float], v0: float,
                 ccca: int = 1, ballistic: bool = True) -> None:
        self.law = law
        self.ballistic = ballistic
        self.ccca = ccca
        self.p = params
        self.x = list(xs)              # front-bumper positions, index 0 = leader
        self.v = [v0] * len(xs)
        self.a = [0.0] * len(xs)       # SUMO's VAR_ACCELERATION (0 after insertion)
        self.u = [0.0] * len(xs)       # CC controllerAcceleration (0 initially)
        self.alpha = DT / (CC_TAU + DT)
        self.one_minus_alpha = 1 - self.alpha
        if law == "path_cacc":         # MSCFModel_CC::recomputeParameters
            c1, xi, wn = params["c1"], params["xi"], params["omega_n_rad_per_s"]
            self.a1 = 1 - c1
            self.a2 = c1
            self.a3 = -(2 * xi - c1 * (xi + math.sqrt(xi * xi - 1))) * wn
            self.a4 = -(xi + math.sqrt(xi * xi - 1)) * wn * c1
            self.a5 = -wn * wn
        # fed beacons (ccpsa / cclsa) per follower: (speed, accel, u)
        self.front: dict[int, Fed] = {}
        self.leader: dict[int, Fed] = {}

    def feed(self) -> None:
        """What the harness feeds SUMO before the next step (leader u = its measured accel;
        a CC vehicle's u goes through ccsa's 6-digit formatting)."""
        for i in range(1, len(self.x)):
            j = i - 1
            uj = self.a[j] if j == 0 else g6(self.u[j])
            self.front[i] = (self.v[j], self.a[j], uj)
            self.leader[i] = (self.v[0], self.a[0], self.a[0])

    def desired(self, i: int) -> float:
        """MSCFModel_CC::_v's controller acceleration for follower i at the current state."""
        v = self.v[i]
        gap = (self.x[i - 1] - LEN) - self.x[i] - CC_MINGAP     # SUMO's leader gap (minus minGap)
        vp_radar = self.v[i - 1]
        p = self.p
        if self.law == "acc":
            h = p["time_gap_s"]
            lam = p["lambda_per_s"]
            cca = min(1.5, max(-1.5, -1.0 * (v - CRUISE)))                  # _cc, kp 1
            acc = -1.0 / h * (v - vp_radar + lam * (-gap + h * v + 2))     # _acc
            return cca if (gap > 250 or cca < acc) else acc
        if self.law == "path_cacc":
            fs, fa, fu = self.front[i]
            ls, la, lu = self.leader[i]
            if not self.ccca:
                fu, lu = fa, la
            eps = -gap + p["desired_gap_m"]
            eps_dot = v - fs
            return (self.a1 * fu + self.a2 * lu + self.a3 * eps_dot + self.a4 * (v - ls)
                    + self.a5 * eps)
        if self.law == "ploeg":
            h, kp, kd = p["time_gap_s"], p["kp"], p["kd"]
            fs, fa, fu = self.front[i]
            if not self.ccca:
                fu = fa
            du = (1 / h * (-self.u[i] + kp * (gap - (2 + h * v))
                           + kd * (vp_radar - v - h * self.a[i]) + fu)) * DT
            return self.u[i] + du
        raise ValueError(self.law)

    def step(self, v_leader_next: float) -> None:
        n = len(self.x)
        # planMove: every vehicle decides from the state at the start of the step
        v_pos = [0.0] * n
        for i in range(1, n):
            ud = self.desired(i)
            vp = max(0.0, self.v[i] + ud * DT)                       # _v
            vp = min(vp, self.v[i] + 100.0 * DT, CRUISE, 50.0)       # maxNextSpeed, laneMaxV
            v_pos[i] = vp
        # executeMove
        new_v = [v_leader_next] + [0.0] * (n - 1)
        for i in range(1, n):
            u = (v_pos[i] - self.v[i]) / DT                          # finalizeSpeed
            u = min(1e6, max(-1e6, u))
            ae = min(100.0, max(-100.0, self.alpha * u + self.one_minus_alpha * self.a[i]))
            new_v[i] = max(0.0, self.v[i] + ae * DT)
            self.u[i] = u
        for i in range(n):
            vn = new_v[i]
            if self.ballistic:
                self.x[i] += (self.v[i] + vn) * 0.5 * DT              # ballistic
            else:
                self.x[i] += vn * DT                                  # Euler (SUMO default)
            self.a[i] = (vn - self.v[i]) / DT
            self.v[i] = vn


# ----------------------------------------------------------------------------- SUMO run
def run_sumo(law: str, params: dict[str, float], gaps: tuple[float, float], workdir: str,
             ccca: int, ballistic: bool) -> tuple[list[float], list[list[State]]]:
    """One libsumo run of leader + 2 CC followers; the initial positions and every step's states."""
    cfg = os.path.join(workdir, "paper_straight.sumocfg")
    add = os.path.join(workdir, "cc_types.add.xml")
    libsumo.start(["sumo", "-c", cfg, "--additional-files", add, "--step-length", repr(DT),
                   "--step-method.ballistic", "true" if ballistic else "false",
                   "--no-step-log", "true", "--no-warnings", "true", "--collision.action", "warn"])
    V = libsumo.vehicle
    C = libsumo.constants
    xL = 100.0
    xs = [xL, xL - LEN - gaps[0], xL - 2 * LEN - gaps[0] - gaps[1]]
    ids = ["L", "F1", "F2"]
    V.add("L", "platoon_route", typeID="platoon_car", depart="now", departPos=repr(xs[0]),
          departSpeed=repr(V0))
    V.setSpeedMode("L", 32)
    V.setLaneChangeMode("L", 0)
    for vid, x in zip(ids[1:], xs[1:]):
        V.add(vid, "platoon_route", typeID="cc_car", depart="now", departPos=repr(x),
              departSpeed=repr(V0))
        V.setLaneChangeMode(vid, 0)
    libsumo.simulationStep()            # insertion step: t = 0.001, everybody at departPos
    for vid in ids:
        V.subscribe(vid, [C.VAR_SPEED, C.VAR_ACCELERATION, C.VAR_LANEPOSITION])
    for vid in ids[1:]:
        cc.configure(vid, law, params, CRUISE)
        if not ccca:
            V.setParameter(vid, "carFollowModel.ccca", "0")
    V.setSpeed("L", V0)
    log: list[list[State]] = []
    res = V.getAllSubscriptionResults()

    def state(vid: str) -> State:
        r = res[vid]
        return r[C.VAR_LANEPOSITION], r[C.VAR_SPEED], r[C.VAR_ACCELERATION]

    log.append([state(v) for v in ids])
    n_steps = int(round(T_END / DT))
    for k in range(n_steps):
        t = libsumo.simulation.getTime()  # = ms / 1000 exactly
        # beacons measured after the previous step
        sL = state("L")
        bL = cc.Broadcast(speed_mps=sL[1], accel_mps2=sL[2], desired_accel_mps2=sL[2], time_s=t,
                          x_m=sL[0])
        s1 = state("F1")
        u1 = cc.read("F1")["controller_accel_mps2"]  # ccsa: 6 digits
        b1 = cc.Broadcast(speed_mps=s1[1], accel_mps2=s1[2], desired_accel_mps2=u1, time_s=t,
                          x_m=s1[0])
        cc.feed("F1", bL, bL)
        cc.feed("F2", b1, bL)
        V.setSpeed("L", leader_speed(t + DT))
        libsumo.simulationStep()
        res = V.getAllSubscriptionResults()
        log.append([state(v) for v in ids])
    libsumo.close()
    return xs, log


def compare(law: str, xs: list[float], log: list[list[State]], verbose: bool, ccca: int,
            ballistic: bool) -> float:
    """Print the worst differences of SUMO's run from the reference; return the larger of the
    speed and gap differences."""
    params = LAWS[law][0]
    ref = Reference(law, params, xs, V0, ccca, ballistic)
    worst = {"speed": 0.0, "gap": 0.0, "accel": 0.0}
    for k, row in enumerate(log):
        t = (k + 1) / 1000.0  # time after this row's step, as SUMO computes it (ms / 1000)
        if k > 0:
            ref.feed()
            ref.step(leader_speed(t))
        for i, (x, v, a) in enumerate(row):
            worst["speed"] = max(worst["speed"], abs(v - ref.v[i]))
            worst["accel"] = max(worst["accel"], abs(a - ref.a[i]))
            if i > 0:
                g_sumo = (row[i - 1][0] - LEN) - x
                g_ref = (ref.x[i - 1] - LEN) - ref.x[i]
                worst["gap"] = max(worst["gap"], abs(g_sumo - g_ref))
        if verbose and k % 1000 == 0:
            print(f"  t={t:6.3f} F2 v sumo={row[2][1]:.12f} ref={ref.v[2]:.12f} "
                  f"gap12 sumo={(row[1][0] - LEN) - row[2][0]:.9f}")
    last = log[-1]
    name = law + ("" if ccca else " ccca=0") + ("" if ballistic else " euler")
    print(f"{name:16s} max|dv|={worst['speed']:.3e} m/s  max|dgap|={worst['gap']:.3e} m  "
          f"max|da|={worst['accel']:.3e} m/s^2   (end: v=[{', '.join(f'{r[1]:.4f}' for r in last)}]"
          f" gaps=[{(last[0][0] - LEN) - last[1][0]:.4f}, {(last[1][0] - LEN) - last[2][0]:.4f}])")
    return max(worst["speed"], worst["gap"])


def main() -> int:
    verbose = "--verbose" in sys.argv
    src = os.path.join(REPO, "sumo_scenarios", "paper_straight")
    bad = []
    with tempfile.TemporaryDirectory(prefix="cc_reference_") as tmp:
        work = os.path.join(tmp, "paper_straight")
        shutil.copytree(src, work)
        with open(os.path.join(work, "cc_types.add.xml"), "w") as f:
            f.write(CC_VTYPE)
        runs = ([(law, 1, True) for law in LAWS] + [(law, 0, True) for law in CCCA0]
                + [(law, 1, False) for law in EULER])
        for law, ccca, ballistic in runs:
            params, gaps = LAWS[law]
            xs, log = run_sumo(law, params, gaps, work, ccca, ballistic)
            err = compare(law, xs, log, verbose, ccca, ballistic)
            if not err <= TOL:
                bad.append(f"{law} ccca={ccca} ballistic={ballistic}")
    print(f"tolerance {TOL:g} (speed and gap): " + ("OK" if not bad else f"FAILED: {bad}"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
