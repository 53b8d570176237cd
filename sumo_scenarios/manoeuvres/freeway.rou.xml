<?xml version="1.0" encoding="UTF-8"?>
<!--
  The manoeuvre freeway. The platoon (vType platoon_car, as in ../comparison) is inserted from Rust
  on route "freeway" (lane 1). Background traffic: passenger cars (SUMO's Krauss, sigma 0.5) on
  lane 0, through, entering at the on-ramp and leaving at the off-ramp; SUMO's default seed makes
  it the same every run. vType "cutter": the car a cut-in manoeuvre puts beside the platoon; it
  drives by Krauss with no cooperation (the manoeuvre turns its lane-change safety off),
  accepts a short gap (tau 0.5 s, minGap 1 m) and brakes at most 4 m/s^2 to open it.
-->
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <vType id="platoon_car" vClass="custom1" length="4.0" minGap="0.0" maxSpeed="50.0"
           accel="10.0" decel="100.0" emergencyDecel="100.0" apparentDecel="100.0"
           sigma="0.0" tau="0.001" speedFactor="1.0" speedDev="0.0" collisionMinGapFactor="0.0"
           carFollowModel="Krauss" color="0,0.6,1"/>
    <vType id="car" vClass="passenger" length="4.5" minGap="2.5" maxSpeed="33.0" accel="2.6"
           decel="4.5" sigma="0.5" speedFactor="1.0" speedDev="0.1" color="0.7,0.7,0.7"/>
    <vType id="cutter" vClass="custom2" length="4.5" minGap="1.0" maxSpeed="33.0" accel="2.6"
           decel="3.0" emergencyDecel="4.0" tau="0.5" sigma="0.0" speedFactor="1.0" speedDev="0.0"
           collisionMinGapFactor="0.0" color="1,0.3,0.1"/>
    <route id="freeway" edges="e0 e1 e2"/>
    <route id="through" edges="e0 e1 e2"/>
    <route id="exit" edges="e0 e1 off"/>
    <route id="enter" edges="on e1 e2"/>
    <flow id="bg_through" type="car" route="through" begin="0" end="120" vehsPerHour="900"
          departLane="0" departSpeed="max" departPos="base"/>
    <flow id="bg_exit" type="car" route="exit" begin="0" end="120" vehsPerHour="300"
          departLane="0" departSpeed="max" departPos="base"/>
    <flow id="bg_enter" type="car" route="enter" begin="0" end="120" vehsPerHour="400"
          departLane="0" departSpeed="max" departPos="base"/>
</routes>
