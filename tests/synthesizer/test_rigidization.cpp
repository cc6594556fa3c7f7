// Rigidization synthesis (Eq. 16 in the corrected form): start/end properties for thousands of
// random measured states, identity, bounded deviation, the linear-recovery claim of the
// derivation, an independent evaluation path, the exact limit check, and status codes.
#include "test_support.hpp"

#include <tumblegrasp/core/error.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <sstream>
#include <utility>

using namespace tumblegrasp::synthesizer;
using namespace tumblegrasp::synthesizer::testing;

namespace {

std::string describe(const Eigen::VectorXd& q0m, const Eigen::VectorXd& qd0m, const RigidizationPlan& p) {
  std::ostringstream os;
  os.precision(17);
  os << "q0m = [" << q0m.transpose() << "], qd0m = [" << qd0m.transpose() << "], N_B = " << p.num_parameters()
     << ", T = " << p.duration << ", q_start = [" << p.q_start.transpose() << "], qd_start = ["
     << p.qd_start.transpose() << "], parameters =\n"
     << p.parameters;
  return os.str();
}

RigidizationSynthesizer make_synth(int nj, int capacity = 16, JointLimits limits = {}) {
  RigidizationConfig c;
  c.num_joints = nj;
  c.max_parameters = capacity;
  c.limits = limits.q_min.size() ? limits : wide_limits(nj);
  return RigidizationSynthesizer(c);
}

// Random plan: smooth parameters around q_start.
RigidizationPlan random_plan(std::mt19937_64& rng, int nj, int nb, double T) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  RigidizationPlan p;
  p.duration = T;
  p.q_start.resize(nj);
  p.qd_start.resize(nj);
  p.parameters.resize(nj, nb);
  for (int j = 0; j < nj; ++j) {
    p.q_start(j) = 0.5 * U(rng);
    p.qd_start(j) = 0.05 * U(rng);
    for (int i = 0; i < nb; ++i) p.parameters(j, i) = p.q_start(j) + 0.1 * U(rng);
  }
  return p;
}

}  // namespace

// The hot calls are noexcept: checked when this file compiles (a runtime test would add nothing).
static_assert(noexcept(std::declval<RigidizationSynthesizer&>().start(std::declval<const RigidizationPlan&>(),
                                                                      std::declval<const RigidizationInput&>())));
static_assert(noexcept(std::declval<RigidizationSynthesizer&>().start(std::declval<const RigidizationPlan&>(), nullptr,
                                                                      nullptr, 0.0)));
static_assert(noexcept(std::declval<const RigidizationSynthesizer&>().evaluate(0.0, std::declval<JointState&>())));
static_assert(noexcept(std::declval<const RigidizationSynthesizer&>().evaluate(0.0, nullptr, nullptr, nullptr)));

// Eq. 16 with a non-finite measured state or start time: refused with ErrorInvalidInput (never
// a NaN trajectory), the previous trajectory cleared, validate() naming the field.
TEST(Rigidization, NonFiniteMeasuredStateOrStartTimeIsRefused) {
  const int nj = 7;
  std::mt19937_64 rng(15);
  RigidizationSynthesizer synth = make_synth(nj, 6);
  const RigidizationPlan plan = random_plan(rng, nj, 6, 5.0);
  RigidizationInput good = synth.make_input();
  good.q0m = plan.q_start;
  good.qd0m = plan.qd_start;
  good.t_ri = 18.5;
  JointState x = synth.make_output();
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  struct Case {
    const char* name;
    std::function<void(RigidizationInput&)> spoil;
    const char* field;
  };
  const Case cases[] = {
      {"NaN qd0m", [&](RigidizationInput& in) { in.qd0m(3) = nan; }, "qd0m"},
      {"+inf qd0m", [&](RigidizationInput& in) { in.qd0m(0) = inf; }, "qd0m"},
      {"-inf qd0m", [&](RigidizationInput& in) { in.qd0m(6) = -inf; }, "qd0m"},
      {"+inf q0m", [&](RigidizationInput& in) { in.q0m(1) = inf; }, "q0m"},
      {"-inf q0m", [&](RigidizationInput& in) { in.q0m(5) = -inf; }, "q0m"},
      {"NaN t_ri", [&](RigidizationInput& in) { in.t_ri = nan; }, "t_ri"},
      {"+inf t_ri", [&](RigidizationInput& in) { in.t_ri = inf; }, "t_ri"},
      {"-inf t_ri", [&](RigidizationInput& in) { in.t_ri = -inf; }, "t_ri"},
  };
  for (const Case& c : cases) {
    ASSERT_EQ(synth.start(plan, good), Result::Ok);
    ASSERT_EQ(synth.evaluate(20.0, x), Result::Ok);
    RigidizationInput in = good;
    c.spoil(in);
    EXPECT_EQ(synth.start(plan, in), Result::ErrorInvalidInput) << c.name;
    EXPECT_EQ(synth.evaluate(20.0, x), Result::ErrorNotStarted) << c.name << ": a refused start clears the trajectory";
    EXPECT_EQ(synth.start(plan, in.q0m.data(), in.qd0m.data(), in.t_ri), Result::ErrorInvalidInput) << c.name;
    try {
      synth.validate(plan, in);
      ADD_FAILURE() << c.name << ": validate accepted it";
    } catch (const tumblegrasp::Error& e) {
      EXPECT_NE(std::string(e.what()).find(c.field), std::string::npos) << c.name << ": " << e.what();
    }
  }
}

