#pragma once
/// \file
/// Planning one tumble state end to end: the approach NLP, the tracking phase and the rigidization
/// NLP in sequence, assembled into a database entry with an honest status.
///
/// Status of the entry (synthesizer::EntryStatus):
///  - Optimal: both NLPs returned Solve_Succeeded, tracking kept every limit, and the re-check below
///    passed; Acceptable: the same with an NLP at Solved_To_Acceptable_Level;
///  - Infeasible: an NLP reported Infeasible_Problem_Detected, tracking left a limit, or the re-check
///    failed (the phase and constraint are named in `PlanResult::failure`, and as a structured
///    synthesizer::FailureRecord in `PlanResult::failure_record` = Entry::failure_record);
///  - SolverFailed: any other solver outcome (iteration or time limit, restoration failure, an
///    evaluation error) or a converged point whose violation exceeds kMaxViolation.
/// Later phases are not run after a failed one; an unusable entry carries no trajectory.
///
/// Starts: with planner.starts = N > 1 the three phases run from quick_starts (the first N IK
/// branches of the global search's start list, search_starts: ApproachProblem::initial_guesses(N),
/// each blend that penetrates a collision shape replaced by an OMPL path) in order until one start
/// gives a usable entry (a fallback for one key, plan-one --first-usable: the first usable start wins, not
/// the cheapest; plan_global below is the grid generator's global search). The entry's multistart
/// record says how many were tried and which one was stored; its solver_iterations and wall time
/// cover all of them.
/// Without a usable start the first start's record is kept and `failure` lists every start's reason.
///
/// Re-check: the approach and rigidization trajectories are evaluated again at 10x the via-point
/// density (plus the end points) and every limit must hold there within kRecheckTolerance: the
/// URDF's joint position, velocity and torque limits, and in the approach the FOV band, the depth
/// and the pixel-velocity bounds as configured. The NLP imposes them at its via points with room to
/// spare (planner.position_margin, velocity/torque fractions, camera.via_margin_fraction), which is
/// what lets them hold in between.

#include <Eigen/Core>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "tumblegrasp/planner/rigidization.hpp"
#include "tumblegrasp/planner/scenario.hpp"
#include "tumblegrasp/planner/solve.hpp"
#include "tumblegrasp/planner/tracking.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"

