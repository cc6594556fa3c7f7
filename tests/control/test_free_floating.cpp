// free_floating_terms against the forward dynamics: tau = M_hat qdd + h_tilde must give back the
// joint accelerations dynamics::forward_dynamics computes for the free base, with and without
// momentum.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "test_support.hpp"
#include "tumblegrasp/control/free_floating.hpp"

namespace tumblegrasp::control {
namespace {

using namespace testing;

TEST(FreeFloating, InverseDynamicsInvertsForwardDynamics) {
  std::mt19937 rng(3);
  std::normal_distribution<double> nd(0.0, 1.0);
  const dynamics::Model& m = chaser();
  const int n = m.n_joints;
  FreeFloatingTerms t(m);
  dynamics::Data d2(m);
  for (int trial = 0; trial < 20; ++trial) {
    MeasuredState s = make_measured_state(n);
    s.H_IB = dynamics::SE3(
        Eigen::AngleAxisd(nd(rng), Eigen::Vector3d(nd(rng), nd(rng), nd(rng)).normalized()).toRotationMatrix(),
        Eigen::Vector3d(nd(rng), nd(rng), nd(rng)));
    for (int j = 0; j < n; ++j) {
      s.q[j] = 0.8 * nd(rng);
      s.qd[j] = 0.3 * nd(rng);
    }
    if (trial % 2)
      for (int k = 0; k < 6; ++k) s.momentum[k] = 5.0 * nd(rng);
    Eigen::VectorXd tau(n);
    for (int j = 0; j < n; ++j) tau[j] = 2.0 * nd(rng);
    // Forward: the base velocity from the momentum, then M^-1 (tau - C nu).
    free_floating_terms(m, ee_frame(), s, t);
    const Eigen::VectorXd& nu = t.nu;
    Eigen::VectorXd gen = Eigen::VectorXd::Zero(6 + n);
    gen.tail(n) = tau;
    dynamics::forward_kinematics(m, d2, s.H_IB, s.q);
    dynamics::forward_dynamics(m, d2, nu, gen);
    const Eigen::VectorXd qdd = d2.ddq.tail(n);
    const Eigen::VectorXd tau_back = t.M_hat() * qdd + t.h;
    EXPECT_LT((tau_back - tau).norm(), 1e-9 * (1.0 + tau.norm())) << "trial " << trial << "\n"
                                                                  << tau.transpose() << "\n"
                                                                  << tau_back.transpose();
    // The momentum of nu is the one given (Eq. 32).
    dynamics::momentum(m, d2, nu);
    EXPECT_LT((d2.momentum - s.momentum).norm(), 1e-9 * (1.0 + s.momentum.norm()));
  }
}

// The terms from the evaluation core (in B, rotated into I) against the per-algorithm path they
// replaced (forward_kinematics, crba, generalized_jacobian, base_twist_from_momentum and
// nonlinear_effects on dynamics::Data, all in I), at random states with momentum and a tilted,
// displaced base.
TEST(FreeFloating, CoreTermsMatchThePerAlgorithmPath) {
  std::mt19937 rng(11);
  std::normal_distribution<double> nd(0.0, 1.0);
  const dynamics::Model& m = chaser();
  const int n = m.n_joints;
  const int frame = ee_frame();
  FreeFloatingTerms t(m);
  dynamics::Data d(m);
  double worst = 0.0;
  const auto rel = [&worst](const auto& a, const auto& b) {
    const double r = (a - b).norm() / (1.0 + b.norm());
    worst = std::max(worst, r);
    return r;
  };
  for (int trial = 0; trial < 10; ++trial) {
    MeasuredState s = make_measured_state(n);
    s.H_IB = dynamics::SE3(
        Eigen::AngleAxisd(1.0 + nd(rng), Eigen::Vector3d(nd(rng), nd(rng), nd(rng)).normalized()).toRotationMatrix(),
        Eigen::Vector3d(nd(rng), nd(rng), nd(rng)));
    for (int j = 0; j < n; ++j) {
      s.q[j] = 0.8 * nd(rng);
      s.qd[j] = 0.3 * nd(rng);
    }
    for (int k = 0; k < 6; ++k) s.momentum[k] = 5.0 * nd(rng);
    free_floating_terms(m, frame, s, t);

    // The old path, in I.
    dynamics::forward_kinematics(m, d, s.H_IB, s.q);
    dynamics::crba(m, d);
    dynamics::generalized_jacobian(m, d, frame);
    Vector6d vb;
    dynamics::base_twist_from_momentum(m, d, s.momentum, s.qd, vb);
    Eigen::VectorXd nu(6 + n);
    nu << vb, s.qd;
    dynamics::nonlinear_effects(m, d, nu);
    Eigen::VectorXd h = d.nle.tail(n);
    h.noalias() -= d.Mb_inv_Mbm.transpose() * d.nle.head<6>();
    const Vector6d twist = d.J * nu;
    const dynamics::SE3& H = d.frame_pose[static_cast<size_t>(frame)];

    EXPECT_LT(rel(t.nu, nu), 1e-10) << "trial " << trial << "\n" << t.nu.transpose() << "\n" << nu.transpose();
    EXPECT_LT(rel(t.h, h), 1e-10) << "trial " << trial << "\n" << t.h.transpose() << "\n" << h.transpose();
    EXPECT_LT(rel(t.M_hat(), d.M_hat), 1e-10) << "trial " << trial;
    EXPECT_LT(rel(t.J_g, d.J_g), 1e-10) << "trial " << trial << "\n" << t.J_g << "\n" << d.J_g;
    EXPECT_LT(rel(t.H_IF.p, H.p), 1e-10) << "trial " << trial;
    EXPECT_LT(rel(t.H_IF.R, H.R), 1e-10) << "trial " << trial;
    EXPECT_LT(rel(t.twist, twist), 1e-10) << "trial " << trial << "\n"
                                          << t.twist.transpose() << "\n"
                                          << twist.transpose();
  }
  std::printf("core terms against the per-algorithm path: largest relative difference %.1e\n", worst);
}

}  // namespace
}  // namespace tumblegrasp::control