TEST(Rigidization, Eq16PropertiesForRandomMeasuredStates) {
  std::mt19937_64 rng(16160016);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const int nj = 7;
  RigidizationSynthesizer synth = make_synth(nj);
  RigidizationInput in = synth.make_input();
  JointState x = synth.make_output(), y = synth.make_output();
  int failures = 0;
  for (int trial = 0; trial < 5000 && failures < 3; ++trial) {
    const int nb = 1 + trial % 10;
    const double T = 1.0 + 9.0 * (U(rng) + 1.0) / 2.0;
    const RigidizationPlan plan = random_plan(rng, nj, nb, T);
    for (int j = 0; j < nj; ++j) {
      in.q0m(j) = plan.q_start(j) + 0.2 * U(rng);
      in.qd0m(j) = plan.qd_start(j) + 0.1 * U(rng);
    }
    in.t_ri = 100.0 * U(rng);
    const Result r = synth.start(plan, in);
    ASSERT_TRUE(r == Result::Ok || r == Result::ErrorLimitViolation) << to_string(r);
    const double t0 = in.t_ri, t1 = in.t_ri + T, h = T / nb;

    // Start: C1 with the measured motion.
    synth.evaluate(t0, x);
    const double e_q0 = (x.q - in.q0m).cwiseAbs().maxCoeff();
    const double e_qd0 = (x.qd - in.qd0m).cwiseAbs().maxCoeff();
    // End: planned final configuration, at rest.
    synth.evaluate(t1, y);
    const double e_q1 = (y.q - plan.parameters.col(nb - 1)).cwiseAbs().maxCoeff();
    const double e_qd1 = y.qd.cwiseAbs().maxCoeff();
    // Deviation from the plan bounded by the convex hull of the correction: |dq| + |dqd| h.
    RigidizationSynthesizer planned = make_synth(nj);
    planned.start(plan, plan.q_start.data(), plan.qd_start.data(), in.t_ri);
    double worst_excess = 0.0;
    for (int s = 0; s <= 50; ++s) {
      const double t = t0 + T * s / 50.0;
      synth.evaluate(t, x);
      planned.evaluate(t, y);
      for (int j = 0; j < nj; ++j) {
        const double bound = std::abs(in.q0m(j) - plan.q_start(j)) + std::abs(in.qd0m(j) - plan.qd_start(j)) * h;
        worst_excess = std::max(worst_excess, std::abs(x.q(j) - y.q(j)) - bound);
      }
    }
    const bool ok = e_q0 <= 1e-12 && e_qd0 <= 1e-12 && e_q1 <= 1e-12 && e_qd1 <= 1e-12 && worst_excess <= 1e-12;
    if (!ok) {
      ++failures;
      ADD_FAILURE() << "trial " << trial << ": |q(t_ri) - q0m| = " << e_q0 << ", |qd(t_ri) - qd0m| = " << e_qd0
                    << ", |q(t_rf) - q_final| = " << e_q1 << ", |qd(t_rf)| = " << e_qd1
                    << ", deviation beyond bound = " << worst_excess << "\nfailing input (t_ri = " << in.t_ri
                    << "): " << describe(in.q0m, in.qd0m, plan);
    }
  }
}

