// The plant: conservation laws with zero torque, work = change of kinetic energy, RK4's order,
// the Target against the dynamics' own propagator, and momentum across the grasp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "tumblegrasp/simulation/plant.hpp"

namespace tumblegrasp::simulation {
namespace {

using dynamics::SE3;

std::string source_path(const std::string& rel) {
  return std::string(TUMBLEGRASP_SOURCE_DIR) + "/" + rel;
}

const dynamics::Model& chaser() {
  static const dynamics::Model m = dynamics::load_urdf_file(source_path("models/chaser.urdf"));
  return m;
}
const dynamics::TargetModel& target() {
  static const dynamics::TargetModel t = dynamics::load_target_urdf(source_path("models/target.urdf"));
  return t;
}

Eigen::VectorXd random_vector(int n, double scale, std::mt19937& rng) {
  std::normal_distribution<double> nd(0.0, scale);
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = nd(rng);
  return v;
}

// A tumbling Target 2 m in front of the chaser, with a drift, and an arm in motion.
struct Scene {
  Eigen::VectorXd q, qd;
  dynamics::TargetState ts;
};
Scene make_scene(unsigned seed) {
  std::mt19937 rng(seed);
  Scene s;
  s.q = 0.5 * random_vector(chaser().n_joints, 1.0, rng).cwiseMin(1.5).cwiseMax(-1.5);
  s.qd = random_vector(chaser().n_joints, 0.2, rng);
  s.ts.H_IT = SE3(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
                  Eigen::Vector3d(2.0, 0.1, 0.8));
  s.ts.omega_T = Eigen::Vector3d(0.02, -0.03, 0.035);
  s.ts.v_com = Eigen::Vector3d(0.001, -0.002, 0.0005);
  return s;
}

Plant make_plant(const Scene& s) {
  Plant p(chaser(), chaser().frame_id("camera"), target());
  p.reset(SE3::Identity(), s.q, s.qd, s.ts);
  return p;
}

double rotation_angle(const Eigen::Matrix3d& A, const Eigen::Matrix3d& B) {
  return Eigen::AngleAxisd(A.transpose() * B).angle();
}

TEST(Plant, ResetGivesZeroChaserMomentum) {
  const Scene s = make_scene(1);
  Plant p = make_plant(s);
  EXPECT_LT(p.chaser_momentum().norm(), 1e-12);
  EXPECT_TRUE(p.q().isApprox(s.q));
  EXPECT_TRUE(p.qd().isApprox(s.qd));
}

TEST(Plant, ZeroTorqueConservesMomentumAndEnergy) {
  for (unsigned seed : {2u, 3u, 4u}) {
    const Scene s = make_scene(seed);
    Plant p = make_plant(s);
    const Vector6d L0 = p.total_momentum();
    const double T0 = p.kinetic_energy();
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(chaser().n_joints);
    for (int k = 0; k < 3000; ++k) p.step(1e-3, zero);
    EXPECT_LT((p.total_momentum() - L0).norm(), 1e-9) << "seed " << seed;
    EXPECT_LT(p.chaser_momentum().norm(), 1e-9) << "seed " << seed;
    EXPECT_NEAR(p.kinetic_energy(), T0, 1e-9 * T0) << "seed " << seed;
    EXPECT_DOUBLE_EQ(p.work(), 0.0);
  }
}

TEST(Plant, WorkOfTorquesEqualsChangeOfKineticEnergy) {
  for (unsigned seed : {5u, 6u}) {
    const Scene s = make_scene(seed);
    Plant p = make_plant(s);
    std::mt19937 rng(seed + 100);
    const double T0 = p.kinetic_energy();
    Eigen::VectorXd tau;
    for (int k = 0; k < 2000; ++k) {
      // Torques change every 100 ms (held per step, as the 1 kHz controller does).
      if (k % 100 == 0) tau = random_vector(chaser().n_joints, 0.3, rng);
      p.step(1e-3, tau);
    }
    const double dT = p.kinetic_energy() - T0;
    EXPECT_GT(std::abs(dT), 1e-3) << "the torques must change the energy for the test to mean anything";
    EXPECT_NEAR(p.work(), dT, 1e-8 * std::max(1.0, std::abs(dT))) << "seed " << seed;
    EXPECT_LT(p.chaser_momentum().norm(), 1e-9) << "internal torques keep the momentum";
  }
}

TEST(Plant, Rk4ConvergesAtFourthOrder) {
  const Scene s = make_scene(7);
  std::mt19937 rng(8);
  const Eigen::VectorXd tau = random_vector(chaser().n_joints, 0.3, rng);
  auto run = [&](double h) {
    Plant p = make_plant(s);
    const int n = static_cast<int>(std::lround(1.0 / h));
    for (int k = 0; k < n; ++k) p.step(h, tau);
    return p;
  };
  Plant ref = run(1.0 / 4096);
  double prev = 0.0;
  for (int m : {32, 64, 128}) {
    Plant p = run(1.0 / m);
    const double err = (p.q() - ref.q()).norm() + (p.nu() - ref.nu()).norm() +
                       rotation_angle(p.base_pose().R, ref.base_pose().R) +
                       (p.base_pose().p - ref.base_pose().p).norm();
    if (prev > 0) {
      const double order = std::log2(prev / err);
      std::printf("RK4 h = 1/%d s: error %.3e, observed order %.3f\n", m, err, order);
      EXPECT_GT(order, 3.6) << "h = 1/" << m << ": error " << err << ", previous " << prev;
      EXPECT_LT(order, 4.4) << "h = 1/" << m << ": error " << err << ", previous " << prev;
    }
    prev = err;
  }
}

TEST(Plant, TargetMatchesTheDynamicsPropagator) {
  const Scene s = make_scene(9);
  Plant p = make_plant(s);
  std::mt19937 rng(10);
  const Eigen::VectorXd tau = random_vector(chaser().n_joints, 0.3, rng);
  for (int k = 0; k < 2000; ++k) p.step(1e-3, tau);  // the arm's motion must not affect the Target
  const dynamics::TargetState a = p.target_state();
  const dynamics::TargetState b = dynamics::propagate_target(target(), s.ts, 2.0, 1e-4);
  EXPECT_LT(rotation_angle(a.H_IT.R, b.H_IT.R), 1e-10);
  EXPECT_LT((a.H_IT.p - b.H_IT.p).norm(), 1e-12);
  EXPECT_LT((a.omega_T - b.omega_T).norm(), 1e-10);
}

TEST(Plant, GraspAttachesAtTheActualPoseAndKeepsMomentum) {
  Scene s = make_scene(11);
  Plant probe = make_plant(s);
  SE3 H_IE;
  Vector6d twist_E;
  probe.ee_motion(H_IE, twist_E);
  // The Target where its grasp frame is 1 cm and 2 deg from E, tumbling and drifting.
  const dynamics::TargetModel& tm = target();
  const SE3 H_TG = tm.frames[tm.frame_id("grasp")].placement;
  const SE3 H_EG_actual(Eigen::AngleAxisd(2.0 * M_PI / 180, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix(),
                        Eigen::Vector3d(0.01, 0.0, 0.0));
  s.ts.H_IT = H_IE * H_EG_actual * H_TG.inverse();
  Plant p = make_plant(s);
  const Vector6d L_before = p.total_momentum();
  const dynamics::TargetState before = p.target_state();
  const Eigen::VectorXd qd_before = p.qd();
  p.grasp();
  EXPECT_TRUE(p.grasped());
  EXPECT_EQ(p.model().n_joints, chaser().n_joints);
  EXPECT_NEAR(p.model().total_mass(), chaser().total_mass() + tm.mass, 1e-9);
  EXPECT_LT((p.total_momentum() - L_before).norm(), 1e-9)
      << "before " << L_before.transpose() << "\nafter  " << p.total_momentum().transpose();
  const dynamics::TargetState after = p.target_state();
  EXPECT_LT((after.H_IT.p - before.H_IT.p).norm(), 1e-12);
  EXPECT_LT(rotation_angle(after.H_IT.R, before.H_IT.R), 1e-12);
  EXPECT_LT((p.qd() - qd_before).norm(), 1e-15) << "Eq. 33 keeps the joint rates";
  EXPECT_GT(p.total_momentum().norm(), 1e-3) << "the Target brought momentum";
  // The compound keeps it afterwards, with zero and with non-zero torques.
  std::mt19937 rng(12);
  const Eigen::VectorXd tau = random_vector(chaser().n_joints, 0.3, rng);
  const double T0 = p.kinetic_energy();
  for (int k = 0; k < 2000; ++k) p.step(1e-3, tau);
  // Integration error only (RK4, 1 ms): relative to the momentum's size.
  EXPECT_LT((p.total_momentum() - L_before).norm(), 1e-9 * L_before.norm()) << "|L| = " << L_before.norm();
  EXPECT_NEAR(p.work(), p.kinetic_energy() - T0, 1e-8);
  EXPECT_THROW(p.grasp(), Error);
}

}  // namespace
}  // namespace tumblegrasp::simulation
