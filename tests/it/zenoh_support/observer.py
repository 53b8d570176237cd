#!/usr/bin/env python3
"""A misbehaving observer for tests/wall_time/zenoh_hostile.rs: logs in with the run's observer login, as
watch_platoon.py does, subscribes to platoon/<name>/** and then

  --stall-s S        blocks its callback for S seconds on the first sample (a frozen watcher);
  --slow             reads at a tenth of the rate samples arrive (timed on the first 200);
  --churn-steps K    connects, subscribes until it has seen K steps of measurements, disconnects,
                     and again, until the run status is final or --cycles cycles are done.

It declares platoon/<name>/observer/<pid> while connected (so that --wait-for-observers counts it).
Prints "observer: ready" once subscribed, then at exit "observer: samples=N cycles=C
missed_measurements=M" (M: measurements missing between the first and last step of each cycle).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time

import zenoh


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--platoon", required=True)
    p.add_argument("--connect", required=True)
    p.add_argument("--credentials", required=True)
    p.add_argument("--stall-s", type=float, default=0.0)
    p.add_argument("--slow", action="store_true")
    p.add_argument("--churn-steps", type=int, default=0)
    p.add_argument("--cycles", type=int, default=1_000_000)
    p.add_argument("--timeout-s", type=float, default=120.0)
    # Seconds between declaring the token and saying ready, for a caller that then SIGSTOPs this
    # process: the declaration must have left the socket, or the bridge never counts it.
    p.add_argument("--settle-s", type=float, default=0.0)
    a = p.parse_args()
    with open(a.credentials, encoding="utf-8") as f:
        login = json.load(f)["observer"]
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", json.dumps([a.connect]))
    conf.insert_json5("connect/timeout_ms", "3000")
    conf.insert_json5("connect/exit_on_failure", "true")
    conf.insert_json5("transport/auth/usrpwd/user", json.dumps(login["user"]))
    conf.insert_json5("transport/auth/usrpwd/password", json.dumps(login["password"]))
    prefix = f"platoon/{a.platoon}"
    lock = threading.Lock()
    state = {"samples": 0, "first_seq": None, "last_seq": None, "final": False, "arrivals": [],
             "per_seq": {}, "missed": 0}

    def on_sample(sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        with lock:
            state["samples"] += 1
            n = state["samples"]
        if a.stall_s and n == 1:
            time.sleep(a.stall_s)
        if key == f"{prefix}/status":
            if json.loads(sample.payload.to_bytes()).get("state") in ("finished", "failed", "refused"):
                with lock:
                    state["final"] = True
        elif key.endswith("/measurement"):
            seq = json.loads(sample.payload.to_bytes()).get("seq")
            with lock:
                if state["first_seq"] is None:
                    state["first_seq"] = seq
                state["last_seq"] = seq
                state["per_seq"][seq] = state["per_seq"].get(seq, 0) + 1
        if a.slow:
            arrivals = state["arrivals"]
            if len(arrivals) < 200:
                arrivals.append(time.monotonic())
            else:
                # Nine more inter-arrival times per sample: a tenth of the rate.
                time.sleep(9 * (arrivals[-1] - arrivals[0]) / (len(arrivals) - 1))

    cycles = 0
    until = time.monotonic() + a.timeout_s
    while cycles < a.cycles and time.monotonic() < until:
        try:
            session = zenoh.open(conf)
        except zenoh.ZError as e:  # the run is over and its bridge gone
            print(f"observer: cannot connect: {e}", file=sys.stderr)
            break
        sub = session.declare_subscriber(f"{prefix}/**", on_sample)
        token = session.liveliness().declare_token(f"{prefix}/observer/{os.getpid()}")
        time.sleep(a.settle_s)
        print("observer: ready", flush=True)
        with lock:
            state["first_seq"] = None
        while time.monotonic() < until:
            time.sleep(0.005)
            with lock:
                first, last, final = state["first_seq"], state["last_seq"], state["final"]
            if final or (a.churn_steps and first is not None and last - first >= a.churn_steps):
                break
        token.undeclare()
        sub.undeclare()
        session.close()
        with lock:
            per = state["per_seq"]
            if per:
                # Measurements missed between the first and last step heard in this cycle.
                n, lo, hi = max(per.values()), min(per), max(per)
                state["missed"] += n * (hi - lo + 1) - sum(per.values())
            state["per_seq"] = {}
        cycles += 1
        if state["final"] or not a.churn_steps:
            break
    print(f"observer: samples={state['samples']} cycles={cycles} missed_measurements={state['missed']}", flush=True)
    sys.exit(0)


if __name__ == "__main__":
    main()
