"""platoon_bridge: batch wrapper around libsumo for the Rust `platoon` crate (imported through PyO3).

The Rust side does ``sys.path.insert(0, "<repo>/python_bridge")`` and
``site.addsitedir("<repo>/.venv/lib/python3.X/site-packages")`` and then ``import platoon_bridge``.
libsumo allows ONE simulation per process, so at most one :class:`Bridge` may be open at a time.

API
===

``Bridge(sumocfg: str, step_length_s: float, extra_args: Sequence[str])``
    Starts libsumo with::

        ["sumo", "-c", sumocfg, "--step-length", str(step_length_s),
         "--step-method.ballistic", "true", "--no-step-log", "true", "--no-warnings", "true",
         "--collision.action", "warn", "--collision.check-junctions", "true", *extra_args]

    Raises ``ValueError`` (naming the file and the reason) if the .sumocfg is missing or malformed, if a
    net-file / route-file it names is missing, or if SUMO refuses to load (libsumo's TraCIException /
    FatalTraCIError is re-raised as ``ValueError("...: <reason>")``). After a failed start libsumo is
    closed again, so the process can exit cleanly or try again. ``RuntimeError`` if another Bridge is open.

``Bridge(..., positions: bool = True, gui_options: gui.GuiOptions | None = None)``
    With ``gui_options`` (``(speed, screenshot, screenshot_time_s)``), the same simulation runs in a
    sumo-gui process driven through traci instead of libsumo (:mod:`platoon_bridge.gui`): every
    call below is the same, ``step`` keeps to the chosen speed, and ``close`` saves the screenshot.
    ``follow(ids)`` then colours the leader and makes the view follow the platoon, and
    ``paint(ids, errors_m)`` colours followers by spacing error; without a GUI both do nothing.

``add_platoon(route_id: str, type_id: str, vehicles: Sequence[tuple[str, float, float, int]],
cc_type_id: str | None = None, cc_ids: Iterable[str] = ()) -> None``
    ``vehicles`` = ``(vehicle_id, depart_pos_m, depart_speed_mps, lane_index)``; depart_pos_m is the
    FRONT bumper position on the route's first edge. Validates first (route/type exist, unique ids,
    finite numbers, speed >= 0, lane exists, ``length <= pos <= lane length``, and on each lane the gap
    between consecutive vehicles is >= 0 (else "overlap") and >= the vType minGap (else "insufficient
    space", SUMO would refuse the insertion)). Then ``vehicle.add(depart="now", ...)``, speedMode 32,
    laneChangeMode 0, ONE simulationStep, checks that every vehicle is in the network (else
    ``ValueError`` naming the missing vehicles and the reason) and fixes each vehicle's speed at its
    depart speed with ``setSpeed`` (without it SUMO's car-following would accelerate it at ``accel``
    until the first :meth:`step` sets a speed). Each vehicle is then watched (read after every step
    with getSpeed, getAcceleration, getDistance, getLeader(id, 200.0) and, unless
    ``positions=False``, getLanePosition, getRoadID and getPosition), and appended to the
    watch list. The vehicles named in ``cc_ids`` are inserted with the vType ``cc_type_id`` (SUMO's CC
    car-following model; its length and minGap must equal those of ``type_id``) and are never given a
    speed: SUMO drives them (see :mod:`platoon_bridge.cc`).

``add_platoons(platoons: Sequence[tuple[route_id, type_id, vehicles, cc_type_id, cc_ids]]) -> None``
    add_platoon for several platoons in the same ONE simulationStep, so that no platoon moves before
    the last is inserted; the overlap checks run across them, lane by lane. :meth:`step` inserts
    platoons that depart later the same way, in its own simulationStep.

``configure_cc(vehicle_id: str, law: str, params: Mapping[str, float], cruise_speed_mps: float, v2v_accel: str = "desired") -> None``
    Selects the CC law of a CC vehicle added by add_platoon (:func:`platoon_bridge.cc.configure`) and
    appends it to the list whose controller accelerations every :class:`StepResult` reports.

``add_sumo_leader(vehicle_id: str, max_wait_s: float = 60.0) -> None``
    For a leader that is a real SUMO vehicle from the .rou.xml, driven by SUMO's own car-following
    model. If it is not yet in the network, simulationStep is called (at most ``ceil(max_wait_s /
    step_length)`` times) until it has departed; ``ValueError`` if it never does. Collision/teleport/
    arrival events of those extra steps are kept and returned by the next :meth:`step`. Its speed mode is
    left alone. It is watched like a platoon vehicle and appended to the watch list.

``step(speeds_mps: Sequence[float], ids: Sequence[str], cc_feeds: Iterable[CcFeed] = (), platoons: Sequence[PlatoonSpec] = ()) -> StepResult``
    ``vehicle.setSpeed(ids[k], speeds_mps[k])`` for each k (the vehicles whose motion Rust integrates),
    ``ValueError`` on a length mismatch or a non-finite / negative speed (nothing is sent to SUMO then);
    ids of watched vehicles that already left the network are skipped (their row says present=False);
    each ``cc_feeds`` entry ``(vehicle_id, predecessor, leader)`` hands a CC vehicle its beacons, each a
    ``(speed_mps, accel_mps2, desired_accel_mps2, time_s)`` tuple or ``None`` to keep the last one
    (:func:`platoon_bridge.cc.feed`); ``platoons`` are checked and added as by :meth:`add_platoons`
    (they stand at their depart positions after the step, and are watched from this step's rows on);
    then ONE simulationStep, and each watched vehicle read with
    libsumo's getters (``Bridge(..., positions=False)`` leaves lane_pos_m, road_id, x_m and y_m 0 / "").
    Returns a :class:`StepResult` ``(time_s, rows, events, cc_accel_mps2)``; the Rust side reads every
    field by name, except a row's, which it reads by position (keep VehicleRow's field order):

    * ``rows``: one :class:`VehicleRow` per watched vehicle, in the order added (add_platoon /
      add_sumo_leader): ``present, speed_mps, accel_mps2, lane_pos_m, road_id, x_m, y_m,
      odometer_m, leader_id, leader_gap_m``.
      ``leader_gap_m`` is bumper-to-bumper (getLeader's distance + the follower's minGap); without a
      leader within 200 m it is ``-1.0`` and ``leader_id`` is ``""``. A vehicle that is no longer in
      the network has ``present=False`` and zeros. No NaN anywhere.
    * ``events``: a :class:`StepEvents` with ``collisions`` (:class:`Collision` ``collider, victim,
      type``), ``teleports`` (ids that started a teleport), ``arrived`` (ids that arrived) and
      ``removed`` (watched ids that left the network in this step, reported once). Arrivals and
      teleports cover every vehicle, background traffic too.
    * ``cc_accel_mps2``: per vehicle given to :meth:`configure_cc` (in that order), the controller
      acceleration u SUMO's CC model applied in this step (6 significant digits); 0.0 once it left.

``observe() -> StepResult``
    The same :class:`StepResult` as :meth:`step`, for the current state, without stepping.

``facts() -> SumoFacts``
    What the loaded files define, for checks before anything is inserted: the route ids and every
    vType as :class:`VTypeFacts` ``(id, length_m, min_gap_m, file)`` (``file`` is the route or
    additional file that defines it, ``""`` for SUMO's built-in types).

``route_start(route_id: str) -> RouteStart``
    The route's first edge and the lengths of its lanes (index order); ``ValueError`` for an unknown
    route.

``vehicle_type_of(vehicle_id: str) -> VTypeFacts``
    The vType of a vehicle in the network (e.g. a SUMO leader after :meth:`add_sumo_leader`), with
    the vehicle's own length and minGap.

``close() -> None``
    Closes libsumo; idempotent.

Semantics measured with SUMO 1.28.0 (details and numbers in python_bridge/FINDINGS.md):

* ``time_s`` is the simulation time after the step (``k * step_length`` after k steps).
* speedMode 32 turns every check off (bits 0..4 = 0: safe speed, max accel, max decel, right of way
  before junctions, red lights; bit 5 = 1: disregard right of way inside junctions). Mode 0 would still
  respect vehicles already inside a junction.
* With ``--step-method.ballistic``, ``setSpeed(v)`` makes the lane position advance by exactly
  ``(v_old + v) / 2 * dt`` and VAR_ACCELERATION reports ``(v - v_old) / dt``.
* Collisions are reported when gap < minGap * collisionMinGapFactor - 0.001 m; the scenario vTypes
  use collisionMinGapFactor = 0, so "collision" means the bumpers overlap (gap < -1 mm).
* speedMode 32 also ignores the lane speed limit and the vType maxSpeed (setSpeed(60) on a 50 m/s
  vType gave 60 m/s). Only the insertion (departSpeed) is checked against them.
* add_platoon uses one simulationStep: afterwards the simulation time is one step later and the
  vehicles stand exactly at their depart positions with their depart speeds (no movement yet).
"""

