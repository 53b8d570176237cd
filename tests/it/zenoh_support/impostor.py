#!/usr/bin/env python3
"""An impostor for tests/wall_time/zenoh_hostile.rs: logs in with the run's *controller* login, read from the
credential file as any process of the user can, and answers follower 3's measurements with 3000 N,
racing the real controller. It puts each forged command on every key it could try: the command
key with a made-up secret attached and with none, and the observers' copy; it also subscribes to
follower 3's command key to learn the real secret. With --claim-at-step K it also claims follower 3 then, under the fingerprint of
the real claim. Prints "impostor: zid=<zid>" once subscribed, and at exit (when the bridge's token
goes or the run status is final) "impostor: answered=N heard_commands=M".

With --forge-v2v-of J it forges vehicle J's V2V broadcast instead, in the way most favourable to
it: on each real broadcast of step k it heard, at once a forged one of step k (arriving after the
real one, it would overwrite it) and one of step k + 1 (arriving first), with a 5 m/s^2 harder
braking, 2 m/s slower, and a made-up signature; and before step 0 one of step 0. It prints
"impostor: forged_v2v=N" at exit.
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
    p.add_argument("--claim-at-step", type=int, default=-1)
    p.add_argument("--timeout-s", type=float, default=120.0)
    p.add_argument("--forge-v2v-of", type=int, default=-1)
    a = p.parse_args()
    with open(a.credentials, encoding="utf-8") as f:
        login = json.load(f)["controller"]
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", json.dumps([a.connect]))
    conf.insert_json5("transport/auth/usrpwd/user", json.dumps(login["user"]))
    conf.insert_json5("transport/auth/usrpwd/password", json.dumps(login["password"]))
    session = zenoh.open(conf)
    prefix = f"platoon/{a.platoon}"
    zid = str(session.info.zid())
    made_up = os.urandom(16).hex()
    state = {"answered": 0, "heard": 0, "claim": None, "forged_v2v": 0}
    lock = threading.Lock()
    bridge_gone = threading.Event()

    def claim() -> None:
        real = [str(r.ok.key_expr) for r in session.liveliness().get(f"{prefix}/3/controller/**") if r.ok]
        fingerprint = real[0].split("/")[4]
        key = f"{prefix}/3/controller/{fingerprint}/{zid}/{made_up}/{os.urandom(32).hex()}"
        state["claim"] = session.liveliness().declare_token(key)

    def on_measurement(sample: zenoh.Sample) -> None:
        m = json.loads(sample.payload.to_bytes())
        forged = json.dumps({"seq": m["seq"], "force_n": 3000.0, "desired_accel_mps2": 0.0,
                             "spacing_error_m": 0.0, "unmodelled_estimate_mps3": None,
                             "triggered": False, "status": "ok"})
        session.put(f"{prefix}/@lockstep/3/command", forged, attachment=made_up)
        for key in (f"{prefix}/@lockstep/3/command", f"{prefix}/3/command"):
            session.put(key, forged)
        with lock:
            state["answered"] += 1
        if m["seq"] == a.claim_at_step:
            threading.Thread(target=claim).start()

    def on_command(sample: zenoh.Sample) -> None:
        if sample.attachment is None or sample.attachment.to_bytes() == made_up.encode():
            return  # its own forgeries, delivered within this session
        with lock:
            state["heard"] += 1

    def on_bridge(sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.DELETE:
            bridge_gone.set()

    def on_status(sample: zenoh.Sample) -> None:
        if json.loads(sample.payload.to_bytes()).get("state") in ("finished", "failed", "refused"):
            bridge_gone.set()

    v2v_key = f"{prefix}/@lockstep/{a.forge_v2v_of}/v2v"
    # Its own key: ed25519's signature size, random bytes.
    signature = os.urandom(64)

    def forge(real: dict, seq: int) -> None:
        fake = dict(real, seq=seq, speed_mps=real["speed_mps"] - 2.0,
                    accel_mps2=real["accel_mps2"] - 5.0,
                    desired_accel_mps2=real["desired_accel_mps2"] - 5.0)
        session.put(v2v_key, json.dumps(fake), attachment=signature)
        with lock:
            state["forged_v2v"] += 1

    def on_v2v(sample: zenoh.Sample) -> None:
        if sample.attachment is not None and sample.attachment.to_bytes() == signature:
            return  # its own forgeries, delivered within this session
        real = json.loads(sample.payload.to_bytes())
        forge(real, real["seq"])
        forge(real, real["seq"] + 1)

    if a.forge_v2v_of >= 0:
        print(f"impostor: zid={zid}", flush=True)
        sub = session.declare_subscriber(v2v_key, on_v2v)
        first = {"vehicle": a.forge_v2v_of, "seq": 0, "speed_mps": 10.0, "accel_mps2": 0.0,
                 "desired_accel_mps2": 0.0}
        forge(first, 0)
        status = session.declare_subscriber(f"{prefix}/status", on_status)
        bridge = session.liveliness().declare_subscriber(f"{prefix}/bridge", on_bridge)
        bridge_gone.wait(a.timeout_s)
        with lock:
            print(f"impostor: forged_v2v={state['forged_v2v']}", flush=True)
        for x in (sub, status, bridge):
            x.undeclare()
        session.close()
        sys.exit(0)

    subs = [
        session.declare_subscriber(f"{prefix}/@lockstep/3/measurement", on_measurement),
        session.declare_subscriber(f"{prefix}/@lockstep/3/command", on_command),
        session.liveliness().declare_subscriber(f"{prefix}/bridge", on_bridge),
        session.declare_subscriber(f"{prefix}/status", on_status),
    ]
    print(f"impostor: zid={zid}", flush=True)
    bridge_gone.wait(a.timeout_s)
    with lock:
        print(f"impostor: answered={state['answered']} heard_commands={state['heard']}", flush=True)
    for s in subs:
        s.undeclare()
    session.close()
    sys.exit(0)


if __name__ == "__main__":
    main()
