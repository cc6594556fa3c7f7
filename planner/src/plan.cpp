#include "tumblegrasp/planner/plan.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <sstream>
#include <vector>

#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/camera.hpp"
#include "tumblegrasp/planner/rigidization.hpp"
#include "ompl_seed.hpp"
#include "splitmix.hpp"

namespace tumblegrasp::planner {

namespace sy = synthesizer;

namespace {

using FK = sy::FailureKind;
using FP = sy::FailurePhase;

const char* phase_word(FP p) { return p == FP::RigidizationRecheck ? "rigidization" : "approach"; }

// Records the largest excess of `value` over [lo, hi] in `r`: in words (`worst`) and as a record
// (`what` is the re-checked quantity's name; `name` overrides it in the words, e.g. for collisions).
void check(Recheck& r, double value, double lo, double hi, FP phase, double t, FK kind, int index,
           const std::string& what, const std::string& name = "") {
  const double v = !std::isfinite(value) ? INFINITY : std::max({lo - value, value - hi, 0.0});
  if (v > r.max_violation) {
    r.max_violation = v;
    std::ostringstream os;
    os << phase_word(phase) << " t=" << t << " s: " << (name.empty() ? what : name);
    r.worst = os.str();
    sy::FailureRecord& f = r.worst_record;
    f = {};
    f.phase = phase;
    f.kind = kind;
    f.index = index;
    f.t = t;
    f.value = value;
    f.bound = value < lo ? lo : value > hi ? hi : NAN;
    f.constraint = what;
  }
}

// The re-checks hold a trajectory to the URDF's nominal joint limits (the NLPs keep the planner's
// position margin and velocity/torque fractions from them at their via points).
void check_joints(Recheck& r, const dynamics::Model& m, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                  const Eigen::VectorXd& tau, FP phase, double t) {
  for (Eigen::Index j = 0; j < q.size(); ++j) {
    const std::string idx = '[' + std::to_string(j) + ']';
    const int i = static_cast<int>(j);
    check(r, q[j], m.q_min[j], m.q_max[j], phase, t, FK::JointPosition, i, "q" + idx);
    check(r, qd[j], -m.qd_max[j], m.qd_max[j], phase, t, FK::JointVelocity, i, "qd" + idx);
    check(r, tau[j], -m.tau_max[j], m.tau_max[j], phase, t, FK::JointTorque, i, "tau" + idx);
  }
}

// Distances of the checked pairs against half the NLP's margin (the nominal margin: the NLP keeps
// the full margin at its via points, as it keeps the position margin from the joint limits).
// `near_grasp`: from the homing-in on, where the allowed_near_grasp pairs are not checked.
class CollisionRecheck {
 public:
  explicit CollisionRecheck(const ScenarioModels& m) : model_(m.collision.get()), fk_(m.chaser) {
    if (model_) data_.emplace(*model_);
  }

  void check_at(Recheck& r, const dynamics::Model& chaser, const Eigen::VectorXd& q, const dynamics::SE3& H_IB,
                const dynamics::SE3& H_IT, bool near_grasp, FP phase, double t) {
    if (!model_) return;
    dynamics::forward_kinematics(chaser, fk_, dynamics::SE3::Identity(), q);
    collision::compute_distances(*model_, *data_, fk_, H_IB, H_IT, false);
    for (size_t k = 0; k < model_->pairs().size(); ++k) {
      const collision::CollisionPair& p = model_->pairs()[k];
      if (near_grasp && p.near_grasp_allowed) continue;
      const double d = data_->pairs[k].distance, bound = 0.5 * p.margin;
      if (d >= bound) continue;
      std::ostringstream what;
      what << "collision " << p.name << " (" << collision::group_name(p.group) << ", distance " << d
           << " m, nominal margin " << bound << " m)";
      check(r, d, bound, INFINITY, phase, t, FK::Collision, static_cast<int>(k), p.name, what.str());
    }
  }

