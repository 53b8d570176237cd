#!/usr/bin/env python3
"""Follow a live platoon run over Zenoh: spacing errors, and a count of messages per step.

Subscribes to platoon/<name>/** and prints, every --every steps, each follower's spacing error
(gap minus desired gap, the desired gap read from the scenario TOML) or its gap when no scenario
is given. Counts per step the followers' measurements and commands and the V2V broadcasts: the
followers' (v2v) and, with the radio on, the leader's (leader_v2v, vehicle 0); a step is complete
when all of them arrived. What it receives are the observers' copies, dropped rather than queued when
this watcher lags (it can never hold up the run): at the end it reports the samples it missed and the
gaps of steps they fell in, from the step numbers (seq) every sample carries. Declares the liveliness token platoon/<name>/observer/<pid>, so that a bridge started
with --wait-for-observers 1 does not begin before this watcher listens. Exits when the run status
says finished or failed, after the last step's messages are in (or --grace-s passed), and prints:

    watch_platoon: status=finished steps=1001 first=0 last=1000 complete=1001 incomplete=0 measurements=8008 commands=8008 v2v=0 leader_v2v=0 undecodable=0 missed=0 gaps=0

Exit 0 when the run finished, 1 when it failed or no final status came within --timeout-s.

Without --connect it joins the bridge's default unix socket in the private runtime dir. On a TCP or
TLS endpoint it logs in as the run's observer with the bridge's credential file (--credentials, by
default the one the bridge wrote on this host): an observer may subscribe, never publish. Through
a secured `platoon router`, pass --zenoh-config with this host's TLS certificate instead.

Usage:
    .venv/bin/python python_bridge/examples/watch_platoon.py --scenario sumo_scenarios/paper_straight/eps_0_1.toml \
        --connect tcp/127.0.0.1:7447
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
import tomllib
from collections import defaultdict
from typing import Any

import zenoh


def parse_args() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    p.add_argument("--scenario", help="scenario TOML: gives the platoon name and the desired gaps")
    p.add_argument("--platoon", help="platoon name (key prefix platoon/<name>) [default: the scenario name]")
    p.add_argument("--connect", action="append", default=[], help="Zenoh endpoint to connect to (repeatable)")
    p.add_argument("--mode", default="client", choices=["client", "peer"], help="Zenoh mode [client]")
    p.add_argument("--credentials", help="the bridge's credential file [default: <runtime dir>/<platoon>.json]")
    p.add_argument("--zenoh-config", help="Zenoh configuration (JSON5) that authenticates this watcher, e.g. by its TLS certificate; no credential file is read then")
    p.add_argument("--every", type=int, default=1000, help="print spacing errors every N steps (0: never)")
    p.add_argument("--timeout-s", type=float, default=60.0, help="give up when the run has not finished by then")
    p.add_argument("--grace-s", type=float, default=2.0, help="after the final status, wait this long at most for stragglers")
    return p.parse_args()


def runtime_dir() -> str:
    """Where the bridge keeps its socket and credentials: $XDG_RUNTIME_DIR/platoon or /tmp/platoon-<uid>."""
    base = os.environ.get("XDG_RUNTIME_DIR")
    return os.path.join(base, "platoon") if base else f"/tmp/platoon-{os.getuid()}"


def observer_login(path: str, timeout_s: float) -> tuple[str, str]:
    """The observer's user and password from the bridge's credential file, waiting for the bridge to write it."""
    until = time.monotonic() + timeout_s
    while True:
        try:
            with open(path, encoding="utf-8") as f:
                obs = json.load(f)["observer"]
            return str(obs["user"]), str(obs["password"])
        except (OSError, ValueError, KeyError) as e:
            if time.monotonic() > until:
                sys.exit(f"watch_platoon: no credentials in {path} ({e}): is the bridge running on this host?")
            time.sleep(0.1)


def main() -> None:
    a = parse_args()
    desired: list[float] | None = None
    name: str | None = a.platoon
    if a.scenario:
        with open(a.scenario, "rb") as f:
            sc = tomllib.load(f)
        pl = sc["platoon"]
        spacing = pl.get("spacing_per_follower_m") or [pl["spacing_m"]] * pl["followers"]
        desired = [r - pl["vehicle_length_m"] for r in spacing]
        name = name or sc["name"]
    if not name:
        sys.exit("watch_platoon: give --scenario or --platoon")
    prefix = f"platoon/{name}"
    endpoints = a.connect or [f"unixsock-stream/{runtime_dir()}/{name}.sock"]

    conf = zenoh.Config.from_file(a.zenoh_config) if a.zenoh_config else zenoh.Config()
    conf.insert_json5("mode", json.dumps(a.mode))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", json.dumps(endpoints))
    # Started before the bridge: keep trying to connect until the timeout.
    conf.insert_json5("connect/timeout_ms", str(int(a.timeout_s * 1000)))
    conf.insert_json5("connect/exit_on_failure", "true")
    conf.insert_json5("connect/retry", '{"period_init_ms": 100, "period_max_ms": 500, "period_increase_factor": 2}')
    if not a.zenoh_config and not all(e.startswith("unixsock-stream/") for e in endpoints):
        login = observer_login(a.credentials or os.path.join(runtime_dir(), f"{name}.json"), a.timeout_s)
        conf.insert_json5("transport/auth/usrpwd/user", json.dumps(login[0]))
        conf.insert_json5("transport/auth/usrpwd/password", json.dumps(login[1]))

    lock = threading.Lock()
    # step -> [measurements, commands, followers' v2v, leader's v2v]
    counts: defaultdict[int, list[int]] = defaultdict(lambda: [0, 0, 0, 0])
    gaps: dict[tuple[int, int], tuple[float | None, float]] = {}  # (step, vehicle) -> (gap, time),
    # kept only for printed steps
    status: dict[str, Any] = {}
    done = threading.Event()
    rejected = [0]
    kinds = {"measurement": 0, "command": 1, "v2v": 2}

    def on_sample(sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        parts = key[len(prefix) + 1:].split("/")
        try:
            msg = json.loads(sample.payload.to_bytes())
        except ValueError:
            with lock:
                rejected[0] += 1
            return
        with lock:
            if parts == ["status"]:
                status.update(msg)
                if msg.get("state") in ("finished", "failed", "refused"):
                    done.set()
                return
            if len(parts) != 2 or parts[1] not in kinds:
                return
            seq = msg.get("seq")
            kind = kinds[parts[1]]
            if kind == 2 and parts[0] == "0":
                kind = 3  # the leader's radio
            counts[seq][kind] += 1
            if parts[1] == "measurement" and a.every and seq % a.every == 0:
                gaps[(seq, int(parts[0]))] = (msg["gap_m"], msg["time_s"])

    session = zenoh.open(conf)
    sub = session.declare_subscriber(f"{prefix}/**", on_sample)
    token = session.liveliness().declare_token(f"{prefix}/observer/{os.getpid()}")
    print(f"watch_platoon: listening on {prefix}/** via {endpoints}", flush=True)

    printed: set[int] = set()

    def print_ready(final: bool = False) -> None:
        with lock:
            n = status.get("followers")
            ready = sorted(s for s in {s for s, _ in gaps} if s not in printed)
            for s in ready:
                row = {v: g for (k, v), g in gaps.items() if k == s}
                if not final and n and len(row) < n:
                    continue
                printed.add(s)
                t = next(iter(row.values()))[1]
                cells = []
                for v in sorted(row):
                    g = row[v][0]
                    e = None if g is None else (g - desired[v - 1] if desired else g)
                    cells.append(f"{v}:{'nan' if e is None else format(e, '+.4f')}")
                label = "e" if desired else "gap"
                print(f"step {s:>6} t={t:8.3f} s {label} " + " ".join(cells), flush=True)

    deadline = time.monotonic() + a.timeout_s
    while not done.wait(0.2):
        print_ready()
        if time.monotonic() > deadline:
            print(f"watch_platoon: no final run status within {a.timeout_s} s", file=sys.stderr)
            break

    # Commands reach us over other links than the status: wait for the last step's messages.
    grace = time.monotonic() + a.grace_s
    while done.is_set() and time.monotonic() < grace:
        with lock:
            last = status.get("steps_run", 0) - 1
            n = status.get("followers", 0)
            c = counts.get(last)
            radio = any(k[2] or k[3] for k in counts.values())
            if last < 0 or (c and c[0] >= n and c[1] >= n and (not radio or (c[2] >= n and c[3]))):
                break
        time.sleep(0.02)
    print_ready(final=True)
    token.undeclare()
    sub.undeclare()
    session.close()

    with lock:
        n = status.get("followers", 0)
        v2v_expected = any(c[2] or c[3] for c in counts.values())
        steps = sorted(k for k in counts if isinstance(k, int))
        first, last = (steps[0], steps[-1]) if steps else (-1, -1)
        if steps and status.get("steps_run"):
            last = status["steps_run"] - 1  # from the first step heard (it may have joined late)
        expected = [n, n, n if v2v_expected else 0, 1 if v2v_expected else 0]
        missed = 0
        gap_ranges: list[list[int]] = []  # [first step, last step] with samples missing
        for k in range(first, last + 1):
            c = counts.get(k, [0, 0, 0, 0])
            short = sum(max(e - g, 0) for e, g in zip(expected, c))
            if short:
                missed += short
                if gap_ranges and gap_ranges[-1][1] == k - 1:
                    gap_ranges[-1][1] = k
                else:
                    gap_ranges.append([k, k])
        complete = sum(
            1 for k in steps
            if counts[k][0] == n and counts[k][1] == n
            and (not v2v_expected or (counts[k][2] == n and counts[k][3] == 1))
        )
        tot = [sum(c[i] for c in counts.values()) for i in range(4)]
        state = status.get("state", "unknown")
        if gap_ranges:
            shown = ", ".join(f"{g[0]}-{g[1]}" if g[1] > g[0] else f"{g[0]}" for g in gap_ranges[:5])
            more = f" and {len(gap_ranges) - 5} more" if len(gap_ranges) > 5 else ""
            print(
                f"watch_platoon: missed {missed} samples in {len(gap_ranges)} gap(s) of steps: {shown}{more} "
                "(dropped while this watcher lagged: observers never hold up the run)",
                flush=True,
            )
        print(
            f"watch_platoon: status={state} steps={len(steps)} first={first} last={last} "
            f"complete={complete} incomplete={last - first + 1 - complete} measurements={tot[0]} "
            f"commands={tot[1]} v2v={tot[2]} leader_v2v={tot[3]} undecodable={rejected[0]} "
            f"missed={missed} gaps={len(gap_ranges)}",
            flush=True,
        )
    sys.exit(0 if state == "finished" else 1)


if __name__ == "__main__":
    main()
