<?xml version="1.0" encoding="UTF-8"?>
<!-- Lane 0 carries the background traffic (passenger cars, which may not leave it) and the
     ramps' traffic; lanes 1 and 2 belong to the platoon (custom1) and to the cars that cut in
     (custom2). A platoon vehicle that leaves changes to lane 0 and may take the off-ramp. -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="e0" from="n0" to="n1" numLanes="3" speed="33.33" priority="2">
        <lane index="0" allow="passenger custom1"/>
        <lane index="1" allow="custom1 custom2"/>
        <lane index="2" allow="custom1 custom2"/>
    </edge>
    <edge id="e1" from="n1" to="n2" numLanes="3" speed="33.33" priority="2">
        <lane index="0" allow="passenger custom1"/>
        <lane index="1" allow="custom1 custom2"/>
        <lane index="2" allow="custom1 custom2"/>
    </edge>
    <edge id="e2" from="n2" to="n3" numLanes="3" speed="33.33" priority="2">
        <lane index="0" allow="passenger custom1"/>
        <lane index="1" allow="custom1 custom2"/>
        <lane index="2" allow="custom1 custom2"/>
    </edge>
    <edge id="on" from="ramp_in" to="n1" numLanes="1" speed="25.0" priority="1" allow="passenger"/>
    <edge id="off" from="n2" to="ramp_out" numLanes="1" speed="25.0" priority="1" allow="passenger custom1"/>
</edges>
