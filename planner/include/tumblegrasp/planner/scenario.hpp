#pragma once
/// \file
/// Scenario configuration: the chaser and target models, their initial placement and the phase
/// durations. A YAML (or JSON) file validated against schemas/scenario.schema.json; every error
/// names the file, the field and what was expected.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "tumblegrasp/collision/collision.hpp"
#include "tumblegrasp/dynamics/model.hpp"
#include "tumblegrasp/dynamics/target.hpp"

namespace tumblegrasp::planner {

/// When the approach NLP holds the tracking law's predicted joint rates (PhaseSettings::tracking_rows).
enum class TrackingRows {
  None,    ///< never
  Repair,  ///< in a second solve, from the converged approach, after tracking met a joint's rate limit
  Always,  ///< in every approach solve (a prediction in every evaluation: docs/planner.md has the cost)
};

/// Discretization of one NLP phase.
struct PhaseSettings {
  int free_parameters = 6;      ///< N_B per joint
  int via_points = 15;          ///< k
  int integration_steps = 150;  ///< base-attitude integration steps over the phase
  /// Instants t_c = c t_f1 / camera_points (c = 1..camera_points) where the camera constraints of
  /// Eqs. 8-10 hold (approach only; 0 = at the via points). A multiple of via_points dividing
  /// integration_steps: the camera view changes faster between via points than the joints do.
  int camera_points = 0;
  /// Weight (W^2 s^3 / rad^2) of the integral of |qdd|^2 added to the energy cost as a tie-breaker
  /// (rigidization only): the energy cost alone is minimized by every
  /// constant-power profile, a flat valley in which Ipopt does not converge.
  double acceleration_weight = 0.0;
  /// Gauss-Legendre points per knot span of the cost quadrature (1..64): the rule integrates the
  /// cost and its derivatives; too few let the optimizer place the power between the points.
  int cost_points_per_span = 8;
  /// Approach only (docs/planner.md, "Tracking rows"): when the approach NLP has the tracking rows.
  /// Each holds, for one joint j, the soft maximum over the tracking phase of |qd_j| / qd_max_j
  /// within tracking_rate_fraction, qd_j the tracking law's rates predicted from the approach's end
  /// state (t_f1), qd_max_j the URDF's velocity limit, which tracking is checked against.
  TrackingRows tracking_rows = TrackingRows::None;
  double tracking_rate_fraction = 0.95;   ///< in (0, 1]: room for the prediction's error
  double tracking_prediction_step = 0.1;  ///< s, > 0: the prediction's RKMK4 step (tracking itself: tracking_step)
};

/// How Ipopt obtains the Hessian of the Lagrangian.
enum class HessianMode {
  /// Forward differences of the exact first derivatives (one gradient + Jacobian evaluation per
  /// variable and iteration): Newton steps, converges where L-BFGS stalls.
  Difference,
  /// Ipopt's limited-memory BFGS approximation: cheap iterations, slow final convergence.
  LimitedMemory,
  /// Gauss-Newton for the least-squares cost (2 J_r^T J_r) plus a symmetric-rank-one estimate of
  /// the constraints' curvature: no evaluation beyond the first derivatives Ipopt asks for.
  GaussNewton,
  /// The problem's own (ApproachProblem / RigidizationProblem::structured_hessian): the exact second
  /// derivatives of each instant's cost integrand and rows in its local state, chained through the
  /// spline basis and the attitude sensitivity. The approach's adds the attitude's second-order
  /// sensitivity (exact up to forward differences); the rigidization's leaves it out.
  Structured,
};

/// The global search per grid node (schema section `planner.global_search`; see global_search.hpp).
struct GlobalSearchSettings {
  int starts = 16;  ///< S, the most starts: IK branches first, then perturbations of them
  /// The fewest starts before the stopping rule may end the search (plan_global); = starts runs
  /// every start.
  int min_starts = 6;
  /// Stop a start whose converged approach repeats an earlier start's (parameters within
  /// duplicate_tolerance) or costs at least the best usable entry so far: it cannot win.
  bool prune = true;
  double duplicate_tolerance = 1e-4;  ///< rad, max norm of the approach parameters' difference
  /// A start's approach iteration cap after the first converged one: this many times the most
  /// iterations a converged approach took (at least 30, at most planner.solver.max_iter); 0: none.
  double iteration_factor = 3.0;
  /// A start's approach is stopped (User_Requested_Stop, IpoptStats::stalled) once its primal
  /// infeasibility (Ipopt's own measure, as its intermediate callback reports it: the scaled rows
  /// and slacks) has stayed above kStallInfeasibility for this many iterations without falling
  /// below half of its best value before them (from iteration 1: the start point is not the
  /// solve's progress), and is not below half of its value this many iterations ago: a start stuck
  /// far from feasibility, with growing regularization and tiny steps, that would otherwise run to
  /// the iteration cap; 0: never. Applies to plan_global's
  /// approaches (generate, plan-one --global, the neighbour sweep, refine without the cold start
  /// behind its warm one); plan_entry's starts and the rigidization are not watched.
  int stall_iterations = 50;
  static constexpr double kStallInfeasibility = 1e-2;  ///< the stall rule's floor (Ipopt's measure)
  double perturbation = 0.15;      ///< rad, scale of the perturbations (ApproachProblem::perturbed_guess)
  double minima_tolerance = 1e-4;  ///< relative: usable costs closer than this are one local minimum
  int max_sweeps = 3;              ///< neighbour-consistency sweeps after the pass
  double sweep_tolerance = 1e-3;   ///< relative: a sweep converges when no node improves by more
};

/// Everything the planner needs beyond the models (schema section `planner`).
struct PlannerSettings {
  std::uint64_t seed = 1;
  /// Initial guesses tried per tumble state (ApproachProblem::initial_guesses order, an OMPL path
  /// where a blend penetrates a collision shape: plan_entry) until one gives
  /// a usable entry: the lowest-cost approach can end where the tracking law meets a joint limit
  /// that another branch of the IK avoids.
  int starts = 1;
  PhaseSettings approach, rigidization;
  double pregrasp_standoff = 0.10;    ///< m, behind G along -z_G at t_f1
  double homing_duration = 2.0;       ///< s, constant-velocity homing at the start of tracking
  double tracking_step = 0.01;        ///< s, inverse differential kinematics step
  double position_margin = 0.0;       ///< rad, kept from each joint position limit
  double velocity_fraction = 1.0;     ///< of each URDF velocity limit
  double torque_fraction = 1.0;       ///< of each URDF effort limit
  double pitch_mid = 0.0;             ///< rad, phi_e_mid (Eq. 8)
  double pitch_delta = 0.0;           ///< rad, phi_e_delta (Eq. 8)
  double pixel_velocity_max_x = 0.0;  ///< 1/s (Eq. 9)
  double pixel_velocity_max_y = 0.0;  ///< 1/s (Eq. 10)
  /// Fraction of pitch_delta and of the pixel-velocity bounds the NLP keeps free at its via points,
  /// so that the nominal bounds also hold between them (the joint limits have position_margin and
  /// the velocity/torque fractions for the same purpose).
  double camera_margin = 0.05;
  double tol = 1e-8;
  double constr_viol_tol = 1e-8;
  double acceptable_tol = 0.0;       ///< Ipopt's acceptable_tol (0: Ipopt's default, 1e-6)
  int acceptable_iter = 15;          ///< Ipopt's acceptable_iter
  double warm_start_mu_init = 1e-4;  ///< barrier parameter of a warm start from a neighbour's multipliers
  int max_iter = 300;
  double max_wall_time = 120.0;  ///< s, enforced through Ipopt's intermediate callback
  int print_level = 0;
  HessianMode hessian = HessianMode::Difference;  ///< the bundled default scenario chooses Structured
  /// `difference` only: the differenced Hessian is recomputed every this many Ipopt iterations and
  /// updated in between by symmetric-rank-one steps from the change of the exact Lagrangian
  /// gradient (no extra evaluations). 1 = a differenced Hessian at every iteration.
  int hessian_refresh = 1;
  /// hessian_refresh of a warm start with a neighbour's multipliers (Ipopt's warm-start point):
  /// started next to the solution, the SR1 updates are good steps and halve the Hessians that are
  /// differenced (measured in docs/planner.md, "Warm starts"). Cold starts keep hessian_refresh:
  /// from far away the lagged Hessian costs the worst key more than it saves.
  int warm_start_hessian_refresh = 2;
  /// Further Ipopt options, passed as given (schema `planner.solver.ipopt_options`): name -> value
  /// as text; the value's type (string, integer, number) is the option's registered type.
  std::map<std::string, std::string> ipopt_options;
  /// planner.rigidization.hessian: the rigidization's Hessian (absent: `hessian`). The bundled
  /// scenarios choose Structured (docs/planner.md, "Hessian options").
  std::optional<HessianMode> rigidization_hessian;
  /// planner.rigidization.ipopt_options: Ipopt options of the rigidization's solve, over
  /// ipopt_options (same form).
  std::map<std::string, std::string> rigidization_ipopt_options;
  GlobalSearchSettings global_search;

