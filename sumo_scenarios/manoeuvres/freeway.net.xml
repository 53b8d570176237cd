<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-22T02:04:26.718794+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="freeway.nod.xml"/>
        <edge-files value="freeway.edg.xml"/>
    </input>

    <output>
        <output-file value="freeway.net.xml"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,-60.00,3000.00,0.00" origBoundary="0.00,-60.00,3000.00,0.00" projParameter="!"/>

    <edge id=":n1_0" function="internal">
        <lane id=":n1_0_0" index="0" allow="passenger" speed="29.16" length="24.33" shape="548.39,-11.95 552.49,-10.92 557.65,-9.61 564.15,-8.48 572.32,-8.00"/>
    </edge>
    <edge id=":n1_1" function="internal">
        <lane id=":n1_1_0" index="0" allow="passenger custom1" speed="33.33" length="24.32" shape="548.00,-8.00 572.32,-8.00"/>
        <lane id=":n1_1_1" index="1" allow="custom1 custom2" speed="33.33" length="24.32" shape="548.00,-4.80 572.32,-4.80"/>
        <lane id=":n1_1_2" index="2" allow="custom1 custom2" speed="33.33" length="24.32" shape="548.00,-1.60 572.32,-1.60"/>
    </edge>
    <edge id=":n2_0" function="internal">
        <lane id=":n2_0_0" index="0" allow="passenger custom1" speed="29.16" length="24.33" shape="1427.68,-8.00 1435.85,-8.48 1442.35,-9.61 1447.51,-10.92 1451.61,-11.95"/>
    </edge>
    <edge id=":n2_1" function="internal">
        <lane id=":n2_1_0" index="0" allow="passenger custom1" speed="33.33" length="24.32" shape="1427.68,-8.00 1452.00,-8.00"/>
        <lane id=":n2_1_1" index="1" allow="custom1 custom2" speed="33.33" length="24.32" shape="1427.68,-4.80 1452.00,-4.80"/>
        <lane id=":n2_1_2" index="2" allow="custom1 custom2" speed="33.33" length="24.32" shape="1427.68,-1.60 1452.00,-1.60"/>
    </edge>

    <edge id="e0" from="n0" to="n1" priority="2">
        <lane id="e0_0" index="0" allow="passenger custom1" speed="33.33" length="548.00" shape="0.00,-8.00 548.00,-8.00"/>
        <lane id="e0_1" index="1" allow="custom1 custom2" speed="33.33" length="548.00" shape="0.00,-4.80 548.00,-4.80"/>
        <lane id="e0_2" index="2" allow="custom1 custom2" speed="33.33" length="548.00" shape="0.00,-1.60 548.00,-1.60"/>
    </edge>
    <edge id="e1" from="n1" to="n2" priority="2">
        <lane id="e1_0" index="0" allow="passenger custom1" speed="33.33" length="855.37" shape="572.32,-8.00 1427.68,-8.00"/>
        <lane id="e1_1" index="1" allow="custom1 custom2" speed="33.33" length="855.37" shape="572.32,-4.80 1427.68,-4.80"/>
        <lane id="e1_2" index="2" allow="custom1 custom2" speed="33.33" length="855.37" shape="572.32,-1.60 1427.68,-1.60"/>
    </edge>
    <edge id="e2" from="n2" to="n3" priority="2">
        <lane id="e2_0" index="0" allow="passenger custom1" speed="33.33" length="1548.00" shape="1452.00,-8.00 3000.00,-8.00"/>
        <lane id="e2_1" index="1" allow="custom1 custom2" speed="33.33" length="1548.00" shape="1452.00,-4.80 3000.00,-4.80"/>
        <lane id="e2_2" index="2" allow="custom1 custom2" speed="33.33" length="1548.00" shape="1452.00,-1.60 3000.00,-1.60"/>
    </edge>
    <edge id="off" from="n2" to="ramp_out" priority="1">
        <lane id="off_0" index="0" allow="passenger custom1" speed="25.00" length="252.99" shape="1451.61,-11.95 1699.69,-61.57"/>
    </edge>
    <edge id="on" from="ramp_in" to="n1" priority="1">
        <lane id="on_0" index="0" allow="passenger" speed="25.00" length="252.99" shape="300.31,-61.57 548.39,-11.95"/>
    </edge>

    <junction id="n0" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-9.60"/>
    <junction id="n1" type="priority" x="600.00" y="0.00" incLanes="on_0 e0_0 e0_1 e0_2" intLanes=":n1_0_0 :n1_1_0 :n1_1_1 :n1_1_2" shape="572.32,0.00 572.32,-9.60 567.23,-9.73 563.48,-10.10 560.42,-10.68 557.38,-11.46 553.70,-12.42 548.71,-13.52 548.08,-10.38 548.00,-9.60 548.00,0.00">
        <request index="0" response="1110" foes="1110" cont="0"/>
        <request index="1" response="0000" foes="0001" cont="0"/>
        <request index="2" response="0000" foes="0000" cont="0"/>
        <request index="3" response="0000" foes="0000" cont="0"/>
    </junction>
    <junction id="n2" type="priority" x="1400.00" y="0.00" incLanes="e1_0 e1_1 e1_2" intLanes=":n2_0_0 :n2_1_0 :n2_1_1 :n2_1_2" shape="1452.00,0.00 1452.00,-9.60 1451.92,-10.38 1451.29,-13.52 1446.30,-12.42 1442.62,-11.46 1439.58,-10.68 1436.52,-10.10 1432.77,-9.73 1427.68,-9.60 1427.68,0.00">
        <request index="0" response="0000" foes="0000" cont="0"/>
        <request index="1" response="0000" foes="0000" cont="0"/>
        <request index="2" response="0000" foes="0000" cont="0"/>
        <request index="3" response="0000" foes="0000" cont="0"/>
    </junction>
    <junction id="n3" type="dead_end" x="3000.00" y="0.00" incLanes="e2_0 e2_1 e2_2" intLanes="" shape="3000.00,-9.60 3000.00,0.00"/>
    <junction id="ramp_in" type="dead_end" x="300.00" y="-60.00" incLanes="" intLanes="" shape="300.00,-60.00 300.63,-63.14"/>
    <junction id="ramp_out" type="dead_end" x="1700.00" y="-60.00" incLanes="off_0" intLanes="" shape="1699.37,-63.14 1700.00,-60.00"/>

    <connection from="e0" to="e1" fromLane="0" toLane="0" via=":n1_1_0" dir="s" state="M"/>
    <connection from="e0" to="e1" fromLane="1" toLane="1" via=":n1_1_1" dir="s" state="M"/>
    <connection from="e0" to="e1" fromLane="2" toLane="2" via=":n1_1_2" dir="s" state="M"/>
    <connection from="e1" to="off" fromLane="0" toLane="0" via=":n2_0_0" dir="R" state="M"/>
    <connection from="e1" to="e2" fromLane="0" toLane="0" via=":n2_1_0" dir="s" state="M"/>
    <connection from="e1" to="e2" fromLane="1" toLane="1" via=":n2_1_1" dir="s" state="M"/>
    <connection from="e1" to="e2" fromLane="2" toLane="2" via=":n2_1_2" dir="s" state="M"/>
    <connection from="on" to="e1" fromLane="0" toLane="0" via=":n1_0_0" dir="s" state="m"/>

    <connection from=":n1_0" to="e1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":n1_1" to="e1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":n1_1" to="e1" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":n1_1" to="e1" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from=":n2_0" to="off" fromLane="0" toLane="0" dir="R" state="M"/>
    <connection from=":n2_1" to="e2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":n2_1" to="e2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":n2_1" to="e2" fromLane="2" toLane="2" dir="s" state="M"/>

</net>