from __future__ import annotations

import math
import time
import os
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any, Literal, NamedTuple, NotRequired, TypedDict


from . import _api, actions, cc, gui

__all__ = ["Bridge", "VehicleRow", "Collision", "StepEvents", "StepResult", "Beacon", "CcFeed",
           "DepartSpec", "PlatoonSpec", "VTypeFacts", "SumoFacts", "RouteStart"]

#: ``(vehicle_id, depart_pos_m, depart_speed_mps, lane_index)``: one vehicle for add_platoon.
DepartSpec = tuple[str, float, float, int]
#: ``(route_id, type_id, vehicles, cc_type_id, cc_ids)``: one platoon for add_platoons.
PlatoonSpec = tuple[str, str, Sequence[DepartSpec], "str | None", Iterable[str]]
#: ``(speed_mps, accel_mps2, desired_accel_mps2, time_s)``: a beacon, see :class:`cc.Broadcast`.
Beacon = tuple[float, float, float, float]
#: ``(vehicle_id, predecessor, leader)``: the beacons fed to one CC vehicle before a step.
CcFeed = tuple[str, Beacon | None, Beacon | None]


class _Depart(NamedTuple):
    """One vehicle of add_platoons, checked and about to be inserted."""
    vid: str
    pos: float
    speed: float
    lane: int
    edge: str
    route_id: str
    type_id: str
    length: float
    min_gap: float
    cc: bool


class VehicleRow(NamedTuple):
    """One watched vehicle after a step (the Rust side reads it by position: keep the field order)."""

    present: bool
    speed_mps: float
    accel_mps2: float
    lane_pos_m: float
    road_id: str
    x_m: float
    y_m: float
    odometer_m: float
    leader_id: str
    leader_gap_m: float


class Collision(NamedTuple):
    """A collision SUMO reported in the step."""

    collider: str
    victim: str
    type: str


class StepEvents(NamedTuple):
    """Events since the previous step (arrivals and teleports cover background traffic too)."""

    collisions: list[Collision]
    teleports: list[str]
    arrived: list[str]
    removed: list[str]


class StepResult(NamedTuple):
    """What step() and observe() return."""

    time_s: float
    rows: list[VehicleRow]
    events: StepEvents
    #: The controller acceleration u (m/s^2) SUMO's CC model applied in the last step, per vehicle
    #: configured with configure_cc (in that order); 0.0 for one that left the network.
    cc_accel_mps2: list[float]


class VTypeFacts(NamedTuple):
    """A vType as SUMO loaded it, and the file that defines it ("" if built in or not found)."""

    id: str
    length_m: float
    min_gap_m: float
    file: str


class SumoFacts(NamedTuple):
    """What the loaded files define: route ids, vTypes, the network's edges (no internal ones),
    and the ids of the flows and of the vehicles and trips in the route files."""

    routes: list[str]
    vtypes: list[VTypeFacts]
    edges: list[str]
    flows: list[str]
    vehicles: list[str]


