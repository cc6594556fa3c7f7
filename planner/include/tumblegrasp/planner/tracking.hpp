#pragma once
/// \file
/// The tracking phase [t_f1, t_f2] (paper Sec. II-A.1): inverse differential kinematics with the
/// generalized Jacobian J_g that keeps the end-effector E on the tumbling grasp frame G while homing
/// in from the pre-grasp pose, with the chaser base free-floating at zero total momentum.
///
/// Relative motion commanded (in G, tau = t - t_f1, T_h = planner.homing_duration,
/// s = planner.pregrasp_standoff, u = tau / T_h, sigma(u) = 10 u^3 - 15 u^4 + 6 u^5):
///   tau <  T_h:  ^g r^{ge} = (0, 0, -s (1 - sigma(u))), R_ge = 1, ^g v^{ge} = (0, 0, s sigma'(u) / T_h), ^g w^{ge} = 0
///   tau >= T_h:  H_ge = identity, zero relative twist.
/// At tau = 0 this is the pre-grasp frame P of the approach (s behind G along -z_G). The profile is
/// rest to rest with zero acceleration at both ends, so the relative motion is C2 across t_f1 and
/// across the end of homing (the paper: "the transition from the approach to the tracking phase is
/// smooth"); the null-space reference hands the approach's final joint rates over to the posture
/// term along the same profile, so the joint rates are continuous there too.
///
/// Joint rates (all twists [v of E's origin; w] in I):
///   qd = J_g^# (xdot_des + K e) + (1 - J_g^# J_g) z,  z = sigma(u) k_n (q_pref - q) + (1 - sigma(u)) qd_start
/// (z = k_n (q_pref - q) after homing; qd_start = start.qd, the approach's final rates, which realize
/// the task twist at t_f1, so qd(t_f1) = qd_start up to the approach's terminal residual)
/// with xdot_des the twist of the commanded E frame (G's twist composed with the relative motion),
/// e = [p_des - p_E; Log(R_des R_E^T)] the pose error in I, and J_g^# the pseudo-inverse of J_g
/// weighted by the generalized inertia M^ (Eq. 25), i.e. the joint rates of least kinetic energy
/// (qd^T M^ qd / 2 is the system's kinetic energy at zero momentum) that realize the task twist.
/// Near a kinematic singularity (smallest singular value of J_g below
/// TrackingOptions::singular_threshold) it is damped.
///
/// Joint limits (saturation in the null space, after Flacco, De Luca and Khatib, "Motion control of
/// redundant robots under joint constraints: saturation in the null space", ICRA 2012, without task
/// scaling): each joint's rate is bounded by its velocity limit and, near a position limit, by
/// limit_gain times its distance to it, both the planner's (planner.position_margin and
/// velocity_fraction applied). While a joint's rate leaves its bounds and more joints are free than
/// the task's 6 rows, the worst joint is fixed on its bound and the same least-energy problem,
/// min (qd - z)^T M^ (qd - z) subject to J_g qd = u with z = k_n (q_pref - q), is solved over the rest.
/// The law is continuous where a joint saturates (its optimal rate is then the bound itself) and
/// realizes the task exactly as long as the remaining joints can; with the redundancy used up, the
/// remaining excess is left to the limit check and reported.
///
/// Integration: before the grasp the momentum is zero, so the base twist is M_b^-1 (0 - M_bm qd)
/// (the dynamics' evaluation core, dynamics/free_floating.hpp, which also gives J_g, M^ and the
/// recorded torques) and the system CoM stays where it is at t_f1. The state is
/// (R_IB, q) in SO(3) x R^n; the base position follows algebraically, p_B = c_0 - R_IB c_B(q) (exact
/// linear momentum). The closed loop is integrated by the 4th-order Runge-Kutta-Munthe-Kaas method
/// (so3::rkmk4_step, the joints as the vector part):
/// classical RK4 on (theta, q) with R_IB = R_k Exp(theta), dtheta/dt = J_r(theta)^-1 w_B, where w_B is
/// the base angular velocity in B. Steps are at most planner.tracking_step, with the end of homing
/// t_f1 + T_h a node where the law switches pieces (both agree there). The Target is propagated with
/// dynamics::propagate_target as in ApproachProblem: from its t = 0 state to t_f1 in one call, then
/// from node to node (and to each step's midpoint).

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tumblegrasp/dynamics/target.hpp"
#include "tumblegrasp/planner/scenario.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"
#include "tumblegrasp/synthesizer/sampled_reference.hpp"

