// The approach NLP: exact derivatives against central finite differences at random points, the
// tracking rows against the tracking law they predict, and (label "slow") a solve of the default
// scenario re-checked independently.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "fixture.hpp"
#include "tracking_law.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/camera.hpp"
#include "tumblegrasp/planner/solve.hpp"

namespace tumblegrasp::planner {
namespace {

using test::Fixture;
using test::fixture;
using test::mechanics_fixture;

// Trial 0 is x0 itself, later trials x0 with N(0, 0.05^2) added to every parameter.
Eigen::VectorXd trial_point(const Eigen::VectorXd& x0, int trial, std::mt19937& rng) {
  Eigen::VectorXd x = x0;
  std::normal_distribution<double> nd(0.0, 0.05);
  if (trial > 0)
    for (Eigen::Index i = 0; i < x.size(); ++i) x[i] += nd(rng);
  return x;
}

// The constraint Jacobian as a dense matrix from its values in jacobian_structure() order.
Eigen::MatrixXd dense_jacobian(ApproachProblem& p, const Eigen::VectorXd& jac) {
  const auto& st = p.jacobian_structure();
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(p.num_constraints(), p.num_variables());
  for (size_t k = 0; k < st.rows.size(); ++k) J(st.rows[k], st.cols[k]) = jac[static_cast<Eigen::Index>(k)];
  return J;
}

// Fourth-order central differences of every row of p along x_i, step h.
Eigen::VectorXd row_differences(ApproachProblem& p, const Eigen::VectorXd& x, int i, double h) {
  auto at = [&](double step) {
    Eigen::VectorXd xs = x, gs;
    xs[i] += step;
    double fs;
    p.evaluate(xs, false, fs, gs, nullptr, nullptr);
    return gs;
  };
  return (8 * (at(h) - at(-h)) - (at(2 * h) - at(-2 * h))) / (12 * h);
}

// The starts: the first is the deterministic initial guess, the others end at distinct IK solutions
// of the pre-grasp pose.
TEST(Approach, InitialGuessesAreDistinctIkSolutions) {
  Fixture& s = mechanics_fixture();
  const Eigen::Vector3d key(0.0, 2.0 * M_PI / 180.0, 0.0);
  ApproachProblem p(s.sc, s.models, key);
  const std::vector<Eigen::VectorXd> g = p.initial_guesses(4);
  ASSERT_EQ(g.size(), 4u);
  EXPECT_TRUE(g.front() == p.initial_guess());
  EXPECT_EQ(p.initial_guesses(1).size(), 1u);
  dynamics::Data d(s.models.chaser);
  const dynamics::SE3 P = p.pregrasp_pose(p.duration());
  for (size_t i = 0; i < g.size(); ++i) {
    const Eigen::MatrixXd C = p.control_points(g[i]);
    const Eigen::VectorXd q_end = C.col(C.cols() - 1);
    // The end point realizes the pre-grasp pose with the base at its initial pose (the IK's model).
    dynamics::forward_kinematics(s.models.chaser, d, s.sc.H_IB0, q_end);
    const dynamics::SE3& E = d.frame_pose[static_cast<size_t>(s.models.end_effector_frame)];
    EXPECT_LT((E.p - P.p).norm(), 1e-6) << i;
    EXPECT_LT(Eigen::AngleAxisd(P.R.transpose() * E.R).angle(), 1e-6) << i;
    for (size_t k = 0; k < i; ++k) {
      const Eigen::MatrixXd Ck = p.control_points(g[k]);
      EXPECT_GT((Ck.col(Ck.cols() - 1) - q_end).norm(), 0.1) << i << " vs " << k;
    }
  }
}

TEST(Approach, DerivativesMatchFiniteDifferences) {
  Fixture& s = mechanics_fixture();
  const double deg = M_PI / 180.0;
  std::mt19937 rng(4);
  const std::vector<Eigen::Vector3d> keys = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2 * deg, 0, 0),
                                             Eigen::Vector3d(0.8 * deg, -1.1 * deg, 1.2 * deg)};
  for (const Eigen::Vector3d& w : keys) {
    ApproachProblem p(s.sc, s.models, w);
    const Eigen::VectorXd x0 = p.initial_guess();
    std::normal_distribution<double> nd(0.0, 0.05);
    // Points where every camera depth is at least kMinDepth, the side of the depth rows the solver
    // works on (the pixel-velocity rows have no pole at z = 0: see the next test).
    std::vector<int> depth_rows;
    for (int r = 0; r < p.num_constraints(); ++r)
      if (p.constraint_names()[static_cast<size_t>(r)].find(".depth") != std::string::npos) depth_rows.push_back(r);
    ASSERT_FALSE(depth_rows.empty());
    for (int trial = 0; trial < 2; ++trial) {
      Eigen::VectorXd x;
      double f;
      Eigen::VectorXd g, grad, jac;
      for (int draw = 0;; ++draw) {
        ASSERT_LT(draw, 100) << "no random point with every camera depth >= kMinDepth";
        x = x0;
        for (Eigen::Index i = 0; i < x.size(); ++i) x[i] += nd(rng);
        p.evaluate(x, true, f, g, &grad, &jac);
        bool deep = true;
        for (int r : depth_rows) deep = deep && g[r] >= kMinDepth;
        if (deep) break;
      }
      const Eigen::MatrixXd J = dense_jacobian(p, jac);
      double worst_f = 0.0, worst_g = 0.0;
      std::string where;
      for (int i = 0; i < p.num_variables(); ++i) {
        // Fourth-order central differences with h = 1e-3: truncation ~h^4, roundoff ~eps/h, so the
        // oracle is good to ~1e-11 even for the tiny wrist torques (2nd order at h = 1e-6 is not).
        const double h = 1e-3;
        auto at = [&](double step, double& f_out, Eigen::VectorXd& g_out) {
          Eigen::VectorXd xs = x;
          xs[i] += step;
          p.evaluate(xs, false, f_out, g_out, nullptr, nullptr);
        };
        double fp1, fm1, fp2, fm2;
        Eigen::VectorXd gp1, gm1, gp2, gm2;
        at(h, fp1, gp1);
        at(-h, fm1, gm1);
        at(2 * h, fp2, gp2);
        at(-2 * h, fm2, gm2);
        const double dfd = (8 * (fp1 - fm1) - (fp2 - fm2)) / (12 * h);
        // Relative to the entry or to 1e-3 of the largest entry: a gradient of zero cannot pass.
        worst_f = std::max(worst_f,
                           std::abs(dfd - grad[i]) / (std::abs(grad[i]) + 1e-3 * grad.cwiseAbs().maxCoeff() + 1e-300));
        const Eigen::VectorXd dg = (8 * (gp1 - gm1) - (gp2 - gm2)) / (12 * h);
        for (int r = 0; r < p.num_constraints(); ++r) {
          const double scale = std::abs(J(r, i)) + 1e-3 * J.row(r).cwiseAbs().maxCoeff() + 1e-12;
          const double e = std::abs(dg[r] - J(r, i)) / scale;
          if (e > worst_g) {
            worst_g = e;
            where = p.constraint_names()[static_cast<size_t>(r)] + " / x[" + std::to_string(i) + "]";
          }
        }
      }
      ASSERT_GT(grad.norm(), 1e-9) << "the cost gradient vanished: nothing would be checked";
      EXPECT_LT(worst_f, 1e-6) << "w = " << w.transpose();
      EXPECT_LT(worst_g, 1e-6) << "w = " << w.transpose() << " worst at " << where;
    }
  }
}