class RouteStart(NamedTuple):
    """A route's first edge and the lengths of its lanes, in index order."""

    edge: str
    lane_lengths_m: list[float]


class _Events(TypedDict):
    """Events gathered from SUMO before they become a :class:`StepEvents`."""

    collisions: list[tuple[str, str, str]]
    teleports: list[str]
    arrived: list[str]
    removed: NotRequired[list[str]]


_C = _api.sumo.constants
_SIM_COLLISIONS = _C.VAR_COLLIDING_VEHICLES_NUMBER
_SIM_TELEPORTS = _C.VAR_TELEPORT_STARTING_VEHICLES_IDS
_SIM_ARRIVED = _C.VAR_ARRIVED_VEHICLES_IDS
_SIM_VARS = [_SIM_COLLISIONS, _SIM_TELEPORTS, _SIM_ARRIVED]

LEADER_LOOKAHEAD_M = 200.0
# speedMode 32 = only bit 5 ("disregard right of way within intersections") set: every check off.
SPEED_MODE_ALL_CHECKS_OFF = 32
LANE_CHANGE_MODE_NONE = 0
# SUMO's defaults, for a vehicle handed back to its driver model.
SPEED_MODE_DEFAULT = 31
LANE_CHANGE_MODE_DEFAULT = 1621
# How long a TraCI lane-change request holds the vehicle on its target lane, s.
LANE_CHANGE_HOLD_S = 1e6
_new_row = tuple.__new__  # a NamedTuple without its Python-level __new__
_NO_LEADER = ("", -1.0)
_ABSENT_ROW = VehicleRow(False, 0.0, 0.0, 0.0, "", 0.0, 0.0, 0.0, "", -1.0)

_clock = time.perf_counter
_active: Bridge | None = None  # the open Bridge, if any (libsumo: one simulation per process)


def _sumo_reason(exc: BaseException, stderr_text: str = "") -> str:
    """libsumo's exceptions are SWIG proxies: str(exc) is useless, the message is args[0]. SUMO also
    prints "Error: ..." lines to stderr (captured during start); use those if args has nothing."""
    msg = ""
    if exc.args and isinstance(exc.args[0], str):
        msg = exc.args[0].strip()
    errors = [ln.strip() for ln in stderr_text.splitlines() if ln.strip() and not ln.startswith("Warning")]
    if errors and (not msg or msg not in " ".join(errors)):
        msg = (msg + " | " if msg else "") + " ".join(errors)
    return msg if msg else type(exc).__name__


def _start_capturing_stderr(cmd: list[str]) -> None:
    """libsumo.start(cmd); on failure raise ValueError with SUMO's own error text (copied from fd 2)."""
    import tempfile
    try:
        saved = os.dup(2)
    except OSError:
        saved = None
    if saved is None:
        _api.sumo.start(cmd)
        return
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        try:
            os.dup2(tmp.fileno(), 2)
            try:
                _api.sumo.start(cmd)
                exc: Exception | None = None
            except Exception as e:  # noqa: BLE001 - TraCIException, FatalTraCIError, SWIG errors
                exc = e
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        tmp.seek(0)
        text = tmp.read().decode("utf-8", "replace")
    if text:  # pass SUMO's messages on, as without the capture
        try:
            os.write(2, text.encode("utf-8"))
        except OSError:
            pass
    if exc is not None:
        _safe_close()
        raise ValueError(f"SUMO could not load {cmd[2]!r}: {_sumo_reason(exc, text)}") from None


def _check_xml(path: str, what: str, sumocfg: str, root_tags: tuple[str, ...]) -> None:
    """Raise ValueError unless ``path`` is well-formed XML with one of ``root_tags`` as its root."""
    # A malformed (not well-formed) net file makes libsumo.start crash with SIGSEGV (seen with
    # SUMO 1.28.0, e.g. a truncated .net.xml), so well-formedness is checked here first.
    try:
        for _event, elem in ET.iterparse(path, events=("start",)):
            if elem.tag not in root_tags:
                raise ValueError(f"SUMO config {sumocfg!r}: {what} {path!r}: root element is "
                                 f"<{elem.tag}>, expected <{root_tags[0]}>")
            break
        for _ in ET.iterparse(path):
            pass
    except ET.ParseError as exc:
        raise ValueError(f"SUMO config {sumocfg!r}: {what} {path!r} is malformed XML: {exc}") from None


def _check_sumocfg(sumocfg: str) -> None:
    """Fail early, with the file named, on a missing/malformed config or missing input files."""
    if not os.path.isfile(sumocfg):
        raise ValueError(f"SUMO config {sumocfg!r}: file not found")
    try:
        root = ET.parse(sumocfg).getroot()
    except ET.ParseError as exc:
        raise ValueError(f"SUMO config {sumocfg!r}: malformed XML: {exc}") from None
    except OSError as exc:
        raise ValueError(f"SUMO config {sumocfg!r}: cannot read: {exc}") from None
    if root.tag != "configuration" and not root.tag.endswith("Configuration"):
        raise ValueError(
            f"SUMO config {sumocfg!r}: root element is <{root.tag}>, expected <configuration>")
    base = os.path.dirname(os.path.abspath(sumocfg))
    for key in ("net-file", "route-files", "additional-files"):
        for elem in root.iter(key):
            value = elem.get("value", "")
            for name in (s.strip() for s in value.split(",")):
                if not name:
                    continue
                path = name if os.path.isabs(name) else os.path.join(base, name)
                if not os.path.isfile(path):
                    raise ValueError(
                        f"SUMO config {sumocfg!r}: {key} {name!r} not found (looked for {path})")
                roots = {"net-file": ("net",), "route-files": ("routes", "additional"),
                         "additional-files": ("additional", "routes")}[key]
                _check_xml(path, key, sumocfg, roots)


