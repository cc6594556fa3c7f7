// The problems apart from their workspaces: evaluations in workspaces of their own, from two
// threads at once, equal the problem's own evaluate() to the bit (the problem is not changed by
// an evaluation); a solved approach integrated once (ApproachTrajectory) gives the samples that
// sample() gives, in any order of the times.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "fixture.hpp"
#include "rigidization_fixture.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/rigidization.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::planner {
namespace {

using test::Fixture;
using test::fixture;
using test::mechanics_fixture;

constexpr double kDeg = M_PI / 180.0;

struct Evaluation {
  double f = 0.0;
  Eigen::VectorXd g, grad, jac;
};

template <class Problem>
Evaluation own(Problem& p, const Eigen::VectorXd& x) {
  Evaluation e;
  p.evaluate(x, true, e.f, e.g, &e.grad, &e.jac);
  return e;
}

template <class Problem>
void expect_threads_match_own(Problem& p, const std::vector<Eigen::VectorXd>& xs) {
  std::vector<Evaluation> expected;
  for (const Eigen::VectorXd& x : xs) expected.push_back(own(p, x));
  const Problem& cp = p;  // the threads see the problem const
  std::vector<Evaluation> got[2];
  auto work = [&](int t) {
    typename Problem::Workspace ws(cp);
    for (int rep = 0; rep < 2; ++rep)
      for (const Eigen::VectorXd& x : xs) {
        Evaluation e;
        cp.evaluate(ws, x, true, e.f, e.g, &e.grad, &e.jac);
        if (rep == 1) got[t].push_back(std::move(e));
      }
  };
  std::thread a(work, 0), b(work, 1);
  a.join();
  b.join();
  for (int t = 0; t < 2; ++t) {
    ASSERT_EQ(got[t].size(), xs.size());
    for (size_t i = 0; i < xs.size(); ++i) {
      EXPECT_EQ(got[t][i].f, expected[i].f) << "thread " << t << " point " << i;
      EXPECT_TRUE(got[t][i].g == expected[i].g) << "thread " << t << " point " << i;
      EXPECT_TRUE(got[t][i].grad == expected[i].grad) << "thread " << t << " point " << i;
      EXPECT_TRUE(got[t][i].jac == expected[i].jac) << "thread " << t << " point " << i;
    }
  }
}

std::vector<Eigen::VectorXd> points_near(const Eigen::VectorXd& x0, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, 0.05);
  std::vector<Eigen::VectorXd> xs{x0};
  for (int k = 0; k < 2; ++k) {
    Eigen::VectorXd x = x0;
    for (Eigen::Index i = 0; i < x.size(); ++i) x[i] += nd(rng);
    xs.push_back(x);
  }
  return xs;
}

TEST(Workspace, ApproachEvaluationsInOwnWorkspacesEqualTheProblemsOwn) {
  Fixture& s = mechanics_fixture();
  ApproachProblem p(s.sc, s.models, Eigen::Vector3d(0.0, 0.0, 2.0 * M_PI / 180.0));
  expect_threads_match_own(p, points_near(p.initial_guess(), 3));
}

TEST(Workspace, RigidizationEvaluationsInOwnWorkspacesEqualTheProblemsOwn) {
  Fixture& s = mechanics_fixture();
  RigidizationProblem p(s.sc, s.models, grasp_start(s, Eigen::Vector3d(0.0, 1.0 * kDeg, 0.5 * kDeg)));
  expect_threads_match_own(p, points_near(p.initial_guess(), 5));
}

// The same with the collision section on: the collision queries' scratch is per workspace too.
TEST(Workspace, EvaluationsWithCollisionRowsInOwnWorkspacesEqualTheProblemsOwn) {
  Fixture& s = fixture();
  const auto& [sc, models] = s;
  ASSERT_NE(models.collision, nullptr);
  ApproachProblem a(sc, models, Eigen::Vector3d(0.8, -1.1, 1.2) * kDeg);
  expect_threads_match_own(a, points_near(a.initial_guess(), 9));
  // The grasp state does not depend on the collision section.
  RigidizationProblem r(sc, models, grasp_start(s, Eigen::Vector3d(0.0, 0.0, 1.0 * kDeg)));
  expect_threads_match_own(r, points_near(r.initial_guess(), 11));
}