namespace tumblegrasp::planner {

/// Largest constraint violation a usable phase may have (constraint units: m, rad, rad/s, N m, 1/s).
inline constexpr double kMaxViolation = 1e-6;
/// Largest violation of a via-point limit between the via points (re-check at 10x density).
inline constexpr double kRecheckTolerance = 1e-6;

/// A starting point from another solution (a neighbouring tumble state): the approach and
/// rigidization parameters, optionally with the constraints' multipliers. With multipliers the
/// solves use Ipopt's warm-start point (planner.solver.warm_start_mu_init); without, a plain primal
/// start. Vectors of the wrong size are ignored (that phase starts from its own initial guess).
struct WarmStart {
  Eigen::VectorXd approach_x, approach_lambda;
  Eigen::VectorXd rigidization_x, rigidization_lambda;
};

/// One start of a search: where it came from and its point (approach parameters at least; a
/// neighbour's or a warm start's multipliers and rigidization parameters when it has them).
struct SearchStart {
  synthesizer::StartKind kind = synthesizer::StartKind::IkBranch;
  WarmStart warm;
  std::int64_t source = -1;  ///< IK branch index (branches, perturbations) or neighbour grid index
};

struct PlanOptions {
  /// Receives one line per step ("approach: Solve_Succeeded, 35 iterations, ..."); may be empty.
  std::function<void(const std::string&)> progress;
  /// If not empty, Ipopt's iteration logs are written to <log_prefix>approach.log and
  /// <log_prefix>rigidization.log (the first start), <log_prefix>start2.approach.log, ... (the others).
  std::string log_prefix;
  /// Spacing of the stored approach reference samples (s).
  double approach_sample_step = 0.1;
  /// If set, the first start: the three phases run from it before the deterministic starts.
  const WarmStart* warm_start = nullptr;
  /// If set, no NLP solve runs past it: each solve's wall-time limit is the smaller of the
  /// scenario's (planner.solver.max_wall_time_s) and the time left, checked between Ipopt
  /// iterations, and no start of a search begins after it. A solve cut by it ends unconverged, so
  /// its start is not usable.
  std::optional<std::chrono::steady_clock::time_point> deadline;
};

/// Result of re-checking a phase at a finer density than its via points.
struct Recheck {
  int samples = 0;
  double max_violation = 0.0;  ///< largest excess over a bound (constraint units), 0 if none
  std::string worst;           ///< e.g. "approach t=7.35 s: qd[3]" (empty if none)
  /// The same, structured: phase approach_recheck / rigidization_recheck, the kind, joint or
  /// collision pair index, t, the value and the bound it exceeds, `constraint` e.g. "qd[3]" or the
  /// pair "a/b" (empty if none).
  synthesizer::FailureRecord worst_record;
};

/// Why the global search stopped a start after its approach converged (StartRecord::pruned).
enum class PruneKind {
  None,       ///< not stopped: the start ran to its end
  Duplicate,  ///< its converged approach repeats an earlier start's (PruneRecord::start)
  CannotWin,  ///< its approach cost is at least the best usable entry's so far (costs are >= 0)
};

/// A prune reason, structured: its kind and what it names. Plain data; `empty()` (kind None) for a
/// start that was not stopped.
struct PruneRecord {
  PruneKind kind = PruneKind::None;
  int start = 0;      ///< Duplicate: the earlier start's number (1-based)
  double cost = 0.0;  ///< CannotWin: the approach's cost
  double best = 0.0;  ///< CannotWin: the best usable entry's cost so far
  bool empty() const noexcept { return kind == PruneKind::None; }
};

/// The reason in words: "duplicate of start K", "approach cost C >= best B" (C and B as an
/// std::ostream prints them by default), or "" for kind None.
std::string to_string(const PruneRecord& record);

/// What one start of a search ended with.
struct StartRecord {
  synthesizer::StartKind kind = synthesizer::StartKind::IkBranch;
  std::int64_t source = -1;
  synthesizer::EntryStatus status = synthesizer::EntryStatus::NotSolved;
  double cost = 0.0;  ///< approach + rigidization (NaN if a phase did not run)
  std::int32_t iterations = 0;
  double wall_time_s = 0.0;
  std::string failure;
  synthesizer::FailureRecord failure_record;  ///< the same, structured (empty if usable)
  /// Why the global search stopped this start after its approach converged (status NotSolved);
  /// empty if it ran to its end.
  PruneRecord pruned;
  /// The stall rule stopped its approach (IpoptStats::stalled; GlobalSearchSettings::stall_iterations).
  bool stalled = false;
  /// Tracking met a joint's rate limit and the approach was solved again with the tracking rows
  /// (planner.approach.tracking_rows: repair); the result is the repaired one's (pruned if it could
  /// not win), or the first failure's with the repair's appended if the repair failed (`stalled` is
  /// the first approach's either way).
  bool tracking_repaired = false;
};

struct PlanResult {
  synthesizer::Entry entry;
  std::vector<StartRecord> starts;     ///< every start run, in order
  SolveResult approach, rigidization;  ///< full solver records (x empty if the phase was not run)
  TrackingResult tracking;
  Recheck approach_recheck, rigidization_recheck;
  std::string failure;             ///< why the entry is not usable (empty when it is)
  PruneRecord pruned;              ///< why the global search stopped this start early (StartRecord::pruned)
  bool tracking_repaired = false;  ///< StartRecord::tracking_repaired
  /// After a repair that tracked within the limits (or that the search pruned): the first
  /// approach's parameters and iterations, which the global search counts as the start's minimum
  /// (`approach` is the repair's solve). Empty / 0 otherwise.
  Eigen::VectorXd first_approach_x;
  int first_approach_iterations = 0;
  /// The same, structured (Entry::failure_record): the record of the start whose entry is kept.
  synthesizer::FailureRecord failure_record;
};

/// Plans tumble key `omega_T0` (Target body rate at t = 0 in T, rad/s) for `scenario`, storing it
/// under `grid_index`. Deterministic: same scenario, key and seed give a bit-identical entry.
/// Throws Error only for unusable input (non-finite key, models that do not fit the planner); every
/// solver outcome is recorded in the entry instead.
PlanResult plan_entry(const Scenario& scenario, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                      std::int64_t grid_index, const PlanOptions& options = {});

/// The seed of grid node `grid_index` under global seed `global_seed` (splitmix64 of
/// global_seed + (grid_index + 1) * 0x9E3779B97F4A7C15): the planner.seed a node is planned with,
/// so each node's IK restarts and perturbations are its own and do not depend on the order or the
/// process that plans it. Stored as Entry::seed.
std::uint64_t node_seed(std::uint64_t global_seed, std::int64_t grid_index);

/// The global search's starts for one key (planner.global_search.starts = S of them): the distinct
/// IK branches of the pre-grasp pose (ApproachProblem::pregrasp_configurations, nearest q_in
/// first), then seeded perturbations of them in turn (perturbed_guess with
/// global_search.perturbation, from a stream seeded by planner.seed). With collision checking, an
/// IK branch whose blend penetrates a shape (a pair's signed distance < 0 at 10x the via points,
/// against the moving Target and base) becomes an OMPL joint-space path around the shapes to the
/// same branch (StartKind::PlannedPath; docs/collision.md, "OMPL seeds"); if OMPL finds none, the
/// blend stays. Deterministic (bit-identical in any process).
std::vector<SearchStart> search_starts(const Scenario& scenario, const ScenarioModels& models,
                                       const Eigen::Vector3d& omega_T0);

/// plan_entry's deterministic starts for one key: the first planner.starts IK branches of the
/// pre-grasp pose as search_starts makes them (the same OMPL replacement of a blend that penetrates
/// a shape, the same seeds), without the perturbations; fewer if the IK has fewer branches.
/// Deterministic. Throws Error(Usage) for planner.starts < 1.
std::vector<SearchStart> quick_starts(const Scenario& scenario, const ScenarioModels& models,
                                      const Eigen::Vector3d& omega_T0);

/// The global search: the starts run in order (approach, tracking, rigidization and the re-checks)
/// and the cheapest usable entry is kept (ties: the earlier start). With planner.global_search:
///  - prune: a start whose converged approach repeats an earlier start's (duplicate_tolerance) or
///    costs at least the best usable entry so far stops there (it cannot win: costs are >= 0);
///  - iteration_factor: after the first converged approach, later approaches are capped at that
///    many times the most iterations a converged approach took;
///  - stall_iterations: an approach stuck far from feasibility for that many iterations is stopped
///    (GlobalSearchSettings::stall_iterations);
///  - min_starts < starts: after min_starts starts the search stops once the Bayesian estimate of
///    the number of approach minima (Boender and Rinnooy Kan: w (n - 1) / (n - w - 2) after n
///    converged approaches that found w distinct ones, n >= w + 3) is below w + 0.5.
/// All of it depends on the starts' results alone, so the entry is the same in any process.
/// Its multi-start record counts the starts run, the usable ones, the winner and its kind, and the
/// distinct local minima (usable costs clustered: a cost more than minima_tolerance relative above
/// a cluster's lowest starts a new one). Without a usable start the first start's record is kept
/// with every start's reason in `failure`. Throws Error(Usage) for an empty start list or a
/// non-finite key.
PlanResult plan_global(const Scenario& scenario, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                       std::int64_t grid_index, const std::vector<SearchStart>& starts,
                       const PlanOptions& options = {});

/// The entry to store when a further search (e.g. from the neighbours' solutions) produced
/// `candidate` for a node that holds `stored`: nullopt unless the candidate is better (usable beats
/// unusable, then the lower cost); otherwise the candidate with the two searches' records combined
/// (starts, usable starts and iterations added, the winner numbered after the stored search's
/// starts, the candidate's minima that differ from the stored cost added).
std::optional<synthesizer::Entry> improved_entry(const synthesizer::Entry& stored, const synthesizer::Entry& candidate,
                                                 double minima_tolerance);

/// The warm start a stored entry gives (for any tumble key of the same scenario): the approach
/// parameters fitted (least squares, exact for an entry of the same settings) to its stored joint
/// samples; no multipliers (entries do not store them). The rigidization starts from its own initial
/// guess (it depends on this plan's grasp state, not the neighbour's).
/// Throws Error if the entry has no trajectory or its joint count differs from the chaser's.
WarmStart warm_start_from_entry(const Scenario& scenario, const ScenarioModels& models,
                                const synthesizer::Entry& entry);

/// The warm start a plan's own solves give (parameters and multipliers of both NLPs).
WarmStart warm_start_from_result(const PlanResult& result);

/// The rigidization's start: the chaser and Target state at the end of tracking (the grasp).
RigidizationStart rigidization_start(const TrackingFinalState& end_of_tracking);

/// Re-checks an approach solution x at `density` times the via points of the problem: the joints
/// against the URDF's nominal limits, the camera constraints, and (if `models` has a collision
/// model) every checked pair's signed distance against half its NLP margin; the worst excess is
/// named by phase, time and constraint (for a collision: the pair, its group and its distance).
Recheck recheck_approach(const ApproachProblem& problem, const Eigen::VectorXd& x, const dynamics::Model& chaser,
                         const PlannerSettings& settings, int density = 10, const ScenarioModels* models = nullptr);
/// The same on an already integrated approach.
Recheck recheck_approach(const ApproachTrajectory& trajectory, const dynamics::Model& chaser,
                         const PlannerSettings& settings, int density = 10, const ScenarioModels* models = nullptr);

}  // namespace tumblegrasp::planner
