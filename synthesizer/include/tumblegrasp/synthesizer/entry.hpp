#pragma once
/// \file
/// One database entry: the planned maneuver for one tumble state, with its quality record.
/// Produced by the planner, stored by the database, served by the Table.
///
/// Phase times (paper Sec. II-A, Fig. 5), all in seconds:
///  - maneuver time 0 is the planning epoch = start of the approach;
///  - t_f1: end of the approach (approach duration), default 15 s;
///  - t_f2: end of the tracking phase, measured from maneuver time 0 (tracking lasts t_f2 - t_f1),
///    default 18.5 s;
///  - t_f3: duration of the rigidization phase (t_rf - t_ri), default 5 s.

#include "tumblegrasp/synthesizer/result.hpp"
#include "tumblegrasp/synthesizer/sampled_reference.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

namespace tumblegrasp::synthesizer {

/// Outcome of planning one tumble state. The numeric values are stored in databases: never renumber.
enum class EntryStatus : std::int32_t {
  Optimal = 0,       ///< every NLP converged to tolerance and all constraints hold
  Acceptable = 1,    ///< converged to the solver's acceptable level; constraints hold within tolerance
  Infeasible = 2,    ///< a phase was found (locally) infeasible
  SolverFailed = 3,  ///< a solver error, iteration or time limit, or an exception
  NotSolved = 4,     ///< placeholder for a grid point not planned yet
};

/// Optimal and Acceptable entries are usable; the Table never returns any other as usable.
constexpr bool is_usable(EntryStatus s) noexcept {
  return s == EntryStatus::Optimal || s == EntryStatus::Acceptable;
}
const char* to_string(EntryStatus s) noexcept;

/// Names of the key dimensions. Keys are SI (DESIGN.md); the default is the Target body angular
/// velocity w = ^T w^{IT} at the planning epoch, expressed in T (principal axes), rad/s.
struct KeySpec {
  std::vector<std::string> names{"omega_x", "omega_y", "omega_z"};
  std::vector<std::string> units{"rad/s", "rad/s", "rad/s"};
  std::size_t size() const noexcept { return names.size(); }
};

struct PhaseTimes {
  double t_f1 = 15.0;  ///< end of approach (s from maneuver start)
  double t_f2 = 18.5;  ///< end of tracking (s from maneuver start)
  double t_f3 = 5.0;   ///< rigidization duration (s)
};

/// Statistics of one phase's solve. For the tracking phase (inverse differential kinematics, no NLP)
/// solver_status is 0 and iterations counts the integration steps.
struct SolveStats {
  std::int32_t solver_status = 0;  ///< raw solver code (Ipopt ApplicationReturnStatus), never collapsed
  std::int32_t iterations = 0;     ///< solver iterations
  double cost = std::numeric_limits<double>::quiet_NaN();                      ///< objective value (W^2 s for Eq. 7)
  double max_constraint_violation = std::numeric_limits<double>::quiet_NaN();  ///< SI units of each constraint
  /// s; a run statistic, not solution content: stored apart and outside the content checksum
  double wall_time_s = std::numeric_limits<double>::quiet_NaN();
};

/// Where a start of the global search came from. The numeric values are stored in databases: never
/// renumber.
enum class StartKind : std::int32_t {
  None = -1,         ///< no start produced a usable solution
  IkBranch = 0,      ///< the blend towards one distinct IK solution of the pre-grasp pose
  Perturbation = 1,  ///< a seeded random perturbation of an IK branch's blend
  Neighbour = 2,     ///< the solution of a neighbouring grid node (continuation)
  WarmStart = 3,     ///< a solution the caller supplied (plan-one --warm-start)
  PlannedPath = 4,   ///< an OMPL joint-space path around the obstacles to an IK branch (collision scenarios)
};
const char* to_string(StartKind k) noexcept;

/// Global (multi-start) search record for the entry.
struct MultiStartStats {
  std::int32_t starts = 0;           ///< starts attempted
  std::int32_t feasible_starts = 0;  ///< starts that ended usable
  std::int32_t best_start = -1;      ///< index of the start that produced the stored solution
  /// Clusters of the usable starts' costs (planner.global_search.minima_tolerance, relative).
  std::int32_t distinct_minima = 0;
  StartKind best_kind = StartKind::None;  ///< kind of start `best_start`
};

/// The phase in which an entry became unusable. Stored in databases by name (to_string): never rename.
enum class FailurePhase : std::int32_t {
  None = 0,                 ///< no failure (usable entries, not-yet-planned nodes)
  Approach = 1,             ///< the approach NLP (Eqs. 2-10)
  Tracking = 2,             ///< the tracking law (inverse differential kinematics)
  Rigidization = 3,         ///< the rigidization NLP (Eqs. 11-15)
  ApproachRecheck = 4,      ///< the approach re-checked at 10x the via-point density
  RigidizationRecheck = 5,  ///< the rigidization re-checked at 10x the via-point density
  Worker = 6,               ///< the generator's worker: killed, timed out, or planning threw
};
const char* to_string(FailurePhase p) noexcept;
/// The phase named `name` (to_string's spelling); false if there is none.
bool from_string(std::string_view name, FailurePhase& out) noexcept;

/// What failed. Names follow the planner's constraint names (q/qd/tau rows, fov_pitch, depth,
/// pixel_velocity_x/y, terminal.*, terminal.lookahead[j], collision). Stored by name: never rename.
enum class FailureKind : std::int32_t {
  None = 0,
  SolverStatus = 1,    ///< the NLP ended with a status that is not usable (FailureRecord::solver_status)
  JointPosition = 2,   ///< q_j outside its limits (rad)
  JointVelocity = 3,   ///< qd_j outside its limits (rad/s)
  JointTorque = 4,     ///< tau_j outside its limits (N m)
  FovPitch = 5,        ///< the camera pitch band, Eq. 8 (NLP row: rad^2; re-check: rad)
  Depth = 6,           ///< the Target's depth in the camera (m)
  PixelVelocityX = 7,  ///< Eq. 9 (NLP row: m^2/s^2; re-check: 1/s)
  PixelVelocityY = 8,  ///< Eq. 10 (as x)
  Collision = 9,       ///< a signed distance below its margin (m)
  Terminal = 10,       ///< the approach's terminal pose/twist rows (m, rad, m/s, rad/s)
  Lookahead = 11,      ///< the hand-over row q(t_f1) + qd(t_f1) / k within the joint limits (rad)
  Numerical = 12,      ///< NaN or inf in an integration
  Process = 13,        ///< the worker process died or exceeded its time limit
  Exception = 14,      ///< planning threw (an input the planner refused for this node)
};
const char* to_string(FailureKind k) noexcept;
/// The kind named `name` (to_string's spelling); false if there is none.
bool from_string(std::string_view name, FailureKind& out) noexcept;

/// Structured account of why an entry is not usable: the first check that failed, in the phase
/// where it failed. Plain data; `empty()` (phase None) for usable entries. Solution content (inside
/// the database's content checksum). The free-text Entry::failure says the same in words.
///
///  - index: the joint index (0-based, as q[j] in the constraint names) for joint_position,
///    joint_velocity, joint_torque and lookahead; the collision pair's index in
///    collision::CollisionModel::pairs() for a re-check's or the tracking's collision; -1 otherwise
///    (an NLP collision row is per group: `constraint` names it).
///  - t: maneuver time (s, t = 0 at the start of the approach) where it failed; for an NLP row the
///    time of its via or camera point; NaN if none (a solver status without a violated row).
///  - value, bound: the constrained quantity there and the bound it exceeds, in the constraint's
///    units (the NLP row's own for NLP phases: e.g. squared for fov_pitch and pixel_velocity_*);
///    NaN if none.
///  - For kind solver_status, index, t, value, bound and constraint describe the worst row at the
///    point the solver returned (NaN and -1 if none is violated).
struct FailureRecord {
  FailurePhase phase = FailurePhase::None;
  FailureKind kind = FailureKind::None;
  std::int32_t index = -1;
  double t = std::numeric_limits<double>::quiet_NaN();
  double value = std::numeric_limits<double>::quiet_NaN();
  double bound = std::numeric_limits<double>::quiet_NaN();
  /// Ipopt ApplicationReturnStatus name of the phase's solve ("Maximum_Iterations_Exceeded"; a
  /// solve the global search stopped reads "User_Requested_Stop (stalled)"), for the NLP phases;
  /// empty otherwise.
  std::string solver_status;
  /// What exactly: the NLP row ("via[3].qd[2]"), the re-check's quantity ("qd[3]"), the joint's URDF
  /// name (tracking), the collision pair "a/b", or the worker's reason. May be empty.
  std::string constraint;

