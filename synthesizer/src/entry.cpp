#include "tumblegrasp/synthesizer/entry.hpp"

#include <cmath>
#include <cstdio>
#include <iterator>
#include <string>

#include "tumblegrasp/core/number_text.hpp"

namespace tumblegrasp::synthesizer {

const char* to_string(EntryStatus s) noexcept {
  switch (s) {
    case EntryStatus::Optimal: return "Optimal";
    case EntryStatus::Acceptable: return "Acceptable";
    case EntryStatus::Infeasible: return "Infeasible";
    case EntryStatus::SolverFailed: return "SolverFailed";
    case EntryStatus::NotSolved: return "NotSolved";
  }
  return "Unknown";
}

const char* to_string(StartKind k) noexcept {
  switch (k) {
    case StartKind::None: return "none";
    case StartKind::IkBranch: return "ik_branch";
    case StartKind::Perturbation: return "perturbation";
    case StartKind::Neighbour: return "neighbour";
    case StartKind::WarmStart: return "warm_start";
    case StartKind::PlannedPath: return "planned_path";
  }
  return "unknown";
}

namespace {

constexpr const char* kPhaseNames[] = {
    "none", "approach", "tracking", "rigidization", "approach_recheck", "rigidization_recheck", "worker"};
constexpr const char* kKindNames[] = {
    "none",      "solver_status", "joint_position",   "joint_velocity",   "joint_torque",
    "fov_pitch", "depth",         "pixel_velocity_x", "pixel_velocity_y", "collision",
    "terminal",  "lookahead",     "numerical",        "process",          "exception"};

template <typename E, std::size_t N>
bool lookup(std::string_view name, const char* const (&names)[N], E& out) noexcept {
  for (std::size_t i = 0; i < N; ++i)
    if (name == names[i]) {
      out = static_cast<E>(i);
      return true;
    }
  return false;
}

bool same(double a, double b) noexcept {
  return (std::isnan(a) && std::isnan(b)) || a == b;
}

std::string short_num(double v) {
  return number_text(v, kDigitsShort);
}

}  // namespace

const char* to_string(FailurePhase p) noexcept {
  const auto i = static_cast<std::size_t>(p);
  return i < std::size(kPhaseNames) ? kPhaseNames[i] : "unknown";
}

const char* to_string(FailureKind k) noexcept {
  const auto i = static_cast<std::size_t>(k);
  return i < std::size(kKindNames) ? kKindNames[i] : "unknown";
}

bool from_string(std::string_view name, FailurePhase& out) noexcept {
  return lookup(name, kPhaseNames, out);
}
bool from_string(std::string_view name, FailureKind& out) noexcept {
  return lookup(name, kKindNames, out);
}

bool FailureRecord::operator==(const FailureRecord& o) const noexcept {
  return phase == o.phase && kind == o.kind && index == o.index && same(t, o.t) && same(value, o.value) &&
         same(bound, o.bound) && solver_status == o.solver_status && constraint == o.constraint;
}

std::string describe(const FailureRecord& r) {
  if (r.empty()) return "none";
  std::string s = std::string(to_string(r.phase)) + " " + to_string(r.kind);
  // A solver status's index is its worst row's, which `constraint` names in full.
  if (r.index >= 0 && r.kind != FailureKind::SolverStatus) s += "[" + std::to_string(r.index) + "]";
  if (!r.solver_status.empty()) s += " " + r.solver_status;
  if (!std::isnan(r.t)) s += " at t=" + short_num(r.t) + " s";
  if (!std::isnan(r.value) || !std::isnan(r.bound)) s += ": " + short_num(r.value) + " beyond " + short_num(r.bound);
  if (!r.constraint.empty()) s += " (" + r.constraint + ")";
  return s;
}

Result Entry::reference(double t, ReferenceSample& out) const noexcept {
  if (!std::isfinite(t)) return Result::ErrorInvalidInput;
  return (t < phases.t_f1) ? approach.evaluate(t, out) : tracking.evaluate(t, out);
}

namespace {
std::string num(double v) {
  return number_text(v, kDigitsExact);
}
}  // namespace

std::vector<std::string> find_problems(const Entry& e, std::size_t key_size) {
  std::vector<std::string> out;
  if (static_cast<std::size_t>(e.key.size()) != key_size)
    out.push_back("key: has " + std::to_string(e.key.size()) + " values, expected " + std::to_string(key_size));
  else if (!e.key.allFinite())
    out.push_back("key: contains NaN or inf");
  const auto s = static_cast<std::int32_t>(e.status);
  if (s < 0 || s > 4) out.push_back("status: " + std::to_string(s) + " is not an EntryStatus (0..4)");
  if (!is_usable(e.status)) return out;

  const PhaseTimes& p = e.phases;
  if (!(std::isfinite(p.t_f1) && std::isfinite(p.t_f2) && std::isfinite(p.t_f3) && p.t_f1 > 0.0 && p.t_f2 > p.t_f1 &&
        p.t_f3 > 0.0))
    out.push_back("phases: expected 0 < t_f1 < t_f2 and t_f3 > 0, got t_f1 = " + num(p.t_f1) +
                  ", t_f2 = " + num(p.t_f2) + ", t_f3 = " + num(p.t_f3));

  const RigidizationPlan& r = e.rigidization;
  const int nj = r.num_joints();
  if (nj < 1 || r.num_parameters() < 1)
    out.push_back("rigidization.parameters: is " + std::to_string(r.parameters.rows()) + " x " +
                  std::to_string(r.parameters.cols()) + ", expected n_joints >= 1 rows and N_B >= 1 columns");
  if (r.q_start.size() != nj || r.qd_start.size() != nj)
    out.push_back("rigidization.q_start/qd_start: have " + std::to_string(r.q_start.size()) + "/" +
                  std::to_string(r.qd_start.size()) + " values, expected " + std::to_string(nj));
  if (!r.parameters.allFinite() || !r.q_start.allFinite() || !r.qd_start.allFinite())
    out.push_back("rigidization: contains NaN or inf");
  if (!(std::abs(r.duration - p.t_f3) <= 1e-9))
    out.push_back("rigidization.duration: " + num(r.duration) + " s, expected t_f3 = " + num(p.t_f3) + " s");

  append_problems(e.approach, nj, "approach", out);
  append_problems(e.tracking, nj, "tracking", out);
  constexpr double tol = 1e-9;
  if (e.approach.num_samples() >= 2 &&
      !(std::abs(e.approach.t_begin()) <= tol && std::abs(e.approach.t_end() - p.t_f1) <= tol))
    out.push_back("approach.t: covers [" + num(e.approach.t_begin()) + ", " + num(e.approach.t_end()) +
                  "] s, expected [0, t_f1 = " + num(p.t_f1) + "]");
  if (e.tracking.num_samples() >= 2 &&
      !(std::abs(e.tracking.t_begin() - p.t_f1) <= tol && std::abs(e.tracking.t_end() - p.t_f2) <= tol))
    out.push_back("tracking.t: covers [" + num(e.tracking.t_begin()) + ", " + num(e.tracking.t_end()) +
                  "] s, expected [t_f1 = " + num(p.t_f1) + ", t_f2 = " + num(p.t_f2) + "]");
  return out;
}

}  // namespace tumblegrasp::synthesizer
