// Controller update times (EKF predict/update, servo + impedance, PD+) and simulated seconds per
// wall second of the closed loop. Each controller benchmark also reports the worst single call
// (max) over its iterations, timed with steady_clock.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>

#include "synthetic_entry.hpp"
#include "tumblegrasp/control/impedance.hpp"
#include "tumblegrasp/control/joint_pd_plus.hpp"
#include "tumblegrasp/control/target_ekf.hpp"
#include "tumblegrasp/simulation/closed_loop.hpp"

namespace {

using namespace tumblegrasp;
using simulation::testing::chaser;
using simulation::testing::target;
using Clock = std::chrono::steady_clock;

Eigen::VectorXd q_grasp() {
  Eigen::VectorXd q(7);
  q << 0.3, 0.6, -0.2, -1.2, 0.4, 0.8, 0.1;
  return q;
}

template <class F>
void timed(benchmark::State& state, F&& f) {
  double worst = 0.0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    f();
    const double dt = std::chrono::duration<double, std::nano>(Clock::now() - t0).count();
    worst = std::max(worst, dt);
  }
  state.counters["max_ns"] = worst;
}

void BM_EkfPredict1ms(benchmark::State& state) {
  control::TargetEkfConfig c;
  c.principal_inertia = target().principal_inertia;
  control::TargetEkf ekf(c);
  control::TargetEstimate e;
  e.omega_T << 0.02, -0.01, 0.03;
  e.covariance *= 1e-3;
  ekf.initialize(e);
  double t = 0.0;
  timed(state, [&] {
    t += 1e-3;
    benchmark::DoNotOptimize(ekf.predict(t, e));
  });
}
BENCHMARK(BM_EkfPredict1ms);

// An update 70 ms after its capture: predict the base 50 ms, update, re-predict 70 ms.
void BM_EkfUpdateDelayed70ms(benchmark::State& state) {
  control::TargetEkfConfig c;
  c.principal_inertia = target().principal_inertia;
  control::TargetEkf ekf(c);
  control::TargetEstimate e;
  e.omega_T << 0.02, -0.01, 0.03;
  e.covariance *= 1e-3;
  ekf.initialize(e);
  control::TargetPoseMeasurement m;
  m.covariance = control::Matrix6d::Identity() * 1e-4;
  double t = 0.07;
  ekf.predict(t, e);
  timed(state, [&] {
    t += 0.05;
    ekf.predict(t, e);
    m.t_capture = t - 0.07;
    benchmark::DoNotOptimize(ekf.update(m));
  });
}
BENCHMARK(BM_EkfUpdateDelayed70ms);

void BM_ServoAndImpedance(benchmark::State& state) {
  const int ee = chaser().frame_id("camera");
  control::VisualServo servo(control::VisualServoConfig{});
  control::CartesianImpedance imp(chaser(), ee, control::CartesianImpedanceConfig{});
  control::VisualServoInput sin;
  sin.reference = synthesizer::make_reference_sample(7);
  sin.reference.position_ge << 0, 0, -0.1;
  control::VisualServoOutput sout;
  control::CartesianImpedanceInput in = control::make_impedance_input(7);
  in.state.q = q_grasp();
  in.state.qd.setConstant(0.01);
  control::CartesianImpedanceOutput out = imp.make_output();
  timed(state, [&] {
    servo.update(sin, sout);
    in.H_desired = sout.H_virtual;
    in.twist_desired = sout.twist_virtual;
    benchmark::DoNotOptimize(imp.update(in, out));
  });
}
BENCHMARK(BM_ServoAndImpedance);

void BM_JointPdPlus(benchmark::State& state) {
  const int ee = chaser().frame_id("camera");
  dynamics::Data d(chaser());
  dynamics::forward_kinematics(chaser(), d, dynamics::SE3::Identity(), q_grasp());
  const dynamics::SE3 H_TG = target().frames[target().frame_id("grasp")].placement;
  const dynamics::Model compound = dynamics::attach_payload(chaser(), ee, target().body(), H_TG.inverse());
  control::JointPdPlus pd(compound, ee, control::JointPdPlusConfig{});
  control::MeasuredState ms = control::make_measured_state(7);
  ms.q = q_grasp();
  ms.momentum << 0.1, 0.2, 0.0, 0.5, -0.3, 0.2;
  pd.set_gains(ms);
  control::JointReference ref = control::make_joint_reference(7);
  ref.q = ms.q;
  control::JointPdPlusOutput out = pd.make_output();
  timed(state, [&] { benchmark::DoNotOptimize(pd.update(ms, ref, out)); });
}
BENCHMARK(BM_JointPdPlus);

// The whole closed loop on the synthetic entry (10 s observation + 18.5 s approach/tracking +
// 5 s rigidization + 1 s): simulated seconds per wall second.
void BM_ClosedLoopRun(benchmark::State& state) {
  static const simulation::testing::SyntheticCase c =
      simulation::testing::make_synthetic_case(Eigen::Vector3d(0.6, -0.4, 0.5) * M_PI / 180.0);
  const synthesizer::Table table(synthesizer::KeySpec{}, std::vector<synthesizer::Entry>{c.entry});
  simulation::ClosedLoopConfig cfg;
  double simulated = 0.0, wall = 0.0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    const simulation::RunRecord r = simulation::run_closed_loop(c.scene, table, cfg);
    wall += std::chrono::duration<double>(Clock::now() - t0).count();
    simulated += r.rows.empty() ? 0.0 : r.rows.back().t - r.rows.front().t;
    benchmark::DoNotOptimize(r.outcome.success);
  }
  state.counters["simulated_s_per_wall_s"] = simulated / wall;
}
BENCHMARK(BM_ClosedLoopRun)->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
