#!/usr/bin/env python3
"""Writes freeway_many.toml (64 platoons of 8 followers, the fleet) and freeway_many.rou.xml
(the vTypes, the route and the background traffic). Deterministic: rerun after editing the numbers."""

from pathlib import Path

HERE = Path(__file__).resolve().parent
PLATOONS = 64
PLATOON_LANES = (2, 3)
PITCH_M = 140.0          # front-to-front distance between consecutive platoons on a lane
FIRST_OFFSET_M = 20.0    # position_offset_m of the rearmost platoon on each lane
BACKGROUND_EVERY_M = 50.0
BACKGROUND_TO_M = 5000.0


def fleet() -> str:
    out = [
        "# 64 platoons of 8 followers (512 controlled vehicles) on the two platoon lanes of a 6 km",
        "# freeway, among background traffic on the other two. Written by build_fleet.py.",
        'name = "freeway_many"',
        'description = "64 copies of Section 5\'s eps = 0.1 platoon, each with its own seed '
        '(vehicle parameters), on lanes 2 and 3 of a 6 km freeway, 140 m apart; Krauss background '
        'traffic on lanes 0 and 1."',
        'scenario = "platoon.toml"',
    ]
    per_lane = PLATOONS // len(PLATOON_LANES)
    for p in range(PLATOONS):
        lane = PLATOON_LANES[p % len(PLATOON_LANES)]
        slot = per_lane - 1 - p // len(PLATOON_LANES)   # p00 and p01 lead their lanes
        offset = FIRST_OFFSET_M + slot * PITCH_M
        out += [
            "",
            "[[platoons]]",
            f'name = "p{p:02d}"',
            f"run = {{ seed = {1000 + p} }}",
            f"sumo = {{ lane = {lane}, position_offset_m = {offset:.1f} }}",
        ]
    return "\n".join(out) + "\n"


def routes() -> str:
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<!-- Written by build_fleet.py. platoon_car: the platoon vehicles, inserted from Rust "
        "(vClass custom1: only the platoon lanes 2 and 3 allow it; otherwise as in paper_straight). "
        "car: background traffic, SUMO's Krauss with lane changes, on lanes 0 and 1 only. -->",
        '<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
        'xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">',
        '    <vType id="platoon_car" vClass="custom1" length="4.0" minGap="0.0" maxSpeed="50.0"'
        ' accel="10.0" decel="100.0" emergencyDecel="100.0" apparentDecel="100.0" sigma="0.0"'
        ' tau="0.001" speedFactor="1.0" speedDev="0.0" collisionMinGapFactor="0.0"'
        ' carFollowModel="Krauss" color="0,0.6,1"/>',
        '    <vType id="car" vClass="passenger" length="4.5" minGap="2.5" maxSpeed="36.0"'
        ' accel="2.6" decel="4.5" sigma="0.5" speedFactor="1.0" speedDev="0.1" color="0.7,0.7,0.7"/>',
        '    <route id="freeway" edges="e0"/>',
    ]
    k = 0
    pos = BACKGROUND_EVERY_M
    while pos <= BACKGROUND_TO_M:
        for lane in (0, 1):
            out.append(f'    <vehicle id="bg{k:03d}" type="car" route="freeway" depart="0.00" '
                       f'departLane="{lane}" departPos="{pos + 25.0 * lane:.1f}" departSpeed="25.00"/>')
            k += 1
        pos += BACKGROUND_EVERY_M
    out.append('    <flow id="bgflow" type="car" route="freeway" begin="0" end="3600" '
               'vehsPerHour="2400" departLane="best" departSpeed="max"/>')
    out.append("</routes>")
    return "\n".join(out) + "\n"


(HERE / "freeway_many.toml").write_text(fleet())
(HERE / "freeway_many.rou.xml").write_text(routes())