namespace tumblegrasp::planner {

/// The commanded motion of E relative to G (the relative motion of the header, in G) at tau = t - t_f1
/// during homing: position r and velocity v (R_ge = 1, zero relative rate). The one place that
/// builds this reference: the approach's pre-grasp frame is its value at tau = 0, the tracking law
/// follows it; after homing it is zero.
struct RelativeReference {
  Eigen::Vector3d r = Eigen::Vector3d::Zero();  ///< m, ^g r^{ge}
  Eigen::Vector3d v = Eigen::Vector3d::Zero();  ///< m/s, ^g v^{ge}
};
RelativeReference homing_reference(const PlannerSettings& settings, double tau);

/// The pre-grasp frame P for the grasp frame's pose H_IG: homing_reference at tau = 0 (s behind G
/// along -z_G, same orientation).
dynamics::SE3 pregrasp_frame(const PlannerSettings& settings, const dynamics::SE3& H_IG);

/// The chaser's state at t_f1 = scenario.t_approach, as the approach ends.
struct TrackingStart {
  dynamics::SE3 H_IB;  ///< base pose in I
  Eigen::VectorXd q;   ///< joint positions (rad), n
  Eigen::VectorXd qd;  ///< joint velocities (rad/s), n: the null-space reference at t_f1 (header)
};

/// Gains of the inverse differential kinematics. Defaults and why:
///  - task_gain K = 10 1/s (position and orientation): closes a residual pose error with a 0.1 s time
///    constant, so an error left by the approach (its NLP tolerance, or a start slightly off the
///    pre-grasp pose) has decayed by e^-5 < 1% after 0.5 s, well inside the 2 s homing; K h = 0.1 at
///    h = 0.01 s keeps RK4 far inside its stability region (|lambda h| < 2.78), and the feedback
///    velocity K e stays below the 0.05 m/s homing speed for errors under 5 mm.
///  - nullspace_gain k_n = 1 1/s: pulls the redundant DOF towards q_pref with a 1 s time constant,
///    slower than the task loop (so it never competes with it) but fast enough over the 3.5 s phase
///    to undo the self-motion the task induces; q_pref is the approach's final configuration, where
///    the arm starts, so the term is zero initially and only counters drift.
///  - singular_threshold 0.02 and max_damping 0.02: J_g's smallest singular value sigma_min (linear
///    rows in m/rad, angular rows in rad/rad) stays above 0.1 in the default workspace (measured
///    0.109-0.2 over the tests' keys), so the law is undamped there; below the threshold the
///    pseudo-inverse is damped with lambda^2 = max_damping^2 (1 - (sigma_min / threshold)^2)
///    (lambda in the units of sigma, against the inertia-normalized weight M^ n / tr(M^)), which
///    bounds the joint rates at a singularity at the cost of tracking accuracy there.
struct TrackingOptions {
  double task_gain = 10.0;           ///< K (1/s)
  double nullspace_gain = 1.0;       ///< k_n (1/s)
  double singular_threshold = 0.02;  ///< sigma_min of J_g below which damping starts
  double max_damping = 0.02;         ///< lambda at sigma_min = 0 (units of J_g's singular values)
  /// Saturation in the null space (header). limit_gain 10 1/s: a joint approaches a position bound
  /// no faster than exponentially with a 0.1 s time constant, so within the 0.01 s steps (gain x step
  /// = 0.1) no RK4 stage carries it past the bound; the bound binds only within qd_max / 10 of it
  /// (0.12-0.21 rad with 0.9 of the iiwa's velocity limits).
  bool saturate_limits = true;
  double limit_gain = 10.0;  ///< 1/s
  /// Which joint limits the status checks: false = the planner's (URDF with planner.position_margin
  /// and velocity_fraction applied), true = the URDF's nominal limits (what plan_entry holds the
  /// unoptimized tracking law to, as its re-checks do).
  bool nominal_limits = false;
};

enum class TrackingStatus : int {
  Ok = 0,                ///< all joint position and velocity limits hold at every node
  LimitViolated = 1,     ///< a limit is exceeded at some node (see first_violation)
  NumericalFailure = 2,  ///< the integration produced NaN/inf (the outputs end at the last finite node)
  /// A checked collision pair is closer than half its margin at some node (see first_collision);
  /// joint limits held. Only with a collision model (ScenarioModels::collision).
  CollisionViolated = 3,
};
const char* to_string(TrackingStatus s) noexcept;

enum class LimitKind : int { None = 0, Position = 1, Velocity = 2 };
const char* to_string(LimitKind k) noexcept;

/// The first limit violation in time (joint order breaks ties).
struct LimitViolation {
  LimitKind kind = LimitKind::None;
  int joint = -1;          ///< joint index, -1 if none
  std::string joint_name;  ///< URDF name of that joint
  double time = 0.0;       ///< s, maneuver time
  double value = 0.0;      ///< q (rad) or qd (rad/s) there
  double limit = 0.0;      ///< the bound it exceeds (with margin / fraction applied)
};

/// The first node in time where a checked pair is closer than its nominal margin (half the NLP's
/// margin, as plan_entry's re-checks), or, without such a node, the closest pair met (`bound` then
/// holds). Pairs allowed near the grasp (gripper and ring) are not checked in this phase: it is the
/// homing-in.
struct CollisionClearance {
  std::string pair;       ///< "a/b" (collision::CollisionPair::name); empty without collision model
  std::string group;      ///< "target", "bus" or "self"
  double time = 0.0;      ///< s, maneuver time
  double distance = 0.0;  ///< m, signed distance there
  double bound = 0.0;     ///< m, half the pair's margin
  int pair_index = -1;    ///< the pair's index in collision::CollisionModel::pairs(), -1 if none
};

/// State at t_f2 for the rigidization phase.
struct TrackingFinalState {
  double t = 0.0;                                                                ///< t_f2 (s)
  dynamics::SE3 H_IB;                                                            ///< base pose in I
  Eigen::VectorXd q, qd;                                                         ///< joint state (rad, rad/s)
  Eigen::Matrix<double, 6, 1> base_twist = Eigen::Matrix<double, 6, 1>::Zero();  ///< [v_b; w_b] in I
  dynamics::TargetState target;                                                  ///< Target at t_f2
};

/// Result of track(). Samples are the integration nodes t_f1 = t_0 < ... < t_{K-1} = t_f2 plus one
/// doubled node at the end of homing: t_f1 + T_h carries the rates of the homing law (left limit)
/// and t_f1 + T_h + 1e-6 s those of the dwell law (the two agree: the homing profile ends at rest,
/// the node only marks where the law changes). Rates at t_f1 are the law's, equal to start.qd up
/// to the approach's terminal residual (start_velocity_step).
struct TrackingResult {
  TrackingStatus status = TrackingStatus::Ok;
  LimitViolation first_violation;
  double max_violation = 0.0;  ///< largest excess over a bound (rad or rad/s; 0 when Ok)