// Eqs. 9-10 are rows v^2 - (k z)^2 <= 0 (k the via-margin-tightened bound): finite and
// differentiable where the Target's CoM passes the lens (z through 0, where v / z has its pole, as
// the initial guess at 2 deg/s about z does), and with z >= kMinDepth the same condition as
// |v / z| <= k, checked against the pixel velocities the samples report.
TEST(Approach, PixelVelocityRowsAreTheBoundWithoutTheDepthPole) {
  Fixture& s = mechanics_fixture();
  const double deg = M_PI / 180.0;
  ApproachProblem p(s.sc, s.models, Eigen::Vector3d(0, 0, 2 * deg));
  const auto& names = p.constraint_names();
  std::vector<int> depth_rows;
  for (int r = 0; r < p.num_constraints(); ++r)
    if (names[static_cast<size_t>(r)].find(".depth") != std::string::npos) depth_rows.push_back(r);
  const int cams = static_cast<int>(depth_rows.size());
  ASSERT_GT(cams, 0);
  const PlannerSettings& ps = s.sc.planner;
  const double kx = (1.0 - ps.camera_margin) * ps.pixel_velocity_max_x;
  const double ky = (1.0 - ps.camera_margin) * ps.pixel_velocity_max_y;
  std::vector<double> times;
  for (int c = 0; c < cams; ++c) times.push_back((c + 1) * p.duration() / cams);
  std::mt19937 rng(9);
  const Eigen::VectorXd x0 = p.initial_guess();
  int behind = 0, compared = 0, outside = 0;
  for (int trial = 0; trial < 4; ++trial) {
    const Eigen::VectorXd x = trial_point(x0, trial, rng);
    double f;
    Eigen::VectorXd g, grad, jac;
    p.evaluate(x, true, f, g, &grad, &jac);
    ASSERT_TRUE(g.allFinite() && jac.allFinite() && grad.allFinite()) << "trial " << trial;
    const std::vector<ApproachSample> smp = p.sample(x, times);
    for (int c = 0; c < cams; ++c) {
      const int rd = depth_rows[static_cast<size_t>(c)];
      ASSERT_EQ(names[static_cast<size_t>(rd + 1)], "camera[" + std::to_string(c + 1) + "].pixel_velocity_x");
      const ApproachSample& a = smp[static_cast<size_t>(c)];
      EXPECT_NEAR(g[rd], a.depth, 1e-12);
      if (a.depth < kMinDepth) ++behind;
      if (a.depth <= 0.0) continue;
      for (const auto& [row, pix, k] :
           {std::tuple<int, double, double>{rd + 1, a.pixel_vx, kx}, {rd + 2, a.pixel_vy, ky}}) {
        const double v = pix * a.depth;
        EXPECT_NEAR(g[row], v * v - k * k * a.depth * a.depth, 1e-12 * (1.0 + v * v))
            << names[static_cast<size_t>(row)];
        if (std::abs(std::abs(pix) - k) < 1e-9) continue;  // on the bound: either side is rounding
        EXPECT_EQ(g[row] <= 0.0, std::abs(pix) <= k) << names[static_cast<size_t>(row)] << " trial " << trial;
        ++compared;
        if (std::abs(pix) > k) ++outside;
      }
    }
  }
  // The comparison saw both sides of the bound and the initial guess's pass behind the lens.
  EXPECT_GT(behind, 0);
  EXPECT_GT(outside, 0);
  EXPECT_GT(compared - outside, 0);
}

