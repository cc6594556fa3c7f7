<?xml version="1.0"?>
<robot name="broken">
<link name="bus"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="100"/><inertia ixx="10" ixy="0" ixz="0" iyy="10" iyz="0" izz="10"/></inertial></link>
<link name="arm">
</robot>
