// The rigidization NLP (Eqs. 11-15): exact derivatives against 4th-order central finite
// differences, conservation of the compound's momentum, continuity of the base twist through the
// grasp, convergence of the attitude integration, the stored plan, and refusal of bad input.
#include <gtest/gtest.h>

#include <cstdio>
#include <iostream>
#include <random>

#include "fixture.hpp"
#include "rigidization_fixture.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/rigidization.hpp"
#include "tumblegrasp/synthesizer/bspline.hpp"

namespace tumblegrasp::planner {
namespace {

using test::Fixture;
using test::fixture;
using test::grasp_start;
using test::mechanics_fixture;

constexpr double kDeg = M_PI / 180.0;

TEST(Rigidization, DerivativesMatchFiniteDifferences) {
  Fixture& s = mechanics_fixture();
  std::mt19937 rng(11);
  // A 1 deg/s tumble at rest in I, and a faster oblique one whose CoM drifts (non-zero linear
  // momentum exercises every term of the momentum in B).
  const std::vector<RigidizationStart> starts = {
      grasp_start(s, Eigen::Vector3d(0, 0, 1 * kDeg)),
      grasp_start(s, Eigen::Vector3d(1.2 * kDeg, -0.9 * kDeg, 1.1 * kDeg), Eigen::Vector3d(0.01, -0.02, 0.015))};
  for (const RigidizationStart& st : starts) {
    RigidizationProblem p(s.sc, s.models, st);
    const Eigen::VectorXd x0 = p.initial_guess();
    std::normal_distribution<double> nd(0.0, 0.05);
    for (int trial = 0; trial < 2; ++trial) {
      Eigen::VectorXd x = x0;
      for (Eigen::Index i = 0; i < x.size(); ++i) x[i] += nd(rng);
      double f;
      Eigen::VectorXd g, grad, jac;
      p.evaluate(x, true, f, g, &grad, &jac);
      // Value parts of the derivative evaluation equal the plain evaluation.
      double f_plain;
      Eigen::VectorXd g_plain;
      p.evaluate(x, false, f_plain, g_plain, nullptr, nullptr);
      EXPECT_NEAR(f, f_plain, 1e-12 * std::abs(f_plain));
      EXPECT_LT((g - g_plain).cwiseAbs().maxCoeff(), 1e-9);
      const auto& str = p.jacobian_structure();
      Eigen::MatrixXd J = Eigen::MatrixXd::Zero(p.num_constraints(), p.num_variables());
      for (size_t k = 0; k < str.rows.size(); ++k) J(str.rows[k], str.cols[k]) = jac[static_cast<Eigen::Index>(k)];
      double worst_f = 0.0, worst_g = 0.0;
      std::string where;
      Eigen::MatrixXd Jfd = Eigen::MatrixXd::Zero(p.num_constraints(), p.num_variables());
      for (int i = 0; i < p.num_variables(); ++i) {
        // Fourth-order central differences with h = 1e-3 (as for the approach).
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
        worst_f = std::max(worst_f,
                           std::abs(dfd - grad[i]) / (std::abs(grad[i]) + 1e-3 * grad.cwiseAbs().maxCoeff() + 1e-300));
        Jfd.col(i) = (8 * (gp1 - gm1) - (gp2 - gm2)) / (12 * h);
      }
      for (int r = 0; r < p.num_constraints(); ++r)
        for (int i = 0; i < p.num_variables(); ++i) {
          const double scale = std::abs(J(r, i)) + 1e-3 * J.row(r).cwiseAbs().maxCoeff() + 1e-12;
          const double e = std::abs(Jfd(r, i) - J(r, i)) / scale;
          if (e > worst_g) {
            worst_g = e;
            where = p.constraint_names()[static_cast<size_t>(r)] + " / x[" + std::to_string(i) + "]";
          }
        }
      // Nothing outside the declared structure.
      Eigen::MatrixXd mask = Eigen::MatrixXd::Zero(p.num_constraints(), p.num_variables());
      for (size_t k = 0; k < str.rows.size(); ++k) mask(str.rows[k], str.cols[k]) = 1.0;
      EXPECT_LT((Jfd.array() * (1.0 - mask.array())).abs().maxCoeff(), 1e-9) << "derivative outside the structure";
      std::cout << "omega_T " << st.target.omega_T.transpose() / kDeg << " deg/s: cost " << f
                << ", worst gradient error " << worst_f << ", worst Jacobian error " << worst_g << " (" << where
                << ")\n";
      ASSERT_GT(grad.norm(), 1e-12) << "the cost gradient vanished: nothing would be checked";
      EXPECT_LT(worst_f, 1e-6) << "omega_T = " << st.target.omega_T.transpose();
      EXPECT_LT(worst_g, 1e-6) << "omega_T = " << st.target.omega_T.transpose() << " worst at " << where;
    }
  }
}

// Momentum about I's origin, [P; L_O], of the compound at one sample, summed over the bodies
// (dynamics::momentum), independently of the M_b solve that produced the base twist.
Eigen::Matrix<double, 6, 1> sample_momentum(const RigidizationProblem& p, const RigidizationSample& smp) {
  const dynamics::Model& m = p.compound_model();
  dynamics::Data d(m);
  dynamics::forward_kinematics(m, d, smp.H_IB, smp.q);
  Eigen::VectorXd nu(6 + m.n_joints);
  nu << smp.base_twist, smp.qd;
  dynamics::momentum(m, d, nu);
  Eigen::Matrix<double, 6, 1> out;
  out << d.momentum.head<3>(), d.momentum.tail<3>() + smp.H_IB.p.cross(Eigen::Vector3d(d.momentum.head<3>()));
  return out;
}

// With a collision section: one row per via point and group, the Target moving with E after the
// grasp; the rows against central differences, and the pairs the rows leave out named.
TEST(Rigidization, CollisionRowDerivativesMatchFiniteDifferences) {
  Fixture& s = fixture();
  const auto& [sc, models] = s;
  ASSERT_NE(models.collision, nullptr);
  RigidizationProblem p(sc, models, grasp_start(s, Eigen::Vector3d(0.5, -0.8, 1.0) * kDeg));
  std::vector<int> rows;
  for (int r = 0; r < p.num_constraints(); ++r)
    if (p.constraint_names()[static_cast<size_t>(r)].find(".collision.") != std::string::npos) rows.push_back(r);
  ASSERT_EQ(rows.size(), 3u * sc.planner.rigidization.via_points);
  std::mt19937 rng(4);
  std::normal_distribution<double> nd(0.0, 0.03);
  double worst = 0.0, worst_abs = 0.0;
  std::string where;
  for (int trial = 0; trial < 2; ++trial) {
    Eigen::VectorXd x = p.initial_guess();
    if (trial > 0)
      for (Eigen::Index i = 0; i < x.size(); ++i) x[i] += nd(rng);
    double f;
    Eigen::VectorXd g, grad, jac;
    p.evaluate(x, true, f, g, &grad, &jac);
    double lowest = INFINITY;
    for (int r : rows) lowest = std::min(lowest, g[r]);
    std::printf("trial %d: lowest collision row %.4f m\n", trial, lowest);
    EXPECT_TRUE(std::isfinite(lowest));
    const auto& st = p.jacobian_structure();
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(p.num_constraints(), p.num_variables());
    for (size_t k = 0; k < st.rows.size(); ++k) J(st.rows[k], st.cols[k]) = jac[static_cast<Eigen::Index>(k)];
    for (int i = 0; i < p.num_variables(); ++i) {
      const double h = 1e-4;  // 1e-5 and 1e-3 give the same worst error
      auto at = [&](double step) {
        Eigen::VectorXd xs = x, gs;
        xs[i] += step;
        double fs;
        p.evaluate(xs, false, fs, gs, nullptr, nullptr);
        return gs;
      };
      const Eigen::VectorXd dg = (8 * (at(h) - at(-h)) - (at(2 * h) - at(-2 * h))) / (12 * h);
      for (int r : rows) {
        // Relative to the row's largest entry (or 1e-3 m/rad), as the approach's collision test,
        // less 1e-8 m/rad of noise in the differences: after the grasp the adapter ring is coaxial
        // with joint 7, so its distance to link 6 does not change with q_7 (analytic entry 0), and
        // the differences of GJK distances on the turned cylinder show 1e-13 m / h (1.4e-9 m/rad).
        worst_abs = std::max(worst_abs, std::abs(dg[r] - J(r, i)));
        const double e = std::max(0.0, std::abs(dg[r] - J(r, i)) - 1e-8) / (J.row(r).cwiseAbs().maxCoeff() + 1e-3);
        if (e > worst) {
          worst = e;
          where = p.constraint_names()[static_cast<size_t>(r)] + " / x[" + std::to_string(i) + "]: analytic " +
                  std::to_string(J(r, i)) + ", differences " + std::to_string(dg[r]) + ", row max " +
                  std::to_string(J.row(r).cwiseAbs().maxCoeff());
        }
      }
    }
  }
  std::printf(
      "rigidization collision rows: worst absolute difference %.2e m/rad; worst relative error beyond "
      "1e-8 of noise %.2e %s\n",
      worst_abs, worst, where.c_str());
  EXPECT_GT(worst_abs, 0.0);
  EXPECT_LT(worst, 1e-6) << where;
}

TEST(Rigidization, CompoundKeepsTheTargetsMomentum) {
  Fixture& s = mechanics_fixture();
  const RigidizationStart st =
      grasp_start(s, Eigen::Vector3d(0.7 * kDeg, 0.5 * kDeg, -1.0 * kDeg), Eigen::Vector3d(0.02, 0.01, -0.01));
  RigidizationProblem p(s.sc, s.models, st);
  // The Target's momentum, computed from its own model.
  const double m_T = s.models.target.mass;
  const Eigen::Vector3d P = m_T * st.target.v_com;
  const Eigen::Vector3d L = dynamics::target_angular_momentum(s.models.target, st.target) + st.target.H_IT.p.cross(P);
  Eigen::Matrix<double, 6, 1> h0;
  h0 << P, L;
  ASSERT_LT((p.total_momentum() - h0).norm(), 1e-12 * h0.norm());
  ASSERT_GT(L.norm(), 1.0) << "the check needs a sizeable angular momentum";

  std::mt19937 rng(5);
  std::normal_distribution<double> nd(0.0, 0.05);
  Eigen::VectorXd x = p.initial_guess();
  for (Eigen::Index i = 0; i < x.size(); ++i) x[i] += nd(rng);
  std::vector<double> times;
  for (int i = 0; i <= 50; ++i) times.push_back(i * p.duration() / 50);
  const auto samples = p.sample(x, times);
  const dynamics::Model& m = p.compound_model();
  dynamics::Data d(m);
  dynamics::forward_kinematics(m, d, samples[0].H_IB, samples[0].q);
  dynamics::center_of_mass(m, d);
  const Eigen::Vector3d c0 = d.com;
  const double mass = d.mass;
  EXPECT_NEAR(mass, s.models.chaser.total_mass() + m_T, 1e-9);
  double worst = 0.0, worst_com = 0.0;
  for (const RigidizationSample& smp : samples) {
    const Eigen::Matrix<double, 6, 1> h = sample_momentum(p, smp);
    worst = std::max(worst, (h - h0).norm() / h0.norm());
    dynamics::forward_kinematics(m, d, smp.H_IB, smp.q);
    dynamics::center_of_mass(m, d);
    worst_com = std::max(worst_com, (d.com - (c0 + smp.t / mass * P)).norm());
  }
  EXPECT_LT(worst, 1e-9) << "relative change of the total momentum";
  EXPECT_LT(worst_com, 1e-12) << "the CoM moves with P / m";
  // The rigid attachment: T stays where it was relative to E.
  for (const RigidizationSample& smp : samples) {
    const dynamics::SE3 H_ET = smp.H_IE.inverse() * smp.H_IT;
    EXPECT_LT((H_ET.p - p.target_in_end_effector().p).norm(), 1e-12);
  }
}

TEST(Rigidization, BaseTwistContinuousThroughTheGrasp) {
  Fixture& s = mechanics_fixture();
  for (const Eigen::Vector3d& v :
       std::vector<Eigen::Vector3d>{Eigen::Vector3d::Zero(), Eigen::Vector3d(0.01, -0.02, 0.005)}) {
    const RigidizationStart st = grasp_start(s, Eigen::Vector3d(0.3 * kDeg, -0.6 * kDeg, 0.8 * kDeg), v);
    RigidizationProblem p(s.sc, s.models, st);
    const RigidizationSample s0 = p.sample(p.initial_guess(), {0.0})[0];
    // The chaser's base twist at the end of tracking: zero momentum, EE moving with G.
    dynamics::Data d(s.models.chaser);
    dynamics::forward_kinematics(s.models.chaser, d, st.H_IB, st.q);
    dynamics::crba(s.models.chaser, d);
    Eigen::Matrix<double, 6, 1> tw;
    dynamics::base_twist_from_momentum(s.models.chaser, d, Eigen::Matrix<double, 6, 1>::Zero(), st.qd, tw);
    EXPECT_LT((s0.base_twist - tw).norm(), 1e-9 * tw.norm()) << s0.base_twist.transpose() << " vs " << tw.transpose();
    ASSERT_GT(tw.tail<3>().norm(), 1e-6) << "the chaser must be moving for the check to mean anything";
    // The phase starts at the start state, at the start poses.
    EXPECT_LT((s0.q - st.q).norm(), 1e-12);
    EXPECT_LT((s0.qd - st.qd).norm(), 1e-12);
    EXPECT_LT((s0.H_IB.p - st.H_IB.p).norm(), 1e-12);
    EXPECT_LT((s0.H_IB.R - st.H_IB.R).norm(), 1e-12);
    EXPECT_LT((s0.H_IT.p - st.target.H_IT.p).norm(), 1e-12);
    EXPECT_LT((s0.H_IT.R - st.target.H_IT.R).norm(), 1e-12);
    const RigidizationSample s1 = p.sample(p.initial_guess(), {p.duration()})[0];
    EXPECT_LT(s1.qd.norm(), 1e-12) << "Eq. 14: at rest relative to the chaser at the end";
  }
}

// Work-energy theorem, an independent check of the compound's torques with non-zero momentum: the
// work of the joint torques, integral of tau^T qd, equals the change of the compound's kinetic
// energy (summed over the bodies); at the grasp that energy is the chaser's plus the Target's.
TEST(Rigidization, JointWorkEqualsEnergyChange) {
  Fixture& s = mechanics_fixture();
  const RigidizationStart st =
      grasp_start(s, Eigen::Vector3d(0.9 * kDeg, -1.0 * kDeg, 0.6 * kDeg), Eigen::Vector3d(0.01, 0.0, -0.02));
  std::mt19937 rng(8);
  std::normal_distribution<double> nd(0.0, 0.03);
  Eigen::VectorXd x;
  double error[2] = {0.0, 0.0};
  for (int refine = 0; refine < 2; ++refine) {
    Scenario sc = s.sc;
    if (refine) sc.planner.rigidization.integration_steps *= 10;
    RigidizationProblem p(sc, s.models, st);
    if (!refine) {
      x = p.initial_guess();
      for (Eigen::Index i = 0; i < x.size(); ++i) x[i] += nd(rng);
    }
    const dynamics::Model& m = p.compound_model();
    dynamics::Data d(m);
    auto energy = [&](const RigidizationSample& smp) {
      dynamics::forward_kinematics(m, d, smp.H_IB, smp.q);
      Eigen::VectorXd nu(6 + m.n_joints);
      nu << smp.base_twist, smp.qd;
      return dynamics::kinetic_energy(m, d, nu);
    };
    // 3-point Gauss-Legendre on 100 subintervals per knot span: the power is only C1 at the knots
    // (the jerk jumps), so the subintervals must not straddle them.
    const double gx[3] = {-std::sqrt(0.6), 0.0, std::sqrt(0.6)}, gw[3] = {5.0 / 9, 8.0 / 9, 5.0 / 9};
    const int parts = 100 * sc.planner.rigidization.free_parameters;  // N_B spans (EndCondition::Rest)
    const double hp = p.duration() / parts;
    std::vector<double> times, weights;
    for (int k = 0; k < parts; ++k)
      for (int i = 0; i < 3; ++i) {
        times.push_back(hp * (k + 0.5 * (gx[i] + 1.0)));
        weights.push_back(0.5 * hp * gw[i]);
      }
    double work = 0.0;
    const auto samples = p.sample(x, times);
    for (size_t k = 0; k < samples.size(); ++k) work += weights[k] * samples[k].tau.dot(samples[k].qd);
    const auto ends = p.sample(x, {0.0, p.duration()});
    const double E0 = energy(ends[0]), E1 = energy(ends[1]);
    // At the grasp: the chaser (zero momentum) plus the Target moving with G.
    dynamics::Data dch(s.models.chaser);
    dynamics::forward_kinematics(s.models.chaser, dch, st.H_IB, st.q);
    dynamics::crba(s.models.chaser, dch);
    Eigen::Matrix<double, 6, 1> tw;
    dynamics::base_twist_from_momentum(s.models.chaser, dch, Eigen::Matrix<double, 6, 1>::Zero(), st.qd, tw);
    Eigen::VectorXd nu(13);
    nu << tw, st.qd;
    const double E_chaser = dynamics::kinetic_energy(s.models.chaser, dch, nu);
    const double E_target = dynamics::target_rotational_energy(s.models.target, st.target) +
                            0.5 * s.models.target.mass * st.target.v_com.squaredNorm();
    EXPECT_NEAR(E0, E_chaser + E_target, 1e-12 * E0);
    error[refine] = std::abs(work - (E1 - E0)) / E0;
    std::cout << sc.planner.rigidization.integration_steps << " steps: kinetic energy " << E0 << " J -> " << E1
              << " J, joint work " << work << " J, relative mismatch " << error[refine] << "\n";
  }
  // What is left is the attitude integration's error, second order in the step.
  EXPECT_LT(error[0], 1e-5);
  EXPECT_LT(error[1], 2e-7);
  EXPECT_GT(error[0] / error[1], 30.0);
}

TEST(Rigidization, AttitudeIntegrationConverges) {
  Fixture& s = mechanics_fixture();
  const RigidizationStart st = grasp_start(s, Eigen::Vector3d(1.4 * kDeg, 0.0, 1.4 * kDeg));
  RigidizationProblem p(s.sc, s.models, st);
  Scenario fine_sc = s.sc;
  fine_sc.planner.rigidization.integration_steps *= 20;
  RigidizationProblem fine(fine_sc, s.models, st);
  const Eigen::VectorXd x = p.initial_guess();
  const RigidizationSample a = p.sample(x, {p.duration()})[0];
  const RigidizationSample b = fine.sample(x, {p.duration()})[0];
  const double angle = Eigen::AngleAxisd(a.H_IB.R.transpose() * b.H_IB.R).angle();
  const double turned = Eigen::AngleAxisd(st.H_IB.R.transpose() * b.H_IB.R).angle();
  std::cout << "base turns " << turned / kDeg << " deg over the phase; " << s.sc.planner.rigidization.integration_steps
            << " steps are " << angle << " rad and " << (a.H_IE.p - b.H_IE.p).norm() << " m (EE) off "
            << fine_sc.planner.rigidization.integration_steps << "\n";
  EXPECT_GT(turned, 1e-3);
  EXPECT_LT(angle, 1e-6);
  EXPECT_LT((a.H_IE.p - b.H_IE.p).norm(), 1e-6);
}

TEST(Rigidization, PlanStartsAtTheGraspStateEndsAtRestAndIsDifferentiable) {
  Fixture& s = mechanics_fixture();
  const RigidizationStart st = grasp_start(s, Eigen::Vector3d(0, 1 * kDeg, 0));
  RigidizationProblem p(s.sc, s.models, st);
  const Eigen::VectorXd x = p.initial_guess();
  const synthesizer::RigidizationPlan plan = p.plan(x);
  EXPECT_EQ(plan.num_joints(), 7);
  EXPECT_EQ(plan.num_parameters(), s.sc.planner.rigidization.free_parameters);
  EXPECT_EQ(plan.duration, s.sc.t_rigidization);
  Eigen::MatrixXd C;
  synthesizer::control_points_from_parameters(plan.parameters, plan.q_start, plan.qd_start, plan.duration,
                                              synthesizer::EndCondition::Rest, C);
  EXPECT_TRUE(C == p.control_points(x));
  // The stored plan starts from the grasp state it was given (not from anything the problem
  // computed) and ends at its last parameter at rest ...
  EXPECT_TRUE(plan.q_start == st.q);
  EXPECT_TRUE(plan.qd_start == st.qd);
  const synthesizer::JointSpline spline(C, plan.duration);
  Eigen::VectorXd q(7), qd(7), qdd(7), qa(7), qb(7), qda(7), qdb(7);
  spline.evaluate(0.0, &q, &qd, &qdd);
  EXPECT_LT((q - st.q).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((qd - st.qd).cwiseAbs().maxCoeff(), 1e-12);
  spline.evaluate(plan.duration, &q, &qd, &qdd);
  EXPECT_LT((q - plan.parameters.col(plan.num_parameters() - 1)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(qd.cwiseAbs().maxCoeff(), 1e-12);
  // ... and the rates the synthesizer will serve are the derivatives of its positions (central
  // differences), so a controller tracking (q, qd, qdd) gets one consistent motion.
  const double h = 1e-5;
  for (double t : {0.4, 1.3, 2.5, 3.77, 4.9}) {
    spline.evaluate(t, &q, &qd, &qdd);
    spline.evaluate(t - h, &qa, &qda, nullptr);
    spline.evaluate(t + h, &qb, &qdb, nullptr);
    EXPECT_LT((qd - (qb - qa) / (2 * h)).cwiseAbs().maxCoeff(), 1e-7) << "t = " << t;
    EXPECT_LT((qdd - (qdb - qda) / (2 * h)).cwiseAbs().maxCoeff(), 1e-5) << "t = " << t;
  }
  // The initial guess is feasible for a slow tumble: within every bound.
  double f;
  Eigen::VectorXd g, lo, hi;
  p.evaluate(x, false, f, g, nullptr, nullptr);
  p.constraint_bounds(lo, hi);
  EXPECT_TRUE(((g.array() >= lo.array()) && (g.array() <= hi.array())).all());
  EXPECT_GT(f, 0.0);
}

void expect_error(const Fixture& s, const RigidizationStart& st, const std::string& fragment) {
  try {
    RigidizationProblem p(s.sc, s.models, st);
    ADD_FAILURE() << "no error for " << fragment;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(Rigidization, RefusesBadStartStates) {
  Fixture& s = mechanics_fixture();
  const RigidizationStart good = grasp_start(s, Eigen::Vector3d(0, 0, 1 * kDeg));
  {
    RigidizationStart st = good;
    st.q[2] = std::nan("");
    expect_error(s, st, "start.q has a non-finite value");
  }
  {
    RigidizationStart st = good;
    st.qd[4] = INFINITY;
    expect_error(s, st, "start.qd has a non-finite value");
  }
  {
    RigidizationStart st = good;
    st.target.omega_T.x() = std::nan("");
    expect_error(s, st, "start.target.omega_T");
  }
  {
    RigidizationStart st = good;
    st.H_IB.p.y() = std::nan("");
    expect_error(s, st, "start.H_IB.p");
  }
  {
    RigidizationStart st = good;
    st.qd.resize(6);
    expect_error(s, st, "start.qd has 6 entries, expected 7");
  }
  {
    RigidizationStart st = good;
    st.q[3] = s.models.chaser.q_max[3] + 0.01;
    expect_error(s, st, "start.q[3]");
  }
  {
    RigidizationStart st = good;
    st.qd[0] = -1.01 * s.models.chaser.qd_max[0];
    expect_error(s, st, "exceeds the velocity limit");
  }
  {
    RigidizationStart st = good;
    st.target.H_IT.R(0, 0) *= 1.1;
    expect_error(s, st, "start.target.H_IT.R must be a rotation");
  }
  RigidizationProblem p(s.sc, s.models, good);
  double f;
  Eigen::VectorXd g;
  EXPECT_THROW(p.evaluate(Eigen::VectorXd::Zero(5), false, f, g, nullptr, nullptr), Error);
  EXPECT_THROW(p.sample(p.initial_guess(), {p.duration() + 0.1}), Error);
  Scenario bad = s.sc;
  bad.planner.rigidization.integration_steps = 101;
  EXPECT_THROW(RigidizationProblem(bad, s.models, good), Error);
}

}  // namespace
}  // namespace tumblegrasp::planner
