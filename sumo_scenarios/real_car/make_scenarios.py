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
actuator = { max_traction_n = 6000.0, max_braking_n = 12000.0, input_delay_s = @DELAY_S@ }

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

# The 50 ms car with its sensors at their real rates and latencies, and an on-board estimator.
# In variants/, beside the shipped scenarios, until their envelopes and reference traces are
# recorded. The sensors' noise stays noise.toml's; only the rates and latencies are new.
RATED_SENSORS = """# noise.toml's noise at the sensors' real rates; each reading is held until the next sample
# and arrives one cycle after it was taken.
[sensors.gap]                # long-range radar, range accuracy +/-0.2 m; cycle time ~72 ms
noise_std_m = 0.1            # (Continental ARS 408-21 datasheet), the object list one cycle late
sample_period_s = 0.072
delay_s = 0.072
[sensors.preceding_speed]    # the same radar: speed accuracy +/-2 km/h, same cycle
noise_std_mps = 0.28
sample_period_s = 0.072
delay_s = 0.072
[sensors.speed]              # wheel-speed odometry: ABS/ESC wheel speeds on CAN at 100 Hz
noise_std_mps = 0.05
quantum_mps = 0.01
sample_period_s = 0.01
delay_s = 0.01
[sensors.accel]              # MEMS accelerometer, 5 mg offset after calibration; the ESC's
noise_std_mps2 = 0.026       # inertial sensor cluster on CAN at 100 Hz
bias_mps2 = 0.05
sample_period_s = 0.01
delay_s = 0.01
"""
ESTIMATORS = {
    # A Kalman filter per follower (docs: Realism, The on-board estimator): the predecessor's
    # jerk bound ISO 15622's 2.5 m/s^3, the own car's the [vehicles.disturbance] bound.
    "estimator": '[estimator]\nkind = "kalman"\n',
    # The baseline: each channel through a 0.1 s first-order low-pass.
    "low_pass": '[estimator]\nkind = "low_pass"\ntime_constant_s = 0.1\n',
}
SENSORS = TEMPLATE[TEMPLATE.index("# realism/noise.toml's sensors"):TEMPLATE.index("[radio]")]
(HERE / "variants").mkdir(exist_ok=True)
for name, table in ESTIMATORS.items():
    text = TEMPLATE.replace("@TUNED@", TUNED).replace(SENSORS, RATED_SENSORS + "\n" + table + "\n")
    text = text.replace("@MS@ms", f"050ms_{name}", 1).replace("@MS@", "050").replace("@DELAY_S@", "0.05")
    text = text.replace('config = "../comparison/', 'config = "../../comparison/')
    text = text.replace("realistic sensor noise,", "realistic sensor noise at real rates, an on-board estimator,", 1)
    (HERE / "variants" / f"{name}_050ms.toml").write_text(text)
    print(f"wrote variants/{name}_050ms.toml")

# The 50 ms car with a disturbance it can meet: road grades of +/-4 % and winds of +/-10 m/s
# ([vehicles.road_load]) in place of Section 5's box (up to 16 kN on these cars, more than they
# brake), each law told its own car's limits. In variants/ until the shipped files move to it
# (their envelopes and reference traces then need recording again).
SECTION_5 = TEMPLATE[TEMPLATE.index("[vehicles.disturbance]"):TEMPLATE.index("[leader]")]
ROAD_LOAD = """[vehicles.disturbance]       # none of Section 5's: up to 16 kN on these cars, more than they brake
decay_amplitude_mps3 = [0.0, 0.0]
decay_rate_per_s = [0.0, 0.0]
sine_amplitude_mps3 = [0.0, 0.0]
sine_freq_rad_per_s = [0.0, 0.0]

[vehicles.road_load]         # a disturbance a car meets, drawn per follower and seed
grade_percent = [-4.0, 4.0]  # motorway design grades: 3-6 % (AASHTO 2018), 4-6 % (RAA 2008)
head_wind_mps = [-10.0, 10.0]  # up to Beaufort 5, head or tail

"""


def road_load(text):
    """`text` with the road load in place of Section 5's box and each car's own limits."""
    text = text.replace(SECTION_5, ROAD_LOAD)
    text = text.replace("max_traction_n = 6000.0", "max_traction_accel_mps2 = 4.0")
    text = text.replace("max_braking_n = 12000.0", "max_braking_accel_mps2 = 8.0")
    text = text.replace('config = "../comparison/', 'config = "../../comparison/')
    return text.replace("realistic sensor noise,", "road grade and wind, each car's own limits, realistic sensor noise,", 1)


text = road_load(TEMPLATE.replace("@TUNED@", TUNED))
text = text.replace("@MS@ms", "050ms_road_load", 1).replace("@MS@", "050").replace("@DELAY_S@", "0.05")
(HERE / "variants" / "road_load_050ms.toml").write_text(text)
print("wrote variants/road_load_050ms.toml")
text = road_load(mc).replace("050ms_monte_carlo", "050ms_monte_carlo_road_load", 1)
(HERE / "variants" / "road_load_monte_carlo_050ms.toml").write_text(text)
print("wrote variants/road_load_monte_carlo_050ms.toml")
