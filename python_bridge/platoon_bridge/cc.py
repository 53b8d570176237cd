"""Drive SUMO's own CC car-following model (Plexe's controllers inside eclipse-sumo) through libsumo.

Facts behind every choice here are in ``python_bridge/CC_FINDINGS.md`` (measured with SUMO 1.28.0);
``python_bridge/examples/cc_reference.py`` re-implements the per-step update and checks it against SUMO.

A CC vehicle must use a vType with ``carFollowModel="CC"`` (and ``lanesCount``), see CC_FINDINGS.md.
It is driven by SUMO itself: do NOT call ``setSpeed`` on it (measured: setSpeed overrides the CC
law, bypasses the engine lag and leaves the lag state at the forced acceleration, e.g. -100 m/s^2,
which keeps braking after ``setSpeed(id, -1)`` hands control back). speedMode has no effect on it
(0, 31 and 32 gave bit-identical runs). Use laneChangeMode 0 like the other platoon vehicles.
:func:`configure` works right after ``vehicle.add``, before the insertion step.

Usage, once per CC vehicle after it is in the network::

    cc.configure("f3", "path_cacc", {"c1": 0.5, "xi": 1.0, "omega_n_rad_per_s": 0.2,
                                     "desired_gap_m": 5.0}, cruise_speed_mps=30.0)

and before every ``simulationStep`` (data set before step k+1 is used in that step)::

    cc.feed("f3", predecessor=Broadcast(...), leader=Broadcast(...))
    libsumo.simulationStep()
    state = cc.read("f3")

Which fields each law really uses (SUMO 1.28, ``MSCFModel_CC::_v``):

* ACC (``ccac`` 1): nothing that is fed. Gap and predecessor speed come from SUMO's own leader
  ("radar", ``getLeader``: bumper gap minus the follower's minGap, within 250 m).
* PATH CACC (``ccac`` 2): the gap from SUMO's leader; the predecessor's and leader's *speeds* and
  accelerations from ``ccpsa``/``cclsa``. Until both were fed once the controller output is 0.
* Ploeg (``ccac`` 4): gap AND predecessor speed from SUMO's leader; only the predecessor's
  acceleration from ``ccpsa``. Until ``ccpsa`` was fed once the output is 0.
* With ``ccca`` = 1 (SUMO's default; :func:`configure` with ``v2v_accel="desired"``) the *fed*
  acceleration used is ``desired_accel_mps2`` (the sender's controller output u); with ``ccca`` = 0
  (``v2v_accel="measured"``, what plexe-pyapi sets) it is ``accel_mps2``.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TypedDict

from . import _api


__all__ = ["Broadcast", "CcState", "configure", "controller_accel", "feed", "read",
           "vtype_cf_attribute", "vtype_element", "LAWS", "ACC_STANDSTILL_M", "PLOEG_STANDSTILL_M", "RADAR_RANGE_M"]

_P = "carFollowModel."
#: ``ccac`` values (Plexe::ACTIVE_CONTROLLER in CC_Const.h)
LAWS: dict[str, int] = {"driver": 0, "acc": 1, "path_cacc": 2, "faked_cacc": 3, "ploeg": 4,
                        "consensus": 5, "flatbed": 6}
#: hard-coded standstill distance of ACC (``... + 2`` in MSCFModel_CC::_acc), metres of
#: (bumper gap - minGap)
ACC_STANDSTILL_M = 2.0
#: hard-coded standstill distance of Ploeg's CACC (``gap - (2 + h*v)`` in MSCFModel_CC::_ploeg)
PLOEG_STANDSTILL_M = 2.0
#: the CC model's radar range: beyond it ACC runs the cruise controller
RADAR_RANGE_M = 250.0

# law -> {our parameter name: (CC key, must be > 0?)}
_LAW_KEYS: dict[str, dict[str, tuple[str, bool]]] = {
    "acc": {"time_gap_s": ("ccaht", True)},  # lambda_per_s: vType attribute only, checked below
    "path_cacc": {"c1": ("ccc1", False), "xi": ("ccxi", False),
                  "omega_n_rad_per_s": ("ccon", True), "desired_gap_m": ("ccsp", False)},
    "ploeg": {"time_gap_s": ("ccph", True), "kp": ("ccpkp", False), "kd": ("ccpkd", False)},
}
#: ``ccca`` for each ``v2v_accel``: which fed acceleration CACC and Ploeg read
_CCCA: dict[str, str] = {"desired": "1", "measured": "0"}
_OPTIONAL: dict[str, tuple[str, bool]] = {
    "engine_tau_s": ("cctau", True), "u_min_mps2": ("ccumin", False),
    "u_max_mps2": ("ccumax", False)}


@dataclass(frozen=True)
class Broadcast:
    """What a vehicle broadcasts about itself (one beacon), in the order SUMO's parser wants it.

    ``accel_mps2`` is the measured acceleration, ``desired_accel_mps2`` the controller output u
    (for a vehicle driven by setSpeed use the acceleration it was commanded). ``x_m``/``y_m`` (SUMO
    network coordinates of the front bumper) and ``time_s`` (when the data was measured) are only
    used by SUMO's prediction (``ccup``, off by default), the faked CACC and the consensus law.
    """
    speed_mps: float
    accel_mps2: float
    desired_accel_mps2: float
    time_s: float
    x_m: float = 0.0
    y_m: float = 0.0
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    angle_rad: float = 0.0

    def to_param(self) -> str:
        """``speed:accel:x:y:time:u:vx:vy:angle`` (MSCFModel_CC::setParameter, keys ccpsa/cclsa).

        NOTE the order differs from what ``ccsa`` returns (speed:accel:u:x:y:time:vx:vy:angle).
        Numbers are written with repr() (shortest round-trip), which C++ ``stringstream >>``
        parses exactly; non-finite values are refused (SUMO would silently read garbage as 0).
        """
        vals = (self.speed_mps, self.accel_mps2, self.x_m, self.y_m, self.time_s,
                self.desired_accel_mps2, self.vx_mps, self.vy_mps, self.angle_rad)
        names = ("speed_mps", "accel_mps2", "x_m", "y_m", "time_s", "desired_accel_mps2",
                 "vx_mps", "vy_mps", "angle_rad")
        out: list[str] = []
        for n, v in zip(names, vals):
            f = float(v)
            if not math.isfinite(f):
                raise ValueError(f"Broadcast.{n}: must be finite, got {v!r}")
            out.append(repr(f))
        return ":".join(out)


def _num(key: str, value: float, positive: bool) -> str:
    """``repr(float(value))``, or ValueError naming ``key`` if it is not a finite (positive) number."""
    try:
        f = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{key}: not a number: {value!r}") from None
    if not math.isfinite(f) or (positive and f <= 0.0):
        raise ValueError(f"{key}: must be finite{' and > 0' if positive else ''}, got {value!r}")
    return repr(f)


def _set(vehicle_id: str, key: str, value: str) -> None:
    """Set the CC parameter ``key``; ValueError naming it if SUMO refuses the value."""
    try:
        _api.sumo.vehicle.setParameter(vehicle_id, _P + key, value)
    except _api.ERRORS as exc:
        raise ValueError(f"{key}: SUMO refused {value!r} for {vehicle_id!r}: "
                         f"{exc.args[0] if exc.args else exc}") from None


def _get(vehicle_id: str, key: str) -> str:
    """The CC parameter ``key`` as SUMO formats it ("" for an unknown key or a non-CC vehicle)."""
    value: str = _api.sumo.vehicle.getParameter(vehicle_id, _P + key)
    return value


def loaded_roots() -> list[tuple[str, ET.Element]]:
    """Each loaded route and additional file that parses, with its root element."""
    cfg: str = _api.sumo.simulation.getOption("configuration-file")
    bases: list[str] = [os.path.dirname(os.path.abspath(cfg))] if cfg else []
    bases.append(os.getcwd())
    roots = []
    for opt in ("route-files", "additional-files"):
        for name in (s.strip() for s in _api.sumo.simulation.getOption(opt).split(",")):
            if not name:
                continue
            for base in bases:
                path = name if os.path.isabs(name) else os.path.join(base, name)
                if os.path.isfile(path):
                    break
            else:
                continue
            try:
                roots.append((path, ET.parse(path).getroot()))
            except (ET.ParseError, OSError):
                continue
    return roots


def vtype_element(type_id: str) -> tuple[str, ET.Element] | None:
    """The file and ``<vType>`` element that define ``type_id`` among the loaded route/additional
    files, or ``None`` (e.g. SUMO's built-in DEFAULT_VEHTYPE)."""
    for path, root in loaded_roots():
        for elem in root.iter("vType"):
            if elem.get("id") == type_id:
                return path, elem
    return None


def declared_ids(tags: tuple[str, ...]) -> list[str]:
    """The ids of every element of ``tags`` (e.g. ``flow``) in the loaded route/additional files."""
    return [elem.get("id", "") for _, root in loaded_roots()
            for tag in tags for elem in root.iter(tag)]


def vtype_cf_attribute(vehicle_id: str, attribute: str) -> str | None:
    """The value of a car-following attribute (e.g. ``lambda``) of the vehicle's vType as written in
    the loaded route/additional files (libsumo cannot read CC attributes back). ``None`` if the vType
    or the attribute is not found (then SUMO uses its default)."""
    type_id: str = _api.sumo.vehicle.getTypeID(vehicle_id).split("@")[0]  # singular copies: "t@veh"
    found = vtype_element(type_id)
    return found[1].get(attribute) if found else None


def configure(vehicle_id: str, law: str, params: Mapping[str, float],
              cruise_speed_mps: float, v2v_accel: str = "desired") -> None:
    """Select the CC law of ``vehicle_id`` and set its gains.

    ``law``: ``"acc"`` (params ``time_gap_s``, ``lambda_per_s``), ``"path_cacc"`` (``c1``, ``xi``,
    ``omega_n_rad_per_s``, ``desired_gap_m``) or ``"ploeg"`` (``time_gap_s``, ``kp``, ``kd``).
    Optional for every law: ``engine_tau_s`` (``cctau``), ``u_min_mps2``/``u_max_mps2``
    (``ccumin``/``ccumax``, SUMO's defaults -1e6/1e6). Missing gains keep their current value.
    ``cruise_speed_mps`` sets ``ccds`` (default 14 m/s!); it also caps the speed of EVERY law, since
    the CC model sets the vehicle's speed factor to ccds / lane speed limit, so pass a value above
    any speed the platoon should reach.

    ACC's ``lambda_per_s`` has no runtime key in SUMO 1.28; it is taken from the vType attribute
    ``lambda`` at insertion. If given, it is compared with the vType's value and a ValueError is
    raised when they differ. Gains are set before ``ccac``. ``v2v_accel`` sets ``ccca``:
    ``"desired"`` 1 (use the fed controller acceleration u, SUMO's default), ``"measured"`` 0 (the
    fed measured acceleration, as plexe-pyapi sets it).

    Raises ValueError naming the key on an unknown law/parameter, a non-finite value or a
    non-positive time gap / omega_n / engine tau, and if the vehicle is not a CC vehicle.
    """
    if law not in _LAW_KEYS:
        raise ValueError(f"law: unknown CC law {law!r} (expected one of {sorted(_LAW_KEYS)})")
    if v2v_accel not in _CCCA:
        raise ValueError(f"v2v_accel: {v2v_accel!r} is not one of {sorted(_CCCA)}")
    if _get(vehicle_id, "ccac") == "":
        raise ValueError(f"ccac: vehicle {vehicle_id!r} does not use carFollowModel=\"CC\"")
    keys = _LAW_KEYS[law]
    todo: list[tuple[str, str]] = []
    for name, value in params.items():
        if name in keys:
            ck, pos = keys[name]
        elif name in _OPTIONAL:
            ck, pos = _OPTIONAL[name]
        elif law == "acc" and name == "lambda_per_s":
            lam = float(_num("lambda_per_s", value, True))
            declared = vtype_cf_attribute(vehicle_id, "lambda")
            have = 0.1 if declared is None else float(declared)
            if abs(have - lam) > 1e-12 * max(1.0, abs(lam)):
                raise ValueError(
                    f"lambda_per_s: SUMO's CC model takes ACC's lambda only from the vType "
                    f"attribute 'lambda' (no runtime key); vType "
                    f"{_api.sumo.vehicle.getTypeID(vehicle_id)!r} of {vehicle_id!r} has "
                    f"{have!r}, requested {lam!r}: use a vType with lambda=\"{lam!r}\"")
            continue
        else:
            raise ValueError(f"{name}: not a parameter of CC law {law!r} "
                             f"(expected {sorted(keys) + sorted(_OPTIONAL)})")
        todo.append((ck, _num(ck if name == ck else f"{name} ({ck})", value, pos)))
    cs = _num("cruise_speed_mps (ccds)", cruise_speed_mps, True)
    if law == "path_cacc":  # alpha3/alpha4 use sqrt(xi^2 - 1): xi < 1 gives NaN inside SUMO
        xi = next((float(v) for k, v in todo if k == "ccxi"), None)
        if xi is not None and xi < 1.0:
            raise ValueError(f"xi (ccxi): must be >= 1 (SUMO computes sqrt(xi^2 - 1)), got {xi!r}")
    for ck, v in todo:
        _set(vehicle_id, ck, v)
    _set(vehicle_id, "ccds", cs)
    _set(vehicle_id, "ccca", _CCCA[v2v_accel])
    _set(vehicle_id, "ccac", str(LAWS[law]))


def feed(vehicle_id: str, predecessor: Broadcast | None, leader: Broadcast | None) -> None:
    """Hand the latest beacons to ``vehicle_id``'s controller (``ccpsa`` = predecessor,
    ``cclsa`` = platoon leader). Call before ``simulationStep``; the step uses them. ``None`` leaves
    the previous beacon in place (SUMO keeps the last one it got)."""
    if predecessor is not None:
        _set(vehicle_id, "ccpsa", predecessor.to_param())
    if leader is not None:
        _set(vehicle_id, "cclsa", leader.to_param())


def controller_accel(vehicle_id: str) -> float:
    """The controller acceleration u (m/s^2) the CC model applied in the last step (``ccsa``, 6 digits)."""
    return float(_get(vehicle_id, "ccsa").split(":")[2])


class CcState(TypedDict):
    """What :func:`read` returns: the CC model's view of one vehicle after the last step."""

    speed_mps: float
    accel_mps2: float
    controller_accel_mps2: float
    radar_gap_m: float
    radar_rel_speed_mps: float
    acc_accel_mps2: float
    law: int
    crashed: bool
    time_s: float


def read(vehicle_id: str) -> CcState:
    """The CC model's view of ``vehicle_id`` after the last step.

    Keys: ``speed_mps``, ``accel_mps2`` (full precision, from libsumo's getters),
    ``controller_accel_mps2`` (u of the last step, from ``ccsa``: only 6 significant digits,
    SUMO formats it with a default stringstream), ``radar_gap_m`` and ``radar_rel_speed_mps``
    (``ccrd``: SUMO's leader within 250 m, bumper gap minus minGap; -1 and 0 without a leader,
    6 digits), ``acc_accel_mps2`` (``ccacc``: what ACC would command now, 6 digits), ``law``
    (``ccac`` as int), ``crashed`` (``cccr``), ``time_s``.
    """
    veh = _api.sumo.vehicle
    sa = _get(vehicle_id, "ccsa").split(":")
    rd = _get(vehicle_id, "ccrd").split(":")
    return {
        "speed_mps": veh.getSpeed(vehicle_id),
        "accel_mps2": veh.getAcceleration(vehicle_id),
        "controller_accel_mps2": float(sa[2]),
        "radar_gap_m": float(rd[0]),
        "radar_rel_speed_mps": float(rd[1]),
        "acc_accel_mps2": float(_get(vehicle_id, "ccacc")),
        "law": int(_get(vehicle_id, "ccac")),
        "crashed": _get(vehicle_id, "cccr") == "1",
        "time_s": float(sa[5]),
    }