#include "tumblegrasp/simulation/plant.hpp"

namespace tumblegrasp::control {
namespace {
using namespace testing;

// The same on the plant after a grasp (the compound model, non-zero momentum): a short step of
// the plant under tau changes qd by h M_hat^-1 (tau - h_tilde).
TEST(FreeFloating, MatchesThePlantAfterTheGrasp) {
  simulation::Plant p(chaser(), ee_frame(), target());
  const Eigen::VectorXd q = grasp_configuration();
  dynamics::Data d(chaser());
  dynamics::forward_kinematics(chaser(), d, dynamics::SE3::Identity(), q);
  dynamics::TargetState ts;
  ts.H_IT = d.frame_pose[ee_frame()] * target().frames[target().frame_id("grasp")].placement.inverse();
  ts.omega_T = Eigen::Vector3d(0.017, 0.0, 0.0);
  const Eigen::VectorXd qd0 = (Eigen::VectorXd(7) << 0.02, -0.01, 0.03, 0.0, 0.01, -0.02, 0.01).finished();
  p.reset(dynamics::SE3::Identity(), q, qd0, ts);
  p.grasp();
  const int n = 7;
  for (int k = 0; k < 100; ++k) p.step(1e-3, Eigen::VectorXd::Constant(7, 1.0));
  MeasuredState s = make_measured_state(n);
  s.H_IB = p.base_pose();
  s.q = p.q();
  s.qd = p.qd();
  s.momentum = p.chaser_momentum();
  FreeFloatingTerms t(p.model());
  free_floating_terms(p.model(), ee_frame(), s, t);
  EXPECT_LT((t.nu - p.nu()).norm(), 1e-12) << t.nu.transpose() << "\n" << p.nu().transpose();
  const Eigen::VectorXd tau = (Eigen::VectorXd(7) << 5, -3, 2, 4, -1, 2, 1).finished();
  const Eigen::VectorXd qdd = t.M_hat().llt().solve(tau - t.h);
  const double dt = 1e-6;
  p.step(dt, tau);
  const Eigen::VectorXd qdd_plant = (p.qd() - s.qd) / dt;
  EXPECT_LT((qdd_plant - qdd).norm(), 1e-5 * qdd.norm()) << qdd_plant.transpose() << "\n" << qdd.transpose();
}

}  // namespace
}  // namespace tumblegrasp::control
