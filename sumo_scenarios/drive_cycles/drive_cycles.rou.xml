<?xml version="1.0" encoding="UTF-8"?>
<!--
  Drive-cycle scenarios (an 18 km straight road). The platoon (leader + followers) is inserted from Rust through
  platoon_bridge.Bridge.add_platoon on route "platoon_route"; no vehicles and no background traffic here.

  vType "platoon_car" (numbers measured in python_bridge/FINDINGS.md):
    collisionMinGapFactor=0 -> SUMO reports a collision exactly when the bumper-to-bumper gap is < 0
                               (SUMO's default factor 1 reports one as soon as gap < minGap).
    minGap=0                -> getLeader's distance is the bumper gap itself (the bridge adds minGap
                               anyway), and insertion does not need an extra minGap of free space.
    tau=0.001, decel=100    -> SUMO's Krauss insertion check (safe speed) accepts tight starts: at
                               equal speeds of 10 m/s a gap of 0.1 m, and 1 m gap with 13 behind 10 m/s.
                               With tau=1, decel=20 a follower 4 m behind a 10 m/s car is refused.
    accel 10, emergencyDecel 100, maxSpeed 50: irrelevant with speedMode 32 (no accel/decel limits);
                               only maxSpeed caps the speeds we impose.
-->
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <vType id="platoon_car" vClass="passenger" length="4.0" minGap="0.0" maxSpeed="50.0"
           accel="10.0" decel="100.0" emergencyDecel="100.0" apparentDecel="100.0"
           sigma="0.0" tau="0.001" speedFactor="1.0" speedDev="0.0" collisionMinGapFactor="0.0"
           carFollowModel="Krauss" color="0,0.6,1"/>
    <route id="platoon_route" edges="e0"/>
</routes>