TEST(Rigidization, MeasuredStateEqualToPlanReproducesThePlan) {
  std::mt19937_64 rng(7);
  const int nj = 7;
  RigidizationSynthesizer synth = make_synth(nj);
  JointState x = synth.make_output();
  Eigen::VectorXd q(nj), qd(nj), qdd(nj);
  for (int trial = 0; trial < 200; ++trial) {
    const int nb = 1 + trial % 8;
    const RigidizationPlan plan = random_plan(rng, nj, nb, 5.0);
    synth.start(plan, plan.q_start.data(), plan.qd_start.data(), 0.0);
    // Independent path: control points of the plan -> generic B-spline weights.
    Eigen::MatrixXd C;
    control_points_from_parameters(plan.parameters, plan.q_start, plan.qd_start, plan.duration, EndCondition::Rest, C);
    const JointSpline ref(C, plan.duration);
    for (int s = 0; s <= 97; ++s) {
      const double t = 5.0 * s / 97.0;
      synth.evaluate(t, x);
      ref.evaluate(t, &q, &qd, &qdd);
      ASSERT_LE((x.q - q).cwiseAbs().maxCoeff(), 1e-12) << "trial " << trial << " t " << t;
      ASSERT_LE((x.qd - qd).cwiseAbs().maxCoeff(), 1e-11) << "trial " << trial << " t " << t;
      ASSERT_LE((x.qdd - qdd).cwiseAbs().maxCoeff(), 1e-10) << "trial " << trial << " t " << t;
    }
  }
}

TEST(Rigidization, DerivativesMatchFiniteDifferencesAndAreContinuous) {
  std::mt19937_64 rng(8);
  const int nj = 7, nb = 6;
  RigidizationSynthesizer synth = make_synth(nj);
  const RigidizationPlan plan = random_plan(rng, nj, nb, 5.0);
  Eigen::VectorXd q0m = plan.q_start.array() + 0.1, qd0m = plan.qd_start.array() - 0.05;
  synth.start(plan, q0m.data(), qd0m.data(), 2.0);
  JointState a = synth.make_output(), b = synth.make_output(), m = synth.make_output();
  const double e = 1e-6;
  for (int s = 1; s < 300; ++s) {
    const double t = 2.0 + 5.0 * s / 300.0;  // includes the knots 2 + k 5/6 up to rounding
    synth.evaluate(t - e, a);
    synth.evaluate(t + e, b);
    synth.evaluate(t, m);
    ASSERT_LE(((b.q - a.q) / (2 * e) - m.qd).cwiseAbs().maxCoeff(), 1e-6) << "t " << t;
    ASSERT_LE(((b.qd - a.qd) / (2 * e) - m.qdd).cwiseAbs().maxCoeff(), 1e-5) << "t " << t;
    ASSERT_LE((b.qdd - a.qdd).cwiseAbs().maxCoeff(), 1e-4) << "qdd continuous, t " << t;
  }
}

TEST(Rigidization, CorrectionRecoversLinearlyInTheMiddleSpans) {
  // Derivation claim (docs/synthesizer.md): on [2h, T - 2h] the correction q_mod - q_plan equals
  // delta (1 - t/T), delta = dq + dqd h, exactly (linear precision at the Greville abscissae).
  std::mt19937_64 rng(9);
  const int nj = 7, nb = 8;
  const double T = 5.0, h = T / nb;
  const RigidizationPlan plan = random_plan(rng, nj, nb, T);
  RigidizationSynthesizer synth = make_synth(nj), planned = make_synth(nj);
  Eigen::VectorXd q0m(nj), qd0m(nj);
  for (int j = 0; j < nj; ++j) {
    q0m(j) = plan.q_start(j) + 0.05 * (j - 3);
    qd0m(j) = plan.qd_start(j) - 0.02 * j;
  }
  synth.start(plan, q0m.data(), qd0m.data(), 0.0);
  planned.start(plan, plan.q_start.data(), plan.qd_start.data(), 0.0);
  JointState x = synth.make_output(), y = synth.make_output();
  for (int s = 0; s <= 40; ++s) {
    const double t = 2 * h + (T - 4 * h) * s / 40.0;
    synth.evaluate(t, x);
    planned.evaluate(t, y);
    for (int j = 0; j < nj; ++j) {
      const double delta = (q0m(j) - plan.q_start(j)) + (qd0m(j) - plan.qd_start(j)) * h;
      EXPECT_NEAR(x.q(j) - y.q(j), delta * (1.0 - t / T), 1e-13) << "joint " << j << " t " << t;
    }
  }
}

