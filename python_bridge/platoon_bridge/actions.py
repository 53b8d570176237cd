"""The manoeuvre actions Rust asks of SUMO before a step (src/manoeuvre/action.rs), one class per
kind. Rust builds them in one place (src/world/sumo/act.rs, whose ``ACTION_KINDS`` lists these
classes and their fields in order); :meth:`platoon_bridge.Bridge.act` carries each out by its class
(the table ``platoon_bridge._ACTS``). A test checks that both sides name the same kinds."""

from __future__ import annotations

from typing import NamedTuple, Union

__all__ = ["Insert", "ChangeLane", "Release", "Drive", "Capture", "Action", "KINDS"]


class Insert(NamedTuple):
    """Put ``car`` (vType ``vtype``) on ``lane`` beside the gap between platoon vehicles
    ``ahead`` and ``behind``, centred in it, at ``behind``'s speed."""
    car: str
    vtype: str
    lane: int
    ahead: str
    behind: str


class ChangeLane(NamedTuple):
    """A platoon vehicle or a cut-in car to ``lane`` (no lane change of its own after it)."""
    vehicle: str
    lane: int


class Release(NamedTuple):
    """Hand a platoon vehicle to SUMO's driver, bound for ``exit_edge`` if given."""
    vehicle: str
    exit_edge: str | None


class Drive(NamedTuple):
    """SUMO's driver drives a platoon vehicle (a joiner, the leader of a part) at ``speed_mps``,
    safely and in lane."""
    vehicle: str
    speed_mps: float


class Capture(NamedTuple):
    """A joiner or merging leader that is in: its speed is set by Rust from now on."""
    vehicle: str


Action = Union[Insert, ChangeLane, Release, Drive, Capture]

#: Every kind, in the order of Rust's ``ACTION_KINDS``.
KINDS: tuple[type[Action], ...] = (Insert, ChangeLane, Release, Drive, Capture)
