<?xml version="1.0" encoding="UTF-8"?>
<!-- Straight single-lane road for the drive cycles: n0 -> n1, 18000 m (HWFET covers 16.51 km). -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="n0" x="0.0" y="0.0" type="priority"/>
    <node id="n1" x="18000.0" y="0.0" type="priority"/>
</nodes>
