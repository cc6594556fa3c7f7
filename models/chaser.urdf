<?xml version="1.0"?>
<!-- tumblegrasp default chaser: free-floating servicer bus + KUKA LBR iiwa 7 R800 arm + gripper.
     SI units, angles in radians. Sources of every number: models/README.md.
     The root link "bus" is the chaser base B; the free-flyer (6-DoF) is added in code. -->
<robot name="chaser">

  <!-- Chaser base B (assumption): 400 kg box 1.6 (x) x 1.5 (y) x 1.7 (z) m, CoM at the link origin.
       I = m/12 (b^2 + c^2) etc. = 171.3333, 181.6667, 160.3333 kg m^2. -->
  <link name="bus">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="400"/>
      <inertia ixx="171.3333" ixy="0" ixz="0" iyy="181.6667" iyz="0" izz="160.3333"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="1.6 1.5 1.7"/></geometry>
    </collision>
  </link>

  <!-- Arm base on the centre of the bus +x face (x = +0.8 m); Ry(+pi/2) maps the arm z axis onto bus +x. -->
  <joint name="bus_to_arm" type="fixed">
    <parent link="bus"/>
    <child link="iiwa_link_0"/>
    <origin xyz="0.8 0 0" rpy="0 1.570796326794897 0"/>
  </joint>

  <!-- KUKA LBR iiwa 7 R800: link frames, masses, CoMs and inertias of Drake's iiwa7 description;
       joint origins below are its model-frame link poses expressed in the parent link frame.
       Every joint axis is the child link's z axis. Collision cylinders: rough bounds (assumption). -->

  <link name="iiwa_link_0">
    <inertial>
      <origin xyz="-0.013 0 0.07" rpy="0 0 0"/>
      <mass value="3.863"/>
      <inertia ixx="0.0141" ixy="0" ixz="0" iyy="0.0171" iyz="0" izz="0.0178"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.1575"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/>
    <child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- +-170 deg, 85 deg/s, 320 N m -->
    <limit lower="-2.967060" upper="2.967060" velocity="1.483530" effort="320"/>
  </joint>

  <link name="iiwa_link_1">
    <inertial>
      <origin xyz="0 -0.0347 0.113" rpy="0 0 0"/>
      <mass value="2.7025"/>
      <inertia ixx="0.0171" ixy="0" ixz="0" iyy="0.0163" iyz="0" izz="0.006"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.11" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.25"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/>
    <child link="iiwa_link_2"/>
    <origin xyz="0 0 0.183" rpy="1.570796326794897 0 -3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <!-- +-120 deg, 85 deg/s, 320 N m -->
    <limit lower="-2.094395" upper="2.094395" velocity="1.483530" effort="320"/>
  </joint>

  <link name="iiwa_link_2">
    <inertial>
      <origin xyz="0 0.0668 0.0344" rpy="0 0 0"/>
      <mass value="2.7258"/>
      <inertia ixx="0.0170" ixy="0" ixz="0" iyy="0.0162" iyz="0" izz="0.0061"/>
    </inertial>
    <collision>
      <origin xyz="0 0.07 0" rpy="1.570796326794897 0 0"/>
      <geometry><cylinder radius="0.075" length="0.26"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/>
    <child link="iiwa_link_3"/>
    <origin xyz="0 0.184 0" rpy="1.570796326794897 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <!-- +-170 deg, 100 deg/s, 176 N m -->
    <limit lower="-2.967060" upper="2.967060" velocity="1.745329" effort="176"/>
  </joint>

  <link name="iiwa_link_3">
    <inertial>
      <origin xyz="0 0.0296 0.1265" rpy="0 0 0"/>
      <mass value="3.175"/>
      <inertia ixx="0.025" ixy="0" ixz="0" iyy="0.0238" iyz="0" izz="0.0076"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.11" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.25"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/>
    <child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.570796326794897 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- +-120 deg, 75 deg/s, 176 N m -->
    <limit lower="-2.094395" upper="2.094395" velocity="1.308997" effort="176"/>
  </joint>

  <link name="iiwa_link_4">
    <inertial>
      <origin xyz="0 0.067 0.034" rpy="0 0 0"/>
      <mass value="2.73"/>
      <inertia ixx="0.017" ixy="0" ixz="0" iyy="0.0162" iyz="0" izz="0.0061"/>
    </inertial>
    <collision>
      <origin xyz="0 0.07 0" rpy="1.570796326794897 0 0"/>
      <geometry><cylinder radius="0.075" length="0.26"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/>
    <child link="iiwa_link_5"/>
    <origin xyz="0 0.184 0" rpy="1.570796326794897 0 -3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <!-- +-170 deg, 130 deg/s, 110 N m -->
    <limit lower="-2.967060" upper="2.967060" velocity="2.268928" effort="110"/>
  </joint>

  <link name="iiwa_link_5">
    <inertial>
      <origin xyz="0.0001 0.021 0.076" rpy="0 0 0"/>
      <mass value="1.69"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.0087" iyz="0" izz="0.00449"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.24"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/>
    <child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.570796326794897 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- +-120 deg, 135 deg/s, 40 N m -->
    <limit lower="-2.094395" upper="2.094395" velocity="2.356194" effort="40"/>
  </joint>

  <link name="iiwa_link_6">
    <inertial>
      <origin xyz="0 0.0026 0.0005" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.0051" ixy="0" ixz="0" iyy="0.0049" iyz="0" izz="0.0035"/>
    </inertial>
    <collision>
      <origin xyz="0 0.02 0" rpy="1.570796326794897 0 0"/>
      <geometry><cylinder radius="0.07" length="0.16"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/>
    <child link="iiwa_link_7"/>
    <origin xyz="0 0.0805 0" rpy="1.570796326794897 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <!-- +-175 deg, 135 deg/s, 40 N m -->
    <limit lower="-3.054326" upper="3.054326" velocity="2.356194" effort="40"/>
  </joint>

  <link name="iiwa_link_7">
    <inertial>
      <origin xyz="0 0 0.0294" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0005"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.06"/></geometry>
    </collision>
  </link>

  <!-- Gripper (assumption): 1.2 kg solid cylinder, radius 0.05 m, length 0.12 m, on the flange
       (z = 0.045 m in iiwa_link_7), mounted at 90 deg about the flange axis so that the default grasp
       poses put joint 7 mid-range (models/README.md). Ixx = Iyy = m (3 r^2 + L^2) / 12 = 0.00219, Izz = m r^2 / 2 = 0.0015 kg m^2. -->
  <joint name="iiwa_link_7_to_gripper" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="gripper"/>
    <origin xyz="0 0 0.045" rpy="0 0 1.570796326794897"/>
  </joint>

  <link name="gripper">
    <inertial>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.00219" ixy="0" ixz="0" iyy="0.00219" iyz="0" izz="0.0015"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
    </collision>
  </link>

  <!-- End-effector frame E ("camera"): massless, at the gripper tip (grasp point between the fingers),
       0.12 m beyond the flange, same orientation as the gripper (z = approach / optical axis). -->
  <joint name="gripper_to_camera" type="fixed">
    <parent link="gripper"/>
    <child link="camera"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
  </joint>

  <link name="camera"/>

</robot>
