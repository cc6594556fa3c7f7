// The checks of an entry shared by writer, reader and validation (docs/database.md): its key on
// the grid, its shapes, and the consistency of its status, multistart counts and failure record.
#include <algorithm>
#include <cmath>
#include <string_view>

#include "codec.hpp"

namespace tumblegrasp::database::detail {

namespace sy = synthesizer;

namespace {

// grid_index inside the grid, and the key equal to the grid node's (within 1e-9 of the axis's
// spacing or bounds), unless the key's size or finiteness is already a find_problems() problem.
void key_problems(const sy::Entry& e, const GridSpec& grid, std::vector<std::string>& out) {
  if (e.grid_index < 0 || e.grid_index >= grid.size()) {
    out.push_back("grid_index: " + std::to_string(e.grid_index) + " is outside the grid [0, " +
                  std::to_string(grid.size()) + ")");
    return;
  }
  if (static_cast<std::size_t>(e.key.size()) != grid.dimensions() || !e.key.allFinite()) return;
  const Eigen::VectorXd node = grid.key(e.grid_index);
  for (std::size_t d = 0; d < grid.dimensions(); ++d) {
    const double spacing = grid.counts[d] > 1 ? (grid.upper[d] - grid.lower[d]) / double(grid.counts[d] - 1) : 0.0;
    const double tol = 1e-9 * std::max({spacing, std::abs(grid.lower[d]), std::abs(grid.upper[d])});
    const auto i = static_cast<Eigen::Index>(d);
    if (!(std::abs(e.key(i) - node(i)) <= tol))
      out.push_back("key[" + std::to_string(d) + "] (" + grid.key_spec.names[d] + "): " + num(e.key(i)) +
                    ", expected the grid node value " + num(node(i)) + " of grid_index " +
                    std::to_string(e.grid_index));
  }
}

// A non-empty joint array `name` must have `nj` rows.
void rows_problem(Eigen::Index rows, Eigen::Index size, std::int64_t nj, const char* name,
                  std::vector<std::string>& out) {
  if (rows != nj && size != 0)
    out.push_back(std::string(name) + ": has " + std::to_string(rows) +
                  " rows, expected n_joints = " + std::to_string(nj));
}

// Shapes must agree with one joint count (rigidization rows), so the row encoding is exact; the
// arrays of each reference have one sample count.
void shape_problems(const sy::Entry& e, std::vector<std::string>& out) {
  const std::int64_t nj = joints_of(e);
  rows_problem(e.approach.q.rows(), e.approach.q.size(), nj, "approach.q", out);
  rows_problem(e.approach.qd.rows(), e.approach.qd.size(), nj, "approach.qd", out);
  rows_problem(e.tracking.q.rows(), e.tracking.q.size(), nj, "tracking.q", out);
  rows_problem(e.tracking.qd.rows(), e.tracking.qd.size(), nj, "tracking.qd", out);
  rows_problem(e.rigidization.parameters.rows(), e.rigidization.parameters.size(), nj, "rigidization.parameters", out);
  if (e.rigidization.q_start.size() != nj || e.rigidization.qd_start.size() != nj)
    out.push_back("rigidization.q_start/qd_start: have " + std::to_string(e.rigidization.q_start.size()) + "/" +
                  std::to_string(e.rigidization.qd_start.size()) +
                  " values, expected n_joints = " + std::to_string(nj));
  const sy::SampledReference* refs[2] = {&e.approach, &e.tracking};
  for (const auto* ref : refs) {
    const Eigen::Index n = ref->t.size();
    if (ref->position_ge.cols() != n || ref->quaternion_ge_wxyz.cols() != n || ref->twist_ge.cols() != n ||
        ref->q.cols() != n || ref->qd.cols() != n) {
      out.push_back(std::string(ref == &e.approach ? "approach" : "tracking") +
                    ": arrays have different sample counts");
    }
  }
}

// The multistart counts among themselves: 0 <= feasible <= starts, best_start and distinct_minima
// in range, best_kind none exactly when there is no best start.
void multistart_problems(const sy::MultiStartStats& ms, std::vector<std::string>& out) {
  if (ms.starts < 0 || ms.feasible_starts < 0 || ms.feasible_starts > ms.starts)
    out.push_back("multistart: expected 0 <= feasible_starts <= starts, got feasible_starts = " +
                  std::to_string(ms.feasible_starts) + ", starts = " + std::to_string(ms.starts));
  if (ms.best_start < -1 || (ms.best_start >= 0 && ms.best_start >= ms.starts))
    out.push_back("multistart.best_start: " + std::to_string(ms.best_start) +
                  ", expected -1 or in [0, starts = " + std::to_string(ms.starts) + ")");
  if (ms.distinct_minima < 0 || ms.distinct_minima > ms.feasible_starts)
    out.push_back("multistart.distinct_minima: " + std::to_string(ms.distinct_minima) +
                  ", expected in [0, feasible_starts = " + std::to_string(ms.feasible_starts) + "]");
  if ((ms.best_start < 0) != (ms.best_kind == sy::StartKind::None))
    out.push_back(std::string("multistart.best_kind: ") + sy::to_string(ms.best_kind) + " with best_start " +
                  std::to_string(ms.best_start) + ", expected none exactly when best_start is -1");
}

// Phase and kind known, both none or neither, an empty record when none, index >= -1.
void failure_record_problems(const sy::FailureRecord& f, std::vector<std::string>& out) {
  const bool phase_ok = std::string_view(sy::to_string(f.phase)) != "unknown";
  const bool kind_ok = std::string_view(sy::to_string(f.kind)) != "unknown";
  if (!phase_ok || !kind_ok)
    out.push_back(std::string("failure_record: phase ") + std::to_string(static_cast<int>(f.phase)) + ", kind " +
                  std::to_string(static_cast<int>(f.kind)) + ": not a FailurePhase / FailureKind");
  else if ((f.phase == sy::FailurePhase::None) != (f.kind == sy::FailureKind::None))
    out.push_back(std::string("failure_record: phase ") + sy::to_string(f.phase) + " with kind " +
                  sy::to_string(f.kind) + ", expected both none or neither");
  else if (f.phase == sy::FailurePhase::None && !(f == sy::FailureRecord{}))
    out.push_back("failure_record: phase none with fields set, expected an empty record");
  if (f.index < -1) out.push_back("failure_record.index: " + std::to_string(f.index) + ", expected >= -1");
}

// A usable entry has a finite cost and violation, a feasible best start, and no failure; an
// unusable one has no feasible start (and a NotSolved one no start at all).
void status_problems(const sy::Entry& e, std::vector<std::string>& out) {
  const auto& ms = e.multistart;
  if (sy::is_usable(e.status)) {
    if (!std::isfinite(e.cost)) out.push_back("cost: " + num(e.cost) + ", a usable entry needs a finite cost");
    if (!(std::isfinite(e.max_constraint_violation) && e.max_constraint_violation >= 0.0))
      out.push_back("max_constraint_violation: " + num(e.max_constraint_violation) +
                    ", a usable entry needs a finite value >= 0");
    if (ms.starts > 0 && (ms.feasible_starts < 1 || ms.best_start < 0))
      out.push_back("multistart: a usable entry from " + std::to_string(ms.starts) +
                    " starts needs feasible_starts >= 1 and best_start >= 0");
    if (!e.failure.empty()) out.push_back("failure: '" + e.failure + "' on a usable entry, expected empty");
    if (!(e.failure_record == sy::FailureRecord{}))
      out.push_back("failure_record: " + sy::describe(e.failure_record) + " on a usable entry, expected empty");
  } else {
    if (ms.feasible_starts != 0)
      out.push_back("multistart.feasible_starts: " + std::to_string(ms.feasible_starts) + " for status " +
                    sy::to_string(e.status) + ", expected 0 (an entry with a feasible start is usable)");
    if (e.status == sy::EntryStatus::NotSolved && ms.starts != 0)
      out.push_back("multistart.starts: " + std::to_string(ms.starts) + " for status NotSolved, expected 0");
  }
}

}  // namespace

std::vector<std::string> entry_problems(const sy::Entry& e, const GridSpec& grid) {
  std::vector<std::string> out = sy::find_problems(e, grid.dimensions());
  key_problems(e, grid, out);
  shape_problems(e, out);
  multistart_problems(e.multistart, out);
  failure_record_problems(e.failure_record, out);
  if (e.solver_iterations < 0 || e.approach_stats.iterations < 0 || e.tracking_stats.iterations < 0 ||
      e.rigidization_stats.iterations < 0)
    out.push_back("iterations: negative iteration count");
  status_problems(e, out);
  return out;
}

void append_copy_problems(const EncodedEntry& r, const sy::Entry& e, std::vector<std::string>& problems) {
  auto same = [](double copy, double exact) {
    return (std::isnan(copy) && std::isnan(exact)) || copy == exact;  // == also equates -0 and +0
  };
  const std::pair<const char*, std::pair<double, double>> pairs[] = {
      {"cost", {r.cost, e.cost}},
      {"max_violation", {r.max_violation, e.max_constraint_violation}},
      {"wall_time_s", {r.wall_time_s, e.wall_time_s}},  // the copy of run_stats[0]
      {"t_f1", {r.t_f1, e.phases.t_f1}},
      {"t_f2", {r.t_f2, e.phases.t_f2}},
      {"t_f3", {r.t_f3, e.phases.t_f3}}};
  for (const auto& [name, v] : pairs)
    if (!same(v.first, v.second))
      problems.push_back(std::string(name) + ": REAL column " + num(v.first) + " differs from the exact value " +
                         num(v.second) + " in 'scalars'");
}

}  // namespace tumblegrasp::database::detail
