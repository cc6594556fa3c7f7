// The searches over starts (plan.hpp): plan_entry's starts in order until one is usable, the global
// search's starts with its pruning, iteration cap and stopping rule, the global search's start list,
// and the merge of a further search's entry into a stored one.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "ompl_seed.hpp"
#include "plan_detail.hpp"
#include "splitmix.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/plan.hpp"

namespace tumblegrasp::planner {

namespace sy = synthesizer;

namespace {

using detail::say;
using detail::StartControl;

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

// The search's running record over the starts run so far (run_starts).
struct SearchState {
  PlanResult kept;                               // the start kept so far (the first, or the best usable)
  std::int32_t iterations = 0;                   // solver iterations over every start run
  std::string failures;                          // the starts' reasons, "; "-separated
  int best = -1, ran = 0;                        // the kept usable start's index (-1: none); starts run
  std::vector<double> usable_costs;              // the usable starts' entry costs
  std::vector<StartRecord> records;              // one per start run, in order
  StartControl ctl;                              // what the next start is told
  int distinct_minima = 0, most_iterations = 0;  // among the converged approaches
};

// Runs start k (0-based) of `starts` from its own point, with its own log prefix (the first start:
// opt.log_prefix; start K > 1: <log_prefix>startK.); its wall time (s) in `wall`. `ctl` as plan_from.
PlanResult run_start(const Scenario& sc, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                     std::int64_t grid_index, const PlanOptions& opt, ApproachProblem& approach,
                     const std::vector<SearchStart>& starts, int k, const StartControl* ctl, double& wall) {
  const int n_starts = static_cast<int>(starts.size());
  const SearchStart& st = starts[static_cast<size_t>(k)];
  if (n_starts > 1)
    say(opt,
        "start " + std::to_string(k + 1) + " of " + std::to_string(n_starts) + " (" + sy::to_string(st.kind) + ")");
  const std::string prefix =
      opt.log_prefix.empty() || k == 0 ? opt.log_prefix : opt.log_prefix + "start" + std::to_string(k + 1) + ".";
  const bool warm = st.warm.approach_x.size() == approach.num_variables();
  const Eigen::VectorXd x0 = warm ? st.warm.approach_x : approach.initial_guess();
  const auto t_k = std::chrono::steady_clock::now();
  PlanResult r = detail::plan_from(sc, models, omega_T0, grid_index, opt, approach, x0, prefix, &st.warm, ctl);
  wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_k).count();
  return r;
}

// Counts start k's converged approach (r's approach did not fail; the global search only) for the
// next starts: a distinct minimum unless it repeats an earlier one, and the iteration cap from the
// most iterations a converged approach took.
// A repaired start counts by its first approach (the search's NLP, without the tracking rows), and
// its repaired approach is kept too, so that a later start ending at either is a duplicate.
void note_converged(SearchState& s, const PlanResult& r, int k, const GlobalSearchSettings& g) {
  if (r.failure_record.phase == sy::FailurePhase::Approach) return;
  const bool repaired = r.first_approach_x.size() > 0;
  const Eigen::VectorXd& x = repaired ? r.first_approach_x : r.approach.x;
  if (s.ctl.repeated_start(x) < 0) ++s.distinct_minima;
  s.ctl.converged.emplace_back(k + 1, x);
  if (repaired) s.ctl.converged.emplace_back(k + 1, r.approach.x);
  s.most_iterations = std::max(s.most_iterations, repaired ? r.first_approach_iterations : r.approach.stats.iterations);
  if (g.iteration_factor > 0.0)
    s.ctl.max_iter = std::max(30, static_cast<int>(std::ceil(g.iteration_factor * s.most_iterations)));
}

// Adds unusable start k's reason to the failures ("start K: " first when there are several starts,
// said as progress too); of the pruned starts only a duplicate is named, a start that could not win
// is not.
void note_failure(SearchState& s, const PlanResult& r, int k, int n_starts, const PlanOptions& opt) {
  if (!r.pruned.empty()) {
    if (r.pruned.kind == PruneKind::Duplicate)
      s.failures += (s.failures.empty() ? "" : "; ") + ("start " + std::to_string(k + 1) + ": " + to_string(r.pruned));
    return;
  }
  const std::string why = n_starts > 1 ? "start " + std::to_string(k + 1) + ": " + r.failure : r.failure;
  s.failures += (s.failures.empty() ? "" : "; ") + why;
  if (n_starts > 1) say(opt, why);
}

// Counts start k's result r (run in `wall` s) in the search and keeps r if it is the first or beats
// the kept one; true if r is usable. `first_usable`: plan_entry's search (no converged approaches).
bool count_start(SearchState& s, PlanResult r, const SearchStart& st, int k, int n_starts, double wall,
                 bool first_usable, const GlobalSearchSettings& g, const PlanOptions& opt) {
  ++s.ran;
  s.iterations += r.entry.solver_iterations;
  const bool usable = sy::is_usable(r.entry.status);
  s.records.push_back({st.kind, st.source, r.entry.status, r.entry.cost, r.entry.solver_iterations, wall, r.failure,
                       r.failure_record, r.pruned, r.approach.stats.stalled, r.tracking_repaired});
  if (!first_usable) note_converged(s, r, k, g);
  if (usable)
    s.usable_costs.push_back(r.entry.cost);
  else
    note_failure(s, r, k, n_starts, opt);
  if (k == 0 || better(r.entry, s.kept.entry)) {
    s.kept = std::move(r);
    if (usable) s.best = k;
  }
  return usable;
}

// The stopping rule (Boender and Rinnooy Kan): true (and said as progress) once min_starts starts
// ran, one is left, and the posterior estimate of the number of minima after n converged searches
// that found w, w (n - 1) / (n - w - 2), is within 0.5 of w.
bool stop_searching(const SearchState& s, int k, int n_starts, const GlobalSearchSettings& g, const PlanOptions& opt) {
  const int n_done = static_cast<int>(s.ctl.converged.size()), w = s.distinct_minima;
  if (k + 1 >= g.min_starts && k + 1 < n_starts && n_done >= w + 3 &&
      static_cast<double>(w) * (n_done - 1) / (n_done - w - 2) < w + 0.5) {
    say(opt, "stopping after " + std::to_string(k + 1) + " starts: " + std::to_string(n_done) +
                 " converged approaches, " + std::to_string(w) + " distinct");
    return true;
  }
  return false;
}

// The progress line of the search's end: the entry's status, with several starts the winner (of
// `ran`), its kind, the usable starts and the minima; without a usable start the failures.
std::string entry_line(const sy::Entry& e, const std::string& failure, int best, int ran, int n_starts) {
  return best >= 0 ? std::string("entry: ") + sy::to_string(e.status) +
                         (n_starts > 1 ? " (start " + std::to_string(best + 1) + " of " + std::to_string(ran) + ", " +
                                             sy::to_string(e.multistart.best_kind) + ", " +
                                             std::to_string(e.multistart.feasible_starts) + " usable, " +
                                             std::to_string(e.multistart.distinct_minima) + " distinct minima)"
                                       : "")
                   : std::string("entry: ") + sy::to_string(e.status) + ": " + failure;
}

// The kept start's result with the search's record: every start's record, the iterations of all,
// the multi-start statistics, the failures (without a usable start) and the wall time since t_start.
PlanResult finish_search(SearchState& s, const std::vector<SearchStart>& starts, double minima_tolerance,
                         std::chrono::steady_clock::time_point t_start, const PlanOptions& opt) {
  PlanResult res = std::move(s.kept);
  res.starts = std::move(s.records);
  sy::Entry& e = res.entry;
  e.solver_iterations = s.iterations;
  e.multistart.starts = s.ran;
  e.multistart.feasible_starts = static_cast<std::int32_t>(s.usable_costs.size());
  e.multistart.best_start = s.best;
  e.multistart.best_kind = s.best >= 0 ? starts[static_cast<size_t>(s.best)].kind : sy::StartKind::None;
  e.multistart.distinct_minima = count_minima(s.usable_costs, minima_tolerance);
  if (s.best < 0) res.failure = s.failures;
  e.failure = res.failure;
  e.failure_record = res.failure_record;  // the kept start's (the first, without a usable one)
  e.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  say(opt, entry_line(e, res.failure, s.best, s.ran, static_cast<int>(starts.size())));
  return res;
}

// Runs `starts` in order (all of them, or until the first usable one) and keeps the best.
PlanResult run_starts(const Scenario& sc, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                      std::int64_t grid_index, const PlanOptions& opt, ApproachProblem& approach,
                      const std::vector<SearchStart>& starts, bool first_usable) {
  const auto t_start = std::chrono::steady_clock::now();
  const int n_starts = static_cast<int>(starts.size());
  const GlobalSearchSettings& g = sc.planner.global_search;
  SearchState s;
  s.ctl.prune = g.prune;
  s.ctl.duplicate_tolerance = g.duplicate_tolerance;
  s.ctl.watch.stall_iterations = g.stall_iterations;
  for (int k = 0; k < n_starts; ++k) {
    if (k > 0 && opt.deadline && std::chrono::steady_clock::now() >= *opt.deadline) break;
    double wall = 0.0;
    PlanResult r =
        run_start(sc, models, omega_T0, grid_index, opt, approach, starts, k, first_usable ? nullptr : &s.ctl, wall);
    const bool usable =
        count_start(s, std::move(r), starts[static_cast<size_t>(k)], k, n_starts, wall, first_usable, g, opt);
    if (usable && first_usable) break;
    if (!first_usable && g.prune && s.best >= 0) s.ctl.cost_bound = s.kept.entry.cost;
    if (!first_usable && stop_searching(s, k, n_starts, g, opt)) break;
  }
  return finish_search(s, starts, g.minima_tolerance, t_start, opt);
}

// Smallest signed distance over every pair of the collision model (allowed_near_grasp ones included)
// along the approach x at the re-check's density, against the moving Target and base as sample()
// gives them; the pair and time in `where`.
double closest_distance(const ApproachProblem& approach, const Eigen::VectorXd& x, const ScenarioModels& models,
                        int intervals, std::string& where) {
  const collision::CollisionModel& cm = *models.collision;
  collision::CollisionData cd(cm);
  dynamics::Data fk(models.chaser);
  double closest = INFINITY;
  for (const ApproachSample& s : approach.sample(x, detail::dense_times(approach.duration(), intervals))) {
    dynamics::forward_kinematics(models.chaser, fk, dynamics::SE3::Identity(), s.q);
    // Only the pairs that can come closer than the closest so far are computed.
    collision::distances_below(cm, cd, fk, s.H_IB, s.H_IT, 0.0, closest);
    for (size_t k = 0; k < cm.pairs().size(); ++k)
      if (cd.computed[k] && cd.pairs[k].distance < closest) {
        closest = cd.pairs[k].distance;
        where = cm.pairs()[k].name + " at t=" + std::to_string(s.t) + " s";
      }
  }
  return closest;
}

// One start per end point (IK branch b of the pre-grasp pose): the blend to it, or where that blend
// penetrates a shape (signed distance < 0 at the re-check's density), an OMPL path to the same
// branch; a blend that only comes closer than the margin stays, the NLP's collision rows push it
// out. If OMPL finds no path the blend stays.
std::vector<SearchStart> branch_starts(const Scenario& sc, const ScenarioModels& models,
                                       const Eigen::Vector3d& omega_T0, const ApproachProblem& approach,
                                       const std::vector<Eigen::VectorXd>& ends) {
  std::vector<SearchStart> out;
  for (std::size_t b = 0; b < ends.size(); ++b) {
    SearchStart st{sy::StartKind::IkBranch, {}, static_cast<std::int64_t>(b)};
    st.warm.approach_x = approach.blend_to(ends[b]);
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
  return out;
}

// quick_starts for the problem `approach` of the same key.
std::vector<SearchStart> quick_starts_of(const Scenario& sc, const ScenarioModels& models,
                                         const Eigen::Vector3d& omega_T0, const ApproachProblem& approach) {
  if (sc.planner.starts < 1)
    throw Error("plan: planner.starts = " + std::to_string(sc.planner.starts) + ", expected >= 1", ErrorKind::Usage);
  return branch_starts(sc, models, omega_T0, approach, approach.pregrasp_configurations(sc.planner.starts));
}

}  // namespace

std::vector<SearchStart> quick_starts(const Scenario& sc, const ScenarioModels& models,
                                      const Eigen::Vector3d& omega_T0) {
  return quick_starts_of(sc, models, omega_T0, ApproachProblem(sc, models, omega_T0));
}

PlanResult plan_entry(const Scenario& sc, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                      std::int64_t grid_index, const PlanOptions& opt) {
  if (!omega_T0.allFinite()) throw Error("plan: tumble key must be finite", ErrorKind::Usage);
  ApproachProblem approach(sc, models, omega_T0);
  std::vector<SearchStart> starts;
  // A warm start goes first; the deterministic starts remain as fallbacks.
  if (opt.warm_start && opt.warm_start->approach_x.size() == approach.num_variables())
    starts.push_back({sy::StartKind::WarmStart, *opt.warm_start, -1});
  for (SearchStart& st : quick_starts_of(sc, models, omega_T0, approach)) starts.push_back(std::move(st));
  // Starts in order until one gives a usable entry; without one, the first start's record stands,
  // its failure extended by the others'.
  return run_starts(sc, models, omega_T0, grid_index, opt, approach, starts, true);
}

std::uint64_t node_seed(std::uint64_t global_seed, std::int64_t grid_index) {
  // splitmix64 of the global seed advanced by (index + 1) golden-ratio steps: distinct, well-mixed
  // seeds for neighbouring indices.
  return detail::splitmix_mix(global_seed + detail::kGolden * (static_cast<std::uint64_t>(grid_index) + 1));
}

std::vector<SearchStart> search_starts(const Scenario& sc, const ScenarioModels& models,
                                       const Eigen::Vector3d& omega_T0) {
  const GlobalSearchSettings& g = sc.planner.global_search;
  if (g.starts < 1)
    throw Error("plan: planner.global_search.starts = " + std::to_string(g.starts) + ", expected >= 1",
                ErrorKind::Usage);
  ApproachProblem approach(sc, models, omega_T0);
  const std::vector<Eigen::VectorXd> ends = approach.pregrasp_configurations(g.starts);
  std::vector<SearchStart> out = branch_starts(sc, models, omega_T0, approach, ends);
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
