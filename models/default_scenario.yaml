# tumblegrasp default scenario, the flight configuration: collision avoidance on and 8 deg kept from every joint
# limit. Sources and derivations of every number: README.md next to this file.
# Units: SI; angles in degrees only where a field name says so (_deg, _deg_s); quaternions [w, x, y, z].
schema_version: 1            # format version of this file
name: default
chaser:
  urdf: chaser.urdf            # relative to this file: 400 kg bus B + KUKA LBR iiwa 7 R800 + 1.2 kg gripper
  end_effector_frame: camera   # frame E: gripper tip, z = approach / optical axis
target:
  urdf: target.urdf            # relative to this file: 241 kg box satellite, frame T at its CoM, principal axes
  grasp_frame: grasp           # frame G: on the launch adapter ring, pitched 40 deg about y_T (z_G into the Target)
initial_state:
  # H_IB at t = 0: the inertial frame I is chosen to coincide with the bus frame B at t = 0.
  base_pose: {position: [0.0, 0.0, 0.0], quaternion_wxyz: [1.0, 0.0, 0.0, 0.0]}
  # q_1in, degrees: "ready" pose (joint 7 with the 90 deg gripper mount of chaser.urdf). The camera sits at about
  # (1.60, 0.41, -0.06) m in I, below and to the side of the grasp point (0.56 m from G), looking 10.7 deg past
  # the Target's CoM; its pitch relative to T (Eq. 8: ZYX pitch of R_TE) is 34.9 deg, inside the phi_e band
  # 40 +- 7.5 deg from the start. Every joint is at least 23 deg inside its limit (joint 6: -96 of +-120 is the
  # closest); the elbow is bent 55 deg.
  q_deg: [31.11, 65.85, -60.28, 55.49, 26.56, -96.27, 20.76]
  # H_IT at t = 0: Target CoM 2.0 m ahead of the bus centre (1.2 m ahead of its +x face) and 0.8 m above its
  # axis; orientation a rotation of 55 deg about +y of I (w = cos 27.5 deg, y = sin 27.5 deg). With
  # R_TG = Ry(40 deg) (target.urdf) this gives R_IG = Ry(95 deg): z_G = (0.996, 0, -0.087), i.e. the gripper
  # approaches along +x of I tilted 5 deg down, from the chaser side; the adapter ring faces the chaser.
  # G is then at (1.7778, 0, 0.2782) m in I, 0.695 m from the arm's shoulder (iiwa_joint_2 origin, at
  # (1.1405, 0, 0) m in I). Placement chosen so that every tumble state of the planner's acceptance set
  # (rest, 1 and 2 deg/s about x, y, z, (1,1,1), (1,-2,0.5)) plans with 2 deg kept from the joint limits; with
  # the 8 deg below, 2 deg/s about y does not from the quick starts (README.md, "Reachability").
  target_pose: {position: [2.0, 0.0, 0.8], quaternion_wxyz: [0.8870108331782217, 0.0, 0.4617486132350339, 0.0]}
  target_velocity: [0.0, 0.0, 0.0]   # CoM velocity of T in I, m/s: co-orbiting at rest relative to the chaser (paper I-B)
# Phase durations (paper, Section IV and Fig. 5: phase transitions at t = 15 s and 18.5 s): approach 15 s,
# tracking 3.5 s ("to allow for the gripper to close"), rigidization 5 s.
phases: {approach_s: 15.0, tracking_s: 3.5, rigidization_s: 5.0}
tumble:
  max_rate_deg_s: 2.0          # Target angular-rate limit of the paper (Section I-B)
# Planning grid of the Target body rate at t = 0 (in T, deg/s): 9 x 9 x 9 nodes 0.5 deg/s apart over
# [-2, 2]^3; the 257 nodes with |w| <= 2 deg/s are planned, the others are out of range (tumblegrasp generate).
grid:
  omega_x_deg_s: {lower: -2.0, upper: 2.0, count: 9}
  omega_y_deg_s: {lower: -2.0, upper: 2.0, count: 9}
  omega_z_deg_s: {lower: -2.0, upper: 2.0, count: 9}
