<?xml version="1.0" encoding="UTF-8"?>
<!-- A 3 km freeway with an on-ramp joining at 600 m and an off-ramp leaving at 1400 m. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="n0" x="0.0" y="0.0"/>
    <node id="n1" x="600.0" y="0.0"/>
    <node id="n2" x="1400.0" y="0.0"/>
    <node id="n3" x="3000.0" y="0.0"/>
    <node id="ramp_in" x="300.0" y="-60.0"/>
    <node id="ramp_out" x="1700.0" y="-60.0"/>
</nodes>