TEST(Rigidization, LimitCheckIsExactAndReportsJointAndTime) {
  // A plan whose joint 3 overshoots its position limit between knots, and whose joint 5 exceeds its
  // velocity limit: compare the analytic check with a dense-grid search.
  const int nj = 7, nb = 6;
  std::mt19937_64 rng(10);
  RigidizationPlan plan = random_plan(rng, nj, nb, 5.0);
  plan.parameters.row(3) << 0.6, 1.2, 1.4, 1.3, 1.0, 0.9;
  JointLimits lim = wide_limits(nj);
  lim.q_max(3) = 1.25;
  lim.qd_max(5) = 0.3;
  plan.qd_start(5) = 0.0;
  plan.parameters.row(5).setConstant(plan.q_start(5));  // joint 5 at rest unless the measurement moves it
  RigidizationSynthesizer synth = make_synth(nj, 16, lim);
  Eigen::VectorXd q0m = plan.q_start, qd0m = plan.qd_start;
  qd0m(5) = 0.45;  // measured faster than the limit: violation at t_ri itself
  const double t_ri = 10.0;
  ASSERT_EQ(synth.start(plan, q0m.data(), qd0m.data(), t_ri), Result::ErrorLimitViolation);
  const LimitCheck& c = synth.limit_check();
  EXPECT_EQ(c.num_violations, 2);
  EXPECT_EQ(c.first.kind, LimitKind::Velocity);
  EXPECT_EQ(c.first.joint, 5);
  EXPECT_DOUBLE_EQ(c.first.time, t_ri);
  EXPECT_NEAR(c.first.value, 0.45, 1e-12);
  EXPECT_DOUBLE_EQ(c.first.limit, 0.3);

  // Dense search for the position peak of joint 3, to compare with an analytic check of joint 3 alone.
  qd0m(5) = 0.0;
  ASSERT_EQ(synth.start(plan, q0m.data(), qd0m.data(), t_ri), Result::ErrorLimitViolation);
  JointState x = synth.make_output();
  double peak = -INFINITY, t_peak = 0.0, t_cross = NAN;
  const double step = 5.0 / 200000.0;
  for (int s = 0; s <= 200000; ++s) {
    const double t = t_ri + step * s;
    synth.evaluate(t, x);
    if (x.q(3) > peak) {
      peak = x.q(3);
      t_peak = t;
    }
    if (std::isnan(t_cross) && x.q(3) > 1.25 + 1e-9) t_cross = t;
  }
  ASSERT_GT(peak, 1.25);
  const LimitViolation& f = synth.limit_check().first;
  EXPECT_EQ(synth.limit_check().num_violations, 1);
  EXPECT_EQ(f.kind, LimitKind::Position);
  EXPECT_EQ(f.joint, 3);
  EXPECT_DOUBLE_EQ(f.limit, 1.25);
  EXPECT_LE(f.time, t_cross);  // the excursion starts at most one grid step before the first bad sample
  EXPECT_GT(f.time, t_cross - step);
  EXPECT_NEAR(f.peak_time, t_peak, step);
  EXPECT_NEAR(f.value, peak, 1e-9);
  EXPECT_GE(f.value, peak - 1e-15);  // the analytic maximum is never below the sampled one
  synth.evaluate(f.time, x);
  EXPECT_NEAR(x.q(3), 1.25 + 1e-9, 1e-12) << "the reported start is where the value crosses limit + tolerance";
  const auto& all = synth.violations();
  ASSERT_EQ(all.size(), 21u);
  for (std::size_t i = 0; i < all.size(); ++i) EXPECT_EQ(all[i].joint >= 0, i == 3 * 3 + 0) << "record " << i;
  // Evaluate repeats the violation code but fills the outputs.
  EXPECT_EQ(synth.evaluate(t_ri + 1.0, x), Result::ErrorLimitViolation);
  EXPECT_TRUE(x.q.allFinite());

  // Raise the limit to just above the exact peak: no violation; just below: violation.
  lim.q_max(3) = peak + 1e-7;
  RigidizationSynthesizer above = make_synth(nj, 16, lim);
  EXPECT_EQ(above.start(plan, q0m.data(), qd0m.data(), t_ri), Result::Ok);
  EXPECT_EQ(above.limit_check().num_violations, 0);
  lim.q_max(3) = peak - 1e-7;
  RigidizationSynthesizer below = make_synth(nj, 16, lim);
  EXPECT_EQ(below.start(plan, q0m.data(), qd0m.data(), t_ri), Result::ErrorLimitViolation);
}