 private:
  const collision::CollisionModel* model_;
  dynamics::Data fk_;
  std::optional<collision::CollisionData> data_;
};

std::vector<double> dense_times(double T, int intervals) {
  std::vector<double> t;
  for (int i = 0; i <= intervals; ++i) t.push_back(T * i / intervals);
  return t;
}

sy::EntryStatus status_of(const SolveStats& s) {
  if (s.ipopt_status == 0) return sy::EntryStatus::Optimal;
  if (s.ipopt_status == 1) return sy::EntryStatus::Acceptable;
  if (s.ipopt_status == 2) return sy::EntryStatus::Infeasible;  // Infeasible_Problem_Detected
  return sy::EntryStatus::SolverFailed;
}

sy::SolveStats entry_stats(const SolveStats& s) {
  sy::SolveStats e;
  e.solver_status = s.ipopt_status;
  e.iterations = s.iterations;
  e.cost = s.cost;
  e.max_constraint_violation = s.max_violation;
  e.wall_time_s = s.wall_time_s;
  return e;
}

// The approach reference: E relative to G (sampled_reference.hpp conventions) and the joint state.
sy::SampledReference approach_reference(const ApproachTrajectory& p, double step) {
  const double T = p.duration();
  const int intervals = std::max(1, static_cast<int>(std::ceil(T / step - 1e-9)));
  const std::vector<ApproachSample> smp = p.sample(dense_times(T, intervals));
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
    r.twist_ge.col(k).head<3>() =
        R_G.transpose() * (s.ee_twist.head<3>() - s.grasp_twist.head<3>() - w_G.cross(d));
    r.twist_ge.col(k).tail<3>() = R_G.transpose() * (s.ee_twist.tail<3>() - w_G);
    r.q.col(k) = s.q;
    r.qd.col(k) = s.qd;
  }
  return r;
}

Recheck recheck_rigidization(const RigidizationProblem& p, const Eigen::VectorXd& x, const ScenarioModels& models, int vias,
                             int density) {
  Recheck r;
  const dynamics::Model& chaser = models.chaser;
  CollisionRecheck collisions(models);
  const double t0 = p.start().t;
  for (const RigidizationSample& s : p.sample(x, dense_times(p.duration(), vias * density))) {
    check_joints(r, chaser, s.q, s.qd, s.tau, FP::RigidizationRecheck, t0 + s.t);
    collisions.check_at(r, chaser, s.q, s.H_IB, s.H_IT, true, FP::RigidizationRecheck, t0 + s.t);
    ++r.samples;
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

Recheck recheck_approach(const ApproachProblem& p, const Eigen::VectorXd& x, const dynamics::Model& chaser,
                         const PlannerSettings& s, int density, const ScenarioModels* models) {
  return recheck_approach(p.trajectory(x), chaser, s, density, models);
}

Recheck recheck_approach(const ApproachTrajectory& p, const dynamics::Model& chaser, const PlannerSettings& s,
                         int density, const ScenarioModels* models) {
  Recheck r;
  std::optional<CollisionRecheck> collisions;
  if (models) collisions.emplace(*models);
  for (const ApproachSample& a : p.sample(dense_times(p.duration(), s.approach.via_points * density))) {
    check_joints(r, chaser, a.q, a.qd, a.tau, FP::ApproachRecheck, a.t);
    if (collisions) collisions->check_at(r, chaser, a.q, a.H_IB, a.H_IT, false, FP::ApproachRecheck, a.t);
    if (a.t > 0.0) {  // Eqs. 8-10 hold at the camera points t_c = c t_f1 / m, c >= 1
      const FP ph = FP::ApproachRecheck;
      check(r, a.pitch, s.pitch_mid - s.pitch_delta, s.pitch_mid + s.pitch_delta, ph, a.t, FK::FovPitch, -1, "fov_pitch");
      check(r, a.depth, kMinDepth, INFINITY, ph, a.t, FK::Depth, -1, "depth");
      check(r, a.pixel_vx, -s.pixel_velocity_max_x, s.pixel_velocity_max_x, ph, a.t, FK::PixelVelocityX, -1,
            "pixel_velocity_x");
      check(r, a.pixel_vy, -s.pixel_velocity_max_y, s.pixel_velocity_max_y, ph, a.t, FK::PixelVelocityY, -1,
            "pixel_velocity_y");
    }
    ++r.samples;
  }
  return r;
}

namespace {

// What the global search tells one start (plan_from): a cap on its approach's iterations, and when
// to stop once the approach has converged (it repeats an earlier start's, or cannot win).
struct StartControl {
  int max_iter = 0;                                   // 0: the scenario's planner.solver.max_iter
  double cost_bound = INFINITY;                       // the best usable entry's cost so far
  std::vector<std::pair<int, Eigen::VectorXd>> converged;  // (start number, approach x) so far
  double duplicate_tolerance = 0.0;                   // rad, max norm (global_search.duplicate_tolerance)
  bool prune = false;                                 // global_search.prune

  // The number of the earlier start whose converged approach x repeats, or -1.
  int repeated_start(const Eigen::VectorXd& x) const {
    for (const auto& [start, xi] : converged)
      if ((x - xi).lpNorm<Eigen::Infinity>() < duplicate_tolerance) return start;
    return -1;
  }
};

// Why a converged approach x at cost `cost` need not go on (empty if it must).
std::string prune_reason(const StartControl& c, const Eigen::VectorXd& x, double cost) {
  if (!c.prune) return "";
  if (const int start = c.repeated_start(x); start >= 0) return "duplicate of start " + std::to_string(start);
  if (cost >= c.cost_bound) {
    std::ostringstream os;
    os << "approach cost " << cost << " >= best " << c.cost_bound;
    return os.str();
  }
  return "";
}

// One start: the approach from x0, then tracking and rigidization. Fills everything of the entry
// except its multi-start record and wall time; `failure` is empty when the entry is usable.
PlanResult plan_from(const Scenario& sc, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                     std::int64_t grid_index, const PlanOptions& opt, ApproachProblem& approach,
                     const Eigen::VectorXd& x0, const std::string& log_prefix, const WarmStart* warm,
                     const StartControl* ctl) {
  const PlannerSettings& ps = sc.planner;
  auto say = [&](const std::string& line) {
    if (opt.progress) opt.progress(line);
  };
  auto describe = [](const char* phase, const SolveStats& s) {
    std::ostringstream os;
    os << phase << ": " << s.ipopt_status_name << " after " << s.iterations << " iterations, cost " << s.cost
       << ", max violation " << s.max_violation;
    if (!s.worst_constraint.empty()) os << " (" << s.worst_constraint << ")";
    os << ", " << s.wall_time_s << " s";
    return os.str();
  };

  PlanResult res;
  sy::Entry& e = res.entry;
  e.grid_index = grid_index;
  e.key = omega_T0;
  e.seed = ps.seed;
  e.phases.t_f1 = sc.t_approach;
  e.phases.t_f2 = sc.t_approach + sc.t_tracking;
  e.phases.t_f3 = sc.t_rigidization;
  e.target.mass = models.target.mass;
  e.target.principal_inertia = models.target.principal_inertia;
  e.solver_iterations = 0;

  auto finish = [&](sy::EntryStatus status, const std::string& why, const sy::FailureRecord& record) -> PlanResult& {
    e.status = status;
    res.failure = why;
    res.failure_record = record;
    if (!sy::is_usable(status)) {  // an unusable entry carries no trajectory
      e.approach = {};
      e.tracking = {};
      e.rigidization = {};
    }
    return res;
  };

  // Approach.
  const Eigen::VectorXd* lambda0 =
      warm && warm->approach_lambda.size() == approach.num_constraints() ? &warm->approach_lambda : nullptr;
  PlannerSettings aps = ps;
  if (ctl && ctl->max_iter > 0) aps.max_iter = std::min(aps.max_iter, ctl->max_iter);
  res.approach = solve(approach, x0, aps, log_prefix.empty() ? "" : log_prefix + "approach.log", lambda0);
  const SolveStats& as = res.approach.stats;
  say(describe("approach", as));
  e.approach_stats = entry_stats(as);
  e.solver_iterations += as.iterations;
  e.cost = as.cost;
  e.max_constraint_violation = as.max_violation;
  sy::EntryStatus status = status_of(as);
  if (!sy::is_usable(status))
    return finish(status, "approach: " + as.ipopt_status_name + ", worst constraint " + as.worst_constraint,
                  solve_failure(FP::Approach, as, approach.constraint_rows()));
  if (!(as.max_violation <= kMaxViolation))
    return finish(sy::EntryStatus::SolverFailed,
                  "approach: violation " + std::to_string(as.max_violation) + " at " + as.worst_constraint,
                  solve_failure(FP::Approach, as, approach.constraint_rows()));
  if (ctl) {
    res.pruned = prune_reason(*ctl, res.approach.x, as.cost);
    if (!res.pruned.empty()) {
      say("pruned: " + res.pruned);
      return finish(sy::EntryStatus::NotSolved, "", {});
    }
  }
  // The solution integrated once; the re-check, the stored reference and tracking's start read it.
  const ApproachTrajectory path = approach.trajectory(res.approach.x);
  res.approach_recheck = recheck_approach(path, models.chaser, ps, 10, &models);
  if (res.approach_recheck.max_violation > kRecheckTolerance)
    return finish(sy::EntryStatus::Infeasible,
                  "approach re-check: " + res.approach_recheck.worst + " exceeds its bound by " +
                      std::to_string(res.approach_recheck.max_violation),
                  res.approach_recheck.worst_record);
  e.approach = approach_reference(path, opt.approach_sample_step);

  // Tracking, from the approach's final state.
  const ApproachSample end = path.sample({path.duration()}).front();
  TrackingStart ts;
  ts.H_IB = end.H_IB;
  ts.q = end.q;
  ts.qd = end.qd;
  // Tracking is held to the nominal joint limits, like the re-checks: the planner's position margin
  // and velocity fraction are room the NLPs keep at their via points; the tracking law is not
  // optimized and may use that room (the wrist roll follows G's rotation).
  // Redundancy is resolved towards the approach's final configuration, pulled inside the planner's
  // position margin: the approach may end with a joint on its margin-tightened bound (often the
  // wrist roll), and G's rotation during tracking would otherwise carry it past the URDF limit.
  TrackingOptions topt;
  topt.nominal_limits = true;
  const Eigen::VectorXd q_preferred =
      end.q.cwiseMax((models.chaser.q_min.array() + 2.0 * ps.position_margin).matrix())
          .cwiseMin((models.chaser.q_max.array() - 2.0 * ps.position_margin).matrix());
  res.tracking = track(sc, models, omega_T0, ts, q_preferred, topt);
  const TrackingResult& tr = res.tracking;
  {
    std::ostringstream os;
    os << "tracking: " << to_string(tr.status) << ", " << tr.iterations << " steps, max tracking error "
       << tr.max_position_error << " m / " << tr.max_orientation_error << " rad";
    say(os.str());
  }
  e.tracking_stats = tracking_stats(tr);
  e.solver_iterations += tr.iterations;
  e.max_constraint_violation = std::max(e.max_constraint_violation, tr.max_violation);
  if (tr.status == TrackingStatus::CollisionViolated) {
    const CollisionClearance& c = tr.first_collision;
    std::ostringstream os;
    os << "tracking: CollisionViolated: collision " << c.pair << " (" << c.group << ") at t=" << c.time
       << " s, distance " << c.distance << " m below the nominal margin " << c.bound << " m";
    return finish(sy::EntryStatus::Infeasible, os.str(), tracking_failure(tr));
  }
  if (tr.status != TrackingStatus::Ok) {
    std::ostringstream os;
    os << "tracking: " << to_string(tr.status) << ": " << to_string(tr.first_violation.kind) << " limit of "
       << tr.first_violation.joint_name << " at t=" << tr.first_violation.time << " s (" << tr.first_violation.value
       << " beyond " << tr.first_violation.limit << ")";
    return finish(tr.status == TrackingStatus::LimitViolated ? sy::EntryStatus::Infeasible : sy::EntryStatus::SolverFailed,
                  os.str(), tracking_failure(tr));
  }
  e.tracking = tr.reference;

  // Rigidization, from the state at the grasp.
  RigidizationProblem rigid(sc, models, rigidization_start(tr.final_state));
  const bool warm_rigid = warm && warm->rigidization_x.size() == rigid.num_variables();
  const Eigen::VectorXd* rlambda0 =
      warm_rigid && warm->rigidization_lambda.size() == rigid.num_constraints() ? &warm->rigidization_lambda : nullptr;
  res.rigidization = solve(rigid, warm_rigid ? warm->rigidization_x : rigid.initial_guess(), ps.for_rigidization(),
                           log_prefix.empty() ? "" : log_prefix + "rigidization.log", rlambda0);
  const SolveStats& rsx = res.rigidization.stats;
  say(describe("rigidization", rsx));
  e.rigidization_stats = entry_stats(rsx);
  e.solver_iterations += rsx.iterations;
  e.cost += rsx.cost;
  e.max_constraint_violation = std::max(e.max_constraint_violation, rsx.max_violation);
  const sy::EntryStatus rstatus = status_of(rsx);
  if (!sy::is_usable(rstatus))
    return finish(rstatus, "rigidization: " + rsx.ipopt_status_name + ", worst constraint " + rsx.worst_constraint,
                  solve_failure(FP::Rigidization, rsx, rigid.constraint_rows()));
  if (!(rsx.max_violation <= kMaxViolation))
    return finish(sy::EntryStatus::SolverFailed,
                  "rigidization: violation " + std::to_string(rsx.max_violation) + " at " + rsx.worst_constraint,
                  solve_failure(FP::Rigidization, rsx, rigid.constraint_rows()));
  res.rigidization_recheck = recheck_rigidization(rigid, res.rigidization.x, models, ps.rigidization.via_points, 10);
  if (res.rigidization_recheck.max_violation > kRecheckTolerance)
    return finish(sy::EntryStatus::Infeasible,
                  "rigidization re-check: " + res.rigidization_recheck.worst + " exceeds its bound by " +
                      std::to_string(res.rigidization_recheck.max_violation),
                  res.rigidization_recheck.worst_record);
  e.rigidization = rigid.plan(res.rigidization.x);
  if (status == sy::EntryStatus::Optimal) status = rstatus;
  return finish(status, "", {});
}

}  // namespace

namespace {

// Usable beats not usable, then the lower cost (the database's merge policy, better_entry).
bool better(const sy::Entry& a, const sy::Entry& b) {
  const bool ua = sy::is_usable(a.status), ub = sy::is_usable(b.status);
  if (ua != ub) return ua;
  return ua && a.cost < b.cost;
}

// Clusters of sorted costs: a new minimum starts where a cost exceeds the cluster's first by more
// than `tol` relative.
int count_minima(std::vector<double> costs, double tol) {
  std::sort(costs.begin(), costs.end());
  int n = 0;
  double first = 0.0;
  for (double c : costs)
    if (n == 0 || c > first + tol * std::max(std::abs(first), 1e-300)) {
      ++n;
      first = c;
    }
  return n;
}

// Runs `starts` in order (all of them, or until the first usable one) and keeps the best.
PlanResult run_starts(const Scenario& sc, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                      std::int64_t grid_index, const PlanOptions& opt, ApproachProblem& approach,
                      const std::vector<SearchStart>& starts, bool first_usable) {
  const auto t_start = std::chrono::steady_clock::now();
  auto say = [&](const std::string& line) {
    if (opt.progress) opt.progress(line);
  };
  const int n_starts = static_cast<int>(starts.size());
  PlanResult res;
  std::int32_t iterations = 0;
  std::string failures;
  int best = -1, ran = 0;
  std::vector<double> usable_costs;
  std::vector<StartRecord> records;
  const GlobalSearchSettings& g = sc.planner.global_search;
  StartControl ctl;
  ctl.prune = g.prune;
  ctl.duplicate_tolerance = g.duplicate_tolerance;
  int distinct_minima = 0, most_iterations = 0;
  for (int k = 0; k < n_starts; ++k) {
    const SearchStart& st = starts[static_cast<size_t>(k)];
    if (n_starts > 1) say("start " + std::to_string(k + 1) + " of " + std::to_string(n_starts) + " (" + sy::to_string(st.kind) + ")");
    const std::string prefix =
        opt.log_prefix.empty() || k == 0 ? opt.log_prefix : opt.log_prefix + "start" + std::to_string(k + 1) + ".";
    const bool warm = st.warm.approach_x.size() == approach.num_variables();
    const Eigen::VectorXd x0 = warm ? st.warm.approach_x : approach.initial_guess();
    const auto t_k = std::chrono::steady_clock::now();
    PlanResult r = plan_from(sc, models, omega_T0, grid_index, opt, approach, x0, prefix, &st.warm,
                             first_usable ? nullptr : &ctl);
    const double wall_k = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_k).count();
    ++ran;
    iterations += r.entry.solver_iterations;
    const bool usable = sy::is_usable(r.entry.status);
    records.push_back({st.kind, st.source, r.entry.status, r.entry.cost, r.entry.solver_iterations, wall_k,
                       r.failure, r.failure_record, r.pruned});
    // Whether this start's converged approach repeats an earlier one (what prune_reason judged).
    const bool converged = !first_usable && r.failure_record.phase != sy::FailurePhase::Approach;
    const bool repeat = converged && ctl.repeated_start(r.approach.x) >= 0;
    if (converged) {
      // The search's state for the next starts: converged approaches, their minima and iterations.
      if (!repeat) ++distinct_minima;
      ctl.converged.emplace_back(k + 1, r.approach.x);
      most_iterations = std::max(most_iterations, r.approach.stats.iterations);
      if (g.iteration_factor > 0.0)
        ctl.max_iter = std::max(30, static_cast<int>(std::ceil(g.iteration_factor * most_iterations)));
    }
    if (usable) {
      usable_costs.push_back(r.entry.cost);
    } else if (!r.pruned.empty()) {
      if (repeat)  // a duplicate is named among the failures; a start that could not win is not
        failures += (failures.empty() ? "" : "; ") + ("start " + std::to_string(k + 1) + ": " + r.pruned);
    } else {
      const std::string why = n_starts > 1 ? "start " + std::to_string(k + 1) + ": " + r.failure : r.failure;
      failures += (failures.empty() ? "" : "; ") + why;
      if (n_starts > 1) say(why);
    }
    if (k == 0 || better(r.entry, res.entry)) {
      res = std::move(r);
      if (usable) best = k;
    }
    if (usable && first_usable) break;
    if (!first_usable && g.prune && best >= 0) ctl.cost_bound = res.entry.cost;
    // The stopping rule (Boender and Rinnooy Kan): the posterior estimate of the number of minima
    // after n converged searches that found w, w (n - 1) / (n - w - 2), within 0.5 of w.
    const int n_done = static_cast<int>(ctl.converged.size()), w = distinct_minima;
    if (!first_usable && k + 1 >= g.min_starts && k + 1 < n_starts && n_done >= w + 3 &&
        static_cast<double>(w) * (n_done - 1) / (n_done - w - 2) < w + 0.5) {
      say("stopping after " + std::to_string(k + 1) + " starts: " + std::to_string(n_done) + " converged approaches, " +
          std::to_string(w) + " distinct");
      break;
    }
  }
  res.starts = std::move(records);
  sy::Entry& e = res.entry;
  e.solver_iterations = iterations;
  e.multistart.starts = ran;
  e.multistart.feasible_starts = static_cast<std::int32_t>(usable_costs.size());
  e.multistart.best_start = best;
  e.multistart.best_kind = best >= 0 ? starts[static_cast<size_t>(best)].kind : sy::StartKind::None;
  e.multistart.distinct_minima = count_minima(usable_costs, sc.planner.global_search.minima_tolerance);
  if (best < 0) res.failure = failures;
  e.failure = res.failure;
  e.failure_record = res.failure_record;  // the kept start's (the first, without a usable one)
  e.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  say(best >= 0 ? std::string("entry: ") + sy::to_string(e.status) +
                      (n_starts > 1 ? " (start " + std::to_string(best + 1) + " of " + std::to_string(ran) + ", " +
                                          sy::to_string(e.multistart.best_kind) + ", " +
                                          std::to_string(e.multistart.feasible_starts) + " usable, " +
                                          std::to_string(e.multistart.distinct_minima) + " distinct minima)"
                                    : "")
                : std::string("entry: ") + sy::to_string(e.status) + ": " + res.failure);
  return res;
}

}  // namespace

PlanResult plan_entry(const Scenario& sc, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                      std::int64_t grid_index, const PlanOptions& opt) {
  if (!omega_T0.allFinite()) throw Error("plan: tumble key must be finite", ErrorKind::Usage);
  if (sc.planner.starts < 1)
    throw Error("plan: planner.starts = " + std::to_string(sc.planner.starts) + ", expected >= 1", ErrorKind::Usage);
  ApproachProblem approach(sc, models, omega_T0);
  std::vector<SearchStart> starts;
  // A warm start goes first; the deterministic starts remain as fallbacks.
  if (opt.warm_start && opt.warm_start->approach_x.size() == approach.num_variables())
    starts.push_back({sy::StartKind::WarmStart, *opt.warm_start, -1});
  std::int64_t branch = 0;
  for (Eigen::VectorXd& x : approach.initial_guesses(sc.planner.starts)) {
    SearchStart st{sy::StartKind::IkBranch, {}, branch++};
    st.warm.approach_x = std::move(x);
    starts.push_back(std::move(st));
  }
  // Starts in order until one gives a usable entry; without one, the first start's record stands,
  // its failure extended by the others'.
  return run_starts(sc, models, omega_T0, grid_index, opt, approach, starts, true);
}

std::uint64_t node_seed(std::uint64_t global_seed, std::int64_t grid_index) {
  // splitmix64 of the global seed advanced by (index + 1) golden-ratio steps: distinct, well-mixed
  // seeds for neighbouring indices.
  return detail::splitmix_mix(global_seed + detail::kGolden * (static_cast<std::uint64_t>(grid_index) + 1));
}

namespace {

// Smallest signed distance over every pair of the collision model (allowed_near_grasp ones included)
// along the approach x at the re-check's density, against the moving Target and base as sample()
// gives them; the pair and time in `where`.
double closest_distance(const ApproachProblem& approach, const Eigen::VectorXd& x, const ScenarioModels& models,
                        int intervals, std::string& where) {
  const collision::CollisionModel& cm = *models.collision;
  collision::CollisionData cd(cm);
  dynamics::Data fk(models.chaser);
  double closest = INFINITY;
  for (const ApproachSample& s : approach.sample(x, dense_times(approach.duration(), intervals))) {
    dynamics::forward_kinematics(models.chaser, fk, dynamics::SE3::Identity(), s.q);
    collision::compute_distances(cm, cd, fk, s.H_IB, s.H_IT, false);
    for (size_t k = 0; k < cm.pairs().size(); ++k)
      if (cd.pairs[k].distance < closest) {
        closest = cd.pairs[k].distance;
        where = cm.pairs()[k].name + " at t=" + std::to_string(s.t) + " s";
      }
  }
  return closest;
}

}  // namespace

std::vector<SearchStart> search_starts(const Scenario& sc, const ScenarioModels& models, const Eigen::Vector3d& omega_T0) {
  const GlobalSearchSettings& g = sc.planner.global_search;
  if (g.starts < 1)
    throw Error("plan: planner.global_search.starts = " + std::to_string(g.starts) + ", expected >= 1", ErrorKind::Usage);
  ApproachProblem approach(sc, models, omega_T0);
  const std::vector<Eigen::VectorXd> ends = approach.pregrasp_configurations(g.starts);
  std::vector<SearchStart> out;
  for (std::size_t b = 0; b < ends.size(); ++b) {
    SearchStart st{sy::StartKind::IkBranch, {}, static_cast<std::int64_t>(b)};
    st.warm.approach_x = approach.blend_to(ends[b]);
    // A blend that penetrates a shape (signed distance < 0 at the re-check's density) is replaced
    // by an OMPL path to the same branch; one that only comes closer than the margin stays, the
    // NLP's collision rows push it out. If OMPL finds no path the blend stays.
    std::string where;
    if (models.collision &&
        closest_distance(approach, st.warm.approach_x, models, sc.planner.approach.via_points * 10, where) < 0.0) {
      detail::OmplSeedOptions o;
      o.seed = detail::splitmix_mix(sc.planner.seed ^ 0x4F4D504C5345ED5EULL) + b;  // a stream of its own per branch
      const detail::OmplSeedResult path = detail::plan_seed_path(sc, models, omega_T0, ends[b], o);
      if (path.solved) {
        st.kind = sy::StartKind::PlannedPath;
        st.warm.approach_x = approach.follow_path(path.path);
      }
    }
    out.push_back(std::move(st));
  }
  // Perturbations of the branches in turn, from the node's seed (a stream apart from the IK's).
  std::uint64_t rng = sc.planner.seed ^ 0xD1B54A32D192ED03ULL;
  for (std::size_t k = 0; static_cast<int>(out.size()) < g.starts; ++k) {
    const std::size_t b = k % ends.size();
    SearchStart st{sy::StartKind::Perturbation, {}, static_cast<std::int64_t>(b)};
    st.warm.approach_x = approach.perturbed_guess(ends[b], g.perturbation, rng);
    out.push_back(std::move(st));
  }
  return out;
}

PlanResult plan_global(const Scenario& sc, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                       std::int64_t grid_index, const std::vector<SearchStart>& starts, const PlanOptions& opt) {
  if (!omega_T0.allFinite()) throw Error("plan: tumble key must be finite", ErrorKind::Usage);
  if (starts.empty()) throw Error("plan: the global search needs at least one start", ErrorKind::Usage);
  ApproachProblem approach(sc, models, omega_T0);
  return run_starts(sc, models, omega_T0, grid_index, opt, approach, starts, false);
}

std::optional<synthesizer::Entry> improved_entry(const synthesizer::Entry& stored, const synthesizer::Entry& candidate,
                                                 double minima_tolerance) {
  if (!better(candidate, stored)) return std::nullopt;
  sy::Entry e = candidate;
  const auto& s = stored.multistart;
  const auto& c = candidate.multistart;
  e.multistart.starts = s.starts + c.starts;
  e.multistart.feasible_starts = s.feasible_starts + c.feasible_starts;
  e.multistart.best_start = s.starts + c.best_start;
  // The candidate's minima that are not the stored one's (the stored search's other minima are
  // not known any more: they are counted as they were).
  int extra = c.distinct_minima;
  if (sy::is_usable(stored.status) && count_minima({stored.cost, candidate.cost}, minima_tolerance) == 1) --extra;
  e.multistart.distinct_minima = s.distinct_minima + std::max(0, extra);
  e.solver_iterations = stored.solver_iterations + candidate.solver_iterations;
  e.wall_time_s = stored.wall_time_s + candidate.wall_time_s;
  return e;
}

}  // namespace tumblegrasp::planner

namespace tumblegrasp::planner {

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