class Bridge:
    """One libsumo simulation plus the watched platoon vehicles. See the module docstring."""

    _closed: bool

    def __init__(self, sumocfg: str, step_length_s: float, extra_args: Sequence[str],
                 positions: bool = True, gui_options: gui.GuiOptions | None = None) -> None:
        global _active
        if _active is not None and not _active._closed:
            raise RuntimeError("a platoon_bridge.Bridge is already open (libsumo: one per process)")
        self._closed = True
        sumocfg = str(sumocfg)
        step_length_s = float(step_length_s)
        if not math.isfinite(step_length_s) or step_length_s <= 0.0:
            raise ValueError(f"step_length_s must be finite and > 0, got {step_length_s!r}")
        _check_sumocfg(sumocfg)
        self.sumocfg = sumocfg
        self.step_length_s = step_length_s
        self.cmd = ["sumo", "-c", sumocfg, "--step-length", repr(step_length_s),
                    "--step-method.ballistic", "true", "--no-step-log", "true",
                    "--no-warnings", "true", "--collision.action", "warn",
                    "--collision.check-junctions", "true"] + [str(a) for a in extra_args]
        if gui_options is None:
            _start_capturing_stderr(self.cmd)  # ValueError (libsumo closed again) on failure
            self._view: gui.View | None = None
        else:
            gui.start(self.cmd)  # traci and a sumo-gui process from here on, until close
            self._view = gui.View(gui.GuiOptions(*gui_options))
        self._closed = False
        _active = self
        # watch list: ids in order added, and the follower minGap per id (added to getLeader's dist)
        self._watch: list[str] = []
        self._min_gap: list[float] = []
        self._watch_set: set[str] = set()
        self._gone: set[str] = set()
        self._pending: _Events = {"collisions": [], "teleports": [], "arrived": []}
        self._has_pending = False
        self._vtype_cache: dict[str, tuple[float, float]] = {}
        self._cc_ids: list[str] = []
        # Platoon vehicles handed to SUMO's driver by a manoeuvre: never setSpeed again.
        self._released: set[str] = set()
        # Whether rows carry lane position, road and x/y (three more libsumo calls per vehicle).
        self._positions = bool(positions)
        # Seconds spent inside libsumo calls during step() (for the benchmark's time split).
        self.libsumo_s = 0.0
        self._glue_s = 0.0
        try:
            _api.sumo.simulation.subscribe(_SIM_VARS)
        except _api.ERRORS as exc:
            self.close()
            raise ValueError(f"SUMO simulation subscription failed: {_sumo_reason(exc)}") from None

    # ------------------------------------------------------------------ helpers
    def _require_open(self) -> None:
        if self._closed:
            raise RuntimeError("platoon_bridge.Bridge is closed")

    def _vtype(self, type_id: str) -> tuple[float, float]:
        cached = self._vtype_cache.get(type_id)
        if cached is None:
            cached = (_api.sumo.vehicletype.getLength(type_id), _api.sumo.vehicletype.getMinGap(type_id))
            self._vtype_cache[type_id] = cached
        return cached

    def _subscribe(self, vid: str, min_gap: float) -> None:
        """Watches ``vid``: its row is read with direct getters after every step (measured with
        576 vehicles: 2.5 us a vehicle for speed, acceleration, odometer and leader, where
        vehicle subscriptions cost 7 us)."""
        self._watch.append(vid)
        self._min_gap.append(float(min_gap))
        self._watch_set.add(vid)

    def _sim_step_collect(self) -> None:
        """simulationStep outside step(): keep its events for the next step()."""
        _api.sumo.simulationStep()
        self._collect_sim_events(self._pending)

    def _collect_sim_events(self, ev: _Events) -> None:
        res = _api.sumo.simulation.getSubscriptionResults()
        if res[_SIM_COLLISIONS]:
            ev["collisions"].extend(
                (c.collider, c.victim, c.type) for c in _api.sumo.simulation.getCollisions())
            self._has_pending = True
        if res[_SIM_TELEPORTS]:
            ev["teleports"].extend(res[_SIM_TELEPORTS])
            self._has_pending = True
        if res[_SIM_ARRIVED]:
            ev["arrived"].extend(res[_SIM_ARRIVED])
            self._has_pending = True

    # ------------------------------------------------------------------ API
    def add_platoon(self, route_id: str, type_id: str, vehicles: Sequence[DepartSpec],
                    cc_type_id: str | None = None, cc_ids: Iterable[str] = ()) -> None:
        """Inserts and watches the platoon's vehicles (see the module docstring)."""
        self.add_platoons([(route_id, type_id, vehicles, cc_type_id, cc_ids)])

    def add_platoons(self, platoons: Sequence[PlatoonSpec]) -> None:
        """add_platoon for several platoons at once, in ONE simulationStep: none moves before the
        last is inserted. Vehicles are watched platoon by platoon, in the order given."""
        self._require_open()
        parsed = self._insert(platoons)
        self._sim_step_collect()
        self._check_in(parsed)

    def _insert(self, platoons: Sequence[PlatoonSpec]) -> list[_Depart]:
        """Checks the platoons' vehicles (across them, lane by lane) and adds them with
        depart="now": SUMO inserts them in the next simulationStep."""
        parsed: list[_Depart] = []
        for route_id, type_id, vehicles, cc_type_id, cc_ids in platoons:
            parsed.extend(self._parse_platoon(route_id, type_id, vehicles, cc_type_id, cc_ids,
                                              {p.vid for p in parsed}))
        if not parsed:
            raise ValueError("add_platoons: no platoons given")
        by_lane: dict[tuple[str, int], list[_Depart]] = {}
        for p in parsed:
            by_lane.setdefault((p.edge, p.lane), []).append(p)
        for (edge, lane), lst in by_lane.items():
            lst.sort(key=lambda p: -p.pos)
            for front, rear in zip(lst, lst[1:]):
                gap = front.pos - front.length - rear.pos
                if gap < 0.0:
                    raise ValueError(f"vehicles {front.vid} and {rear.vid} overlap on {edge}_{lane}:"
                                     f" bumper gap {gap:g} m")
                if gap < rear.min_gap:
                    raise ValueError(f"vehicles {front.vid} and {rear.vid}: insufficient space on "
                                     f"{edge}_{lane}: bumper gap {gap:g} m < minGap {rear.min_gap:g} m "
                                     f"of vType {rear.type_id} (SUMO refuses the insertion)")
        veh = _api.sumo.vehicle
        added: list[str] = []
        try:
            for p in parsed:
                veh.add(p.vid, p.route_id, typeID=p.type_id, depart="now", departLane=str(p.lane),
                        departPos=repr(p.pos), departSpeed=repr(p.speed))
                added.append(p.vid)
                # modes set before insertion are kept (checked: 32/0 after the insertion step)
                veh.setSpeedMode(p.vid, SPEED_MODE_ALL_CHECKS_OFF)
                veh.setLaneChangeMode(p.vid, LANE_CHANGE_MODE_NONE)
        except _api.ERRORS as exc:
            for vid in added:
                _try(veh.remove, vid)
            raise ValueError(f"add_platoon: SUMO rejected vehicle {p.vid}: {_sumo_reason(exc)}") from None
        return parsed

    def _check_in(self, parsed: list[_Depart]) -> None:
        """After the insertion step: every vehicle is in the network (else ValueError, and none is
        left behind), holds its depart speed and is watched."""
        veh = _api.sumo.vehicle
        present = set(veh.getIDList())
        missing = [p for p in parsed if p.vid not in present]
        if missing:
            pending = set(_api.sumo.simulation.getPendingVehicles())
            ours = {p.vid for p in parsed}
            reasons = []
            for m in missing:
                ahead = [p for p in parsed if (p.edge, p.lane) == (m.edge, m.lane) and p.pos > m.pos]
                lane_id = f"{m.edge}_{m.lane}"
                there = [v for v in _api.sumo.lane.getLastStepVehicleIDs(lane_id) if v not in ours
                         and -m.min_gap <= veh.getLanePosition(v) - (m.pos - m.length)
                         <= m.length + m.min_gap + veh.getLength(v)]
                if there:
                    ctx = f"the lane is occupied there by {', '.join(sorted(there))}"
                elif ahead:
                    f = min(ahead, key=lambda p: p.pos)
                    decel = _api.sumo.vehicletype.getDecel(m.type_id)
                    ctx = (f"bumper gap {f.pos - f.length - m.pos:g} m to {f.vid} ({f.speed:g} m/s) is "
                           f"too small for its depart speed: SUMO's insertion check wants roughly "
                           f"v^2 <= v_ahead^2 + 2*decel*gap (decel {decel:g} m/s^2 of vType "
                           f"{m.type_id}), or the lane is occupied by another vehicle")
                else:
                    ctx = "insufficient space / unsafe depart speed (lane occupied by another vehicle?)"
                why = (f"not inserted ({ctx})" if m.vid in pending else "not inserted (rejected by SUMO)")
                reasons.append(f"{m.vid} at {m.pos:g} m on {m.edge}_{m.lane}, {m.speed:g} m/s: {why}")
            for p in parsed:  # leave nothing half-inserted behind
                _try(veh.remove, p.vid)
            raise ValueError("add_platoon: vehicles could not be inserted: " + "; ".join(reasons))
        for p in parsed:
            if not p.cc:  # SUMO's CC model drives its own vehicles: never setSpeed them
                veh.setSpeed(p.vid, p.speed)  # hold depart speed until Rust sets one
            self._subscribe(p.vid, p.min_gap)

    def _parse_platoon(self, route_id: str, type_id: str, vehicles: Sequence[DepartSpec],
                       cc_type_id: str | None, cc_ids: Iterable[str], taken: set[str]) -> list[_Depart]:
        """One platoon's vehicles, checked (see the module docstring) but not inserted."""
        veh = _api.sumo.vehicle
        if route_id not in _api.sumo.route.getIDList():
            raise ValueError(f"add_platoon: unknown route {route_id!r}")
        if type_id not in _api.sumo.vehicletype.getIDList():
            raise ValueError(f"add_platoon: unknown vehicle type {type_id!r}")
        if not vehicles:
            raise ValueError("add_platoon: no vehicles given")
        length, min_gap = self._vtype(type_id)
        cc_set = set(cc_ids)
        if cc_set:
            if cc_type_id is None or cc_type_id not in _api.sumo.vehicletype.getIDList():
                raise ValueError(f"add_platoon: unknown CC vehicle type {cc_type_id!r}")
            if self._vtype(cc_type_id) != (length, min_gap):
                raise ValueError(
                    f"add_platoon: CC vehicle type {cc_type_id!r} has length and minGap "
                    f"{self._vtype(cc_type_id)}, vehicle type {type_id!r} has {(length, min_gap)}: "
                    f"they must agree")
        first_edge = _api.sumo.route.getEdges(route_id)[0]
        n_lanes = _api.sumo.edge.getLaneNumber(first_edge)
        existing = set(veh.getIDList()) | set(_api.sumo.simulation.getPendingVehicles())
        parsed: list[_Depart] = []
        seen: set[str] = set()
        for item in vehicles:
            try:
                vid, pos, speed, lane = item
                vid = str(vid)
                pos = float(pos)
                speed = float(speed)
                lane = int(lane)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"add_platoon: bad vehicle entry {item!r}: {exc}") from None
            if vid in seen or vid in taken or vid in self._watch_set or vid in existing:
                raise ValueError(f"add_platoon: duplicate vehicle id {vid!r}")
            seen.add(vid)
            if not math.isfinite(pos) or not math.isfinite(speed):
                raise ValueError(f"add_platoon: vehicle {vid}: non-finite depart pos/speed "
                                 f"({pos!r}, {speed!r})")
            if speed < 0.0:
                raise ValueError(f"add_platoon: vehicle {vid}: negative depart speed {speed} m/s")
            if not 0 <= lane < n_lanes:
                raise ValueError(f"add_platoon: vehicle {vid}: lane index {lane} does not exist on "
                                 f"edge {first_edge} ({n_lanes} lane(s))")
            lane_len = _api.sumo.lane.getLength(f"{first_edge}_{lane}")
            if pos > lane_len:
                raise ValueError(f"vehicle {vid} does not fit: depart position {pos:g} m beyond edge "
                                 f"{first_edge} length {lane_len:g} m")
            if pos - length < 0.0:
                raise ValueError(f"vehicle {vid} does not fit: depart position {pos:g} m minus length "
                                 f"{length:g} m is before the start of edge {first_edge}")
            cc_vehicle = vid in cc_set
            parsed.append(_Depart(vid, pos, speed, lane, first_edge, route_id,
                                  cc_type_id if cc_vehicle and cc_type_id else type_id,
                                  length, min_gap, cc_vehicle))
        return parsed

    def facts(self) -> SumoFacts:
        """The routes and vTypes SUMO loaded (see the module docstring)."""
        self._require_open()
        vt = _api.sumo.vehicletype
        vtypes = []
        for tid in vt.getIDList():
            found = cc.vtype_element(tid)
            vtypes.append(VTypeFacts(tid, vt.getLength(tid), vt.getMinGap(tid),
                                     found[0] if found else ""))
        edges = [e for e in _api.sumo.edge.getIDList() if not e.startswith(":")]
        return SumoFacts(list(_api.sumo.route.getIDList()), vtypes, edges,
                         cc.declared_ids(("flow",)), cc.declared_ids(("vehicle", "trip")))

    def reaches(self, route_id: str, edge: str, type_id: str) -> bool:
        """Whether a car of ``type_id`` on some edge of ``route_id`` can drive on to ``edge``."""
        self._require_open()
        find = _api.sumo.simulation.findRoute
        for e in _api.sumo.route.getEdges(route_id):
            if e == edge or find(e, edge, vType=type_id).edges:
                return True
        return False

    def route_start(self, route_id: str) -> RouteStart:
        """The first edge of ``route_id`` and its lane lengths."""
        self._require_open()
        if route_id not in _api.sumo.route.getIDList():
            raise ValueError(f"route_start: unknown route {route_id!r}")
        edge = _api.sumo.route.getEdges(route_id)[0]
        lanes = _api.sumo.edge.getLaneNumber(edge)
        return RouteStart(edge, [_api.sumo.lane.getLength(f"{edge}_{i}") for i in range(lanes)])

    def vehicle_type_of(self, vehicle_id: str) -> VTypeFacts:
        """The vType of a vehicle in the network, with the vehicle's length and minGap."""
        self._require_open()
        veh = _api.sumo.vehicle
        try:
            tid = veh.getTypeID(vehicle_id).split("@")[0]  # singular copies: "t@veh"
            length, min_gap = veh.getLength(vehicle_id), veh.getMinGap(vehicle_id)
        except _api.ERRORS as exc:
            raise ValueError(f"vehicle_type_of: {vehicle_id!r}: {_sumo_reason(exc)}") from None
        found = cc.vtype_element(tid)
        return VTypeFacts(tid, length, min_gap, found[0] if found else "")

    def configure_cc(self, vehicle_id: str, law: str, params: Mapping[str, float],
                     cruise_speed_mps: float, v2v_accel: str = "desired") -> None:
        """Selects SUMO's CC controller ``law`` for a CC vehicle added by add_platoon (cc.configure)."""
        self._require_open()
        cc.configure(vehicle_id, law, params, cruise_speed_mps, v2v_accel)
        self._cc_ids.append(vehicle_id)

    def add_sumo_leader(self, vehicle_id: str, max_wait_s: float = 60.0) -> None:
        """Watches a vehicle of the route file that SUMO drives, once it has departed."""
        self._require_open()
        vid = str(vehicle_id)
        if vid in self._watch_set:
            raise ValueError(f"add_sumo_leader: vehicle {vid!r} is already watched")
        max_steps = max(1, int(math.ceil(float(max_wait_s) / self.step_length_s)))
        veh = _api.sumo.vehicle
        steps = 0
        while vid not in veh.getIDList():
            if steps >= max_steps:
                raise ValueError(f"add_sumo_leader: vehicle {vid!r} did not depart within "
                                 f"{max_wait_s:g} s ({steps} steps; is it in the .rou.xml, does its "
                                 f"depart time/position fit?)")
            if vid in self._pending["arrived"]:
                raise ValueError(f"add_sumo_leader: vehicle {vid!r} already arrived")
            self._sim_step_collect()
            steps += 1
        self._subscribe(vid, veh.getMinGap(vid))

    def step(self, speeds_mps: Sequence[float], ids: Sequence[str],
             cc_feeds: Iterable[CcFeed] = (), platoons: Sequence[PlatoonSpec] = ()) -> StepResult:
        """Sets the speeds, feeds the CC vehicles, inserts ``platoons`` (as add_platoons, in this
        same step), advances SUMO one step and reads the result."""
        if self._closed:
            raise RuntimeError("platoon_bridge.Bridge is closed")
        if len(speeds_mps) != len(ids):
            raise ValueError(f"step: {len(speeds_mps)} speeds for {len(ids)} ids")
        isfinite = math.isfinite
        # One pass in C for the common case; the loop names the culprit.
        if not all(map(isfinite, speeds_mps)) or (speeds_mps and min(speeds_mps) < 0.0):
            for vid, v in zip(ids, speeds_mps):
                if not isfinite(v) or v < 0.0:
                    raise ValueError(f"step: invalid speed {v!r} m/s for vehicle {vid!r} (must be "
                                     f"finite and >= 0; nothing was sent to SUMO)")
        set_speed = _api.sumo.vehicle.setSpeed
        gone = self._gone
        t0 = _clock()
        try:
            if gone:  # watched vehicles that left the network (arrived): their speeds are ignored
                for vid, v in zip(ids, speeds_mps):
                    if vid not in gone:
                        set_speed(vid, v)
            else:
                for vid, v in zip(ids, speeds_mps):
                    set_speed(vid, v)
        except _api.ERRORS as exc:
            raise ValueError(f"step: setSpeed failed: {_sumo_reason(exc)}") from None
        if cc_feeds:
            try:
                for vid, pred, lead in cc_feeds:
                    if vid not in gone:
                        cc.feed(vid, pred and cc.Broadcast(*pred), lead and cc.Broadcast(*lead))
            except _api.ERRORS as exc:
                raise ValueError(f"step: feeding the CC model failed: {_sumo_reason(exc)}") from None
        departing = self._insert(platoons) if platoons else None
        _api.sumo.simulationStep()
        if departing is not None:
            self._check_in(departing)
        out = self._collect()
        self.libsumo_s += _clock() - t0 - self._glue_s
        if self._view is not None:
            self._view.after_step(out.time_s)
        return out

    # ------------------------------------------------------------------ manoeuvres
    def manoeuvre_view(self, ids: Sequence[str], ahead: Sequence[str | None], cutters: Sequence[str],
                       probe: tuple[int, Sequence[str]] | None
                       ) -> tuple[list[int | None], list[float | None], list[int | None], bool | None]:
        """What a platoon's manoeuvres read after a step: each platoon vehicle's lane index (None:
        not in the network), the speed of each radar target in ``ahead`` that is not watched
        (None for a watched one, or none), each cut-in car's lane index, and whether the probe's
        lane has room beside each of its vehicles (None when not asked)."""
        self._require_open()
        veh = _api.sumo.vehicle
        present = set(veh.getIDList())

        def lane_of(v: str) -> int | None:
            if v not in present:
                return None
            lane: int = veh.getLaneIndex(v)
            return lane if lane >= 0 else None

        lanes = [lane_of(v) for v in ids]
        speeds: list[float | None] = [
            veh.getSpeed(a) if a and a not in self._watch_set and a in present else None
            for a in ahead]
        cutter_lanes = [lane_of(c) for c in cutters]
        clear = None
        if probe is not None:
            lane, who = probe
            clear = all(self._room_beside(v, int(lane)) for v in who if v in present)
        return lanes, speeds, cutter_lanes, clear

    def _room_beside(self, vid: str, lane: int) -> bool:
        """No vehicle on ``lane`` overlaps ``vid``'s length, with a car length of margin."""
        veh = _api.sumo.vehicle
        here = veh.getLaneIndex(vid)
        if here == lane:
            return True
        if abs(here - lane) != 1:
            return False
        right = 1 if lane < here else 0  # getNeighbors: bit 0 right, bit 1 leaders
        margin = veh.getLength(vid)
        for mode in (right | 2, right):  # leaders, then followers, on that side
            for other, dist in veh.getNeighbors(vid, mode):
                if dist < margin:
                    return False
        return True

    def act(self, todo: Sequence[actions.Action]) -> None:
        """Carries out a platoon's manoeuvre actions before the next step, each by its class
        (:mod:`platoon_bridge.actions`, the table ``_ACTS``)."""
        self._require_open()
        for a in todo:
            handler = _ACTS.get(type(a))
            if handler is None:
                raise ValueError(f"act: unknown action {a!r}")
            try:
                handler(self, a)
            except _api.ERRORS as exc:
                raise ValueError(f"act: {type(a).__name__} {a[0]!r} failed: "
                                 f"{_sumo_reason(exc)}") from None

    def _change_lane(self, a: actions.ChangeLane) -> None:
        veh = _api.sumo.vehicle
        veh.setLaneChangeMode(a.vehicle, LANE_CHANGE_MODE_NONE)
        veh.changeLane(a.vehicle, int(a.lane), LANE_CHANGE_HOLD_S)

    def _release(self, a: actions.Release) -> None:
        veh = _api.sumo.vehicle
        self._released.add(a.vehicle)
        veh.setSpeed(a.vehicle, -1.0)
        veh.setSpeedMode(a.vehicle, SPEED_MODE_DEFAULT)
        veh.setLaneChangeMode(a.vehicle, LANE_CHANGE_MODE_DEFAULT)
        if a.exit_edge:
            veh.changeTarget(a.vehicle, a.exit_edge)

    def _drive(self, a: actions.Drive) -> None:
        """SUMO's driver, safely and in lane, at that speed: a joiner, the leader of a part."""
        veh = _api.sumo.vehicle
        veh.setSpeedMode(a.vehicle, SPEED_MODE_DEFAULT)
        veh.setLaneChangeMode(a.vehicle, LANE_CHANGE_MODE_NONE)
        veh.setSpeed(a.vehicle, float(a.speed_mps))

    def _capture(self, a: actions.Capture) -> None:
        """A joiner that is in: setSpeed only."""
        veh = _api.sumo.vehicle
        veh.setSpeedMode(a.vehicle, SPEED_MODE_ALL_CHECKS_OFF)
        veh.setLaneChangeMode(a.vehicle, LANE_CHANGE_MODE_NONE)

    def _insert_beside(self, a: actions.Insert) -> None:
        """Adds ``car`` on ``lane`` of ``behind``'s edge, centred in the gap between ``behind``
        and ``ahead``, at ``behind``'s speed, on the rest of ``behind``'s route."""
        car, vtype, lane, ahead, behind = a
        veh = _api.sumo.vehicle
        if car in veh.getIDList() or car in self._watch_set:
            raise ValueError(f"insert: vehicle id {car!r} is already in the network")
        edge = veh.getRoadID(behind)
        route = veh.getRoute(behind)[veh.getRouteIndex(behind):]
        route_id = f"{car}@route"
        _api.sumo.route.add(route_id, list(route))
        length = _api.sumo.vehicletype.getLength(vtype)
        front_behind = veh.getLanePosition(behind)
        rear_ahead = veh.getLanePosition(ahead) - veh.getLength(ahead)
        if veh.getRoadID(ahead) != edge:
            rear_ahead = front_behind + veh.getLeader(behind, LEADER_LOOKAHEAD_M)[1] \
                + veh.getMinGap(behind)
        pos = 0.5 * (front_behind + rear_ahead) + 0.5 * length
        veh.add(car, route_id, typeID=vtype, depart="now", departLane=str(int(lane)),
                departPos=repr(pos), departSpeed=repr(veh.getSpeed(behind)))
        veh.setLaneChangeMode(car, LANE_CHANGE_MODE_NONE)

    def follow(self, ids: Sequence[str]) -> None:
        """GUI only: colours the leader ``ids[0]`` and makes the view follow the platoon ``ids``."""
        self._require_open()
        if self._view is not None:
            self._view.follow(ids)

    def paint(self, ids: Sequence[str], errors_m: Sequence[float | None]) -> None:
        """GUI only: colours each follower in ``ids`` by its spacing error (:func:`gui.error_color`;
        None: not a member)."""
        self._require_open()
        if self._view is not None:
            self._view.paint([v for v in ids if v not in self._gone],
                             [e for v, e in zip(ids, errors_m) if v not in self._gone])

    def observe(self) -> StepResult:
        """The current ``(time_s, rows, events)`` without stepping."""
        self._require_open()
        return self._collect()

    def _collect(self) -> StepResult:
        sim = _api.sumo.simulation.getSubscriptionResults()
        veh = _api.sumo.vehicle
        speed, accel, odometer, leader = (veh.getSpeed, veh.getAcceleration, veh.getDistance,
                                          veh.getLeader)
        lane_pos, road, xy = veh.getLanePosition, veh.getRoadID, veh.getPosition
        gone = self._gone
        if sim[_SIM_ARRIVED]:
            arrived = self._watch_set.intersection(sim[_SIM_ARRIVED])
        else:
            arrived = set()
        rows: list[VehicleRow] = []
        append = rows.append
        removed: list[str] | None = None
        positions = self._positions
        for vid, mg in zip(self._watch, self._min_gap):
            row = None
            if vid not in gone and vid not in arrived:
                try:
                    # getLeader: (id, dist) with dist = bumper gap - follower minGap; None (or
                    # ("", -1.0)) if none. Followed correctly across edge ends, internal lanes, J2.
                    lid, ldist = leader(vid, LEADER_LOOKAHEAD_M) or _NO_LEADER
                    x, y = xy(vid) if positions else (0.0, 0.0)
                    # tuple.__new__ skips NamedTuple's Python-level __new__.
                    row = _new_row(VehicleRow, (
                        True, speed(vid), accel(vid), lane_pos(vid) if positions else 0.0,
                        road(vid) if positions else "", x, y, odometer(vid), lid,
                        ldist + mg if lid else -1.0))
                except _api.sumo.TraCIException:  # not in the network any more
                    row = None
            if row is None:
                append(_ABSENT_ROW)
                if vid not in gone:
                    gone.add(vid)
                    if removed is None:
                        removed = []
                    removed.append(vid)
                continue
            append(row)
        t_glue = _clock()  # the row loop above is libsumo's getters, a few Python ops apart

        if (self._has_pending or sim[_SIM_COLLISIONS] or sim[_SIM_TELEPORTS]
                or sim[_SIM_ARRIVED]):
            ev: _Events
            if self._has_pending:
                ev = self._pending
                self._pending = {"collisions": [], "teleports": [], "arrived": []}
                self._has_pending = False
            else:
                ev = {"collisions": [], "teleports": [], "arrived": []}
            # SUMO reports a collision when gap < minGap * collisionMinGapFactor - 0.001 m
            # (measured: gap -0.0010 m not reported, -0.0011 m reported); the vTypes use factor 0.
            if sim[_SIM_COLLISIONS]:
                ev["collisions"].extend(
                    (c.collider, c.victim, c.type) for c in _api.sumo.simulation.getCollisions())
            if sim[_SIM_TELEPORTS]:
                ev["teleports"].extend(sim[_SIM_TELEPORTS])
            if sim[_SIM_ARRIVED]:
                ev["arrived"].extend(sim[_SIM_ARRIVED])
            events = _new_row(StepEvents, ([Collision(*c) for c in ev["collisions"]],
                                           ev["teleports"], ev["arrived"],
                                           removed if removed is not None else []))
        else:  # the usual step: nothing happened
            events = _new_row(StepEvents, ([], [], [], removed if removed is not None else []))
        self._glue_s = _clock() - t_glue
        cc_u = ([0.0 if vid in self._gone else cc.controller_accel(vid) for vid in self._cc_ids]
                if self._cc_ids else [])
        return _new_row(StepResult, (_api.sumo.simulation.getTime(), rows, events, cc_u))

    @property
    def watch(self) -> list[str]:
        """Watched vehicle ids, in the order of the rows returned by step()."""
        return list(self._watch)

    def close(self) -> None:
        """Closes libsumo; idempotent."""
        global _active
        if self._closed:
            return
        self._closed = True
        view, self._view = getattr(self, "_view", None), None
        try:
            if view is not None:
                view.finish()
        finally:
            _safe_close()
            _api.select(False)
        if _active is self:
            _active = None

    def __enter__(self) -> Bridge:
        return self

    def __exit__(self, *exc: object) -> Literal[False]:
        self.close()
        return False

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass


#: How :meth:`Bridge.act` carries out each kind of :mod:`platoon_bridge.actions` (every one of
#: ``actions.KINDS``: a test checks both sides name the same kinds).
_ACTS: dict[type[actions.Action], Callable[[Bridge, Any], None]] = {
    actions.Insert: Bridge._insert_beside,
    actions.ChangeLane: Bridge._change_lane,
    actions.Release: Bridge._release,
    actions.Drive: Bridge._drive,
    actions.Capture: Bridge._capture,
}


def _try(fn: Callable[..., Any], *args: Any) -> None:
    try:
        fn(*args)
    except Exception:  # noqa: BLE001
        pass


def _safe_close() -> None:
    try:
        _api.sumo.close()
    except Exception:  # noqa: BLE001 - not loaded / already closed
        pass
