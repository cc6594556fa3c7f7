<?xml version="1.0"?>
<robot name="m">
<link name="bus"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="100"/><inertia ixx="10" ixy="0" ixz="0" iyy="10" iyz="0" izz="10"/></inertial></link>
<link name="arm"><inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="2"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial></link>
<joint name="j1" type="revolute"><parent link="bus"/><child link="arm"/><origin xyz="0 0 0.5" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="10"/></joint>
<link name="arm2"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<joint name="j2" type="revolute"><parent link="arm"/><child link="arm2"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="10"/><mimic joint="j1"/></joint>
</robot>
