#include "tumblegrasp/online/refiner.hpp"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <vector>

#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/core/number_text.hpp"
#include "tumblegrasp/planner/plan.hpp"

namespace tumblegrasp::online {

namespace {

using Clock = std::chrono::steady_clock;

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::string seconds(double s) {
  return number_text(s, 3) + " s";
}

void check_settings(const RefineSettings& s) {
  if (!(s.deadline_s > 0.0) || !std::isfinite(s.deadline_s))
    throw Error("refine: deadline_s = " + std::to_string(s.deadline_s) + ", expected a finite value > 0",
                ErrorKind::Usage);
  if (s.hessian_refresh < 0)
    throw Error("refine: hessian_refresh = " + std::to_string(s.hessian_refresh) + ", expected >= 0", ErrorKind::Usage);
  if (s.max_iterations < 0)
    throw Error("refine: max_iterations = " + std::to_string(s.max_iterations) + ", expected >= 0", ErrorKind::Usage);
}

// The scenario the refinement plans with: the iteration cap, the Hessian refresh and one
// deterministic start behind the warm start (the deadline is PlanOptions::deadline).
planner::Scenario refinement_scenario(const planner::Scenario& sc, const RefineSettings& s) {
  planner::Scenario r = sc;
  if (s.max_iterations > 0) r.planner.max_iter = s.max_iterations;
  if (s.hessian_refresh > 0) r.planner.hessian_refresh = s.hessian_refresh;
  r.planner.starts = 1;
  return r;
}

// refine() timed from `start` (the request).
RefineReport refine_since(Clock::time_point start, const planner::Scenario& scenario,
                          const planner::ScenarioModels& models, const RefineSettings& settings,
                          const synthesizer::Entry& looked_up, const Eigen::Vector3d& omega, synthesizer::Entry& out) {
  const double cpu0 = thread_cpu_s();
  RefineReport rep;
  rep.key = omega;
  rep.cost_looked_up = looked_up.approach_stats.cost + looked_up.rigidization_stats.cost;
  auto finish = [&](RefineOutcome o, std::string reason) {
    rep.outcome = o;
    rep.reason = std::move(reason);
    rep.wall_time_s = std::chrono::duration<double>(Clock::now() - start).count();
    rep.cpu_time_s = thread_cpu_s() - cpu0;
    return rep;
  };
  try {
    const planner::Scenario sc = refinement_scenario(scenario, settings);
    const planner::WarmStart warm = planner::warm_start_from_entry(sc, models, looked_up);
    planner::PlanOptions opt;
    opt.warm_start = &warm;
    opt.deadline =
        start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(settings.deadline_s));
    planner::PlanResult r;
    if (settings.cold_start_after_warm) {
      r = planner::plan_entry(sc, models, omega, looked_up.grid_index, opt);
    } else {
      const std::vector<planner::SearchStart> starts{{synthesizer::StartKind::WarmStart, warm, -1}};
      opt.warm_start = nullptr;  // the one start is the warm one
      r = planner::plan_global(sc, models, omega, looked_up.grid_index, starts, opt);
    }
    rep.starts = static_cast<std::int32_t>(r.starts.size());
    rep.approach_iterations = r.entry.approach_stats.iterations;
    rep.rigidization_iterations = r.entry.rigidization_stats.iterations;
    // Past the deadline first: each solve stops at it, so an unusable plan may be its consequence.
    const double wall = std::chrono::duration<double>(Clock::now() - start).count();
    if (wall > settings.deadline_s)
      return finish(RefineOutcome::Fallback,
                    "deadline missed: " + seconds(wall) + " > " + seconds(settings.deadline_s));
    if (!synthesizer::is_usable(r.entry.status)) return finish(RefineOutcome::Fallback, "unusable: " + r.failure);
    rep.cost_refined = r.entry.approach_stats.cost + r.entry.rigidization_stats.cost;
    out = std::move(r.entry);
    return finish(RefineOutcome::Refined, "");
  } catch (const std::exception& e) {
    return finish(RefineOutcome::Fallback, std::string("error: ") + e.what());
  }
}

}  // namespace

const char* to_string(RefineOutcome o) noexcept {
  switch (o) {
    case RefineOutcome::Idle: return "idle";
    case RefineOutcome::Running: return "running";
    case RefineOutcome::Refined: return "refined";
    case RefineOutcome::Fallback: return "fallback";
  }
  return "unknown";
}

RefineReport refine(const planner::Scenario& scenario, const planner::ScenarioModels& models,
                    const RefineSettings& settings, const synthesizer::Entry& looked_up,
                    const Eigen::Vector3d& omega_estimate, synthesizer::Entry& out) {
  check_settings(settings);
  if (!omega_estimate.allFinite()) throw Error("refine: the tumble estimate must be finite", ErrorKind::Usage);
  return refine_since(Clock::now(), scenario, models, settings, looked_up, omega_estimate, out);
}

Refiner::Refiner(const planner::Scenario& scenario, const planner::ScenarioModels& models, RefineSettings settings)
    : scenario_(scenario), models_(models), settings_(settings) {
  check_settings(settings_);
}

Refiner::~Refiner() {
  join();
}

void Refiner::join() {
  if (worker_.joinable()) worker_.join();
}

void Refiner::request(const synthesizer::Entry& looked_up, const Eigen::Vector3d& omega_estimate) {
  if (outcome() == RefineOutcome::Running)
    throw Error("Refiner::request: a refinement is running (wait() for it first)", ErrorKind::Usage);
  if (!omega_estimate.allFinite())
    throw Error("Refiner::request: the tumble estimate must be finite", ErrorKind::Usage);
  if (!synthesizer::is_usable(looked_up.status))
    throw Error("Refiner::request: the looked-up entry (grid index " + std::to_string(looked_up.grid_index) + ") is " +
                    synthesizer::to_string(looked_up.status) + ": nothing to fall back to",
                ErrorKind::Usage);
  join();
  published_.store(nullptr, std::memory_order_release);
  outcome_.store(RefineOutcome::Running, std::memory_order_release);
  looked_up_ = std::make_unique<synthesizer::Entry>(looked_up);
  result_ = std::make_unique<synthesizer::Entry>();
  report_ = {};
  const Clock::time_point start = Clock::now();
  worker_ = std::thread([this, start, omega_estimate] {
    report_ = refine_since(start, scenario_, models_, settings_, *looked_up_, omega_estimate, *result_);
    if (report_.outcome == RefineOutcome::Refined) published_.store(result_.get(), std::memory_order_release);
    outcome_.store(report_.outcome, std::memory_order_release);
  });
}

RefineReport Refiner::wait() {
  join();
  return report_;
}

}  // namespace tumblegrasp::online
