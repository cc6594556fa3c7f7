// The closed loop end to end on a synthetic, dynamically consistent entry (synthetic_entry.hpp):
// exact models and an exact camera follow the entry to the grasp and end at rest; a noisy camera
// with outliers still grasps; bad situations fail with a reason.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>

#include "../common/temp_dir.hpp"
#include "synthetic_entry.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/simulation/closed_loop.hpp"

namespace tumblegrasp::simulation {
namespace {

using namespace testing;
constexpr double kDeg = M_PI / 180.0;

const SyntheticCase& synthetic() {
  static const SyntheticCase c = make_synthetic_case(Eigen::Vector3d(0.6, -0.4, 0.5) * kDeg);
  return c;
}

synthesizer::Table table_of(const synthesizer::Entry& e) {
  return synthesizer::Table(synthesizer::KeySpec{}, std::vector<synthesizer::Entry>{e});
}

void print(const char* what, const RunOutcome& o) {
  std::printf(
      "%s: %s%s; key error %.2e rad/s; grasp %.3e m, %.4f deg, %.2e m/s, %.3f deg/s; tracking max %.3e m, %.4f deg; "
      "final |qd| %.2e rad/s; frames %ld, applied %ld, outliers %ld, dropped %ld; max |tau|/tau_max %.3f\n",
      what, o.success ? "success" : "FAILED ", o.failure.c_str(), (o.key_estimate - o.key_true).norm(),
      o.grasp_position_error, o.grasp_angle_error / kDeg, o.grasp_relative_speed, o.grasp_relative_rate / kDeg,
      o.max_tracking_position_error, o.max_tracking_angle_error / kDeg, o.final_joint_rate, o.frames, o.applied,
      o.rejected_outliers, o.dropped, o.max_torque_ratio);
}

TEST(ClosedLoop, ExactModelsNoNoiseFollowTheEntryToTheGraspAndEndAtRest) {
  const SyntheticCase& c = synthetic();
  const synthesizer::Table table = table_of(c.entry);
  ClosedLoopConfig cfg;
  cfg.camera.noise = false;
  const RunRecord rec = run_closed_loop(c.scene, table, cfg);
  print("exact", rec.outcome);
  for (const Event& e : rec.events) std::printf("  %8.3f %s %s\n", e.t, e.kind.c_str(), e.detail.c_str());
  const RunOutcome& o = rec.outcome;
  EXPECT_TRUE(o.success) << o.failure;
  EXPECT_LT(o.max_tracking_position_error, 1e-3);
  EXPECT_LT(o.max_tracking_angle_error, 0.1 * kDeg);
  EXPECT_LT(o.grasp_position_error, 1e-3);
  EXPECT_LT(o.grasp_angle_error, 0.1 * kDeg);
  EXPECT_LT(o.final_joint_rate, 1e-3);
  EXPECT_GT(o.dropped, 0) << "the camera loses G near contact";
  // The test's own fresh directory: a record of an earlier run cannot satisfy the checks.
  const test::TempDir tmp("tumblegrasp-closed-loop");
  const std::string dir = tmp.file("closed_loop_exact");
  ASSERT_FALSE(std::filesystem::exists(dir + "/record.csv"));
  write_record(rec, cfg, dir);
  ASSERT_TRUE(std::filesystem::exists(dir + "/record.csv")) << "write_record wrote no record";
  std::ifstream csv(dir + "/record.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_NE(header.find("chi2"), std::string::npos);
  EXPECT_NE(header.find("g_est_qz"), std::string::npos);
  std::string first;
  std::getline(csv, first);
  EXPECT_EQ(std::count(header.begin(), header.end(), ','), std::count(first.begin(), first.end(), ','))
      << "every row has every column";
  EXPECT_TRUE(std::filesystem::exists(dir + "/summary.json"));
}

// ClosedLoopConfig::refine: called once at -lead_s with the entry looked up then; an entry it returns
// is flown from t = 0, a refusal keeps the lookup at 0, and both are recorded.
TEST(ClosedLoop, ARefinedEntryIsFlownAndAFallbackKeepsTheLookup) {
  const SyntheticCase& c = synthetic();
  const synthesizer::Table table = table_of(c.entry);
  ClosedLoopConfig cfg;
  cfg.camera.noise = false;
  int calls = 0;
  Eigen::Vector3d seen = Eigen::Vector3d::Zero();
  cfg.refine.lead_s = 3.0;
  cfg.refine.run = [&](const synthesizer::Entry& looked_up, const Eigen::Vector3d& estimate, synthesizer::Entry& out,
                       std::string& note) {
    ++calls;
    seen = estimate;
    EXPECT_EQ(looked_up.grid_index, c.entry.grid_index);
    out = looked_up;  // the same motion, keyed by the estimate: it must be the one flown
    out.key = estimate;
    out.grid_index = 41;
    note = "test refinement";
    return true;
  };
  const RunRecord rec = run_closed_loop(c.scene, table, cfg);
  EXPECT_EQ(calls, 1);
  EXPECT_TRUE(rec.outcome.success) << rec.outcome.failure_detail;
  EXPECT_EQ(rec.outcome.refine, "refined");
  ASSERT_EQ(rec.outcome.key_selected.size(), 3);
  EXPECT_EQ(Eigen::Vector3d(rec.outcome.key_selected), seen);
  auto event = [&](const RunRecord& r, const std::string& kind) {
    const auto it = std::find_if(r.events.begin(), r.events.end(), [&](const Event& e) { return e.kind == kind; });
    return it == r.events.end() ? Event{NAN, "", ""} : *it;
  };
  EXPECT_NEAR(event(rec, "refine").t, -3.0, 2e-3);
  EXPECT_EQ(event(rec, "refine").detail, "refined: test refinement");
  EXPECT_EQ(event(rec, "lookup").detail.rfind("refined entry for the estimate at t = -3 s", 0), 0u)
      << event(rec, "lookup").detail;

  cfg.refine.run = [&](const synthesizer::Entry&, const Eigen::Vector3d&, synthesizer::Entry&, std::string& note) {
    ++calls;
    note = "deadline missed: 9 s > 3 s";
    return false;
  };
  const RunRecord fallback = run_closed_loop(c.scene, table, cfg);
  EXPECT_EQ(calls, 2);
  EXPECT_TRUE(fallback.outcome.success) << fallback.outcome.failure_detail;
  EXPECT_EQ(fallback.outcome.refine, "fallback: deadline missed: 9 s > 3 s");
  EXPECT_EQ(Eigen::Vector3d(fallback.outcome.key_selected), Eigen::Vector3d(c.entry.key));
  EXPECT_NEAR(event(fallback, "lookup").t, 0.0, 2e-3);

  cfg.refine.lead_s = cfg.observation_s;  // must start after the observation does
  EXPECT_THROW(run_closed_loop(c.scene, table, cfg), Error);
}

TEST(ClosedLoop, NoisyCameraWithOutliersStillGrasps) {
  const SyntheticCase& c = synthetic();
  const synthesizer::Table table = table_of(c.entry);
  ClosedLoopConfig cfg;
  cfg.camera.noise = true;
  cfg.camera.outlier_probability = 0.05;
  cfg.camera.seed = 3;
  const RunRecord rec = run_closed_loop(c.scene, table, cfg);
  print("noisy", rec.outcome);
  EXPECT_TRUE(rec.outcome.success) << rec.outcome.failure;
  EXPECT_GT(rec.outcome.rejected_outliers, 0);
}

TEST(ClosedLoop, AWrongTargetPoseFailsTheGraspWithAReason) {
  SyntheticCase c = synthetic();
  // The Target is 5 cm away from where the entry's plan had it, and the camera sees that: the
  // servo follows G, so the grasp still meets G (the point of tracking relative to G) ...
  c.scene.target0.H_IT.p += Eigen::Vector3d(0.0, 0.05, 0.0);
  const synthesizer::Table table = table_of(c.entry);
  ClosedLoopConfig cfg;
  cfg.camera.noise = false;
  const RunRecord rec = run_closed_loop(c.scene, table, cfg);
  print("shifted target", rec.outcome);
  EXPECT_LT(rec.outcome.grasp_position_error, 0.02);
  // ... while a capture envelope tighter than what is achieved is reported as the failure.
  cfg.grasp.position_m = 1e-9;
  const RunRecord tight = run_closed_loop(c.scene, table, cfg);
  EXPECT_FALSE(tight.outcome.success);
  EXPECT_EQ(tight.outcome.failure, "grasp_position");
}

TEST(ClosedLoop, AJointLeavingItsLimitFailsWithTheJoint) {
  SyntheticCase c = synthetic();
  // Joint 4 moves by +0.2 rad in the synthetic entry: a limit 0.05 rad above its start is crossed.
  // The controllers keep the URDF's limit (they do not know the plant's tighter one).
  ClosedLoopConfig cfg;
  cfg.controller_chaser = c.scene.chaser;
  c.scene.chaser.q_max[3] = c.scene.q0[3] + 0.05;
  const synthesizer::Table table = table_of(c.entry);
  cfg.camera.noise = false;
  const RunRecord rec = run_closed_loop(c.scene, table, cfg);
  EXPECT_FALSE(rec.outcome.success);
  EXPECT_EQ(rec.outcome.failure, "joint_limit");
  ASSERT_FALSE(rec.events.empty());
  bool named = false;
  for (const Event& e : rec.events) named = named || e.detail.find("joint 4") != std::string::npos;
  EXPECT_TRUE(named);
  // The breach as data: joint, phase, how far past the limit, and where the reference was.
  const JointLimitBreach& b = rec.outcome.limit_breach;
  std::printf("breach: %s\n", rec.outcome.failure_detail.c_str());
  EXPECT_EQ(b.joint, 4);
  EXPECT_TRUE(b.phase == 1 || b.phase == 2) << b.phase;
  EXPECT_EQ(b.limit, c.scene.chaser.q_max[3]);
  EXPECT_GT(b.excess, 0.0);
  EXPECT_LT(b.excess, 1e-2) << "caught at the first step past the limit";
  EXPECT_NEAR(b.excess, b.q - b.limit, 1e-15);
  EXPECT_LT(std::abs(b.ref_margin), 1e-3) << "the entry's reference itself reaches this limit, the plant follows it";
  EXPECT_NEAR(b.ref_margin, b.limit - b.q_ref, 1e-15);
  EXPECT_NE(rec.outcome.failure_detail.find("joint 4"), std::string::npos);
  EXPECT_NE(rec.outcome.failure_detail.find("upper limit"), std::string::npos);
  EXPECT_EQ(rec.outcome.limit_margin[b.phase - 1].joint, 4);
  EXPECT_NEAR(rec.outcome.limit_margin[b.phase - 1].margin, -b.excess, 1e-15);
}

// The plant's URDF velocity limits hold throughout: a run whose joints move faster than the
// plant's (tightened) limits fails `joint_rate` at the first such step, naming the joint.
TEST(ClosedLoop, AJointFasterThanItsVelocityLimitFailsWithTheJoint) {
  SyntheticCase c = synthetic();
  const synthesizer::Table table = table_of(c.entry);
  ClosedLoopConfig cfg;
  cfg.camera.noise = false;
  cfg.controller_chaser = c.scene.chaser;  // the controllers keep the URDF's limits
  const RunRecord nominal = run_closed_loop(c.scene, table, cfg);
  ASSERT_TRUE(nominal.outcome.success) << nominal.outcome.failure;
  const double r = nominal.outcome.max_joint_rate_ratio;
  ASSERT_GT(r, 0.0);
  ASSERT_LE(r, 1.0);
  c.scene.chaser.qd_max *= 0.5 * r;
  const RunRecord rec = run_closed_loop(c.scene, table, cfg);
  EXPECT_EQ(rec.outcome.failure, "joint_rate");
  EXPECT_NE(rec.outcome.failure_detail.find("beyond its velocity limit"), std::string::npos)
      << rec.outcome.failure_detail;
  EXPECT_GT(rec.outcome.max_joint_rate_ratio, 1.0);
  EXPECT_LT(rec.outcome.max_joint_rate_ratio, 1.01) << "caught at the first step beyond the limit";
}

TEST(ClosedLoop, TorquesClippedToTheEffortLimitsAreCountedAndNamedInTheFailure) {
  SyntheticCase c = synthetic();
  const synthesizer::Table table = table_of(c.entry);
  ClosedLoopConfig cfg;
  cfg.camera.noise = false;
  const RunRecord nominal = run_closed_loop(c.scene, table, cfg);
  ASSERT_TRUE(nominal.outcome.success) << nominal.outcome.failure;
  EXPECT_EQ(nominal.outcome.torque_saturated_steps, 0);
  ASSERT_GT(nominal.outcome.max_torque_ratio, 0.0);
  // Effort limits at a fifth of what the run commands at most: the controllers clip, the plant
  // cannot follow the entry, and the failure says the torques were clipped.
  c.scene.chaser.tau_max *= 0.2 * nominal.outcome.max_torque_ratio;
  const RunRecord rec = run_closed_loop(c.scene, table, cfg);
  print("effort limits at 0.2 x the need", rec.outcome);
  EXPECT_GT(rec.outcome.torque_saturated_steps, 0);
  EXPECT_LE(rec.outcome.max_torque_ratio, 1.0 + 1e-12) << "the controllers clip to the limits";
  bool event = false, named = rec.outcome.success;
  for (const Event& e : rec.events) {
    event = event || e.kind == "torque_saturation";
    named = named || (e.kind == "failure" && e.detail.find("clipped to the effort limits") != std::string::npos);
  }
  EXPECT_TRUE(event);
  EXPECT_TRUE(named);
  EXPECT_FALSE(rec.outcome.success) << "the entry cannot be followed at a fifth of the torque it needs";
}

TEST(ClosedLoop, NoUsableEntryNearTheKeyFailsTheLookup) {
  SyntheticCase c = synthetic();
  synthesizer::Entry unusable = c.entry;
  unusable.status = synthesizer::EntryStatus::Infeasible;
  const synthesizer::Table table = table_of(unusable);
  ClosedLoopConfig cfg;
  cfg.camera.noise = false;
  const RunRecord rec = run_closed_loop(c.scene, table, cfg);
  EXPECT_FALSE(rec.outcome.success);
  EXPECT_EQ(rec.outcome.failure, "lookup");
  bool named = false;
  for (const Event& e : rec.events) named = named || e.detail.find("for the estimated key") != std::string::npos;
  EXPECT_TRUE(named);
}

// The synthetic entry alone in a table whose tumble-rate limit is `limit_fraction` of its key's rate.
synthesizer::Table table_limited_to(const SyntheticCase& c, double limit_fraction) {
  synthesizer::TableOptions o;
  o.max_key_norm = limit_fraction * c.entry.key.norm();
  return synthesizer::Table(synthesizer::KeySpec{}, std::vector<synthesizer::Entry>{c.entry}, o);
}

// Whether an event of `kind` (any kind if empty) says `piece`.
bool has_event(const RunRecord& r, const std::string& piece, const std::string& kind = "") {
  return std::any_of(r.events.begin(), r.events.end(), [&](const Event& e) {
    return (kind.empty() || e.kind == kind) && e.detail.find(piece) != std::string::npos;
  });
}

// An estimate just beyond the table's tumble-rate limit (here the true rate itself lies 2% beyond
// it) is looked up scaled onto the limit, and the event says so; 11% beyond, or with no tolerance,
// the lookup fails naming the limit; a negative tolerance is refused.
TEST(ClosedLoop, AnEstimateJustBeyondTheTumbleRateLimitIsLookedUpOnIt) {
  const SyntheticCase& c = synthetic();
  const auto run = [&](double limit_fraction, double tolerance) {
    ClosedLoopConfig cfg;
    cfg.camera.noise = false;
    cfg.limit_tolerance = tolerance;
    return run_closed_loop(c.scene, table_limited_to(c, limit_fraction), cfg);
  };
  const RunRecord near = run(0.98, 0.05);
  EXPECT_TRUE(near.outcome.success) << near.outcome.failure;
  EXPECT_TRUE(has_event(near, "beyond the tumble-rate limit", "lookup"));
  EXPECT_EQ(near.outcome.key_selected, c.entry.key);
  for (const RunRecord& rec : {run(0.90, 0.05), run(0.98, 0.0)}) {
    EXPECT_EQ(rec.outcome.failure, "lookup");
    EXPECT_TRUE(has_event(rec, "ErrorBeyondTumbleLimit"));
    EXPECT_FALSE(has_event(rec, "scaled onto the limit"));
  }
  EXPECT_THROW(run(0.98, -0.01), Error);
}

// The refinement's lookup scales the same way: the refiner is handed the estimate on the limit (not
// beyond it) and the refine event says so; without the tolerance it falls back on the lookup's
// refusal and is not called.
TEST(ClosedLoop, TheRefinementPlansAnEstimateJustBeyondTheLimitOnIt) {
  const SyntheticCase& c = synthetic();
  const synthesizer::Table table = table_limited_to(c, 0.98);
  const double limit = table.options().max_key_norm;
  const auto run = [&](double tolerance, int& calls, double& seen_norm) {
    ClosedLoopConfig cfg;
    cfg.camera.noise = false;
    cfg.limit_tolerance = tolerance;
    cfg.refine.lead_s = 3.0;
    cfg.refine.run = [&](const synthesizer::Entry& looked_up, const Eigen::Vector3d& estimate, synthesizer::Entry& out,
                         std::string& note) {
      ++calls;
      seen_norm = estimate.norm();
      out = looked_up;
      out.key = estimate;
      note = "test refinement";
      return true;
    };
    return run_closed_loop(c.scene, table, cfg);
  };
  int calls = 0;
  double seen = NAN;
  const RunRecord scaled = run(0.05, calls, seen);
  EXPECT_EQ(calls, 1);
  EXPECT_LE(seen, limit * (1.0 + 1e-12));
  EXPECT_GE(seen, limit * (1.0 - 1e-12));
  EXPECT_TRUE(has_event(scaled, "scaled onto the limit", "refine"));
  EXPECT_EQ(scaled.outcome.refine, "refined");
  int refused_calls = 0;
  const RunRecord refused = run(0.0, refused_calls, seen);
  EXPECT_EQ(refused_calls, 0);
  EXPECT_EQ(refused.outcome.refine.rfind("fallback: lookup ErrorBeyondTumbleLimit", 0), 0u) << refused.outcome.refine;
}

}  // namespace
}  // namespace tumblegrasp::simulation

#include "tumblegrasp/simulation/monte_carlo.hpp"

namespace tumblegrasp::simulation {
// Rigidization near a limit (docs/control.md): joint 4's planned rigidization reaches its final
// configuration early, 0.002 rad below the upper limit, and the grasp is 0.01 rad beyond the plan's
// start. Eq. 16 as derived shifts the plan across the limit and the PD+ follows it there; the
// closed loop's default clamp keeps the reference inside and the run grasps and ends at rest.
TEST(ClosedLoop, TheRigidizationReferenceIsClampedIntoTheJointLimits) {
  SyntheticCase c = synthetic();
  synthesizer::RigidizationPlan& rp = c.entry.rigidization;
  const double q_final = rp.q_start[3] + 0.05;
  for (int i = 1; i < rp.parameters.cols(); ++i) rp.parameters(3, i) = q_final;
  c.scene.chaser.q_max[3] = q_final + 0.002;
  rp.q_start[3] -= 0.01;
  const synthesizer::Table table = table_of(c.entry);
  ClosedLoopConfig cfg;
  cfg.camera.noise = false;
  ClosedLoopConfig eq16 = cfg;
  eq16.rigidization_clamp = false;
  const RunRecord plain = run_closed_loop(c.scene, table, eq16);
  print("Eq. 16 as derived", plain.outcome);
  EXPECT_EQ(plain.outcome.failure, "joint_limit");
  EXPECT_EQ(plain.outcome.limit_breach.joint, 4);
  EXPECT_EQ(plain.outcome.limit_breach.phase, 3);
  const RunRecord clamped = run_closed_loop(c.scene, table, cfg);
  print("clamped", clamped.outcome);
  EXPECT_TRUE(clamped.outcome.success) << clamped.outcome.failure_detail;
  EXPECT_TRUE(has_event(clamped, "control points clamped into the joint limits", "rigidization_start"));
  EXPECT_GT(clamped.outcome.limit_margin[2].margin, 0.5 * cfg.rigidization_clamp_margin);
  for (const double bad : {-1e-3, 1.6}) {  // negative; more than half of a joint's range
    cfg.rigidization_clamp_margin = bad;
    try {
      run_closed_loop(c.scene, table, cfg);
      ADD_FAILURE() << "accepted rigidization_clamp_margin " << bad;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("rigidization_clamp_margin"), std::string::npos) << e.what();
    }
  }
  cfg.rigidization_clamp = false;
  EXPECT_NO_THROW(run_closed_loop(c.scene, table, cfg)) << "the margin is not read while the clamp is off";
}

namespace {

const ModelErrorBounds kDefaultBounds{};

// Keys are drawn in the box and within the database's tumble-rate limit; a run whose first key
// lies within it draws exactly what it drew without the limit.
TEST(MonteCarlo, KeysStayWithinTheTumbleRateLimit) {
  const SyntheticCase& c = synthetic();
  ModelErrorBounds b;
  b.key_spread_rad_s = 0.5 * kDeg;
  const synthesizer::Table open_table = table_of(c.entry);
  synthesizer::TableOptions limited;
  limited.max_key_norm = c.entry.key.norm();  // cuts the box through its centre
  const synthesizer::Table limited_table(synthesizer::KeySpec{}, std::vector<synthesizer::Entry>{c.entry}, limited);
  int beyond = 0;
  for (int i = 0; i < 200; ++i) {
    MonteCarloRun a, z;
    Scene sa, sz;
    ClosedLoopConfig ca, cz;
    draw_monte_carlo_run(c.scene, open_table, ClosedLoopConfig{}, 5, i, b, a, sa, ca);
    draw_monte_carlo_run(c.scene, limited_table, ClosedLoopConfig{}, 5, i, b, z, sz, cz);
    EXPECT_LE(z.key.norm(), limited.max_key_norm) << "run " << i;
    EXPECT_LE((z.key - c.entry.key).cwiseAbs().maxCoeff(), b.key_spread_rad_s * (1 + 1e-12)) << "run " << i;
    EXPECT_EQ(z.factors, a.factors) << "the other draws do not depend on the limit";
    EXPECT_EQ(z.target_com_offset, a.target_com_offset);
    EXPECT_EQ(cz.camera.seed, ca.camera.seed);
    EXPECT_EQ(sz.target0.omega_T, z.key);
    if (a.key.norm() > limited.max_key_norm)
      ++beyond;
    else
      EXPECT_EQ(z.key, a.key) << "run " << i;
  }
  EXPECT_GT(beyond, 50) << "the limit cuts the box: about half the first keys lie beyond it";
  synthesizer::TableOptions tiny;
  tiny.max_key_norm = 1e-9;  // far from the box
  const synthesizer::Table tiny_table(synthesizer::KeySpec{}, std::vector<synthesizer::Entry>{c.entry}, tiny);
  MonteCarloRun r;
  Scene s;
  ClosedLoopConfig cc;
  EXPECT_THROW(draw_monte_carlo_run(c.scene, tiny_table, ClosedLoopConfig{}, 5, 0, b, r, s, cc), Error);
}

// With a key ball the keys are uniform in it, whatever the table's box, and within the tumble-rate
// limit when that is smaller; a negative or non-finite ball is refused naming the field.
TEST(MonteCarlo, KeysInTheBallAreUniformInItAndWithinTheLimit) {
  const SyntheticCase& c = synthetic();
  ModelErrorBounds b;
  b.key_ball_rad_s = 2.0 * kDeg;
  const synthesizer::Table open_table = table_of(c.entry);
  synthesizer::TableOptions limited;
  limited.max_key_norm = 1.0 * kDeg;
  const synthesizer::Table limited_table(synthesizer::KeySpec{}, std::vector<synthesizer::Entry>{c.entry}, limited);
  const int n = 2000;
  int inner = 0, positive_x = 0, far_from_entry = 0;
  for (int i = 0; i < n; ++i) {
    MonteCarloRun a, z;
    Scene sa, sz;
    ClosedLoopConfig ca, cz;
    draw_monte_carlo_run(c.scene, open_table, ClosedLoopConfig{}, 7, i, b, a, sa, ca);
    ASSERT_LE(a.key.norm(), b.key_ball_rad_s) << "run " << i;
    if (a.key.norm() <= 0.5 * b.key_ball_rad_s) ++inner;
    if (a.key.x() > 0.0) ++positive_x;
    if ((a.key - c.entry.key).norm() > 1.0 * kDeg) ++far_from_entry;
    draw_monte_carlo_run(c.scene, limited_table, ClosedLoopConfig{}, 7, i, b, z, sz, cz);
    ASSERT_LE(z.key.norm(), limited.max_key_norm) << "run " << i;
  }
  // Uniform in the ball: 1/8 of the keys within half its radius (binomial sd 0.0074), half at x > 0.
  EXPECT_NEAR(double(inner) / n, 0.125, 0.03);
  EXPECT_NEAR(double(positive_x) / n, 0.5, 0.04);
  EXPECT_GT(far_from_entry, n / 2) << "the ball, not the one entry's +-key_spread box";
  for (double bad : {-1e-3, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    ModelErrorBounds w;
    w.key_ball_rad_s = bad;
    try {
      validate(w);
      ADD_FAILURE() << "accepted key_ball_rad_s = " << bad;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("key_ball_rad_s"), std::string::npos) << e.what();
    }
  }
}

// Every name bound_names() lists sets its own field, and no other name sets any.
TEST(MonteCarlo, EveryListedBoundNameSetsItsField) {
  std::stringstream names(bound_names());
  int count = 0;
  for (std::string name; std::getline(names >> std::ws, name, ',');) {
    ModelErrorBounds b;
    ASSERT_TRUE(set_bound(b, name, 0.5)) << name;
    EXPECT_NE(std::memcmp(&b, &kDefaultBounds, sizeof b), 0) << name << " changed nothing";
    ++count;
  }
  EXPECT_EQ(count, 8);
  ModelErrorBounds b;
  EXPECT_FALSE(set_bound(b, "key_spread_deg_s", 0.5));
  EXPECT_EQ(std::memcmp(&b, &kDefaultBounds, sizeof b), 0);
}

TEST(MonteCarlo, WilsonInterval) {
  double lo, hi;
  wilson_interval(95, 100, lo, hi);
  EXPECT_NEAR(lo, 0.8882, 1e-3);  // standard tables
  EXPECT_NEAR(hi, 0.9785, 1e-3);
  wilson_interval(0, 10, lo, hi);
  EXPECT_EQ(lo, 0.0);
  EXPECT_NEAR(hi, 0.2775, 1e-3);
}

// Model errors of 10% and keys 0.05 deg/s around the one entry; reproducible from the seed; every
// run that fails names its reason.
TEST(MonteCarlo, SeededRunsWithModelErrorsAreReproducibleAndExplained) {
  const SyntheticCase& c = synthetic();
  const synthesizer::Table table = table_of(c.entry);
  ClosedLoopConfig cfg;
  cfg.camera.outlier_probability = 0.02;
  ModelErrorBounds b;
  b.key_spread_rad_s = 0.05 * kDeg;
  const MonteCarloSummary a = run_monte_carlo(c.scene, table, cfg, 2, 42, b);
  const MonteCarloSummary a2 = run_monte_carlo(c.scene, table, cfg, 2, 42, b);
  ASSERT_EQ(a.details.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    const RunOutcome& o = a.details[i].outcome;
    print("monte carlo", o);
    EXPECT_EQ(o.success, o.failure.empty());
    EXPECT_EQ(o.failure.empty(), o.failure_detail.empty()) << "a failure carries its detail";
    EXPECT_EQ(a.details[i].key, a2.details[i].key);
    EXPECT_EQ(o.grasp_position_error, a2.details[i].outcome.grasp_position_error);
    EXPECT_NE(a.details[i].factors, Eigen::Vector4d::Ones());
    EXPECT_LE((a.details[i].factors.array() - 1.0).abs().maxCoeff(), 0.1);
    EXPECT_EQ(a.details[i].target_com_offset, a2.details[i].target_com_offset);
    EXPECT_GT(a.details[i].target_com_offset.norm(), 0.0);
    EXPECT_LE(a.details[i].target_com_offset.cwiseAbs().maxCoeff(), b.target_com_offset_m);
    EXPECT_GT(a.details[i].bus_com_offset.norm(), 0.0);
    EXPECT_LE(a.details[i].bus_com_offset.cwiseAbs().maxCoeff(), b.bus_com_offset_m);
  }
  EXPECT_EQ(a.successes, 2) << "10% inertia and 1 cm CoM errors at this small key offset still grasp";
  // One run replayed alone (simulate --run I) draws the same and ends the same, with its record.
  MonteCarloRun one;
  const RunRecord replay = replay_monte_carlo_run(c.scene, table, cfg, 42, 1, b, &one);
  EXPECT_EQ(one.index, 1);
  EXPECT_EQ(one.key, a.details[1].key);
  EXPECT_EQ(one.factors, a.details[1].factors);
  EXPECT_EQ(one.bus_com_offset, a.details[1].bus_com_offset);
  EXPECT_EQ(replay.outcome.grasp_position_error, a.details[1].outcome.grasp_position_error);
  EXPECT_EQ(replay.outcome.final_joint_rate, a.details[1].outcome.final_joint_rate);
  EXPECT_FALSE(replay.rows.empty());
  EXPECT_THROW(replay_monte_carlo_run(c.scene, table, cfg, 42, -1, b), Error);
  // monte_carlo.json carries, per run, the failure's detail and the closest approach to the limits.
  const test::TempDir tmp("tumblegrasp-monte-carlo");
  const std::string js = tmp.file("monte_carlo_test.json");
  write_monte_carlo(a, b, 42, js);
  ASSERT_TRUE(std::filesystem::exists(js)) << "write_monte_carlo wrote nothing";
  std::ifstream jf(js);
  const std::string text((std::istreambuf_iterator<char>(jf)), std::istreambuf_iterator<char>());
  EXPECT_EQ(std::count(text.begin(), text.end(), '{'), std::count(text.begin(), text.end(), '}'));
  EXPECT_NE(text.find("\"failure_detail\": \"\""), std::string::npos);
  EXPECT_NE(text.find("\"joint_limit_margins\": {\"approach\": {\"joint\": "), std::string::npos);
  // The CoM offsets reach the plant: without them the same seeds give other grasp errors, and the
  // keys and mass factors (drawn before them) are the same.
  ModelErrorBounds no_offsets = b;
  no_offsets.target_com_offset_m = no_offsets.bus_com_offset_m = 0.0;
  const MonteCarloSummary z = run_monte_carlo(c.scene, table, cfg, 2, 42, no_offsets);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(z.details[i].key, a.details[i].key);
    EXPECT_EQ(z.details[i].factors, a.details[i].factors);
    EXPECT_EQ(z.details[i].target_com_offset, Eigen::Vector3d::Zero());
    EXPECT_NE(z.details[i].outcome.grasp_position_error, a.details[i].outcome.grasp_position_error);
  }
  ModelErrorBounds bad_offset = b;
  bad_offset.bus_com_offset_m = -0.01;
  EXPECT_THROW(validate(bad_offset), Error);
  EXPECT_THROW(run_monte_carlo(c.scene, table, cfg, 0, 1, b), Error);
  b.target_inertia = -0.1;
  EXPECT_THROW(run_monte_carlo(c.scene, table, cfg, 1, 1, b), Error);
  try {
    validate(b);
    ADD_FAILURE() << "a negative bound must be refused";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("target_inertia"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace tumblegrasp::simulation
