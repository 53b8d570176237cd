<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-12T10:26:57.204448+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="city_network.nod.xml"/>
        <edge-files value="city_network.edg.xml"/>
    </input>

    <output>
        <output-file value="city_network.net.xml"/>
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

    <location netOffset="0.00,0.00" convBoundary="0.00,-100.00,1500.00,900.00" origBoundary="0.00,-100.00,1500.00,900.00" projParameter="!"/>

    <edge id=":J1_0" function="internal">
        <lane id=":J1_0_0" index="0" speed="13.89" length="0.10" shape="400.00,-1.60 400.10,-1.60"/>
    </edge>
    <edge id=":J2_0" function="internal">
        <lane id=":J2_0_0" index="0" speed="13.89" length="14.60" shape="798.40,207.20 798.40,192.60"/>
    </edge>
    <edge id=":J2_1" function="internal">
        <lane id=":J2_1_0" index="0" speed="8.00" length="14.19" shape="798.40,207.20 798.95,203.35 800.60,200.60 803.35,198.95 807.20,198.40"/>
    </edge>
    <edge id=":J2_2" function="internal">
        <lane id=":J2_2_0" index="0" speed="6.51" length="9.03" shape="807.20,201.60 804.75,201.95 803.00,203.00 801.95,204.75 801.60,207.20"/>
    </edge>
    <edge id=":J2_3" function="internal">
        <lane id=":J2_3_0" index="0" speed="8.04" length="4.28" shape="807.20,201.60 803.35,201.04 803.02,200.84"/>
    </edge>
    <edge id=":J2_9" function="internal">
        <lane id=":J2_9_0" index="0" speed="8.04" length="10.08" shape="803.02,200.84 800.60,199.35 798.95,196.54 798.40,192.60"/>
    </edge>
    <edge id=":J2_4" function="internal">
        <lane id=":J2_4_0" index="0" speed="6.56" length="9.20" shape="801.60,192.60 801.95,195.14 803.00,196.95 804.75,198.04 807.20,198.40"/>
    </edge>
    <edge id=":J2_5" function="internal">
        <lane id=":J2_5_0" index="0" speed="13.89" length="14.60" shape="801.60,192.60 801.60,207.20"/>
    </edge>
    <edge id=":J2_6" function="internal">
        <lane id=":J2_6_0" index="0" speed="6.38" length="9.04" shape="792.71,197.95 795.20,197.75 796.98,196.79 798.04,195.07 798.40,192.60"/>
    </edge>
    <edge id=":J2_7" function="internal">
        <lane id=":J2_7_0" index="0" speed="13.89" length="14.50" shape="792.71,197.95 807.20,198.40"/>
    </edge>
    <edge id=":J2_8" function="internal">
        <lane id=":J2_8_0" index="0" speed="8.25" length="10.70" shape="792.71,197.95 796.60,198.73 799.38,200.53 801.04,203.36 801.07,203.50"/>
    </edge>
    <edge id=":J2_10" function="internal">
        <lane id=":J2_10_0" index="0" speed="8.25" length="3.74" shape="801.07,203.50 801.60,207.20"/>
    </edge>
    <edge id=":J3_0" function="internal">
        <lane id=":J3_0_0" index="0" speed="13.89" length="0.16" shape="1200.05,201.60 1199.89,201.60"/>
    </edge>
    <edge id=":J3_1" function="internal">
        <lane id=":J3_1_0" index="0" speed="13.89" length="0.29" shape="1199.89,198.40 1200.17,198.41"/>
    </edge>
    <edge id=":J4_0" function="internal">
        <lane id=":J4_0_0" index="0" speed="13.89" length="0.16" shape="1498.40,500.11 1498.40,499.95"/>
    </edge>
    <edge id=":J4_1" function="internal">
        <lane id=":J4_1_0" index="0" speed="13.89" length="0.29" shape="1501.59,499.83 1501.60,500.11"/>
    </edge>

    <edge id="-e2" from="J3" to="J2" priority="3">
        <lane id="-e2_0" index="0" speed="13.89" length="392.69" shape="1199.89,201.60 807.20,201.60"/>
    </edge>
    <edge id="-e3" from="J4" to="J3" priority="3" shape="1500.00,500.00 1499.08,476.46 1496.31,453.07 1491.71,429.97 1485.32,407.29 1477.16,385.19 1467.30,363.80 1455.79,343.25 1442.71,323.66 1428.12,305.17 1412.13,287.87 1394.83,271.88 1376.34,257.29 1356.75,244.21 1336.20,232.70 1314.81,222.84 1292.71,214.68 1270.03,208.29 1246.93,203.69 1223.54,200.92 1200.00,200.00">
        <lane id="-e3_0" index="0" speed="13.89" length="468.51" shape="1498.40,499.95 1497.48,476.59 1494.73,453.32 1490.15,430.34 1483.80,407.78 1475.68,385.80 1465.87,364.53 1454.42,344.09 1441.41,324.60 1426.90,306.21 1411.00,289.00 1393.79,273.10 1375.40,258.59 1355.91,245.58 1335.47,234.13 1314.20,224.32 1292.22,216.20 1269.66,209.85 1246.68,205.27 1223.41,202.52 1200.05,201.60"/>
    </edge>
    <edge id="-e4" from="J5" to="J4" priority="3">
        <lane id="-e4_0" index="0" speed="13.89" length="399.89" shape="1498.40,900.00 1498.40,500.11"/>
    </edge>
    <edge id="e0" from="J0" to="J1" priority="3">
        <lane id="e0_0" index="0" speed="13.89" length="400.00" shape="0.00,-1.60 400.00,-1.60"/>
    </edge>
    <edge id="e1" from="J1" to="J2" priority="3" shape="400.00,0.00 420.00,1.23 440.00,4.89 460.00,10.90 480.00,19.10 500.00,29.29 520.00,41.22 540.00,54.60 560.00,69.10 580.00,84.36 600.00,100.00 620.00,115.64 640.00,130.90 660.00,145.40 680.00,158.78 700.00,170.71 720.00,180.90 740.00,189.10 760.00,195.11 780.00,198.77 800.00,200.00">
        <lane id="e1_0" index="0" speed="13.89" length="448.43" shape="400.10,-1.60 420.19,-0.36 440.38,3.33 460.53,9.39 480.67,17.64 500.77,27.89 520.86,39.87 540.91,53.29 560.95,67.82 580.98,83.09 600.99,98.74 620.98,114.37 640.95,129.62 660.91,144.09 680.86,157.43 700.77,169.31 720.67,179.44 740.53,187.59 760.38,193.55 780.19,197.18 792.71,197.95"/>
    </edge>
    <edge id="e2" from="J2" to="J3" priority="3">
        <lane id="e2_0" index="0" speed="13.89" length="392.69" shape="807.20,198.40 1199.89,198.40"/>
    </edge>
    <edge id="e3" from="J3" to="J4" priority="3" shape="1200.00,200.00 1223.54,200.92 1246.93,203.69 1270.03,208.29 1292.71,214.68 1314.81,222.84 1336.20,232.70 1356.75,244.21 1376.34,257.29 1394.83,271.88 1412.13,287.87 1428.12,305.17 1442.71,323.66 1455.79,343.25 1467.30,363.80 1477.16,385.19 1485.32,407.29 1491.71,429.97 1496.31,453.07 1499.08,476.46 1500.00,500.00">
        <lane id="e3_0" index="0" speed="13.89" length="473.28" shape="1200.17,198.41 1223.67,199.32 1247.18,202.11 1270.40,206.73 1293.20,213.16 1315.42,221.36 1336.93,231.27 1357.59,242.84 1377.28,255.99 1395.87,270.66 1413.26,286.74 1429.34,304.13 1444.01,322.72 1457.16,342.41 1468.73,363.07 1478.64,384.58 1486.84,406.80 1493.27,429.60 1497.89,452.82 1500.68,476.33 1501.59,499.83"/>
    </edge>
    <edge id="e4" from="J4" to="J5" priority="3">
        <lane id="e4_0" index="0" speed="13.89" length="399.89" shape="1501.60,500.11 1501.60,900.00"/>
    </edge>
    <edge id="n_in" from="N" to="J2" priority="1">
        <lane id="n_in_0" index="0" speed="13.89" length="292.80" shape="798.40,500.00 798.40,207.20"/>
    </edge>
    <edge id="n_out" from="J2" to="N" priority="1">
        <lane id="n_out_0" index="0" speed="13.89" length="292.80" shape="801.60,207.20 801.60,500.00"/>
    </edge>
    <edge id="s_in" from="S" to="J2" priority="1">
        <lane id="s_in_0" index="0" speed="13.89" length="292.60" shape="801.60,-100.00 801.60,192.60"/>
    </edge>
    <edge id="s_out" from="J2" to="S" priority="1">
        <lane id="s_out_0" index="0" speed="13.89" length="292.60" shape="798.40,192.60 798.40,-100.00"/>
    </edge>

    <junction id="J0" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-3.20"/>
    <junction id="J1" type="priority" x="400.00" y="0.00" incLanes="e0_0" intLanes=":J1_0_0" shape="400.00,0.00 400.20,-3.19 400.00,-3.20">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>
    <junction id="J2" type="priority" x="800.00" y="200.00" incLanes="n_in_0 -e2_0 s_in_0 e1_0" intLanes=":J2_0_0 :J2_1_0 :J2_2_0 :J2_9_0 :J2_4_0 :J2_5_0 :J2_6_0 :J2_7_0 :J2_10_0" shape="796.80,207.20 803.20,207.20 803.64,204.98 804.20,204.20 804.98,203.64 805.98,203.31 807.20,203.20 807.20,196.80 804.98,196.33 804.20,195.75 803.64,194.93 803.31,193.88 803.20,192.60 796.80,192.60 796.36,194.79 795.80,195.54 795.03,196.04 794.03,196.32 792.81,196.35 792.61,199.55 794.94,200.51 795.75,201.59 796.33,203.06 796.68,204.93">
        <request index="0" response="111001000" foes="111001000" cont="0"/>
        <request index="1" response="110111000" foes="110111000" cont="0"/>
        <request index="2" response="000000000" foes="100100000" cont="0"/>
        <request index="3" response="111000000" foes="111100011" cont="1"/>
        <request index="4" response="010000000" foes="010000010" cont="0"/>
        <request index="5" response="110001100" foes="110001110" cont="0"/>
        <request index="6" response="000000000" foes="000001001" cont="0"/>
        <request index="7" response="000000000" foes="000111011" cont="0"/>
        <request index="8" response="000000100" foes="000101111" cont="1"/>
    </junction>
    <junction id="J3" type="priority" x="1200.00" y="200.00" incLanes="-e3_0 e2_0" intLanes=":J3_0_0 :J3_1_0" shape="1199.99,203.20 1200.24,196.81 1199.89,196.80 1199.89,203.20">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="J4" type="priority" x="1500.00" y="500.00" incLanes="-e4_0 e3_0" intLanes=":J4_0_0 :J4_1_0" shape="1496.80,500.11 1503.20,500.11 1503.19,499.76 1496.80,500.01">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="J5" type="dead_end" x="1500.00" y="900.00" incLanes="e4_0" intLanes="" shape="1500.00,900.00 1503.20,900.00 1500.00,900.00"/>
    <junction id="N" type="dead_end" x="800.00" y="500.00" incLanes="n_out_0" intLanes="" shape="800.00,500.00 803.20,500.00 800.00,500.00"/>
    <junction id="S" type="dead_end" x="800.00" y="-100.00" incLanes="s_out_0" intLanes="" shape="800.00,-100.00 796.80,-100.00 800.00,-100.00"/>

    <junction id=":J2_9_0" type="internal" x="803.02" y="200.84" incLanes=":J2_3_0 e1_0" intLanes=":J2_0_0 :J2_1_0 :J2_5_0 :J2_6_0 :J2_7_0"/>
    <junction id=":J2_10_0" type="internal" x="801.07" y="203.50" incLanes=":J2_8_0 -e2_0" intLanes=":J2_0_0 :J2_1_0 :J2_2_0 :J2_5_0"/>

    <connection from="-e2" to="n_out" fromLane="0" toLane="0" via=":J2_2_0" dir="r" state="M"/>
    <connection from="-e2" to="s_out" fromLane="0" toLane="0" via=":J2_3_0" dir="l" state="m"/>
    <connection from="-e3" to="-e2" fromLane="0" toLane="0" via=":J3_0_0" dir="s" state="M"/>
    <connection from="-e4" to="-e3" fromLane="0" toLane="0" via=":J4_0_0" dir="s" state="M"/>
    <connection from="e0" to="e1" fromLane="0" toLane="0" via=":J1_0_0" dir="s" state="M"/>
    <connection from="e1" to="s_out" fromLane="0" toLane="0" via=":J2_6_0" dir="r" state="M"/>
    <connection from="e1" to="e2" fromLane="0" toLane="0" via=":J2_7_0" dir="s" state="M"/>
    <connection from="e1" to="n_out" fromLane="0" toLane="0" via=":J2_8_0" dir="l" state="m"/>
    <connection from="e2" to="e3" fromLane="0" toLane="0" via=":J3_1_0" dir="s" state="M"/>
    <connection from="e3" to="e4" fromLane="0" toLane="0" via=":J4_1_0" dir="s" state="M"/>
    <connection from="n_in" to="s_out" fromLane="0" toLane="0" via=":J2_0_0" dir="s" state="m"/>
    <connection from="n_in" to="e2" fromLane="0" toLane="0" via=":J2_1_0" dir="l" state="m"/>
    <connection from="s_in" to="e2" fromLane="0" toLane="0" via=":J2_4_0" dir="r" state="m"/>
    <connection from="s_in" to="n_out" fromLane="0" toLane="0" via=":J2_5_0" dir="s" state="m"/>

    <connection from=":J1_0" to="e1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J2_0" to="s_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J2_1" to="e2" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":J2_2" to="n_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J2_3" to="s_out" fromLane="0" toLane="0" via=":J2_9_0" dir="l" state="m"/>
    <connection from=":J2_9" to="s_out" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":J2_4" to="e2" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J2_5" to="n_out" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J2_6" to="s_out" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from=":J2_7" to="e2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J2_8" to="n_out" fromLane="0" toLane="0" via=":J2_10_0" dir="l" state="m"/>
    <connection from=":J2_10" to="n_out" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from=":J3_0" to="-e2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J3_1" to="e3" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J4_0" to="-e3" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":J4_1" to="e4" fromLane="0" toLane="0" dir="s" state="M"/>

</net>