  /// The settings the rigidization's solve uses: rigidization_hessian and
  /// rigidization_ipopt_options applied over hessian and ipopt_options.
  PlannerSettings for_rigidization() const;
};

/// Joint limits as the planner imposes them: the URDF position limits less a margin, the velocity and
/// effort limits times fractions (rad, rad/s, N m; one entry per joint).
struct JointLimits {
  Eigen::VectorXd q_lo, q_hi, qd_max, tau_max;
};
/// [q_min + position_margin, q_max - position_margin], qd_max velocity_fraction, tau_max torque_fraction.
JointLimits joint_limits(const dynamics::Model& model, double position_margin, double velocity_fraction,
                         double torque_fraction);
/// The limits of planner.limits (position_margin, velocity_fraction, torque_fraction): what the
/// approach and rigidization NLPs, the tracking law's saturation and the sampling-based seed keep.
JointLimits planner_joint_limits(const dynamics::Model& model, const PlannerSettings& ps);

/// One key dimension of the planning grid (schema section `grid`), in rad/s.
struct GridAxis {
  double lower = 0.0, upper = 0.0;
  std::int64_t count = 1;
};

struct Scenario {
  std::string source;  ///< where it came from (file path, or "<embedded default>")
  std::string text;    ///< the full text, as read (stored with every database)
  /// The model files it names, read when the scenario was loaded: path as written -> text. With
  /// `text` this makes a scenario a self-contained bundle (a database stores all of it).
  std::map<std::string, std::string> files;
  /// Path as written -> where it was read from (for error messages).
  std::map<std::string, std::string> file_sources;

