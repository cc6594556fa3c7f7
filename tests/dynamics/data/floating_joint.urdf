<?xml version="1.0"?>
<robot name="f">
<link name="bus"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="100"/><inertia ixx="10" ixy="0" ixz="0" iyy="10" iyz="0" izz="10"/></inertial></link>
<link name="arm"><inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="2"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial></link>
<joint name="free" type="floating"><parent link="bus"/><child link="arm"/></joint>
</robot>
