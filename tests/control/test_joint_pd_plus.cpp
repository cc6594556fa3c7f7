// Joint-space PD+ (Eq. 31) on the Eq. 16 rigidization reference, closed on the plant with exact
// models: after the grasp the compound follows the reference, an initial error decays, and the
// compound ends at rest.
#include <gtest/gtest.h>

#include <cstdio>
#include <iostream>

#include "test_support.hpp"
#include "tumblegrasp/control/joint_pd_plus.hpp"
#include "tumblegrasp/simulation/plant.hpp"
#include "tumblegrasp/synthesizer/rigidization.hpp"

namespace tumblegrasp::control {
namespace {

using namespace testing;

// The plant just after a grasp: the Target's G on E, tumbling at 1 deg/s about x_T, the arm in
// motion.
simulation::Plant grasped_plant(const Eigen::VectorXd& qd) {
  simulation::Plant p(chaser(), ee_frame(), target());
  const Eigen::VectorXd q = grasp_configuration();
  dynamics::Data d(chaser());
  dynamics::forward_kinematics(chaser(), d, dynamics::SE3::Identity(), q);
  dynamics::TargetState ts;
  ts.H_IT = d.frame_pose[ee_frame()] * target().frames[target().frame_id("grasp")].placement.inverse();
  ts.omega_T = Eigen::Vector3d(M_PI / 180.0, 0.0, 0.0);
  p.reset(dynamics::SE3::Identity(), q, qd, ts);
  p.grasp();
  return p;
}

synthesizer::RigidizationSynthesizer make_synthesizer() {
  synthesizer::RigidizationConfig c;
  c.num_joints = 7;
  c.limits.q_min = chaser().q_min;
  c.limits.q_max = chaser().q_max;
  c.limits.qd_max = chaser().qd_max;
  return synthesizer::RigidizationSynthesizer(c);
}

struct RunResult {
  double max_error = 0.0, final_error = 0.0, final_qd = 0.0, max_tau = 0.0;
  bool saturated = false;
};

// Runs PD+ on the plant for the reference started at (q0m, qd0m) = measured state + perturbation.
RunResult run(simulation::Plant& p, const Eigen::VectorXd& dq_start, const Eigen::VectorXd& dqd_start,
              double settle_after = 1.0, double* error_at_1s = nullptr, double h = 1e-3) {
  const int n = 7;
  JointPdPlus pd(p.model(), ee_frame(), JointPdPlusConfig{});
  const Eigen::VectorXd offset = (Eigen::VectorXd(n) << 0.1, -0.1, 0.05, 0.1, -0.05, 0.1, 0.05).finished();
  const synthesizer::RigidizationPlan plan = line_plan(p.q(), Eigen::VectorXd::Zero(n), offset, 5.0);
  auto syn = make_synthesizer();
  synthesizer::RigidizationInput in = syn.make_input();
  in.q0m = p.q() + dq_start;
  in.qd0m = p.qd() + dqd_start;
  in.t_ri = p.time();
  EXPECT_EQ(syn.start(plan, in), synthesizer::Result::Ok);
  synthesizer::JointState ref_s = syn.make_output();
  JointReference ref = make_joint_reference(n);
  MeasuredState ms = make_measured_state(n);
  JointPdPlusOutput out = pd.make_output();
  ms.H_IB = p.base_pose();
  ms.q = p.q();
  ms.qd = p.qd();
  ms.momentum = p.chaser_momentum();
  EXPECT_EQ(pd.set_gains(ms), Result::Ok);
  RunResult r;
  const double t_end = syn.end_time() + settle_after;
  while (p.time() < t_end - 1e-9) {
    const synthesizer::Result rr = syn.evaluate(p.time(), ref_s);
    EXPECT_TRUE(rr == synthesizer::Result::Ok || rr == synthesizer::Result::Finished);
    ref.q = ref_s.q;
    ref.qd = ref_s.qd;
    ref.qdd = ref_s.qdd;
    ms.H_IB = p.base_pose();
    ms.q = p.q();
    ms.qd = p.qd();
    ms.momentum = p.chaser_momentum();
    EXPECT_EQ(pd.update(ms, ref, out), Result::Ok);
    r.max_error = std::max(r.max_error, out.error.cwiseAbs().maxCoeff());
    r.max_tau = std::max(r.max_tau, out.tau.cwiseAbs().maxCoeff());
    r.saturated = r.saturated || out.saturated;
    if (error_at_1s && std::abs(p.time() - (in.t_ri + 1.0)) < 0.5 * h) *error_at_1s = out.error.cwiseAbs().maxCoeff();
    p.step(h, out.tau);
  }
  ms.q = p.q();
  r.final_error = (p.q() - plan.parameters.col(plan.num_parameters() - 1)).cwiseAbs().maxCoeff();
  r.final_qd = p.qd().cwiseAbs().maxCoeff();
  return r;
}

TEST(JointPdPlus, FollowsTheEq16ReferenceFromTheMeasuredStateAndEndsAtRest) {
  const Eigen::VectorXd qd0 = (Eigen::VectorXd(7) << 0.02, -0.01, 0.03, 0.0, 0.01, -0.02, 0.01).finished();
  RunResult r[2];
  const double steps[2] = {1e-3, 5e-4};
  for (int k = 0; k < 2; ++k) {
    simulation::Plant p = grasped_plant(qd0);
    r[k] = run(p, Eigen::VectorXd::Zero(7), Eigen::VectorXd::Zero(7), 1.0, nullptr, steps[k]);
    std::printf(
        "exact start, h = %.1e s: max |q_r - q| %.3e rad, final |q - q_final| %.3e rad, final |qd| %.3e rad/s, max "
        "|tau| %.1f N m\n",
        steps[k], r[k].max_error, r[k].final_error, r[k].final_qd, r[k].max_tau);
    EXPECT_FALSE(r[k].saturated);
  }
  // With exact models the only error is the zero-order hold of the torque over a control period:
  // it halves with the period.
  EXPECT_LT(r[0].max_error, 1e-4);
  EXPECT_GT(r[0].max_error / r[1].max_error, 1.8);
  EXPECT_LT(r[0].final_error, 1e-4);
  EXPECT_LT(r[0].final_qd, 1e-4) << "the compound ends rigid: no relative motion of chaser and Target";
}

TEST(JointPdPlus, InitialErrorDecays) {
  const Eigen::VectorXd qd0 = Eigen::VectorXd::Zero(7);
  simulation::Plant p = grasped_plant(qd0);
  // The reference starts 0.002 rad and 0.002 rad/s away from the measured state (small enough that
  // no torque saturates: K_p = 16 M_hat reaches 6000 N m/rad).
  double e1 = 0.0;
  const RunResult r = run(p, Eigen::VectorXd::Constant(7, 0.002), Eigen::VectorXd::Constant(7, 0.002), 3.0, &e1);
  std::printf(
      "perturbed start: max |e| %.3e rad, |e| at 1 s %.3e, final |q - q_final| %.3e rad, final |qd| %.3e rad/s, "
      "saturated %d\n",
      r.max_error, e1, r.final_error, r.final_qd, int(r.saturated));
  EXPECT_FALSE(r.saturated);
  // Critically damped at w = 4 rad/s: e(1 s) = (e0 + (ed0 + w e0) 1 s) exp(-4) = 0.0002 rad.
  EXPECT_LT(e1, 0.2 * 0.002) << "decays within the first second";
  EXPECT_LT(r.final_error, 1e-4);
  EXPECT_LT(r.final_qd, 1e-4);
}

TEST(JointPdPlus, RejectsBadInputAndConfig) {
  JointPdPlus pd(chaser(), ee_frame(), JointPdPlusConfig{});
  MeasuredState ms = make_measured_state(7);
  JointReference ref = make_joint_reference(7);
  JointPdPlusOutput out = pd.make_output();
  EXPECT_EQ(pd.update(ms, ref, out), Result::ErrorNotInitialized);
  EXPECT_EQ(pd.set_gains(ms), Result::Ok);
  EXPECT_EQ(pd.update(ms, ref, out), Result::Ok);
  ms.q[2] = std::nan("");
  EXPECT_EQ(pd.update(ms, ref, out), Result::ErrorInvalidInput);
  ms.q[2] = 0.0;
  ref.qd.resize(6);
  EXPECT_EQ(pd.update(ms, ref, out), Result::ErrorInvalidInput);
  JointPdPlusConfig bad;
  bad.shaping = GainShaping::Diagonal;
  bad.kp = Eigen::VectorXd::Constant(7, 100.0);
  bad.kd = Eigen::VectorXd::Constant(7, 10.0);
  bad.kd[3] = -1.0;
  EXPECT_THROW(JointPdPlus(chaser(), ee_frame(), bad), Error);
  bad.kd = Eigen::VectorXd::Constant(6, 10.0);
  EXPECT_THROW(JointPdPlus(chaser(), ee_frame(), bad), Error);
  bad = JointPdPlusConfig{};
  bad.shaping = GainShaping::Diagonal;
  EXPECT_THROW(JointPdPlus(chaser(), ee_frame(), bad), Error) << "Diagonal needs kp and kd";
  bad = JointPdPlusConfig{};
  bad.bandwidth = 0.0;
  EXPECT_THROW(JointPdPlus(chaser(), ee_frame(), bad), Error);
  static_assert(noexcept(pd.update(ms, ref, out)));
}

}  // namespace
}  // namespace tumblegrasp::control
