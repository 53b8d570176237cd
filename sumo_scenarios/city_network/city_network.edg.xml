<?xml version="1.0" encoding="UTF-8"?>
<!-- City scenario edges. Platoon route e0 e1 e2 e3 e4 (one lane each, priority 3, 13.89 m/s):
       e0 straight 400 m, e1 S-curve (two bends), e2 straight through junction J2, e3 quarter-circle
       left curve (r = 300 m), e4 straight. Opposite direction -e4 -e3 -e2 (background traffic only;
       a separate lane, it never enters the platoon's lane). Crossing road at J2: n_in/s_out (N->S)
       and s_in/n_out (S->N), priority 1, so the crossing traffic yields to the platoon. -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="e0" from="J0" to="J1" numLanes="1" speed="13.89" priority="3"/>
    <edge id="e1" from="J1" to="J2" numLanes="1" speed="13.89" priority="3"
          shape="400.00,0.00 420.00,1.23 440.00,4.89 460.00,10.90 480.00,19.10 500.00,29.29 520.00,41.22 540.00,54.60 560.00,69.10 580.00,84.36 600.00,100.00 620.00,115.64 640.00,130.90 660.00,145.40 680.00,158.78 700.00,170.71 720.00,180.90 740.00,189.10 760.00,195.11 780.00,198.77 800.00,200.00"/>
    <edge id="e2" from="J2" to="J3" numLanes="1" speed="13.89" priority="3"/>
    <edge id="e3" from="J3" to="J4" numLanes="1" speed="13.89" priority="3"
          shape="1200.00,200.00 1223.54,200.92 1246.93,203.69 1270.03,208.29 1292.71,214.68 1314.81,222.84 1336.20,232.70 1356.75,244.21 1376.34,257.29 1394.83,271.88 1412.13,287.87 1428.12,305.17 1442.71,323.66 1455.79,343.25 1467.30,363.80 1477.16,385.19 1485.32,407.29 1491.71,429.97 1496.31,453.07 1499.08,476.46 1500.00,500.00"/>
    <edge id="e4" from="J4" to="J5" numLanes="1" speed="13.89" priority="3"/>
    <edge id="-e2" from="J3" to="J2" numLanes="1" speed="13.89" priority="3"/>
    <edge id="-e3" from="J4" to="J3" numLanes="1" speed="13.89" priority="3"
          shape="1500.00,500.00 1499.08,476.46 1496.31,453.07 1491.71,429.97 1485.32,407.29 1477.16,385.19 1467.30,363.80 1455.79,343.25 1442.71,323.66 1428.12,305.17 1412.13,287.87 1394.83,271.88 1376.34,257.29 1356.75,244.21 1336.20,232.70 1314.81,222.84 1292.71,214.68 1270.03,208.29 1246.93,203.69 1223.54,200.92 1200.00,200.00"/>
    <edge id="-e4" from="J5" to="J4" numLanes="1" speed="13.89" priority="3"/>
    <edge id="n_in" from="N" to="J2" numLanes="1" speed="13.89" priority="1"/>
    <edge id="s_out" from="J2" to="S" numLanes="1" speed="13.89" priority="1"/>
    <edge id="s_in" from="S" to="J2" numLanes="1" speed="13.89" priority="1"/>
    <edge id="n_out" from="J2" to="N" numLanes="1" speed="13.89" priority="1"/>
</edges>
