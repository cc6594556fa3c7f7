// ns per call of the Data-based dynamics algorithms on the default chaser (bus + 7-joint arm).
// Run: build/release/bench/dynamics/bench_dynamics  (see README, Performance)
#include <benchmark/benchmark.h>

#include <random>

#include "tumblegrasp/dynamics/dynamics.hpp"

namespace {

using namespace tumblegrasp::dynamics;

struct Fixture {
  Model model = load_urdf_file(std::string(TUMBLEGRASP_SOURCE_DIR) + "/models/chaser.urdf");
  Data data{model};
  int ee = model.frame_id("camera");
  SE3 H;
  Eigen::VectorXd q, nu, a;
  Fixture() {
    std::mt19937 rng(42);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    H = SE3(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
            Eigen::Vector3d(0.1, 0.2, 0.3));
    q = Eigen::VectorXd::NullaryExpr(model.n_joints, [&] { return u(rng); });
    nu = Eigen::VectorXd::NullaryExpr(model.nv(), [&] { return 0.3 * u(rng); });
    a = Eigen::VectorXd::NullaryExpr(model.nv(), [&] { return u(rng); });
    forward_kinematics(model, data, H, q);
    crba(model, data);
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

void BM_ForwardKinematics(benchmark::State& state) {
  auto& f = fixture();
  for (auto _ : state) {
    forward_kinematics(f.model, f.data, f.H, f.q);
    benchmark::DoNotOptimize(f.data.frame_pose.back().p.data());
  }
}
BENCHMARK(BM_ForwardKinematics);

void BM_Crba(benchmark::State& state) {
  auto& f = fixture();
  forward_kinematics(f.model, f.data, f.H, f.q);
  for (auto _ : state) {
    crba(f.model, f.data);
    benchmark::DoNotOptimize(f.data.M.data());
  }
}
BENCHMARK(BM_Crba);

void BM_Rnea(benchmark::State& state) {
  auto& f = fixture();
  forward_kinematics(f.model, f.data, f.H, f.q);
  for (auto _ : state) {
    rnea(f.model, f.data, f.nu, f.a);
    benchmark::DoNotOptimize(f.data.tau.data());
  }
}
BENCHMARK(BM_Rnea);

void BM_GeneralizedJacobianAndInertia(benchmark::State& state) {
  auto& f = fixture();
  forward_kinematics(f.model, f.data, f.H, f.q);
  crba(f.model, f.data);
  for (auto _ : state) {
    generalized_jacobian(f.model, f.data, f.ee);
    benchmark::DoNotOptimize(f.data.J_g.data());
  }
}
BENCHMARK(BM_GeneralizedJacobianAndInertia);

// The whole chain a controller runs per cycle: FK + CRBA + J_g/M_hat + dynamically consistent J_g*.
void BM_FkCrbaJgPinv(benchmark::State& state) {
  auto& f = fixture();
  for (auto _ : state) {
    forward_kinematics(f.model, f.data, f.H, f.q);
    crba(f.model, f.data);
    generalized_jacobian(f.model, f.data, f.ee);
    dynamically_consistent_pinv(f.model, f.data);
    benchmark::DoNotOptimize(f.data.J_g_pinv.data());
  }
}
BENCHMARK(BM_FkCrbaJgPinv);

void BM_ForwardDynamics(benchmark::State& state) {
  auto& f = fixture();
  const Eigen::VectorXd tau = Eigen::VectorXd::Zero(f.model.nv());
  forward_kinematics(f.model, f.data, f.H, f.q);
  for (auto _ : state) {
    forward_dynamics(f.model, f.data, f.nu, tau);
    benchmark::DoNotOptimize(f.data.ddq.data());
  }
}
BENCHMARK(BM_ForwardDynamics);

}  // namespace

BENCHMARK_MAIN();
