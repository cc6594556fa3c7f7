<?xml version="1.0"?>
<robot name="tg">
<link name="target"><inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="100"/><inertia ixx="10" ixy="0" ixz="0" iyy="12" iyz="0" izz="8"/></inertial></link>
</robot>
