#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>

#include <chrono>
#include <sstream>

#include "ipopt_options.hpp"
#include "problem_tnlp.hpp"
#include "tumblegrasp/planner/solve.hpp"

namespace tumblegrasp::planner {

double max_violation(const Eigen::VectorXd& g, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper, int* where) {
  double worst = 0.0;
  if (where) *where = -1;
  for (Eigen::Index i = 0; i < g.size(); ++i) {
    const double v = !std::isfinite(g[i]) ? INFINITY : std::max({lower[i] - g[i], g[i] - upper[i], 0.0});
    if (v > worst) {
      worst = v;
      if (where) *where = static_cast<int>(i);
    }
  }
  return worst;
}

namespace {

const char* status_name(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded: return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level: return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected: return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small: return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates: return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop: return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found: return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded: return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed: return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation: return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded: return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom: return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition: return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option: return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected: return "Invalid_Number_Detected";
    case Ipopt::Unrecoverable_Exception: return "Unrecoverable_Exception";
    case Ipopt::NonIpopt_Exception_Thrown: return "NonIpopt_Exception_Thrown";
    case Ipopt::Insufficient_Memory: return "Insufficient_Memory";
    case Ipopt::Internal_Error: return "Internal_Error";
  }
  return "Unknown_Status";
}

// A warm start with the neighbour's multipliers: Ipopt's warm-start point with small pushes off the
// bounds and a small barrier parameter, so the iterate starts where the neighbour ended.
void set_warm_start_options(Ipopt::OptionsList& o, const PlannerSettings& s) {
  o.SetStringValue("warm_start_init_point", "yes");
  o.SetNumericValue("warm_start_bound_push", 1e-6);
  o.SetNumericValue("warm_start_bound_frac", 1e-6);
  o.SetNumericValue("warm_start_slack_bound_push", 1e-6);
  o.SetNumericValue("warm_start_slack_bound_frac", 1e-6);
  o.SetNumericValue("warm_start_mult_bound_push", 1e-6);
  o.SetNumericValue("mu_init", s.warm_start_mu_init);
}

template <typename Problem>
SolveResult solve_impl(Problem& problem, const Eigen::VectorXd& x0, const PlannerSettings& s,
                       const std::string& log_file, const Eigen::VectorXd* lambda0, const SolveWatch* watch) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  auto& o = *app->Options();
  o.SetIntegerValue("print_level", s.print_level);
  if (s.print_level >= 5) o.SetStringValue("print_timing_statistics", "yes");
  o.SetStringValue("sb", "yes");
  const bool exact_hessian = s.hessian != HessianMode::LimitedMemory;
  o.SetStringValue("hessian_approximation", exact_hessian ? "exact" : "limited-memory");
  o.SetStringValue("linear_solver", "mumps");
  o.SetNumericValue("tol", s.tol);
  o.SetNumericValue("constr_viol_tol", s.constr_viol_tol);
  o.SetIntegerValue("max_iter", s.max_iter);
  o.SetStringValue("mu_strategy", "adaptive");
  o.SetStringValue("jac_c_constant", "no");
  if (s.acceptable_tol > 0.0) {
    o.SetNumericValue("acceptable_tol", s.acceptable_tol);
    o.SetIntegerValue("acceptable_iter", s.acceptable_iter);
  }
  const bool warm = lambda0 && lambda0->size() == problem.num_constraints();
  if (warm) set_warm_start_options(o, s);
  // The energy cost spans orders of magnitude across tumble states (1e-7 to 1 W^2 s); scale it to
  // about 1 at the start so Ipopt's tolerances mean the same for every state. Costs below
  // kCostFloor (1 mW held for 1 s) are not scaled up further: near rest the cost is quartic in the
  // motion, and scaling a 1e-14 W^2 s start to 1 would ask Ipopt for a dual residual of 1e-22.
  {
    constexpr double kCostFloor = 1e-6;  // W^2 s
    double f0 = 0.0;
    Eigen::VectorXd g0;
    problem.evaluate(x0, false, f0, g0, nullptr, nullptr);
    if (std::isfinite(f0) && f0 > 0.0) o.SetNumericValue("obj_scaling_factor", 1.0 / std::max(f0, kCostFloor));
  }
  // The scenario's own Ipopt options last, so they override the settings above; the scenario
  // checked them when it loaded.
  for (const auto& [name, value] : s.ipopt_options)
    if (!detail::set_ipopt_option(o, name, value))
      throw Error("planner.solver.ipopt_options: Ipopt refused option '" + name + "' = '" + value + "'",
                  ErrorKind::Data);
  if (!log_file.empty()) app->OpenOutputFile(log_file, Ipopt::J_ITERSUMMARY);
  SolveResult result;
  // Initialize("") so that a stray ./ipopt.opt is never read.
  Ipopt::ApplicationReturnStatus st = app->Initialize("");
  auto* raw = new detail::ProblemTNLP<Problem>(problem, x0, warm ? lambda0 : nullptr, s.max_wall_time, s.hessian,
                                               warm ? s.warm_start_hessian_refresh : s.hessian_refresh, watch);
  Ipopt::SmartPtr<Ipopt::TNLP> nlp = raw;
  if (st == Ipopt::Solve_Succeeded) st = app->OptimizeTNLP(nlp);
  result.stats.solver_status = static_cast<int>(st);
  result.stats.ipopt_status_name = status_name(st);
  result.stats.stalled = raw->stalled_;
  if (raw->stalled_) result.stats.ipopt_status_name += " (stalled)";
  result.stats.iterations = raw->iterations_;
  result.stats.wall_time_s = raw->elapsed();
  result.stats.function_evaluations = raw->f_evals_;
  result.stats.derivative_evaluations = raw->d_evals_;
  result.stats.hessian_evaluations = raw->hessian_evals_;
  result.x = raw->x_final_.size() == x0.size() ? raw->x_final_ : x0;
  result.lambda = raw->lambda_final_;
  // Re-evaluate at the returned point so the statistics describe exactly what is returned.
  Eigen::VectorXd g, lo, hi;
  problem.evaluate(result.x, false, result.stats.cost, g, nullptr, nullptr);
  problem.constraint_bounds(lo, hi);
  int worst = -1;
  result.stats.max_constraint_violation = max_violation(g, lo, hi, &worst);
  if (worst >= 0) {
    const auto w = static_cast<Eigen::Index>(worst);
    result.stats.worst_constraint = problem.constraint_names()[static_cast<size_t>(worst)];
    result.stats.worst_row = worst;
    result.stats.worst_value = g[w];
    result.stats.worst_bound = g[w] < lo[w] ? lo[w] : g[w] > hi[w] ? hi[w] : std::numeric_limits<double>::quiet_NaN();
  }
  return result;
}

}  // namespace