# Planner settings (see the README's planner section).
planner:
  seed: 1                      # global seed; every entry's seed derives from it and its grid index
  starts: 4                    # plan-one: initial guesses tried in order until one gives a usable entry (README: planner)
  global_search:               # generate: every start runs, the cheapest usable solution is stored (README: generator)
    starts: 16                 # S: the distinct IK branches of the pre-grasp pose, then seeded perturbations of them
    perturbation_deg: 8.6      # scale of the perturbations (0.15 rad): end point N(0, 4.3^2), mid-course bump N(0, 8.6^2) deg
    minima_tolerance: 1.0e-4   # usable costs closer than this (relative) count as one local minimum
    max_sweeps: 3              # neighbour-consistency sweeps after the pass
    sweep_tolerance: 1.0e-3    # a sweep converges when no node improves by more than this (relative)
  approach:
    free_parameters: 6         # N_B per joint (paper, Section IV)
    tracking_rows: repair      # a start whose tracking meets a joint's rate limit is solved again with the tracking
                               # law's rates predicted from t_f1 as rows (docs/planner.md, "Tracking rows")
    tracking_prediction_step_s: 0.05  # the prediction's step: at 0.1 s two repaired approaches still failed tracking
    via_points: 15             # k: inequality constraints hold every t_f1 / 15 = 1 s
    integration_steps: 45      # base-attitude integration, 1/3 s steps (a multiple of via_points): the EE
                               # position at t_f1 differs by 25 um from a 1500-step reference
    camera_points: 45          # Eqs. 8-10 every 1/3 s: at the via points alone the FOV pitch left its band by
                               # 0.7 deg between them (2 deg/s about (1,1,1))
  rigidization:
    free_parameters: 6         # N_B per joint (paper, Section IV)
    via_points: 10
    integration_steps: 100
    acceleration_weight: 1.0e-2  # tie-breaker: + 1e-2 * integral of |qdd|^2 (README: planner)
    cost_points_per_span: 12   # Gauss-Legendre points per knot span: at 8 the optimum of 2 deg/s about (1,-2,0.5)
                               # sat 3e-5 under its integral (docs/planner.md, "Cost quadrature")
    hessian: structured         # local second derivatives chained (docs/planner.md, "Hessian options of the rigidization")
    ipopt_options: {mu_oracle: probing}  # fewer dearer minima than the default oracle (README: "Hessian options of the rigidization")
  pregrasp_standoff_m: 0.10    # pre-grasp pose 0.10 m behind G along -z_G, closed by homing-in
  homing_duration_s: 2.0       # homing-in at constant speed 0.05 m/s, then 1.5 s for the gripper to close
  limits:
    position_margin_deg: 8.0   # kept from every joint position limit: room for the closed loop off the nodes, where
                               # G drifts toward the edge of the reach and the elbow must bend further than planned
                               # (docs/control.md, "Monte Carlo")
    velocity_fraction: 0.9     # of the URDF velocity limits
    torque_fraction: 0.9       # of the URDF effort limits
  camera:
    pitch_mid_deg: 40.0        # phi_e_mid (paper, Section IV)
    pitch_delta_deg: 7.5       # phi_e_delta (paper, Section IV)
    pixel_velocity_max_x: 0.5  # |v_x / z| of the Target's CoM seen from E, 1/s (assumption)
    pixel_velocity_max_y: 0.5
    via_margin_fraction: 0.10  # of the band and bounds, kept free at the via points (5% left 0.11 deg overshoot at 2 deg/s)
  solver:
    tol: 1.0e-8
    constr_viol_tol: 1.0e-8
    max_iter: 400
    max_wall_time_s: 300
    print_level: 0
    hessian: structured        # exact local second derivatives chained (docs/planner.md, "Hessian options")
# Collision avoidance (docs/collision.md): the signed distances of the checked pairs are rows of both NLPs, every
# tracking node is checked and the 10x re-checks cover them (what the rows cost a node's global search:
# docs/collision.md, "The global search with the rows"). This section is the file's last, so that
# `sed '/^collision:/,$d'` gives the scenario without it.
collision:
  margin_target_m: 0.05        # chaser vs Target shapes
  margin_bus_m: 0.05           # arm vs the bus and the arm's mounting link
  margin_self_m: 0.02          # arm link vs arm link
  allowed_pairs: [[iiwa_link_5, iiwa_link_7]]    # the coarse wrist cylinders overlap by 2.3 mm at the ready pose
  allowed_near_grasp: [[gripper, adapter_ring]]  # the gripper closes on the ring: checked in the approach only
