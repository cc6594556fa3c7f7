<?xml version="1.0"?>
<robot name="ml">
<link name="bus"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="100"/><inertia ixx="10" ixy="0" ixz="0" iyy="10" iyz="0" izz="10"/></inertial></link>
<link name="arm"/>
<joint name="j1" type="revolute"><parent link="bus"/><child link="arm"/><origin xyz="0 0 0.5" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="10"/></joint>
</robot>