Eigen::MatrixXd difference_hessian(ApproachProblem& problem, const Eigen::VectorXd& x, double obj_factor,
                                   const Eigen::VectorXd& lambda) {
  Eigen::MatrixXd H;
  ApproachProblem::Workspace ws(problem);
  if (!detail::difference_hessian_impl(problem, ws, x, obj_factor, lambda, H))
    throw Error("difference_hessian: the approach evaluation failed or was not finite", ErrorKind::Data);
  return H;
}

Eigen::MatrixXd difference_hessian(RigidizationProblem& problem, const Eigen::VectorXd& x, double obj_factor,
                                   const Eigen::VectorXd& lambda) {
  Eigen::MatrixXd H;
  RigidizationProblem::Workspace ws(problem);
  if (!detail::difference_hessian_impl(problem, ws, x, obj_factor, lambda, H))
    throw Error("difference_hessian: the rigidization evaluation failed or was not finite", ErrorKind::Data);
  return H;
}

synthesizer::FailureRecord solve_failure(synthesizer::FailurePhase phase, const IpoptStats& stats,
                                         const std::vector<ConstraintRow>& rows) {
  synthesizer::FailureRecord f;
  f.phase = phase;
  f.kind = synthesizer::FailureKind::SolverStatus;
  f.solver_status = stats.ipopt_status_name;
  if (stats.worst_row >= 0 && static_cast<std::size_t>(stats.worst_row) < rows.size()) {
    const ConstraintRow& r = rows[static_cast<std::size_t>(stats.worst_row)];
    if (stats.succeeded()) f.kind = r.kind;
    f.index = r.index;
    f.t = r.t;
    f.value = stats.worst_value;
    f.bound = stats.worst_bound;
    f.constraint = stats.worst_constraint;
  }
  return f;
}

SolveResult solve(ApproachProblem& problem, const Eigen::VectorXd& x0, const PlannerSettings& settings,
                  const std::string& log_file, const Eigen::VectorXd* lambda0, const SolveWatch* watch) {
  return solve_impl(problem, x0, settings, log_file, lambda0, watch);
}

SolveResult solve(RigidizationProblem& problem, const Eigen::VectorXd& x0, const PlannerSettings& settings,
                  const std::string& log_file, const Eigen::VectorXd* lambda0) {
  return solve_impl(problem, x0, settings, log_file, lambda0, nullptr);
}

}  // namespace tumblegrasp::planner