TEST(Rigidization, AccelerationLimitIsCheckedWhenGiven) {
  std::mt19937_64 rng(11);
  const int nj = 7;
  const RigidizationPlan plan = random_plan(rng, nj, 6, 5.0);
  JointLimits lim = wide_limits(nj);
  lim.qdd_max = Eigen::VectorXd::Constant(nj, 1e-4);
  RigidizationSynthesizer synth = make_synth(nj, 16, lim);
  Eigen::VectorXd q0m = plan.q_start.array() + 0.1;
  EXPECT_EQ(synth.start(plan, q0m.data(), plan.qd_start.data(), 0.0), Result::ErrorLimitViolation);
  EXPECT_EQ(synth.limit_check().first.kind, LimitKind::Acceleration);
}

TEST(Rigidization, StatusCodes) {
  const int nj = 7;
  std::mt19937_64 rng(12);
  RigidizationSynthesizer synth = make_synth(nj, 6);
  JointState x = synth.make_output();
  EXPECT_EQ(synth.evaluate(0.0, x), Result::ErrorNotStarted);
  RigidizationPlan plan = random_plan(rng, nj, 6, 5.0);
  RigidizationInput in = synth.make_input();
  in.q0m = plan.q_start;
  in.qd0m = plan.qd_start;
  in.t_ri = 3.0;
  ASSERT_EQ(synth.start(plan, in), Result::Ok);
  EXPECT_EQ(synth.evaluate(2.999, x), Result::ErrorOutOfRange);
  EXPECT_EQ(synth.evaluate(std::nan(""), x), Result::ErrorInvalidInput);
  EXPECT_EQ(synth.evaluate(8.0, x), Result::Ok);
  EXPECT_EQ(synth.evaluate(8.5, x), Result::Finished);
  EXPECT_LE((x.q - plan.parameters.col(5)).norm(), 0.0);
  EXPECT_EQ(x.qd.norm(), 0.0);
  JointState wrong{Eigen::VectorXd(3), Eigen::VectorXd(7), Eigen::VectorXd(7)};
  EXPECT_EQ(synth.evaluate(4.0, wrong), Result::ErrorInvalidInput);

  in.q0m(2) = std::nan("");
  EXPECT_EQ(synth.start(plan, in), Result::ErrorInvalidInput);
  EXPECT_EQ(synth.evaluate(4.0, x), Result::ErrorNotStarted) << "a failed start clears the previous trajectory";
  EXPECT_THROW(synth.validate(plan, in), tumblegrasp::Error);
  in.q0m(2) = 0.0;
  EXPECT_NO_THROW(synth.validate(plan, in));
  const RigidizationPlan big = random_plan(rng, nj, 7, 5.0);
  EXPECT_EQ(synth.start(big, in), Result::ErrorCapacity);
  try {
    synth.validate(big, in);
    ADD_FAILURE() << "validate accepted a plan beyond capacity";
  } catch (const tumblegrasp::Error& e) {
    EXPECT_NE(std::string(e.what()).find("has 7 columns (N_B), expected 1..6"), std::string::npos) << e.what();
  }
  RigidizationPlan bad = plan;
  bad.duration = 0.0;
  EXPECT_EQ(synth.start(bad, in), Result::ErrorInvalidInput);
  EXPECT_EQ(synth.start(plan, nullptr, in.qd0m.data(), 0.0), Result::ErrorInvalidInput);
  RigidizationInput short_in;
  short_in.q0m = Eigen::VectorXd::Zero(6);
  short_in.qd0m = Eigen::VectorXd::Zero(7);
  EXPECT_EQ(synth.start(plan, short_in), Result::ErrorInvalidInput);
}

