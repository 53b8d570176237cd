<?xml version="1.0" encoding="UTF-8"?>
<!-- One edge "e0", one lane, speed limit 50 m/s (the platoon's speeds are imposed from Rust). -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="e0" from="n0" to="n1" numLanes="1" speed="50.0" priority="1"/>
</edges>