  std::string name;
  std::string chaser_urdf;         ///< as written in the file
  std::string end_effector_frame;  ///< frame E
  std::string target_urdf;         ///< as written in the file
  std::string grasp_frame;         ///< frame G

  dynamics::SE3 H_IB0;                                        ///< base pose at t = 0
  Eigen::VectorXd q_init;                                     ///< q_1in (rad)
  dynamics::SE3 H_IT0;                                        ///< target pose at t = 0
  Eigen::Vector3d target_velocity = Eigen::Vector3d::Zero();  ///< target CoM velocity in I (m/s)

  double t_approach = 0.0;       ///< t_f1 (s)
  double t_tracking = 0.0;       ///< t_f2 - t_f1 (s)
  double t_rigidization = 0.0;   ///< t_f3 (s)
  double max_tumble_rate = 0.0;  ///< rad/s
  /// The planning grid of the Target's body rate at t = 0 (omega_x, omega_y, omega_z in T); empty
  /// if the scenario has no `grid` section (plan-one needs none, generate does).
  std::vector<GridAxis> grid;

  PlannerSettings planner;
  /// The optional `collision` section: without it `collision.enabled` is false (no pair is
  /// checked), with it true unless it says `enabled: false`; margins default to 0.05 m (Target,
  /// bus) and 0.02 m (arm links).
  collision::CollisionSettings collision;
};

/// The models a scenario names, loaded and cross-checked against it.
struct ScenarioModels {
  dynamics::Model chaser;
  int end_effector_frame = -1;  ///< index in chaser.frames
  dynamics::TargetModel target;
  int grasp_frame = -1;  ///< index in target.frames
  /// Shapes and checked pairs (Scenario::collision); null when collision checking is off.
  std::shared_ptr<const collision::CollisionModel> collision;
};

/// Returns the text of a model file named in a scenario (path as written); throws `Error`.
/// Second value: where it was read from, for error messages.
using FileResolver = std::function<std::pair<std::string, std::string>(const std::string& path)>;

/// Reads and validates a scenario file; model paths resolve relative to the file's directory.
/// Throws `Error` naming the file and the field.
Scenario load_scenario_file(const std::string& path);

/// Validates scenario text; `source` names it in errors, `resolve` reads the model files it names.
Scenario parse_scenario(const std::string& text, const std::string& source, const FileResolver& resolve);

/// Rebuilds a scenario from a stored bundle (its text and model files, e.g. from a database).
Scenario scenario_from_bundle(const std::string& text, const std::string& source,
                              const std::map<std::string, std::string>& files);

/// A stable signature of the scenario bundle (text and model files): "fnv1a64:<16 hex digits>".
/// Databases record it; a reader compares it with what the caller expects.
std::string scenario_signature(const Scenario& scenario);

/// The Target's state at t = 0 for tumble key `omega_T0` (its body rate in T, rad/s): the
/// scenario's initial pose and CoM velocity. The one place every phase starts the Target from.
dynamics::TargetState target_initial_state(const Scenario& scenario, const Eigen::Vector3d& omega_T0);

/// The bundled default scenario (models/default_scenario.yaml, compiled into the library).
Scenario default_scenario();

/// Loads the chaser and target models and checks the scenario against them (frames exist, q_init
/// has one entry per joint and lies within the joint limits; with collision checking on, the
/// collision shapes are supported and the allowed pairs name existing links or shapes).
ScenarioModels load_models(const Scenario& scenario);

/// The scenario's JSON schema (schemas/scenario.schema.json, compiled in).
const std::string& scenario_schema_text();

}  // namespace tumblegrasp::planner