  Eigen::VectorXd times;                        ///< s, maneuver time, K
  Eigen::MatrixXd q, qd;                        ///< n x K (rad, rad/s)
  std::vector<dynamics::SE3> H_IB, H_IE, H_IG;  ///< per sample, poses in I
  synthesizer::Matrix6Xd base_twist;            ///< [v_b (of B's origin); w_b], in I, 6 x K
  synthesizer::Matrix6Xd ee_twist;              ///< [v_E; w_E] in I (= J_g qd), 6 x K
  synthesizer::Matrix6Xd grasp_twist;           ///< [v_G; w_G] in I, 6 x K

  /// The relative reference H_ge(t), xdot_ge(t) executed by the arm (from the integrated state, in
  /// the conventions of sampled_reference.hpp), with q, qd: what the synthesizer serves on
  /// [t_f1, t_f2]. It differs from the commanded homing profile by the tracking error below.
  synthesizer::SampledReference reference;

  /// Per sample: distance (m) and rotation angle (rad) between the executed and commanded H_ge.
  Eigen::VectorXd position_error, orientation_error;
  double max_position_error = 0.0;     ///< m, over all samples
  double max_orientation_error = 0.0;  ///< rad, over all samples

  double min_singular_value = 0.0;   ///< smallest sigma_min of J_g met (at the samples)
  double start_velocity_step = 0.0;  ///< max_j |qd_j(t_f1) - start.qd_j| (rad/s)
  /// Joint torques of the executed motion (free-floating inverse dynamics, zero momentum, qdd by
  /// finite differences of qd within each smooth piece), n x K (N m); informational: the tracking
  /// phase is kinematic and torque limits are not part of status.
  Eigen::MatrixXd tau;
  double max_torque_fraction = 0.0;  ///< max_j |tau_j| / tau_max_j (URDF effort limit)

  TrackingFinalState final_state;
  /// Collision checks at every node (only with a collision model): the first violation, if any
  /// (status CollisionViolated), else the pair of least clearance (distance - bound).
  CollisionClearance first_collision, closest_pair;
  int iterations = 0;  ///< integration steps taken
};

/// Runs the tracking phase for tumble key `omega_T0` (Target body rate at t = 0, rad/s in T) from the
/// state at t_f1 = scenario.t_approach, resolving redundancy towards `q_preferred` (n, rad; the
/// approach's final configuration). Throws `Error` (ErrorKind::Usage) for non-finite or wrongly
/// sized input, a non-rotation start attitude, or non-positive step/durations; limit violations and
/// numerical failure are reported in the result's status. With a collision model, every node's
/// signed distances are checked (CollisionClearance): the law has no repulsive term; an entry whose
/// homing-in comes too close is Infeasible, naming the pair. Deterministic: same input, same bits.
TrackingResult track(const Scenario& scenario, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                     const TrackingStart& start, const Eigen::VectorXd& q_preferred,
                     const TrackingOptions& options = {});

/// The entry's tracking-phase record: solver_status 0, iterations = integration steps, cost NaN,
/// max_constraint_violation = max_violation.
synthesizer::SolveStats tracking_stats(const TrackingResult& result);

/// The entry's failure record for a tracking phase that did not end Ok (empty when it did): phase
/// tracking; LimitViolated: kind joint_position / joint_velocity of first_violation (index the
/// joint, t, value, bound = limit, constraint the joint's URDF name); CollisionViolated: kind
/// collision of first_collision (index the pair, value the distance, bound half its margin,
/// constraint the pair's name); NumericalFailure: kind numerical at the last finite node.
synthesizer::FailureRecord tracking_failure(const TrackingResult& result);

}  // namespace tumblegrasp::planner
