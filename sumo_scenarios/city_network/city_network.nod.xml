<?xml version="1.0" encoding="UTF-8"?>
<!-- City scenario nodes. Platoon route J0-J1-J2-J3-J4-J5; J2 is a priority junction where the
     north-south road N-J2-S crosses (the platoon road has priority). -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="J0" x="0.00" y="0.00" type="priority"/>
    <node id="J1" x="400.00" y="0.00" type="priority"/>
    <node id="J2" x="800.00" y="200.00" type="priority"/>
    <node id="J3" x="1200.00" y="200.00" type="priority"/>
    <node id="J4" x="1500.00" y="500.00" type="priority"/>
    <node id="J5" x="1500.00" y="900.00" type="priority"/>
    <node id="N" x="800.00" y="500.00" type="priority"/>
    <node id="S" x="800.00" y="-100.00" type="priority"/>
</nodes>
