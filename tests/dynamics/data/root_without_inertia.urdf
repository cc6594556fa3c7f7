<?xml version="1.0"?>
<robot name="w">
<link name="world"/>
<link name="bus"/>
<joint name="anchor" type="fixed"><parent link="world"/><child link="bus"/></joint>
</robot>