  bool empty() const noexcept { return phase == FailurePhase::None; }
  /// Field-wise equality (NaN equals NaN, so a stored record compares equal to its original).
  bool operator==(const FailureRecord& o) const noexcept;
};

/// One line for humans: "approach_recheck joint_velocity[3] at t=7.35 s: 1.52 beyond 1.48
/// (qd[3])", "approach solver_status Maximum_Iterations_Exceeded at t=15 s: -1.06 beyond 0
/// (terminal.position.x)"; "none" for an empty record.
std::string describe(const FailureRecord& r);

/// Inertial model of the Target the entry was planned for (mass kg, principal inertia kg m^2 about
/// its CoM in T). Not used by the synthesizer; carried for export and consistency checks.
struct TargetModel {
  double mass = std::numeric_limits<double>::quiet_NaN();
  Eigen::Vector3d principal_inertia = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
};

/// Rigidization spline as planned (Eqs. 11-15) with the start state it was planned from.
/// Control points (bspline.hpp, EndCondition::Rest): c_0 = q_start, c_1 = q_start + qd_start h / 3,
/// c_{i+1} = parameters(:, i-1) for i = 1..N_B, c_{N_B+2} = parameters(:, N_B-1); h = duration / N_B.
/// The planned final configuration is parameters(:, N_B-1), reached with zero velocity at `duration`.
struct RigidizationPlan {
  double duration = 0.0;       ///< t_f3 (s)
  Eigen::VectorXd q_start;     ///< planned joint positions at the start of rigidization (rad), n_joints
  Eigen::VectorXd qd_start;    ///< planned joint velocities there (rad/s), n_joints
  Eigen::MatrixXd parameters;  ///< free B-spline parameters, n_joints x N_B (rad)

