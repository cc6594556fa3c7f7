# tumblegrasp default scenario. Sources and derivations of every number: README.md next to this file.
# Units: SI; angles in degrees only where a field name says so (_deg, _deg_s); quaternions [w, x, y, z].
schema_version: 1            # format version of this file
name: default
chaser:
  urdf: chaser.urdf            # relative to this file: 400 kg bus B + KUKA LBR iiwa 7 R800 + 1.2 kg gripper
  end_effector_frame: camera   # frame E: gripper tip, z = approach / optical axis
target:
  urdf: target.urdf            # relative to this file: 241 kg box satellite, frame T at its CoM, principal axes
  grasp_frame: grasp           # frame G: on the launch adapter ring, pitched 40 deg about y_T (into the Target)
initial_state:
  # H_IB at t = 0: the inertial frame I is chosen to coincide with the bus frame B at t = 0.
  base_pose: {position: [0.0, 0.0, 0.0], quaternion_wxyz: [1.0, 0.0, 0.0, 0.0]}
  # q_1in, degrees: planar "ready" pose (joints 1, 3, 5, 7 at zero). Upper arm straight up (+z of I), elbow bent
  # 50 deg, wrist bent 75 deg: the camera sits at about (1.67, 0, 0.50) m in I, 0.53 m from G, its z axis
  # pitched 35 deg down, pointing at the Target's CoM; every joint is at least 30 deg inside its limit
  # (joint 2: -90 of +-120; joint 4: -50 of +-120; joint 6: 75 of +-120); arm-to-Target clearance about 0.28 m.
  q_deg: [0.0, -90.0, 0.0, -50.0, 0.0, 75.0, 0.0]
  # H_IT at t = 0: a rotation of 80 deg about +y of I (w = cos 40 deg, y = sin 40 deg). G is pitched 40 deg
  # about y_T (target.urdf), so R_IG = Ry(120 deg) and z_G = (0.866, 0, -0.5): the grasp point faces the chaser
  # and the gripper approaches along +x of I, tilted 30 deg down. The CoM position puts G at about
  # (1.793, 0, -0.017) m in I, 0.653 m from the arm's shoulder (iiwa_joint_2 origin, (1.1405, 0, 0) m in I).
  # The 40 deg tilt of G makes the camera's pitch relative to T equal phi_e_mid (Eq. 8) at the grasp, and the
  # initial camera (35 deg down, R_IE = Ry(125 deg)) sees T at a pitch of 45 deg, inside the 40 +- 7.5 deg band.
  target_pose: {position: [2.317403, 0.0, 0.379775], quaternion_wxyz: [0.7660444431189782, 0.0, 0.6427876096865393, 0.0]}
  target_velocity: [0.0, 0.0, 0.0]   # CoM velocity of T in I, m/s: co-orbiting at rest relative to the chaser (paper I-B)
# Phase durations (paper, Section IV and Fig. 5: phase transitions at t = 15 s and 18.5 s): approach 15 s,
# tracking 3.5 s ("to allow for the gripper to close"), rigidization 5 s.
phases: {approach_s: 15.0, tracking_s: 3.5, rigidization_s: 5.0}
tumble:
  max_rate_deg_s: 2.0          # Target angular-rate limit of the paper (Section I-B)
# Planner settings (see the README's planner section).
planner:
  seed: 1                      # global seed; every entry's seed derives from it and its grid index
  approach:
    free_parameters: 6         # N_B per joint (paper, Section IV)
    via_points: 15             # k: inequality constraints hold every t_f1 / 15 = 1 s
    integration_steps: 150     # base-attitude integration, 0.1 s steps (a multiple of via_points)
  rigidization:
    free_parameters: 6         # N_B per joint (paper, Section IV)
    via_points: 10
    integration_steps: 100
  pregrasp_standoff_m: 0.10    # pre-grasp pose 0.10 m behind G along -z_G, closed by homing-in
  homing_duration_s: 2.0       # homing-in at constant speed 0.05 m/s, then 1.5 s for the gripper to close
  limits:
    position_margin_deg: 2.0   # kept from every joint position limit
    velocity_fraction: 0.9     # of the URDF velocity limits
    torque_fraction: 0.9       # of the URDF effort limits
  camera:
    pitch_mid_deg: 40.0        # phi_e_mid (paper, Section IV)
    pitch_delta_deg: 7.5       # phi_e_delta (paper, Section IV)
    pixel_velocity_max_x: 0.5  # |v_x / z| of the Target's CoM seen from E, 1/s (assumption)
    pixel_velocity_max_y: 0.5
  solver:
    tol: 1.0e-8
    constr_viol_tol: 1.0e-8
    max_iter: 400
    max_wall_time_s: 300
    print_level: 0