TEST(Workspace, AWorkspaceOfAnotherProblemIsRefused) {
  Fixture& s = mechanics_fixture();
  const ApproachProblem a(s.sc, s.models, Eigen::Vector3d::Zero());
  const ApproachProblem b(s.sc, s.models, Eigen::Vector3d(0.0, 0.0, kDeg));
  ApproachProblem::Workspace wa(a);
  double f;
  Eigen::VectorXd g;
  EXPECT_NO_THROW(a.evaluate(wa, a.initial_guess(), false, f, g, nullptr, nullptr));
  try {
    b.evaluate(wa, b.initial_guess(), false, f, g, nullptr, nullptr);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("another problem"), std::string::npos) << e.what();
  }
  const RigidizationProblem r1(s.sc, s.models, grasp_start(s, Eigen::Vector3d(0.0, 0.0, kDeg)));
  const RigidizationProblem r2(s.sc, s.models, grasp_start(s, Eigen::Vector3d(kDeg, 0.0, 0.0)));
  RigidizationProblem::Workspace w1(r1);
  EXPECT_THROW(r2.evaluate(w1, r2.initial_guess(), false, f, g, nullptr, nullptr), Error);
}

TEST(Workspace, AnApproachIntegratedOnceSamplesAsSampleDoesInAnyOrder) {
  Fixture& s = mechanics_fixture();
  const ApproachProblem p(s.sc, s.models, Eigen::Vector3d(1.0, -0.5, 0.8) * (M_PI / 180.0));
  const Eigen::VectorXd x = points_near(p.initial_guess(), 7).back();
  const ApproachTrajectory path = p.trajectory(x);
  EXPECT_TRUE(path.parameters() == x);
  EXPECT_EQ(path.duration(), p.duration());
  // Node times, times between nodes and the ends; ascending, then shuffled.
  std::vector<double> times;
  for (int k = 0; k <= 40; ++k) times.push_back(p.duration() * k / 40.0);
  for (double t : {0.013, 1.7071, 7.5, p.duration() - 1e-3}) times.push_back(t);
  std::sort(times.begin(), times.end());
  const std::vector<ApproachSample> ascending = p.sample(x, times);
  std::vector<double> shuffled = times;
  std::shuffle(shuffled.begin(), shuffled.end(), std::mt19937(1));
  const std::vector<ApproachSample> from_path = path.sample(shuffled);
  ASSERT_EQ(from_path.size(), times.size());
  for (size_t i = 0; i < shuffled.size(); ++i) {
    const size_t k = static_cast<size_t>(std::lower_bound(times.begin(), times.end(), shuffled[i]) - times.begin());
    const ApproachSample& a = ascending[k];
    const ApproachSample& b = from_path[i];
    EXPECT_EQ(a.t, b.t);
    EXPECT_TRUE(a.H_IB.R == b.H_IB.R && a.H_IB.p == b.H_IB.p) << "t = " << b.t;
    EXPECT_TRUE(a.H_IE.R == b.H_IE.R && a.H_IE.p == b.H_IE.p) << "t = " << b.t;
    EXPECT_TRUE(a.tau == b.tau) << "t = " << b.t;
    EXPECT_EQ(a.pixel_vx, b.pixel_vx) << "t = " << b.t;
  }
  // Sampled alone, the end is the same as among the others (each time reads the stored nodes).
  const ApproachSample end = path.sample({p.duration()}).front();
  EXPECT_TRUE(end.H_IB.R == ascending.back().H_IB.R);
  // The partial steps continue the nodes: just before and after a node time the attitude differs
  // from the node's by |w| dt (a wrong node or step length would jump by a step's rotation).
  const double h = p.duration() / s.sc.planner.approach.integration_steps;
  for (int k : {1, 7, s.sc.planner.approach.integration_steps / 2}) {
    const double tk = k * h, dt = 1e-7;
    const std::vector<ApproachSample> near = path.sample({tk - dt, tk, tk + dt});
    for (int side : {0, 2}) {
      const double angle =
          Eigen::AngleAxisd(near[1].H_IB.R.transpose() * near[static_cast<size_t>(side)].H_IB.R).angle();
      EXPECT_LT(angle, 1e-6) << "node " << k << " side " << side;  // |w_B| < 10 rad/s
    }
  }
  // Outside the phase: an error naming the time, not an extrapolation.
  EXPECT_THROW(path.sample({p.duration() + 0.1}), Error);
  EXPECT_THROW(path.sample({-0.1}), Error);
}

}  // namespace
}  // namespace tumblegrasp::planner