  int num_joints() const noexcept { return static_cast<int>(parameters.rows()); }
  int num_parameters() const noexcept { return static_cast<int>(parameters.cols()); }
};

struct Entry {
  std::int64_t grid_index = -1;  ///< index in the planning grid (database primary key), -1 if none
  Eigen::VectorXd key;           ///< tumble-state key, KeySpec dimensions (SI)
  EntryStatus status = EntryStatus::NotSolved;
  std::uint64_t seed = 0;  ///< seed of the random choices that produced the entry

  // Totals over the phases (the per-phase records follow).
  double cost = std::numeric_limits<double>::quiet_NaN();                      ///< approach + rigidization cost
  double max_constraint_violation = std::numeric_limits<double>::quiet_NaN();  ///< max over phases
  std::int32_t solver_iterations = 0;                                          ///< sum over phases
  // Run statistics: how long this run took and where, not what it found. The database stores them
  // apart from the solution, outside the content checksum, so planning the same key twice gives
  // identical content (`db diff` says unchanged; `db diff --timings` lists these).
  double wall_time_s = std::numeric_limits<double>::quiet_NaN();  ///< whole entry, all starts (s)
  std::string host;  ///< machine that planned the entry (empty if not recorded)
  /// Why the entry is not usable, e.g. "approach: Maximum_Iterations_Exceeded ..." or "worker killed
  /// by signal 6 (Aborted)"; empty for usable entries. Solution content (inside the checksum).
  std::string failure;
  /// The same, structured (empty for usable entries). Solution content (inside the checksum).
  FailureRecord failure_record;

  SolveStats approach_stats, tracking_stats, rigidization_stats;
  MultiStartStats multistart;
  TargetModel target;

  PhaseTimes phases;
  SampledReference approach;  ///< references on [0, t_f1]
  SampledReference tracking;  ///< references on [t_f1, t_f2]
  RigidizationPlan rigidization;

  int num_joints() const noexcept { return rigidization.num_joints(); }

  /// Approach/tracking reference at maneuver time t (s): the approach samples for t < t_f1, the
  /// tracking samples for t_f1 <= t <= t_f2 (the phase boundary may carry a velocity step, e.g. the
  /// start of homing-in, so each phase is interpolated on its own). Result codes as
  /// SampledReference::evaluate. Allocation-free.
  Result reference(double t, ReferenceSample& out) const noexcept;
};

/// Every problem found in an entry, as messages naming the field and expected vs actual value.
/// All entries need a finite key of `key_size` values; usable entries also need consistent phase
/// times, valid references covering [0, t_f1] and [t_f1, t_f2] (within 1e-9 s), a rigidization
/// plan with duration t_f3, N_B >= 1, and finite values with num_joints rows everywhere.
/// Not real-time. The database's semantic validation uses it.
std::vector<std::string> find_problems(const Entry& entry, std::size_t key_size);

}  // namespace tumblegrasp::synthesizer