// sample() propagates the Target from sample to sample while the times ascend: an ascending batch,
// the same times in reverse (each from t = 0) and each time alone agree to the propagation's
// rounding, at 2 deg/s about (1,1,1) over the whole phase.
TEST(Approach, SamplesAgreeInAnyOrderAndAlone) {
  Fixture& s = mechanics_fixture();
  const double w = 2.0 * M_PI / 180.0 / std::sqrt(3.0);
  ApproachProblem p(s.sc, s.models, Eigen::Vector3d(w, w, w));
  const Eigen::VectorXd x = p.initial_guess();
  std::vector<double> times;
  for (int i = 0; i <= 150; ++i) times.push_back(p.duration() * i / 150.0);
  std::vector<double> reversed(times.rbegin(), times.rend());
  const std::vector<ApproachSample> up = p.sample(x, times), down = p.sample(x, reversed);
  double worst = 0.0;
  for (size_t i = 0; i < times.size(); ++i) {
    const ApproachSample& a = up[i];
    const ApproachSample& b = down[times.size() - 1 - i];
    ASSERT_EQ(a.t, b.t);
    const ApproachSample alone = p.sample(x, {times[i]}).front();
    for (const ApproachSample* o : {&b, &alone}) {
      worst = std::max(worst, (a.H_IT.R - o->H_IT.R).cwiseAbs().maxCoeff());
      worst = std::max(worst, (a.H_IT.p - o->H_IT.p).cwiseAbs().maxCoeff());
      worst = std::max(worst, (a.H_IG.p - o->H_IG.p).cwiseAbs().maxCoeff());
      worst = std::max(worst, std::abs(a.depth - o->depth));
    }
  }
  std::printf("ascending batch vs reversed and alone: largest difference %.1e\n", worst);
  EXPECT_LT(worst, 1e-12);
}