TEST(Rigidization, ConstructionErrorsNameTheField) {
  RigidizationConfig c;
  c.num_joints = 2;
  c.limits = wide_limits(2);
  c.limits.q_min(1) = 3.0;
  try {
    RigidizationSynthesizer s(c);
    ADD_FAILURE() << "accepted q_min > q_max";
  } catch (const tumblegrasp::Error& e) {
    EXPECT_NE(std::string(e.what()).find("joint 1 has q_min"), std::string::npos) << e.what();
  }
  c.limits = wide_limits(3);
  EXPECT_THROW(RigidizationSynthesizer{c}, tumblegrasp::Error);
  c.limits = wide_limits(2);
  c.limits.qd_max(0) = 0.0;
  EXPECT_THROW(RigidizationSynthesizer{c}, tumblegrasp::Error);
  c.limits = wide_limits(2);
  c.max_parameters = 0;
  EXPECT_THROW(RigidizationSynthesizer{c}, tumblegrasp::Error);
}

TEST(Rigidization, PositionDeviationDecaysMonotonicallyWithoutOvershoot) {
  // "Smoothly brings the joint configuration back": with a pure position deviation the correction
  // q_mod - q_plan keeps its sign and shrinks monotonically to zero (its control polygon is
  // monotone and B-splines diminish variation). The printed sign of Eq. 16 fails exactly this: its
  // correction starts at +dq (the start condition) and jumps to about -dq at the first free parameter.
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const int nj = 7;
  RigidizationSynthesizer synth = make_synth(nj), planned = make_synth(nj);
  JointState x = synth.make_output(), y = synth.make_output();
  for (int trial = 0; trial < 1000; ++trial) {
    const int nb = 1 + trial % 10;
    const RigidizationPlan plan = random_plan(rng, nj, nb, 5.0);
    Eigen::VectorXd q0m(nj);
    for (int j = 0; j < nj; ++j) q0m(j) = plan.q_start(j) + 0.2 * U(rng);
    synth.start(plan, q0m.data(), plan.qd_start.data(), 0.0);
    planned.start(plan, plan.q_start.data(), plan.qd_start.data(), 0.0);
    Eigen::VectorXd prev = q0m - plan.q_start;
    for (int s = 1; s <= 100; ++s) {
      synth.evaluate(5.0 * s / 100.0, x);
      planned.evaluate(5.0 * s / 100.0, y);
      for (int j = 0; j < nj; ++j) {
        const double e = x.q(j) - y.q(j), dq = q0m(j) - plan.q_start(j);
        ASSERT_GE(e * dq, -1e-15) << "sign change, trial " << trial << " joint " << j << " dq " << dq;
        ASSERT_LE(std::abs(e), std::abs(prev(j)) + 1e-15) << "growth, trial " << trial << " joint " << j;
        prev(j) = e;
      }
    }
  }
}

namespace {
RigidizationSynthesizer make_clamping(int nj, const JointLimits& lim, double margin) {
  RigidizationConfig c;
  c.num_joints = nj;
  c.limits = lim;
  c.clamp_to_limits = true;
  c.clamp_margin = margin;
  return RigidizationSynthesizer(c);
}
}  // namespace

