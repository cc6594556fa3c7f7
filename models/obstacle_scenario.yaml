# tumblegrasp obstacle scenario: the default scenario (default_scenario.yaml, whose README.md gives the sources of
# every number) with the Target turned and moved so that its adapter ring lies across the arm's energy-optimal way
# from the ready pose to the pre-grasp pose, a `collision:` section, and a 3 x 1 x 1 grid. Planned without the
# collision section, the approach runs the gripper into the ring; with it, the global search replaces the
# penetrating blends by OMPL seeds (docs/collision.md, "Obstacle scenario"; tests/planner/test_plan_obstacle.cpp).
# Units: SI; angles in degrees only where a field name says so (_deg, _deg_s); quaternions [w, x, y, z].
schema_version: 1            # format version of this file
name: obstacle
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
  # H_IT at t = 0 (assumption, found by screening placements: tests/planner/test_ompl_seed.cpp,
  # DISABLED_ExploreObstacleNlp): the default orientation turned 7.6 deg about the camera's x axis at the ready
  # pose (which keeps the camera's pitch relative to T at the start) and 169.7 deg about z_T, and moved.
  # G is then at (1.279, -0.131, 0.951) m in I, z_G = (0.286, 0.242, 0.927): above the chaser, the ring between
  # the gripper's ready position and the pre-grasp point. Without collision checking the energy-optimal
  # approach drives the gripper 1.3 cm into the ring (models/README.md, "Obstacle scenario"); the ready pose
  # keeps every pair outside its full margin.
  target_pose: {position: [1.845, -0.157, 0.973], quaternion_wxyz: [0.08811760516811067, 0.4666237364198138, 0.1061708388812074, 0.8736276834214389]}
  target_velocity: [0.0, 0.0, 0.0]   # CoM velocity of T in I, m/s: co-orbiting at rest relative to the chaser (paper I-B)
# Phase durations (paper, Section IV and Fig. 5: phase transitions at t = 15 s and 18.5 s): approach 15 s,
# tracking 3.5 s ("to allow for the gripper to close"), rigidization 5 s.
phases: {approach_s: 15.0, tracking_s: 3.5, rigidization_s: 5.0}
tumble:
  max_rate_deg_s: 2.0          # Target angular-rate limit of the paper (Section I-B)
# Planning grid: w_x in {-0.5, 0, 0.5} deg/s at w_y = w_z = 0 (3 nodes, all within the tumble-rate limit).
grid:
  omega_x_deg_s: {lower: -0.5, upper: 0.5, count: 3}
  omega_y_deg_s: {lower: 0.0, upper: 0.0, count: 1}
  omega_z_deg_s: {lower: 0.0, upper: 0.0, count: 1}
# Planner settings (see the README's planner section).
planner:
  seed: 1                      # global seed; every entry's seed derives from it and its grid index
  starts: 4                    # plan-one: initial guesses tried in order until one gives a usable entry (README: planner)
  global_search:               # generate: every start runs, the cheapest usable solution is stored (README: generator)
    starts: 4                  # S: the distinct IK branches of the pre-grasp pose, then seeded perturbations of them;
                               # a branch whose blend penetrates a shape is replaced by an OMPL seed to it
    perturbation_deg: 8.6      # scale of the perturbations (0.15 rad): end point N(0, 4.3^2), mid-course bump N(0, 8.6^2) deg
    minima_tolerance: 1.0e-4   # usable costs closer than this (relative) count as one local minimum
    max_sweeps: 3              # neighbour-consistency sweeps after the pass
    sweep_tolerance: 1.0e-3    # a sweep converges when no node improves by more than this (relative)
  approach:
    free_parameters: 6         # N_B per joint (paper, Section IV)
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
    hessian: structured         # local second derivatives chained (docs/planner.md, "Hessian options of the rigidization")
    ipopt_options: {mu_oracle: probing}  # fewer dearer minima than the default oracle (README: "Hessian options of the rigidization")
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
    via_margin_fraction: 0.10  # of the band and bounds, kept free at the via points (5% left 0.11 deg overshoot at 2 deg/s)
  solver:
    tol: 1.0e-8
    constr_viol_tol: 1.0e-8
    max_iter: 400
    max_wall_time_s: 300
    print_level: 0
    hessian: difference        # L-BFGS ("limited-memory") stalls on the dual residual here; see README
# Collision checking (docs/collision.md): default margins (Target and bus 0.05 m, arm links 0.02 m). The coarse
# wrist cylinders of links 5 and 7 overlap at the ready pose (an artefact of the bounding shapes); the gripper
# closes on the ring, so that pair is not checked from the homing-in on.
collision:
  allowed_pairs: [[iiwa_link_5, iiwa_link_7]]
  allowed_near_grasp: [[gripper, adapter_ring]]
