// One start of a search (plan.hpp): the approach NLP, the tracking phase and the rigidization NLP in
// sequence, each checked before the next runs, assembled into an entry; and the warm starts.

#include "tumblegrasp/planner/plan.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

#include "plan_detail.hpp"
#include "tracking_law.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/rigidization.hpp"

namespace tumblegrasp::planner {

namespace sy = synthesizer;

namespace {

using FP = sy::FailurePhase;
using detail::say;
using detail::StartControl;

sy::EntryStatus status_of(const IpoptStats& s) {
  if (s.solver_status == 0) return sy::EntryStatus::Optimal;
  if (s.solver_status == 1) return sy::EntryStatus::Acceptable;
  if (s.solver_status == 2) return sy::EntryStatus::Infeasible;  // Infeasible_Problem_Detected
  return sy::EntryStatus::SolverFailed;
}

sy::SolveStats entry_stats(const IpoptStats& s) {
  sy::SolveStats e;
  e.solver_status = s.solver_status;
  e.iterations = s.iterations;
  e.cost = s.cost;
  e.max_constraint_violation = s.max_constraint_violation;
  e.wall_time_s = s.wall_time_s;
  return e;
}

// The approach reference: E relative to G (sampled_reference.hpp conventions) and the joint state.
sy::SampledReference approach_reference(const ApproachTrajectory& p, double step) {
  const double T = p.duration();
  const int intervals = std::max(1, static_cast<int>(std::ceil(T / step - 1e-9)));
  const std::vector<ApproachSample> smp = p.sample(detail::dense_times(T, intervals));
  const auto K = static_cast<Eigen::Index>(smp.size());
  const int n = static_cast<int>(smp.front().q.size());
  sy::SampledReference r;
  r.t.resize(K);
  r.position_ge.resize(3, K);
  r.quaternion_ge_wxyz.resize(4, K);
  r.twist_ge.resize(6, K);
  r.q.resize(n, K);
  r.qd.resize(n, K);
  for (Eigen::Index k = 0; k < K; ++k) {
    const ApproachSample& s = smp[static_cast<size_t>(k)];
    const Eigen::Matrix3d& R_G = s.H_IG.R;
    const Eigen::Vector3d d = s.H_IE.p - s.H_IG.p;
    const Eigen::Vector3d w_G = s.grasp_twist.tail<3>();
    r.t[k] = s.t;
    r.position_ge.col(k) = R_G.transpose() * d;
    Eigen::Vector4d qw = dynamics::quaternion_wxyz(R_G.transpose() * s.H_IE.R);
    if (k > 0 && qw.dot(r.quaternion_ge_wxyz.col(k - 1)) < 0.0) qw = -qw;
    r.quaternion_ge_wxyz.col(k) = qw;
    // d/dt R_G^T d = R_G^T (v_E - v_G - w_G x d); dR_ge/dt = [R_G^T (w_E - w_G)]x R_ge.
    r.twist_ge.col(k).head<3>() = R_G.transpose() * (s.ee_twist.head<3>() - s.grasp_twist.head<3>() - w_G.cross(d));
    r.twist_ge.col(k).tail<3>() = R_G.transpose() * (s.ee_twist.tail<3>() - w_G);
    r.q.col(k) = s.q;
    r.qd.col(k) = s.qd;
  }
  return r;
}

}  // namespace

RigidizationStart rigidization_start(const TrackingFinalState& f) {
  RigidizationStart s;
  s.t = f.t;
  s.H_IB = f.H_IB;
  s.q = f.q;
  s.qd = f.qd;
  s.target = f.target;
  return s;
}

std::string to_string(const PruneRecord& r) {
  switch (r.kind) {
    case PruneKind::None: return "";
    case PruneKind::Duplicate: return "duplicate of start " + std::to_string(r.start);
    case PruneKind::CannotWin: {
      std::ostringstream os;
      os << "approach cost " << r.cost << " >= best " << r.best;
      return os.str();
    }
  }
  return "";
}

namespace detail {

void say(const PlanOptions& opt, const std::string& line) {
  if (opt.progress) opt.progress(line);
}

}  // namespace detail

namespace {

// Why a converged approach x at cost `cost` need not go on (kind None if it must).
PruneRecord prune_reason(const StartControl& c, const Eigen::VectorXd& x, double cost) {
  if (!c.prune) return {};
  if (const int start = c.repeated_start(x); start >= 0) return {PruneKind::Duplicate, start, 0.0, 0.0};
  if (cost >= c.cost_bound) return {PruneKind::CannotWin, 0, cost, c.cost_bound};
  return {};
}

// The progress line of one NLP's solve: status, iterations, cost, worst violation, wall time.
std::string solve_line(const char* phase, const IpoptStats& s) {
  std::ostringstream os;
  os << phase << ": " << s.ipopt_status_name << " after " << s.iterations << " iterations, cost " << s.cost
     << ", max violation " << s.max_constraint_violation;
  if (!s.worst_constraint.empty()) os << " (" << s.worst_constraint << ")";
  os << ", " << s.wall_time_s << " s";
  return os.str();
}

// The Ipopt log file <prefix><name>, or "" (no log) for an empty prefix.
std::string log_file(const std::string& prefix, const char* name) {
  return prefix.empty() ? "" : prefix + name;
}

// A start's result before any phase ran: the entry's key, seed, phase times and Target.
PlanResult new_result(const Scenario& sc, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                      std::int64_t grid_index) {
  PlanResult res;
  sy::Entry& e = res.entry;
  e.grid_index = grid_index;
  e.key = omega_T0;
  e.seed = sc.planner.seed;
  e.phases.t_f1 = sc.t_approach;
  e.phases.t_f2 = sc.t_approach + sc.t_tracking;
  e.phases.t_f3 = sc.t_rigidization;
  e.target.mass = models.target.mass;
  e.target.principal_inertia = models.target.principal_inertia;
  e.solver_iterations = 0;
  return res;
}

// Ends the start with `status`, the failure `why` and its record; an unusable entry carries no
// trajectory.
void finish(PlanResult& res, sy::EntryStatus status, const std::string& why, const sy::FailureRecord& record) {
  sy::Entry& e = res.entry;
  e.status = status;
  res.failure = why;
  res.failure_record = record;
  if (!sy::is_usable(status)) {
    e.approach = {};
    e.tracking = {};
    e.rigidization = {};
  }
}

// True if the NLP of `phase` ended usable within kMaxViolation; otherwise finishes res with the
// solver's failure (`rows`: the problem's constraint rows, naming the worst one) and returns false.
bool solve_converged(PlanResult& res, const char* phase, FP fp, const IpoptStats& st,
                     const std::vector<ConstraintRow>& rows) {
  const sy::EntryStatus status = status_of(st);
  if (!sy::is_usable(status)) {
    finish(res, status, std::string(phase) + ": " + st.ipopt_status_name + ", worst constraint " + st.worst_constraint,
           solve_failure(fp, st, rows));
    return false;
  }
  if (!(st.max_constraint_violation <= kMaxViolation)) {
    finish(res, sy::EntryStatus::SolverFailed,
           std::string(phase) + ": violation " + std::to_string(st.max_constraint_violation) + " at " +
               st.worst_constraint,
           solve_failure(fp, st, rows));
    return false;
  }
  return true;
}

// True if the re-check r of `phase` held within kRecheckTolerance; otherwise finishes res as
// Infeasible with its worst excess and returns false.
bool recheck_passed(PlanResult& res, const char* phase, const Recheck& r) {
  if (!(r.max_violation > kRecheckTolerance)) return true;
  finish(res, sy::EntryStatus::Infeasible,
         std::string(phase) + " re-check: " + r.worst + " exceeds its bound by " + std::to_string(r.max_violation),
         r.worst_record);
  return false;
}

// `ps` with its wall-time limit cut to the time left before opt.deadline, if there is one.
PlannerSettings within_deadline(PlannerSettings ps, const PlanOptions& opt) {
  if (opt.deadline) {
    const double left = std::chrono::duration<double>(*opt.deadline - std::chrono::steady_clock::now()).count();
    ps.max_wall_time = std::min(ps.max_wall_time, std::max(0.0, left));
  }
  return ps;
}

// The approach NLP from x0 (iterations capped by ctl, multipliers from warm if they fit), its
// statistics in the entry. False (res finished: failed, or pruned by ctl) unless it may go on.
bool approach_phase(PlanResult& res, ApproachProblem& approach, const Eigen::VectorXd& x0, const PlanOptions& opt,
                    const PlannerSettings& ps, const std::string& log_prefix, const WarmStart* warm,
                    const StartControl* ctl) {
  sy::Entry& e = res.entry;
  const Eigen::VectorXd* lambda0 =
      warm && warm->approach_lambda.size() == approach.num_constraints() ? &warm->approach_lambda : nullptr;
  PlannerSettings aps = within_deadline(ps, opt);
  if (ctl && ctl->max_iter > 0) aps.max_iter = std::min(aps.max_iter, ctl->max_iter);
  // The global search's stall rule (none for plan_entry's starts).
  res.approach = solve(approach, x0, aps, log_file(log_prefix, "approach.log"), lambda0, ctl ? &ctl->watch : nullptr);
  const IpoptStats& as = res.approach.stats;
  say(opt, solve_line("approach", as));
  e.approach_stats = entry_stats(as);
  e.solver_iterations += as.iterations;
  e.cost = as.cost;
  e.max_constraint_violation = as.max_constraint_violation;
  if (!solve_converged(res, "approach", FP::Approach, as, approach.constraint_rows())) return false;
  if (ctl) {
    res.pruned = prune_reason(*ctl, res.approach.x, as.cost);
    if (!res.pruned.empty()) {
      say(opt, "pruned: " + to_string(res.pruned));
      finish(res, sy::EntryStatus::NotSolved, "", {});
      return false;
    }
  }
  return true;
}

// Why tracking ended unusable (tr.status is not Ok), in words: the collision or the joint limit.
std::string tracking_failure_words(const TrackingResult& tr) {
  std::ostringstream os;
  if (tr.status == TrackingStatus::CollisionViolated) {
    const CollisionClearance& c = tr.first_collision;
    os << "tracking: CollisionViolated: collision " << c.pair << " (" << c.group << ") at t=" << c.time
       << " s, distance " << c.distance << " m below the nominal margin " << c.bound << " m";
  } else {
    os << "tracking: " << to_string(tr.status) << ": " << to_string(tr.first_violation.kind) << " limit of "
       << tr.first_violation.joint_name << " at t=" << tr.first_violation.time << " s (" << tr.first_violation.value
       << " beyond " << tr.first_violation.limit << ")";
  }
  return os.str();
}

// Tracking from the approach's final state `end`, its statistics in the entry. False (res finished
// as failed) unless it kept every limit; then its reference is the entry's.
bool tracking_phase(PlanResult& res, const Scenario& sc, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                    const ApproachSample& end, const PlanOptions& opt) {
  sy::Entry& e = res.entry;
  const PlannerSettings& ps = sc.planner;
  TrackingStart ts;
  ts.H_IB = end.H_IB;
  ts.q = end.q;
  ts.qd = end.qd;
  // Tracking is held to the nominal joint limits, like the re-checks: the planner's position margin
  // and velocity fraction are room the NLPs keep at their via points; the tracking law is not
  // optimized and may use that room (the wrist roll follows G's rotation).
  // Redundancy is resolved towards the approach's final configuration (detail::preferred_posture).
  TrackingOptions topt;
  topt.nominal_limits = true;
  const Eigen::VectorXd q_preferred = detail::preferred_posture(models.chaser, ps, end.q);
  res.tracking = track(sc, models, omega_T0, ts, q_preferred, topt);
  const TrackingResult& tr = res.tracking;
  {
    std::ostringstream os;
    os << "tracking: " << to_string(tr.status) << ", " << tr.iterations << " steps, max tracking error "
       << tr.max_position_error << " m / " << tr.max_orientation_error << " rad";
    say(opt, os.str());
  }
  e.tracking_stats = tracking_stats(tr);
  e.solver_iterations += tr.iterations;
  e.max_constraint_violation = std::max(e.max_constraint_violation, tr.max_violation);
  if (tr.status != TrackingStatus::Ok) {
    const bool infeasible =
        tr.status == TrackingStatus::CollisionViolated || tr.status == TrackingStatus::LimitViolated;
    finish(res, infeasible ? sy::EntryStatus::Infeasible : sy::EntryStatus::SolverFailed, tracking_failure_words(tr),
           tracking_failure(tr));
    return false;
  }
  e.tracking = tr.reference;
  return true;
}

// The rigidization NLP from the state at the grasp (warm's parameters and multipliers if they fit),
// its statistics in the entry and its re-check. False (res finished as failed) unless both passed;
// then its plan is the entry's.
bool rigidization_phase(PlanResult& res, const Scenario& sc, const ScenarioModels& models, const PlanOptions& opt,
                        const std::string& log_prefix, const WarmStart* warm) {
  sy::Entry& e = res.entry;
  const PlannerSettings& ps = sc.planner;
  RigidizationProblem rigid(sc, models, rigidization_start(res.tracking.final_state));
  const bool warm_rigid = warm && warm->rigidization_x.size() == rigid.num_variables();
  const Eigen::VectorXd* rlambda0 =
      warm_rigid && warm->rigidization_lambda.size() == rigid.num_constraints() ? &warm->rigidization_lambda : nullptr;
  res.rigidization =
      solve(rigid, warm_rigid ? warm->rigidization_x : rigid.initial_guess(),
            within_deadline(ps.for_rigidization(), opt), log_file(log_prefix, "rigidization.log"), rlambda0);
  const IpoptStats& rsx = res.rigidization.stats;
  say(opt, solve_line("rigidization", rsx));
  e.rigidization_stats = entry_stats(rsx);
  e.solver_iterations += rsx.iterations;
  e.cost += rsx.cost;
  e.max_constraint_violation = std::max(e.max_constraint_violation, rsx.max_constraint_violation);
  if (!solve_converged(res, "rigidization", FP::Rigidization, rsx, rigid.constraint_rows())) return false;
  res.rigidization_recheck =
      detail::recheck_rigidization(rigid, res.rigidization.x, models, ps.rigidization.via_points, 10);
  if (!recheck_passed(res, "rigidization", res.rigidization_recheck)) return false;
  e.rigidization = rigid.plan(res.rigidization.x);
  return true;
}

// The tracking repair (docs/planner.md, "Tracking rows"): a tracking failure is repaired only if
// the law kept E within kRepairTaskError (m) of its commanded motion, so that the rates, not a lost
// task, broke the limit (a lost task leaves the approach far from any whose tracking keeps the
// rates, and its repair ran to the iteration cap), and the repair's approach gets at most
// kRepairIterations iterations (docs/planner.md, "Tracking rows", has what the repairs took).
constexpr double kRepairTaskError = 5e-3;
constexpr int kRepairIterations = 100;

// A tracking failure that the tracking rows address: the law drove a joint past its velocity
// limit first while it kept the task, and the scenario repairs such starts
// (planner.approach.tracking_rows: repair).
bool repairable(const PlanResult& res, const Scenario& sc) {
  return sc.planner.approach.tracking_rows == TrackingRows::Repair &&
         res.tracking.status == TrackingStatus::LimitViolated &&
         res.tracking.first_violation.kind == LimitKind::Velocity &&
         res.tracking.max_position_error <= kRepairTaskError;
}

// The approach again with the tracking rows, from the converged approach of `res` (its parameters,
// and its multipliers with zeros for the new rows), then its re-check and tracking. True if tracking
// now keeps every limit (out is then the start's result up to the rigidization) or the global
// search pruned the new approach (out says why); false if the repair failed (out.failure says how).
bool repair_tracking(const PlanResult& res, PlanResult& out, const Scenario& sc, const ScenarioModels& models,
                     const Eigen::Vector3d& omega_T0, std::int64_t grid_index, const PlanOptions& opt,
                     const std::string& log_prefix, const StartControl* ctl) {
  Scenario rsc = sc;
  rsc.planner.approach.tracking_rows = TrackingRows::Always;
  rsc.planner.max_iter = std::min(rsc.planner.max_iter, kRepairIterations);
  ApproachProblem approach(rsc, models, omega_T0);
  WarmStart warm;
  warm.approach_lambda = Eigen::VectorXd::Zero(approach.num_constraints());
  if (res.approach.lambda.size() <= warm.approach_lambda.size())
    warm.approach_lambda.head(res.approach.lambda.size()) = res.approach.lambda;
  say(opt, "tracking repair: the approach again with the tracking rows");
  out = new_result(sc, models, omega_T0, grid_index);
  out.tracking_repaired = true;
  const bool ok = [&] {
    if (!approach_phase(out, approach, res.approach.x, opt, rsc.planner, log_file(log_prefix, "repair_"), &warm, ctl))
      return !out.pruned.empty();
    const ApproachTrajectory path = approach.trajectory(out.approach.x);
    out.approach_recheck = recheck_approach(path, models.chaser, sc.planner, 10, &models);
    if (!recheck_passed(out, "approach", out.approach_recheck)) return false;
    out.entry.approach = approach_reference(path, opt.approach_sample_step);
    return tracking_phase(out, sc, models, omega_T0, path.sample({path.duration()}).front(), opt);
  }();
  out.entry.solver_iterations += res.entry.solver_iterations;
  return ok;
}

}  // namespace

namespace detail {

PlanResult plan_from(const Scenario& sc, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                     std::int64_t grid_index, const PlanOptions& opt, ApproachProblem& approach,
                     const Eigen::VectorXd& x0, const std::string& log_prefix, const WarmStart* warm,
                     const StartControl* ctl) {
  PlanResult res = new_result(sc, models, omega_T0, grid_index);
  if (!approach_phase(res, approach, x0, opt, sc.planner, log_prefix, warm, ctl)) return res;
  // The solution integrated once; the re-check, the stored reference and tracking's start read it.
  const ApproachTrajectory path = approach.trajectory(res.approach.x);
  res.approach_recheck = recheck_approach(path, models.chaser, sc.planner, 10, &models);
  if (!recheck_passed(res, "approach", res.approach_recheck)) return res;
  res.entry.approach = approach_reference(path, opt.approach_sample_step);
  if (!tracking_phase(res, sc, models, omega_T0, path.sample({path.duration()}).front(), opt)) {
    if (!repairable(res, sc)) return res;
    PlanResult repaired;
    if (!repair_tracking(res, repaired, sc, models, omega_T0, grid_index, opt, log_prefix, ctl)) {
      res.failure += "; tracking repair: " + repaired.failure;
      res.entry.solver_iterations = repaired.entry.solver_iterations;
      res.tracking_repaired = true;
      return res;
    }
    repaired.first_approach_x = res.approach.x;
    repaired.first_approach_iterations = res.approach.stats.iterations;
    res = std::move(repaired);
    if (!res.pruned.empty()) return res;
  }
  if (!rigidization_phase(res, sc, models, opt, log_prefix, warm)) return res;
  sy::EntryStatus status = status_of(res.approach.stats);
  if (status == sy::EntryStatus::Optimal) status = status_of(res.rigidization.stats);
  finish(res, status, "", {});
  return res;
}

}  // namespace detail

WarmStart warm_start_from_entry(const Scenario& sc, const ScenarioModels& models, const synthesizer::Entry& e) {
  const int n = models.chaser.n_joints;
  if (!synthesizer::is_usable(e.status) || e.approach.q.cols() == 0)
    throw Error("warm start: entry " + std::to_string(e.grid_index) + " (" + synthesizer::to_string(e.status) +
                    ") carries no trajectory",
                ErrorKind::Data);
  if (e.approach.q.rows() != n || e.rigidization.num_joints() != n)
    throw Error("warm start: entry " + std::to_string(e.grid_index) + " has " + std::to_string(e.approach.q.rows()) +
                    " joints, the scenario's chaser " + std::to_string(n),
                ErrorKind::Data);
  // Only the approach: the rigidization's own initial guess, built from this grasp's state, was
  // measured better than a neighbour's parameters (0.25 deg/s about x from the rest entry: 9 against
  // 42 iterations), since its start state differs from the neighbour's.
  WarmStart w;
  const ApproachProblem approach(sc, models, e.key);
  w.approach_x = approach.fit_parameters(e.approach.t, e.approach.q);
  return w;
}

WarmStart warm_start_from_result(const PlanResult& r) {
  WarmStart w;
  w.approach_x = r.approach.x;
  w.approach_lambda = r.approach.lambda;
  w.rigidization_x = r.rigidization.x;
  w.rigidization_lambda = r.rigidization.lambda;
  return w;
}

}  // namespace tumblegrasp::planner