// clamp_to_limits (beyond the paper): for random grasp states that push Eq. 16 beyond a position
// limit, the clamped reference stays inside the limits everywhere (dense samples and the exact
// check), still starts at q0m, ends at rest, and leaves the joints that needed no clamp exactly as
// Eq. 16 builds them.
TEST(Rigidization, ClampKeepsTheReferenceInsideThePositionLimits) {
  const int nj = 7, nb = 6;
  const double T = 3.0, margin = 0.01;
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  JointLimits lim = wide_limits(nj);
  lim.q_min.setConstant(-0.6);
  lim.q_max.setConstant(0.6);
  RigidizationSynthesizer plain = make_synth(nj, 16, lim), clamping = make_clamping(nj, lim, margin);
  JointState x = clamping.make_output(), y = plain.make_output();
  int plain_violations = 0;
  for (int trial = 0; trial < 500; ++trial) {
    const RigidizationPlan plan = random_plan(rng, nj, nb, T);
    Eigen::VectorXd q0m(nj), qd0m(nj);
    for (int j = 0; j < nj; ++j) {
      q0m(j) = std::clamp(plan.q_start(j) + 0.4 * U(rng), -0.6, 0.6);  // a grasp anywhere inside the limits
      qd0m(j) = plan.qd_start(j) + 0.3 * U(rng);
    }
    const std::string what = describe(q0m, qd0m, plan);
    if (plain.start(plan, q0m.data(), qd0m.data(), 0.0) == Result::ErrorLimitViolation &&
        plain.limit_check().first.kind == LimitKind::Position)
      ++plain_violations;
    const Result r = clamping.start(plan, q0m.data(), qd0m.data(), 0.0);
    ASSERT_TRUE(r == Result::Ok || r == Result::ErrorLimitViolation) << what;
    for (const LimitViolation& v : clamping.violations())
      ASSERT_FALSE(v.joint >= 0 && v.kind == LimitKind::Position) << "position limit left, " << what;
    for (int s = 0; s <= 3000; ++s) {
      clamping.evaluate(T * s / 3000.0, x);
      for (int j = 0; j < nj; ++j)
        ASSERT_TRUE(x.q(j) >= -0.6 - 1e-12 && x.q(j) <= 0.6 + 1e-12) << "joint " << j << " at s " << s << ", " << what;
    }
    clamping.evaluate(0.0, x);
    EXPECT_LE((x.q - q0m).cwiseAbs().maxCoeff(), 1e-12) << what;
    clamping.evaluate(T, x);
    EXPECT_LE(x.qd.cwiseAbs().maxCoeff(), 1e-12) << what;
    plain.evaluate(0.5 * T, y);
    clamping.evaluate(0.5 * T, x);
    for (int j = 0; j < nj; ++j) {
      const auto c = clamping.control_points().row(j).head(nb + 3);
      const double lo = std::min(q0m(j), -0.6 + margin), hi = std::max(q0m(j), 0.6 - margin);
      if (c.minCoeff() > lo && c.maxCoeff() < hi) {
        EXPECT_EQ(x.q(j), y.q(j)) << "joint " << j << " unclamped, " << what;
      }
    }
  }
  EXPECT_GT(plain_violations, 100) << "the draws must push Eq. 16 beyond the limits often, or the test proves nothing";
}

// Inside wide limits the clamp changes nothing: the same control points as Eq. 16, bit for bit.
TEST(Rigidization, ClampLeavesAReferenceWellInsideTheLimitsUntouched) {
  const int nj = 7;
  std::mt19937_64 rng(22);
  RigidizationSynthesizer plain = make_synth(nj), clamping = make_clamping(nj, wide_limits(nj), 0.01);
  for (int trial = 0; trial < 100; ++trial) {
    const RigidizationPlan plan = random_plan(rng, nj, 1 + trial % 10, 4.0);
    Eigen::VectorXd q0m = plan.q_start.array() + 0.05, qd0m = plan.qd_start.array() - 0.02;
    ASSERT_EQ(plain.start(plan, q0m.data(), qd0m.data(), 1.0), clamping.start(plan, q0m.data(), qd0m.data(), 1.0));
    EXPECT_EQ(clamping.num_clamped(), 0);
    EXPECT_EQ(plain.control_points(), clamping.control_points());
  }
}

