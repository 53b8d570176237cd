<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cross-check against SUMO's CC model (the paper's straight road). The platoon (leader + followers) is inserted from Rust through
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
    <!-- Followers whose law is sumo_cc: SUMO's own CC car-following model (Plexe's controllers)
         drives them. accel/decel 100 keep the engine limits inactive, as for platoon_car; ccAccel and
         ccDecel bound only the CC model's cruise controller, whose speed (ccds) the bridge sets far
         above the platoon's; lambda must equal the scenario's ACC lambda_per_s (SUMO has no
         per-vehicle key for it); the engine lag tau is set per vehicle from the scenario. -->
    <vType id="cc_car" vClass="passenger" length="4.0" minGap="0.0" maxSpeed="50.0"
           accel="100.0" decel="100.0" emergencyDecel="100.0" apparentDecel="100.0"
           sigma="0.0" tau="0.001" speedFactor="1.0" speedDev="0.0" collisionMinGapFactor="0.0"
           carFollowModel="CC" lanesCount="1" tauEngine="0.5" ccAccel="100.0" ccDecel="100.0"
           kp="1.0" lambda="0.1" constSpacing="4.0" c1="0.5" xi="1.0" omegaN="0.2"
           ploegH="0.5" ploegKp="0.2" ploegKd="0.7" color="1,0,0"/>
    <route id="platoon_route" edges="e0"/>
</routes>
