#!/usr/bin/env python3
"""Writes the real-car scenarios, one per input delay: python3 make_scenarios.py (stdlib only).

The paper's manoeuvre and Table-1 states (sumo_scenarios/paper_straight/eps_0_1.toml) on a real
car: 4 m/s^2 traction, 8 m/s^2 braking, tyre friction 0.9 ([actuator]), the sensor noise of
sumo_scenarios/realism/noise.toml, and an input delay of 0, 20, 50, 100 or 200 ms.
"""
from pathlib import Path

DELAYS_MS = [0, 20, 50, 100, 200]
HERE = Path(__file__).resolve().parent
TEMPLATE = (HERE / "template.toml.in").read_text()

for ms in DELAYS_MS:
    text = TEMPLATE.replace("@MS@", f"{ms:03d}").replace("@DELAY_S@", repr(ms / 1000))
    (HERE / f"delay_{ms:03d}ms.toml").write_text(text)
    print(f"wrote delay_{ms:03d}ms.toml")