// A wrist joint grasped 2.4 deg below its upper limit at 0.25 rad/s toward it, with a plan whose own
// rigidization rises further (the kind of grasp of docs/control.md, "Rigidization near a limit";
// these inputs are the test's own). Eq. 16 leaves the limit; the clamped reference brakes inside it.
TEST(Rigidization, ClampBrakesAJointGraspedNearItsLimit) {
  const int nj = 1, nb = 6;
  RigidizationPlan plan;
  plan.duration = 3.0;
  plan.q_start = Eigen::VectorXd::Constant(1, 2.73);
  plan.qd_start = Eigen::VectorXd::Constant(1, 0.25);
  plan.parameters.resize(1, nb);
  plan.parameters << 2.85, 2.90, 2.91, 2.91, 2.90, 2.90;
  JointLimits lim;
  lim.q_min = Eigen::VectorXd::Constant(1, -3.054326);
  lim.q_max = Eigen::VectorXd::Constant(1, 3.054326);
  lim.qd_max = Eigen::VectorXd::Constant(1, 2.3);
  const double q0m = 3.012, qd0m = 0.249, margin = 0.5 * M_PI / 180.0;
  RigidizationSynthesizer plain = make_synth(nj, 16, lim), clamping = make_clamping(nj, lim, margin);
  ASSERT_EQ(plain.start(plan, &q0m, &qd0m, 18.5), Result::ErrorLimitViolation);
  EXPECT_EQ(plain.limit_check().first.kind, LimitKind::Position);
  ASSERT_EQ(clamping.start(plan, &q0m, &qd0m, 18.5), Result::Ok);
  EXPECT_GT(clamping.num_clamped(), 0);
  EXPECT_LE(clamping.control_points().row(0).head(nb + 3).maxCoeff(), 3.054326 - margin + 1e-15);
  double q = 0.0, qd = 0.0;
  clamping.evaluate(18.5, &q, &qd, nullptr);
  EXPECT_DOUBLE_EQ(q, q0m);
  EXPECT_GT(qd, 0.0) << "the clamped c_1 still leaves toward the limit, only slower";
  EXPECT_LT(qd, qd0m);
  clamping.evaluate(21.6, &q, &qd, nullptr);
  EXPECT_DOUBLE_EQ(q, 2.90);
}

// A plan that itself ends within the margin of a limit: the final point is clamped too, and the
// phase ends at rest there, at T and after it alike.
TEST(Rigidization, ClampedFinalConfigurationIsWhereThePhaseEnds) {
  const int nb = 5;
  RigidizationPlan plan;
  plan.duration = 2.0;
  plan.q_start = Eigen::VectorXd::Constant(1, 0.5);
  plan.qd_start = Eigen::VectorXd::Zero(1);
  plan.parameters.resize(1, nb);
  plan.parameters << 0.6, 0.7, 0.8, 0.9, 0.995;
  JointLimits lim;
  lim.q_min = Eigen::VectorXd::Constant(1, -1.0);
  lim.q_max = Eigen::VectorXd::Constant(1, 1.0);
  lim.qd_max = Eigen::VectorXd::Constant(1, 2.0);
  const double margin = 0.02, q0m = 0.5, qd0m = 0.0;
  RigidizationSynthesizer clamping = make_clamping(1, lim, margin);
  ASSERT_EQ(clamping.start(plan, &q0m, &qd0m, 0.0), Result::Ok);
  double q = 0.0, qd = 1.0, qdd = 1.0;
  EXPECT_EQ(clamping.evaluate(2.0, &q, &qd, &qdd), Result::Ok);
  EXPECT_NEAR(q, 1.0 - margin, 1e-15);
  EXPECT_NEAR(qd, 0.0, 1e-14);
  EXPECT_EQ(clamping.evaluate(2.5, &q, &qd, &qdd), Result::Finished);
  EXPECT_EQ(q, 1.0 - margin) << "held at the clamped final configuration, not the plan's";
  EXPECT_EQ(qd, 0.0);
}

TEST(Rigidization, ClampMarginIsChecked) {
  RigidizationConfig c;
  c.num_joints = 2;
  c.limits = wide_limits(2);
  c.clamp_to_limits = true;
  for (const double bad : {-0.1, std::nan(""), 1e9, std::numeric_limits<double>::infinity(), 2.9 + 1e-12}) {
    c.clamp_margin = bad;
    try {
      RigidizationSynthesizer s(c);
      ADD_FAILURE() << "accepted clamp_margin " << bad;
    } catch (const tumblegrasp::Error& e) {
      EXPECT_NE(std::string(e.what()).find("RigidizationConfig.clamp_margin"), std::string::npos) << e.what();
    }
  }
  c.clamp_margin = 2.9;  // half of the +-2.9 rad range: the band is one point, still well defined
  EXPECT_NO_THROW(RigidizationSynthesizer{c});
  c.clamp_to_limits = false;
  c.clamp_margin = -0.1;
  EXPECT_NO_THROW(RigidizationSynthesizer{c}) << "the margin is not read while the clamp is off";
}
