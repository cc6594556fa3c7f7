#pragma once
/// \file
/// Solving a planner NLP with Ipopt: `solve(problem, initial_guess) -> (solution, stats)`, so that
/// later work can run many starts, warm-start from a neighbour and farm problems out to processes.
/// Ipopt 3.11 with MUMPS is not thread-safe: call this from one thread per process only.

#include <Eigen/Core>
#include <limits>
#include <string>

#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/rigidization.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"

namespace tumblegrasp::planner {

/// One Ipopt solve: what an entry stores of it (synthesizer::SolveStats: `solver_status` is
/// Ipopt's ApplicationReturnStatus kept in full, -199 before a solve; iterations; cost, the objective
/// at the returned point; max_constraint_violation, the largest bound violation of the constraints
/// there; wall_time_s) and the diagnostics the planner judges and explains it by.
struct IpoptStats : synthesizer::SolveStats {
  IpoptStats() noexcept {
    solver_status = -199;
    cost = 0.0;
    max_constraint_violation = 0.0;
    wall_time_s = 0.0;
  }
  std::string ipopt_status_name;  ///< e.g. "Solve_Succeeded", "Infeasible_Problem_Detected"
  std::string worst_constraint;   ///< name of the constraint with the largest violation
  int worst_row = -1;             ///< its row (constraint_names(), constraint_rows()), -1 if none violated
  double worst_value = std::numeric_limits<double>::quiet_NaN();  ///< g there (the row's units)
  double worst_bound = std::numeric_limits<double>::quiet_NaN();  ///< the bound it exceeds
  int function_evaluations = 0;                                   ///< eval_f / eval_g calls that recomputed
  int derivative_evaluations = 0;                                 ///< eval_grad_f / eval_jac_g calls that recomputed
  int hessian_evaluations = 0;  ///< eval_h calls (differenced: num_variables + 1 derivative evaluations each)
  /// Stopped by SolveWatch's stall rule; ipopt_status_name then ends in " (stalled)" and
  /// solver_status is User_Requested_Stop.
  bool stalled = false;
  /// Solve_Succeeded or Solved_To_Acceptable_Level.
  bool succeeded() const { return solver_status == 0 || solver_status == 1; }
};

/// What stops a solve besides its iteration and wall-time limits: the global search's rules for its
/// approaches (GlobalSearchSettings), checked once per Ipopt iteration.
struct SolveWatch {
  int stall_iterations = 0;  ///< the stall rule's window (GlobalSearchSettings::stall_iterations; 0: off)
};

struct SolveResult {
  Eigen::VectorXd x;       ///< the returned point (the last iterate if the solve failed)
  Eigen::VectorXd lambda;  ///< the constraints' multipliers there (for warm starts)
  IpoptStats stats;
};

/// Solves the approach NLP from `x0` with the scenario's solver settings (MUMPS, exact first
/// derivatives, the Hessian of the Lagrangian structured (ApproachProblem::structured_hessian), by
/// forward differences of them, Gauss-Newton + SR1 or L-BFGS as `settings.hessian` says, the
/// wall-time limit enforced between iterations). `log_file`, if not
/// empty, receives Ipopt's iteration log.
/// `lambda0`, if given (num_constraints() entries, e.g. a neighbouring solve's multipliers), starts
/// Ipopt from that dual point too (warm_start_init_point, mu_init = settings.warm_start_mu_init).
/// `watch`, if given, may stop the solve early (IpoptStats::stalled).
SolveResult solve(ApproachProblem& problem, const Eigen::VectorXd& x0, const PlannerSettings& settings,
                  const std::string& log_file = "", const Eigen::VectorXd* lambda0 = nullptr,
                  const SolveWatch* watch = nullptr);

/// Solves the rigidization NLP from `x0` with `settings` as given (plan_entry passes
/// PlannerSettings::for_rigidization(): planner.rigidization.hessian and .ipopt_options over the
/// solver's); HessianMode::Structured uses RigidizationProblem::structured_hessian.
SolveResult solve(RigidizationProblem& problem, const Eigen::VectorXd& x0, const PlannerSettings& settings,
                  const std::string& log_file = "", const Eigen::VectorXd* lambda0 = nullptr);

/// The Hessian of the Lagrangian obj_factor f(x) + lambda^T g(x) as the `difference` mode gives it to
/// Ipopt: forward differences (step 1e-6 max(1, |x_i|)) of the exact gradient, symmetrized
/// (num_variables() square). The approach's collision rows are differenced with the pairs they
/// computed at x frozen (collision::FrozenGroup: at each step no GJK, each separated pair's closest
/// points re-found from the frozen ones). Throws Error if an evaluation fails.
Eigen::MatrixXd difference_hessian(ApproachProblem& problem, const Eigen::VectorXd& x, double obj_factor,
                                   const Eigen::VectorXd& lambda);
Eigen::MatrixXd difference_hessian(RigidizationProblem& problem, const Eigen::VectorXd& x, double obj_factor,
                                   const Eigen::VectorXd& lambda);

/// The failure record of a phase whose solve is not usable (plan_entry): kind solver_status with the
/// status name when `stats` is not Solve_Succeeded / Solved_To_Acceptable_Level, otherwise (a
/// converged point violating a row by more than kMaxViolation) the worst row's kind; index and t
/// from `rows[stats.worst_row]`, value and bound from the stats, `constraint` the row's name.
synthesizer::FailureRecord solve_failure(synthesizer::FailurePhase phase, const IpoptStats& stats,
                                         const std::vector<ConstraintRow>& rows);

/// Largest bound violation of g against [lower, upper], and the index where it occurs (-1 if none).
double max_violation(const Eigen::VectorXd& g, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                     int* where = nullptr);

}  // namespace tumblegrasp::planner
