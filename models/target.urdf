<?xml version="1.0"?>
<!-- tumblegrasp default target satellite (all numbers are assumptions; arithmetic in models/README.md).
     SI units, angles in radians.
     Makeup, given relative to the centre C of the main box:
       body   220 kg box 1.1 (x) x 1.4 (y) x 0.8 (z) m, centre at C
       panel   15 kg plate 1.8 (x) x 1.0 (y) x 0.03 m, 0.10 m above the top (+z) face: centre at z = +0.515
       ring     6 kg launch adapter ring (thin tube), radius 0.30 m, height 0.06 m, under the bottom (-z)
                face: centre at z = -0.43
     Total 241 kg; CoM at z = +0.021349 m above C. The layout is mirror-symmetric about the xz and yz
     planes through C, so the box axes are principal axes.
     The root link "target" IS the Target frame T: origin at the CoM, axes along the principal axes,
     so its <inertial> has a zero origin and a diagonal inertia. Geometry is placed relative to the CoM. -->
<robot name="target">

  <link name="target">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="241"/>
      <!-- principal moments about the CoM, kg m^2 (parallel-axis sums in models/README.md) -->
      <inertia ixx="54.1675" ixy="0" ixz="0" iyy="43.2175" iyz="0" izz="63.9567"/>
    </inertial>
    <!-- main body: centre C at z = -0.021349 in T -->
    <collision name="body">
      <origin xyz="0 0 -0.021349" rpy="0 0 0"/>
      <geometry><box size="1.1 1.4 0.8"/></geometry>
    </collision>
    <!-- solar panel above the top face: centre at 0.515 - 0.021349 = 0.493651 -->
    <collision name="solar_panel">
      <origin xyz="0 0 0.493651" rpy="0 0 0"/>
      <geometry><box size="1.8 1.0 0.03"/></geometry>
    </collision>
    <!-- launch adapter ring (bounded by a solid cylinder): centre at -0.43 - 0.021349 = -0.451349 -->
    <collision name="adapter_ring">
      <origin xyz="0 0 -0.451349" rpy="0 0 0"/>
      <geometry><cylinder radius="0.3" length="0.06"/></geometry>
    </collision>
  </link>

  <!-- Grasp frame G: on the ring rail at its radius (x = +0.30 m), at the ring's free (-z) edge,
       z = -(0.4 + 0.06) - 0.021349 = -0.481349 in T. Orientation R_TG = Ry(40 deg): z_G = (sin 40, 0, cos 40)
       points into the Target (positive z_T component), tilted 40 deg from +z_T towards +x_T; z_G is the
       direction the gripper approaches along (z_E aligned with z_G at the grasp). The 40 deg equals
       phi_e_mid of the paper's camera-pitch band (Eq. 8, pitch of E relative to T), so an end-effector
       aligned with G satisfies that band at the end of the approach. -->
  <joint name="target_to_grasp" type="fixed">
    <parent link="target"/>
    <child link="grasp"/>
    <origin xyz="0.3 0 -0.481349" rpy="0 0.6981317007977318 0"/>
  </joint>

  <link name="grasp"/>

</robot>
