<?xml version="1.0" encoding="UTF-8"?>
<!-- A 6 km, 4-lane freeway "e0". Lanes 0 and 1 carry the background traffic (passenger cars);
     lanes 2 and 3 are platoon lanes, open only to vClass custom1 (the platoon vType). -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="e0" from="n0" to="n1" numLanes="4" speed="33.33" priority="1">
        <lane index="0" allow="passenger"/>
        <lane index="1" allow="passenger"/>
        <lane index="2" allow="custom1" speed="50.0"/>
        <lane index="3" allow="custom1" speed="50.0"/>
    </edge>
</edges>
