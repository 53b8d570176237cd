<?xml version="1.0" encoding="UTF-8"?>
<!--
  City scenario. Leader "leader" (vType leader_car) is a real SUMO vehicle driven by Krauss on
  "platoon_route"; the followers are inserted from Rust with Bridge.add_platoon behind it on e0
  (e0 is 400 m long; the leader departs at 100 m, so 8 followers 8 m apart fit at 92 .. 36 m).
  Rust registers the leader with Bridge.add_sumo_leader("leader"); it departs in the first step.

  platoon_car: see sumo_scenarios/paper_straight/paper_straight.rou.xml (same definition):
    collisionMinGapFactor=0 and minGap=0 -> "collision" means bumper gap < 0 (SUMO tolerance 1 mm);
    tau=0.001/decel=100 let SUMO's insertion check accept tight starts.
  leader_car: plain Krauss, sigma=0 and speedDev=0 so the leader's trajectory is deterministic
    (10 m/s at 100 m, accelerates at 2.6 m/s^2 to min(maxSpeed 14, lane limit 13.89) = 13.89 m/s;
    the route e0 e1 e2 e3 e4 is about 2115 m, so about 150 s).
  bg_car: background traffic (default Krauss, sigma 0.5, SUMO's fixed default seed -> reproducible).
    Deterministic flows (period, no probability):
      ns_flow / sn_flow: cross the platoon road at the priority junction J2 (they yield to it);
      opp_flow: opposite direction -e4 -e3 -e2, then right turn at J2 into n_out.
    None of them uses a platoon lane (e0_0 .. e4_0).
-->
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <vType id="platoon_car" vClass="passenger" length="4.0" minGap="0.0" maxSpeed="50.0"
           accel="10.0" decel="100.0" emergencyDecel="100.0" apparentDecel="100.0"
           sigma="0.0" tau="0.001" speedFactor="1.0" speedDev="0.0" collisionMinGapFactor="0.0"
           carFollowModel="Krauss" color="0,0.6,1"/>
    <vType id="leader_car" vClass="passenger" length="4.0" minGap="2.5" maxSpeed="14.0"
           accel="2.6" decel="4.5" sigma="0.0" tau="1.0" speedFactor="1.0" speedDev="0.0"
           collisionMinGapFactor="0.0" carFollowModel="Krauss" color="1,0,0"/>
    <vType id="bg_car" vClass="passenger" length="4.5" minGap="2.5" maxSpeed="13.89"
           accel="2.6" decel="4.5" sigma="0.5" tau="1.0" speedDev="0.1"
           collisionMinGapFactor="0.0" carFollowModel="Krauss" color="0.7,0.7,0.7"/>

    <route id="platoon_route" edges="e0 e1 e2 e3 e4"/>
    <route id="ns_route" edges="n_in s_out"/>
    <route id="sn_route" edges="s_in n_out"/>
    <route id="opp_route" edges="-e4 -e3 -e2 n_out"/>

    <vehicle id="leader" type="leader_car" route="platoon_route" depart="0.00" departPos="100"
             departSpeed="10" departLane="0"/>
    <flow id="ns_flow" type="bg_car" route="ns_route" begin="0" end="3600" period="9"
          departLane="0" departSpeed="max"/>
    <flow id="opp_flow" type="bg_car" route="opp_route" begin="1" end="3600" period="7"
          departLane="0" departSpeed="max"/>
    <flow id="sn_flow" type="bg_car" route="sn_route" begin="2" end="3600" period="11"
          departLane="0" departSpeed="max"/>
</routes>