// The collision rows (scenario with a `collision` section) against central differences.
TEST(Approach, CollisionRowDerivativesMatchFiniteDifferences) {
  const auto& [sc, models] = test::fixture();
  ASSERT_NE(models.collision, nullptr);
  const double deg = M_PI / 180.0;
  ApproachProblem p(sc, models, Eigen::Vector3d(0.8 * deg, -1.1 * deg, 1.2 * deg));
  std::vector<int> rows;
  for (int r = 0; r < p.num_constraints(); ++r)
    if (p.constraint_names()[static_cast<size_t>(r)].find(".collision.") != std::string::npos) rows.push_back(r);
  ASSERT_EQ(rows.size(), 3u * sc.planner.approach.via_points);
  std::mt19937 rng(5);
  const Eigen::VectorXd x0 = p.initial_guess();
  double worst = 0.0;
  std::string where;
  for (int trial = 0; trial < 2; ++trial) {
    const Eigen::VectorXd x = trial_point(x0, trial, rng);
    double f;
    Eigen::VectorXd g, grad, jac;
    p.evaluate(x, true, f, g, &grad, &jac);
    double lowest = INFINITY;
    for (int r : rows) lowest = std::min(lowest, g[r]);
    std::printf("trial %d: lowest collision row %.4f m\n", trial, lowest);
    const Eigen::MatrixXd J = dense_jacobian(p, jac);
    for (int i = 0; i < p.num_variables(); ++i) {
      // 1e-5 to 1e-3 give the same worst error: it is not the differences
      const Eigen::VectorXd dg = row_differences(p, x, i, 1e-4);
      for (int r : rows) {
        // Relative to the row's largest entry (or 1e-3 m/rad: a group dominated by a pair whose
        // distance does not change, iiwa_link_6/gripper with coaxial end caps, has a near-zero row).
        // The per-entry measure of the other rows' test reaches 4.6e-5 here: the witness points
        // are refined to about 1e-9 m, not to rounding (docs/collision.md).
        const double scale = J.row(r).cwiseAbs().maxCoeff() + 1e-3;
        const double e = std::abs(dg[r] - J(r, i)) / scale;
        if (e > worst) {
          worst = e;
          where = p.constraint_names()[static_cast<size_t>(r)] + " / x[" + std::to_string(i) + "]: analytic " +
                  std::to_string(J(r, i)) + ", differences " + std::to_string(dg[r]) + ", row max " +
                  std::to_string(J.row(r).cwiseAbs().maxCoeff());
        }
      }
    }
  }
  std::printf("collision rows: worst relative error %.2e at %s\n", worst, where.c_str());
  EXPECT_LT(worst, 1e-6) << where;
}

