// Online refinement (online/refiner.hpp): a refined entry for a nearby estimate passes the outside
// re-check, a deadline miss and bad input fall back or are refused with their reasons, and the
// real-time calls neither wait for the worker nor allocate.
#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "../common/allocation_counter.hpp"
#include "../common/entry_recheck.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/online/refiner.hpp"
#include "tumblegrasp/planner/plan.hpp"

namespace tumblegrasp::online {
namespace {

constexpr double kDeg = M_PI / 180.0;

struct World {
  planner::Scenario sc = planner::default_scenario();
  planner::ScenarioModels models = planner::load_models(sc);
  synthesizer::Entry rest;  ///< the looked-up entry: the rest key, as a one-node database holds it
  World() { rest = planner::plan_entry(sc, models, Eigen::Vector3d::Zero(), 0).entry; }
};

World& setup() {
  static World s;
  return s;
}

// A true tumble state 0.5 deg/s per axis away from the rest node.
const Eigen::Vector3d kEstimate(0.5 * kDeg, -0.5 * kDeg, 0.5 * kDeg);

TEST(Refine, ANearbyEstimateGivesAnEntryThatPassesTheOutsideRecheck) {
  World& s = setup();
  ASSERT_TRUE(synthesizer::is_usable(s.rest.status)) << s.rest.failure;
  synthesizer::Entry out;
  RefineSettings settings;
  settings.deadline_s = 3600.0;  // correctness here (also under sanitizers); the deadline is the next test's subject
  const RefineReport r = refine(s.sc, s.models, settings, s.rest, kEstimate, out);
  ASSERT_EQ(r.outcome, RefineOutcome::Refined) << r.reason;
  EXPECT_TRUE(r.reason.empty());
  EXPECT_TRUE(synthesizer::is_usable(out.status));
  ASSERT_EQ(out.key.size(), 3);
  EXPECT_EQ(Eigen::Vector3d(out.key), kEstimate);
  EXPECT_EQ(out.grid_index, s.rest.grid_index);
  EXPECT_GE(r.starts, 1);
  EXPECT_GT(r.approach_iterations, 0);
  EXPECT_GT(r.wall_time_s, 0.0);
  EXPECT_TRUE(std::isfinite(r.cost_refined));
  const test::EntryRecheck rc = test::recheck_entry(s.sc, s.models, out);
  EXPECT_EQ(rc.violation_count, 0) << rc.worst.phase << " " << rc.worst.what << " at t=" << rc.worst.t << ": "
                                   << rc.worst.value << " outside [" << rc.worst.lo << ", " << rc.worst.hi << "]";
}

TEST(Refine, ADeadlineMissFallsBackAndLeavesTheOutputAlone) {
  World& s = setup();
  synthesizer::Entry out;
  out.grid_index = 77;
  RefineSettings settings;
  settings.deadline_s = 1e-4;  // no NLP solve ends this fast
  const RefineReport r = refine(s.sc, s.models, settings, s.rest, kEstimate, out);
  EXPECT_EQ(r.outcome, RefineOutcome::Fallback);
  // The planner stops at the deadline (PlanOptions::deadline); the reason is the deadline.
  EXPECT_EQ(r.reason.rfind("deadline missed: ", 0), 0u) << r.reason;
  EXPECT_GT(r.wall_time_s, settings.deadline_s);
  EXPECT_EQ(out.grid_index, 77);
  EXPECT_TRUE(std::isnan(r.cost_refined));
}

TEST(Refine, AnEntryWithoutATrajectoryFallsBackWithTheReason) {
  World& s = setup();
  synthesizer::Entry failed;
  failed.grid_index = 3;
  failed.key = Eigen::Vector3d::Zero();
  failed.status = synthesizer::EntryStatus::Infeasible;
  synthesizer::Entry out;
  const RefineReport r = refine(s.sc, s.models, {}, failed, kEstimate, out);
  EXPECT_EQ(r.outcome, RefineOutcome::Fallback);
  EXPECT_NE(r.reason.find("error: warm start: entry 3 (Infeasible) carries no trajectory"), std::string::npos)
      << r.reason;
}

TEST(Refine, BadSettingsAndEstimatesAreRefused) {
  World& s = setup();
  synthesizer::Entry out;
  RefineSettings bad;
  bad.deadline_s = 0.0;
  EXPECT_THROW(refine(s.sc, s.models, bad, s.rest, kEstimate, out), Error);
  bad = {};
  bad.max_iterations = -1;
  EXPECT_THROW(refine(s.sc, s.models, bad, s.rest, kEstimate, out), Error);
  EXPECT_THROW(refine(s.sc, s.models, {}, s.rest, Eigen::Vector3d(NAN, 0, 0), out), Error);
  EXPECT_THROW(Refiner(s.sc, s.models, bad), Error);
}

TEST(Refiner, TheCounterSeesThisThreadsAllocationsOnly) {
  if (!test::kCountsAllocations) GTEST_SKIP() << "AddressSanitizer build: allocations are not counted";
  EXPECT_GT(test::allocations_in_this_thread([] {
              volatile int* p = new int(3);
              delete p;
            }),
            0);
  std::thread other;
  EXPECT_EQ(test::allocations_in_this_thread([&] {
              other = std::thread([] {
                volatile int* p = new int(4);
                delete p;
              });
              other.join();
            }),
            1);  // std::thread's own state, allocated here; the other thread's int is not counted
}

TEST(Refiner, TheRealTimeCallsNeitherWaitNorAllocateWhileTheWorkerPlans) {
  World& s = setup();
  RefineSettings settings;
  settings.deadline_s = 3600.0;  // no deadline miss, however slow the build (sanitizers)
  Refiner refiner(s.sc, s.models, settings);
  EXPECT_EQ(refiner.outcome(), RefineOutcome::Idle);
  EXPECT_EQ(&refiner.choose(s.rest), &s.rest);
  refiner.request(s.rest, kEstimate);
  // The worker plans for about a second; the calls below return at once while it does (a call
  // that waited for it would see its end).
  RefineOutcome seen = RefineOutcome::Idle;
  const synthesizer::Entry* chosen = nullptr;
  const synthesizer::Entry* refined = &s.rest;
  const long allocations = test::allocations_in_this_thread([&] {
    seen = refiner.outcome();
    chosen = &refiner.choose(s.rest);
    refined = refiner.refined();
  });
  EXPECT_EQ(allocations, 0);  // 0 also when the build cannot count (kCountsAllocations, ASan)
  EXPECT_EQ(seen, RefineOutcome::Running);
  EXPECT_EQ(chosen, &s.rest);
  EXPECT_EQ(refined, nullptr);
  EXPECT_THROW(refiner.request(s.rest, kEstimate), Error);  // one at a time

  const RefineReport r = refiner.wait();
  ASSERT_EQ(r.outcome, RefineOutcome::Refined) << r.reason;
  EXPECT_EQ(refiner.outcome(), RefineOutcome::Refined);
  const long after = test::allocations_in_this_thread([&] { chosen = &refiner.choose(s.rest); });
  EXPECT_EQ(after, 0);
  ASSERT_NE(chosen, &s.rest);
  EXPECT_EQ(chosen, refiner.refined());
  EXPECT_EQ(Eigen::Vector3d(chosen->key), kEstimate);
}

TEST(Refiner, RefusesAnUnusableLookedUpEntryAndANonFiniteEstimate) {
  World& s = setup();
  Refiner refiner(s.sc, s.models);
  synthesizer::Entry failed = s.rest;
  failed.status = synthesizer::EntryStatus::SolverFailed;
  EXPECT_THROW(refiner.request(failed, kEstimate), Error);
  EXPECT_THROW(refiner.request(s.rest, Eigen::Vector3d(0, INFINITY, 0)), Error);
  EXPECT_EQ(refiner.outcome(), RefineOutcome::Idle);
  EXPECT_EQ(refiner.wait().outcome, RefineOutcome::Idle);
}

}  // namespace
}  // namespace tumblegrasp::online
