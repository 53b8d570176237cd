#!/usr/bin/env python3
"""Writes the real-car scenarios, one per input delay: python3 make_scenarios.py (stdlib only).

The paper's manoeuvre and Table-1 states (sumo_scenarios/paper_straight/eps_0_1.toml) on a real
car: 4 m/s^2 traction, 8 m/s^2 braking, tyre friction 0.9 ([actuator]), the sensor noise of
sumo_scenarios/realism/noise.toml, road grades of +/-4 % and winds of +/-10 m/s ([vehicles.road_load]) in place
of Section 5's disturbance, each law told its own car's limits, and an input delay of 0, 20, 50, 100 or 200 ms.
"""
from pathlib import Path

DELAYS_MS = [0, 20, 50, 100, 200]
HERE = Path(__file__).resolve().parent
TEMPLATE = (HERE / "template.toml.in").read_text()
# The gains `platoon design --tune delay_050ms.toml --corner-disturbance drawn` found (README),
# told each file's delay. Not at 200 ms: there they collide and a follower then drives
# backwards, which SUMO cannot represent (README: On a real car).
TUNED = """[comparison.laws.et_eso_dsc_tuned]   # `platoon design --tune delay_050ms.toml --corner-disturbance drawn` (README), told this file's delay
kind = "et_eso_dsc"
k1 = 0.760
k2 = 2.07
k3 = 454.0
kappa1 = 0.0421
kappa2 = 0.0215
l = 1079.0
b_hat = 0.003
h1 = 2.0
h2 = 8.0
trigger_threshold_n = 50.0
discretisation = "zero_order_hold"
actuator = { max_traction_accel_mps2 = 4.0, max_braking_accel_mps2 = 8.0, input_delay_s = @DELAY_S@ }

"""
TUNED_UP_TO_MS = 100

for ms in DELAYS_MS:
    tuned = TUNED if ms <= TUNED_UP_TO_MS else ""
    text = TEMPLATE.replace("@TUNED@", tuned)
    text = text.replace("@MS@", f"{ms:03d}").replace("@DELAY_S@", repr(ms / 1000))
    (HERE / f"delay_{ms:03d}ms.toml").write_text(text)
    print(f"wrote delay_{ms:03d}ms.toml")

# The Monte Carlo study at 50 ms: from equilibrium with random initial errors up to Table 1's,
# vehicle parameters drawn per seed, [controller] only.
PLATOON = TEMPLATE[TEMPLATE.index("initial_position_m"):TEMPLATE.index("[vehicles]")]
EQUILIBRIUM = """initial_position_m = [80.0, 72.0, 64.0, 56.0, 48.0, 40.0, 32.0, 24.0, 16.0]
initial_speed_mps = [10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0]
initial_accel_mps2 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

[platoon.random_initial]     # Table 1's largest |e_i(0)|, |v_i(0) - v_0| and |a_i(0)|
max_spacing_error_m = 1.5
max_speed_error_mps = 3.5
max_accel_mps2 = 2.0

"""
mc = TEMPLATE.replace("@TUNED@", "").replace(PLATOON, EQUILIBRIUM)
mc = mc[:mc.index("[comparison.laws.")] + mc[mc.index("[objectives]"):]
mc = mc.replace("@MS@ms", "@MS@ms_monte_carlo", 1).replace("@MS@", "050").replace("@DELAY_S@", "0.05")
mc = mc.replace("# The paper's manoeuvre and Table-1 states", "# Monte Carlo over 1000 seeds: the paper's manoeuvre, random initial errors up to Table 1's")
mc += """
[sweep]                      # platoon sweep's default grid
seeds = "1..1000"
"""
(HERE / "monte_carlo_050ms.toml").write_text(mc)
print("wrote monte_carlo_050ms.toml")