// The tracking rows (planner.approach.tracking_rows: always): one per joint after every other row,
// named and bounded as the layout says; each is the soft maximum of |qd_j| / qd_max_j over the
// tracking law's rates predicted from the approach's end state, which this test predicts again from
// the sample at t_f1; and their central-differenced Jacobian agrees with central differences of the
// whole evaluation. The fraction is set low (and the planner's velocity fraction under it) so that
// the rows are past the derivative gate.
TEST(Approach, TrackingRowsAreThePredictedRatesWithTheirDerivatives) {
  const auto& [sc0, models] = test::fixture();
  Scenario sc = sc0;
  sc.planner.approach.tracking_rows = TrackingRows::Always;
  sc.planner.approach.tracking_rate_fraction = 0.05;
  sc.planner.velocity_fraction = 0.02;  // the bound must exceed it plus the soft maximum's slack
  const double deg = M_PI / 180.0;
  const Eigen::Vector3d key(0.8 * deg, -1.1 * deg, 1.2 * deg);
  ApproachProblem without(sc0, models, key), p(sc, models, key);
  const int n = models.chaser.n_joints;
  ASSERT_EQ(p.num_constraints(), without.num_constraints() + n);
  const int r0 = without.num_constraints();
  Eigen::VectorXd lower, upper;
  p.constraint_bounds(lower, upper);
  for (int j = 0; j < n; ++j) {
    EXPECT_EQ(p.constraint_names()[static_cast<size_t>(r0 + j)], "tracking.qd[" + std::to_string(j) + "]");
    EXPECT_EQ(upper[r0 + j], 0.05);
    EXPECT_FALSE(p.linear_rows()[static_cast<size_t>(r0 + j)]);
  }
  const Eigen::VectorXd qd_max = joint_limits(models.chaser, 0.0, 1.0, 1.0).qd_max;
  std::mt19937 rng(7);
  const Eigen::VectorXd x0 = p.initial_guess();
  double worst = 0.0;
  std::string where;
  for (int trial = 0; trial < 2; ++trial) {
    const Eigen::VectorXd x = trial_point(x0, trial, rng);
    double f;
    Eigen::VectorXd g, grad, jac, g_without;
    Eigen::VectorXd g_values;
    p.evaluate(x, false, f, g_values, nullptr, nullptr);
    without.evaluate(x, false, f, g_without, nullptr, nullptr);
    EXPECT_EQ((g_values.head(r0) - g_without).cwiseAbs().maxCoeff(), 0.0) << "the other rows changed";
    p.evaluate(x, true, f, g, &grad, &jac);
    EXPECT_EQ((g - g_values).cwiseAbs().maxCoeff() > 1e-12, false) << "values differ with derivatives";
    // The prediction again, from the approach's own sample at t_f1.
    const ApproachSample a = p.sample(x, {sc.t_approach})[0];
    dynamics::Data d(models.chaser);
    dynamics::forward_kinematics(models.chaser, d, a.H_IB, a.q);
    dynamics::center_of_mass(models.chaser, d);
    dynamics::TargetState s0;
    s0.H_IT = sc.H_IT0;
    s0.omega_T = key;
    s0.v_com = sc.target_velocity;
    detail::TrackingPredictor pred(sc, models, dynamics::propagate_target(models.target, s0, sc.t_approach), d.com,
                                   sc.planner.approach.tracking_prediction_step);
    Eigen::MatrixXd qd;
    ASSERT_TRUE(pred.run(a.H_IB.R, a.q, a.qd, qd));
    const double slack = std::log(2.0 * static_cast<double>(qd.cols())) / 200.0;  // the soft maximum's
    for (int j = 0; j < n; ++j) {
      const double top = qd.row(j).cwiseAbs().maxCoeff() / qd_max[j];
      EXPECT_GE(g[r0 + j], top - 1e-9) << "joint " << j;
      EXPECT_LE(g[r0 + j], top + slack + 1e-9) << "joint " << j;
    }
    std::printf("trial %d: tracking rows %s\n", trial,
                [&] {
                  std::string s;
                  for (int j = 0; j < n; ++j) s += std::to_string(g[r0 + j]) + " ";
                  return s;
                }()
                    .c_str());
    ASSERT_GT(g.segment(r0, n).maxCoeff(), 0.6 * 0.05) << "below the derivative gate: nothing would be checked";
    const Eigen::MatrixXd J = dense_jacobian(p, jac);
    for (int i = 0; i < p.num_variables(); ++i) {
      const Eigen::VectorXd dg = row_differences(p, x, i, 1e-4);
      for (int j = 0; j < n; ++j) {
        const int r = r0 + j;
        // Relative to the row's largest entry: the Jacobian is central differences (1e-5) of the
        // prediction, good to about its third derivative times the step squared.
        const double scale = J.row(r).cwiseAbs().maxCoeff() + 1e-6;
        const double e = std::abs(dg[r] - J(r, i)) / scale;
        if (e > worst) {
          worst = e;
          where = p.constraint_names()[static_cast<size_t>(r)] + " / x[" + std::to_string(i) + "]";
        }
      }
    }
  }
  std::printf("tracking rows: worst relative error %.2e at %s\n", worst, where.c_str());
  EXPECT_LT(worst, 1e-4) << where;
}

}  // namespace
}  // namespace tumblegrasp::planner
