"""sumo-gui for the platoon: start it through traci, colour the platoon by spacing error, follow it,
pace it, take a screenshot; and replay a recorded trace in it (:class:`Replay`).

Why traci and not libsumo: libsumo 1.28 can open sumo-gui (``libsumo.start(["sumo-gui", ...])``), but
start returns before the route files are loaded (seen: 1 start in 6 had no vTypes and no routes yet),
and the view only follows a vehicle when the GUI thread gets wall time. A sumo-gui process driven
over traci has neither problem; the values it returns are the same doubles, so a run's trace is
unchanged. Only ``--gui`` uses it.

Palette (:func:`error_color`): a follower is green while ``|e| < 0.05 m``, then blends through
yellow (``|e|`` = 0.525 m) to red at ``|e| >= 1 m``; the leader is blue; a vehicle with no spacing
error (``None``: not a member, SUMO's driver drives it) is orange.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Sequence
from typing import NamedTuple

from . import _api

__all__ = ["GuiOptions", "View", "Replay", "error_color", "sumo_gui_binary", "start",
           "GREEN", "YELLOW", "RED", "LEADER_COLOR", "SUMO_DRIVEN_COLOR", "GREEN_BELOW_M", "RED_FROM_M"]

Color = tuple[int, int, int, int]
GREEN: Color = (0, 200, 0, 255)
YELLOW: Color = (255, 220, 0, 255)
RED: Color = (230, 0, 0, 255)
LEADER_COLOR: Color = (40, 80, 255, 255)
#: A platoon vehicle that SUMO's driver drives: a joiner, a leaver, a split-off or merging head.
SUMO_DRIVEN_COLOR: Color = (255, 140, 0, 255)
#: Below this |spacing error| a follower is green, m.
GREEN_BELOW_M = 0.05
#: From this |spacing error| on a follower is red, m.
RED_FROM_M = 1.0
VIEW = "View #0"
#: The window (and screenshot) size, px.
WINDOW_PX = (1280, 800)
#: The view spans the platoon's length times this.
VIEW_MARGIN = 1.5


class GuiOptions(NamedTuple):
    """How a GUI run looks and paces itself."""

    #: Simulated seconds per wall-clock second (1: real time); 0: as fast as SUMO goes.
    speed: float
    #: Where to save a screenshot ("" for none).
    screenshot: str
    #: Simulated time of the screenshot, s; negative: at the end.
    screenshot_time_s: float


def error_color(error_m: float | None) -> Color:
    """The palette colour of a follower with spacing error ``error_m`` (NaN: red; None: orange)."""
    if error_m is None:
        return SUMO_DRIVEN_COLOR
    e = abs(error_m)
    if not e < RED_FROM_M:  # NaN too
        return RED
    if e < GREEN_BELOW_M:
        return GREEN
    f = (e - GREEN_BELOW_M) / (RED_FROM_M - GREEN_BELOW_M)
    a, b, g = (GREEN, YELLOW, 2.0 * f) if f < 0.5 else (YELLOW, RED, 2.0 * f - 1.0)
    return (round(a[0] + (b[0] - a[0]) * g), round(a[1] + (b[1] - a[1]) * g),
            round(a[2] + (b[2] - a[2]) * g), 255)


def sumo_gui_binary() -> str:
    """The sumo-gui of the eclipse-sumo wheel."""
    import sumo  # eclipse-sumo: SUMO_HOME is the package directory
    path = os.path.join(sumo.SUMO_HOME, "bin", "sumo-gui")
    if not os.path.isfile(path):
        raise ValueError(f"sumo-gui not found at {path} (is eclipse-sumo installed in the venv?)")
    return path


def start(cmd: Sequence[str]) -> None:
    """Selects traci and starts sumo-gui on ``cmd`` (its first item is replaced by the binary)."""
    full = [sumo_gui_binary(), *cmd[1:], "--start", "true", "--quit-on-end", "true",
            "--window-size", f"{WINDOW_PX[0]},{WINDOW_PX[1]}", "--delay", "0"]
    _api.select(True)
    try:
        with contextlib.redirect_stdout(sys.stderr):  # traci prints "Retrying" while sumo-gui loads
            _api.sumo.start(full, numRetries=30)
    except Exception as exc:  # noqa: BLE001 - FatalTraCIError, TraCIException, OSError
        with contextlib.suppress(Exception):
            _api.sumo.close()
        _api.select(False)
        raise ValueError(f"sumo-gui could not load {cmd[2]!r}: {exc}") from None


class View:
    """The main view of a running sumo-gui: following, colouring, pacing and the screenshot."""

    def __init__(self, options: GuiOptions) -> None:
        self.options = options
        self._wall0: float | None = None
        self._sim0 = 0.0
        self._shot_taken = False

    def follow(self, ids: Sequence[str]) -> None:
        """Colours the leader ``ids[0]``, tracks the middle vehicle and zooms to fit them all."""
        gui, veh = _api.sumo.gui, _api.sumo.vehicle
        veh.setColor(ids[0], LEADER_COLOR)
        for vid in ids[1:]:
            veh.setColor(vid, GREEN)
        lengths = [veh.getLength(vid) for vid in ids]
        fronts = [veh.getDistance(vid) + veh.getLanePosition(vid) for vid in ids]
        span_m = max(fronts) - min(fronts) + max(lengths)
        gui.trackVehicle(VIEW, ids[len(ids) // 2])
        # The visible width scales inversely with the zoom.
        width_m = _width_m(gui.getBoundary(VIEW))
        zoom = gui.getZoom(VIEW) * width_m / max(VIEW_MARGIN * span_m, 20.0)
        gui.setZoom(VIEW, zoom)

    def paint(self, ids: Sequence[str], errors_m: Sequence[float | None]) -> None:
        """Colours each follower by its spacing error."""
        set_color = _api.sumo.vehicle.setColor
        for vid, e in zip(ids, errors_m):
            set_color(vid, error_color(e))

    def after_step(self, time_s: float) -> None:
        """Sleeps to keep to the chosen speed; asks for the screenshot once its time has come."""
        now = time.perf_counter()
        if self._wall0 is None:
            self._wall0, self._sim0 = now, time_s
        elif self.options.speed > 0.0:
            ahead = (time_s - self._sim0) / self.options.speed - (now - self._wall0)
            if ahead > 0.0:
                time.sleep(ahead)
        t = self.options.screenshot_time_s
        if self.options.screenshot and not self._shot_taken and 0.0 <= t <= time_s + 1e-9:
            self._screenshot()

    def _screenshot(self) -> None:
        # sumo-gui draws it at its next step.
        _api.sumo.gui.screenshot(VIEW, self.options.screenshot, WINDOW_PX[0], WINDOW_PX[1])
        self._shot_taken = True

    def finish(self) -> None:
        """Takes the end-of-run screenshot if none was taken, and steps once more to draw it."""
        if self.options.screenshot and not self._shot_taken:
            self._screenshot()
        if self.options.screenshot:
            _api.sumo.simulationStep()


def _width_m(boundary: Sequence[Sequence[float]]) -> float:
    (x0, _), (x1, _) = boundary
    return max(float(x1) - float(x0), 1e-3)


class Replay:
    """A recorded platoon in sumo-gui: each frame moves every vehicle to its recorded place along
    the route and colours it by its recorded spacing error; nothing is controlled."""

    def __init__(self, sumocfg: str, step_length_s: float, extra_args: Sequence[str],
                 options: GuiOptions, route_id: str, type_id: str, lane: int,
                 ids: Sequence[str]) -> None:
        cmd = ["sumo-gui", "-c", sumocfg, "--step-length", repr(float(step_length_s)),
               *[str(a) for a in extra_args], "--no-step-log", "true", "--no-warnings", "true",
               "--collision.action", "none", "--time-to-teleport", "-1"]
        start(cmd)
        self.view = View(GuiOptions(*options))
        self.ids = list(ids)
        self._own = set(self.ids)
        self._route_id, self._type_id, self._lane = route_id, type_id, lane
        self._step_s = float(step_length_s)
        self._added = False
        self._segments = self._route_segments(route_id, lane)

    def _route_segments(self, route_id: str, lane: int) -> list[tuple[str, float, bool]]:
        """The route as ``(lane_id, length_m, normal)`` pieces, junction lanes between edges."""
        s = _api.sumo
        if route_id not in s.route.getIDList():
            raise ValueError(f"replay: unknown route {route_id!r}")
        edges = list(s.route.getEdges(route_id))
        out: list[tuple[str, float, bool]] = []
        for k, edge in enumerate(edges):
            lane_id = f"{edge}_{min(lane, s.edge.getLaneNumber(edge) - 1)}"
            out.append((lane_id, s.lane.getLength(lane_id), True))
            if k + 1 < len(edges):
                for link in s.lane.getLinks(lane_id):
                    succ, via = link[0], link[4]
                    if s.lane.getEdgeID(succ) == edges[k + 1] and via:
                        out.append((via, s.lane.getLength(via), False))
                        break
        return out

    def _place(self, route_m: float) -> tuple[str, float]:
        """The lane and lane position ``route_m`` along the route (a junction lane is shown as the
        end of the lane before it)."""
        left = route_m
        last = self._segments[0][0], 0.0
        for lane_id, length, normal in self._segments:
            if left <= length:
                return (lane_id, max(left, 0.0)) if normal else last
            if normal:
                last = lane_id, length
            left -= length
        return last

    def frame(self, time_s: float, route_m: Sequence[float], speeds_mps: Sequence[float],
              present: Sequence[bool], errors_m: Sequence[float | None]) -> None:
        """Shows one recorded step: vehicle i at ``route_m[i]`` (metres from the route's start,
        front bumper) with speed ``speeds_mps[i]``, follower i coloured by ``errors_m[i - 1]``;
        absent vehicles are removed."""
        s = _api.sumo
        veh = s.vehicle
        if not self._added:
            for vid, x, here in zip(self.ids, route_m, present):
                lane_id, pos = self._place(x)
                if here:
                    veh.add(vid, self._route_id, typeID=self._type_id, depart="now",
                            departLane=str(self._lane), departPos=repr(pos), departSpeed="0")
                    veh.setSpeedMode(vid, 32)
                    veh.setLaneChangeMode(vid, 0)
            s.simulationStep()
            self._added = True
            self.view.follow([v for v, here in zip(self.ids, present) if here])
        live = set(veh.getIDList())
        for vid in live - self._own:  # the route file's own traffic is not part of the replay
            veh.remove(vid)
        for vid, x, v, here in zip(self.ids, route_m, speeds_mps, present):
            if vid not in live:
                continue
            if not here:
                veh.remove(vid)
                continue
            # Put a step behind, at its recorded speed: the step brings it to its place (and
            # the brake lights show only when it brakes).
            lane_id, pos = self._place(x - v * self._step_s)
            veh.moveTo(vid, lane_id, pos)
            veh.setSpeed(vid, v)
        shown = [(v, e) for v, e in zip(self.ids[1:], errors_m) if v in live]
        self.view.paint([v for v, _ in shown], [e for _, e in shown])
        s.simulationStep()
        self.view.after_step(time_s)

    def close(self) -> None:
        """Takes the end screenshot (if asked for) and closes sumo-gui."""
        try:
            self.view.finish()
        finally:
            with contextlib.suppress(Exception):
                _api.sumo.close()
            _api.select(False)
            shot = self.view.options.screenshot
            if shot and not os.path.isfile(shot):
                raise RuntimeError(f"sumo-gui did not write the screenshot {shot}")
