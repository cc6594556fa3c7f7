#pragma once
// Realistic synthetic entries for the database tests, benchmarks and the fuzz corpus (the planner
// does not exist yet): approach/tracking references from smooth motions with consistent rates,
// a rigidization plan built with the synthesizer's own B-spline API, and quality records that
// satisfy the database's status rules.

#include <tumblegrasp/database/database.hpp>
#include <tumblegrasp/synthesizer/synthesizer.hpp>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <string>

namespace tumblegrasp::database::testing {

namespace sy = synthesizer;

/// A 3-D grid of body rates (rad/s) of +-2 deg/s with `n` nodes per axis.
inline GridSpec test_grid(std::int64_t n = 3) {
  GridSpec g;
  const double w = 2.0 * M_PI / 180.0;
  g.lower = {-w, -w, -w};
  g.upper = {w, w, w};
  g.counts = {n, n, n};
  return g;
}

inline Metadata test_metadata(const std::string& signature = "fnv1a64:0123456789abcdef", std::int64_t n = 3) {
  Metadata m;
  m.scenario.text = "name: database test scenario\nphases: {approach_s: 15, tracking_s: 3.5, rigidization_s: 5}\n";
  m.scenario.source = "tests/database/<synthetic>";
  m.scenario.files = {{"chaser.urdf", "<robot name='chaser'/>\n"}, {"target.urdf", "<robot name='target'/>\n"}};
  m.scenario.signature = signature;
  m.grid = test_grid(n);
  m.dependencies = {{"ipopt", "3.11.9 (synthetic test)"}};
  m.global_seed = 20240501;
  return m;
}

inline Eigen::Vector4d rotation_quaternion(const Eigen::Vector3d& phi) {
  const double a = phi.norm();
  const Eigen::Quaterniond q =
      a > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(a, phi / a)) : Eigen::Quaterniond::Identity();
  return {q.w(), q.x(), q.y(), q.z()};
}

/// Quintic blend s(u) = 10u^3 - 15u^4 + 6u^5 (zero rate at both ends) and its derivative.
inline void blend(double u, double& s, double& ds) {
  s = u * u * u * (10 - 15 * u + 6 * u * u);
  ds = 30 * u * u * (1 - u) * (1 - u);
}

/// A phase of the reference on [t0, t1] with `samples` samples: the end-effector closes from
/// `r0` to `r1` in G with a quintic profile while rotating at the constant rate `w` (in G) from
/// the orientation R0, R(t) = Exp(w (t - t0)) R0; the joints move from q0 to q1 with the same
/// profile.
inline sy::SampledReference make_phase(double t0, double t1, int samples, const Eigen::Vector3d& r0,
                                       const Eigen::Vector3d& r1, const Eigen::Vector3d& w,
                                       const Eigen::Quaterniond& R0, const Eigen::VectorXd& q0,
                                       const Eigen::VectorXd& q1) {
  sy::SampledReference r;
  const int nj = static_cast<int>(q0.size());
  r.t = Eigen::VectorXd::LinSpaced(samples, t0, t1);
  r.t(samples - 1) = t1;
  r.position_ge.resize(3, samples);
  r.quaternion_ge_wxyz.resize(4, samples);
  r.twist_ge.resize(6, samples);
  r.q.resize(nj, samples);
  r.qd.resize(nj, samples);
  const double T = t1 - t0;
  for (int k = 0; k < samples; ++k) {
    const double t = r.t(k);
    double s, ds;
    blend((t - t0) / T, s, ds);
    r.position_ge.col(k) = r0 + (r1 - r0) * s;
    r.twist_ge.col(k).head<3>() = (r1 - r0) * ds / T;
    r.twist_ge.col(k).tail<3>() = w;
    const Eigen::Vector4d d = rotation_quaternion(w * (t - t0));
    const Eigen::Quaterniond R = (Eigen::Quaterniond(d[0], d[1], d[2], d[3]) * R0).normalized();
    r.quaternion_ge_wxyz.col(k) << R.w(), R.x(), R.y(), R.z();
    r.q.col(k) = q0 + (q1 - q0) * s;
    r.qd.col(k) = (q1 - q0) * ds / T;
  }
  return r;
}

/// A usable entry for grid node `index`: phases 15 / 18.5 / 5 s, iiwa-like joint motion that
/// depends smoothly on the key, `samples` samples per phase, N_B = 6. `rng` perturbs the
/// quality fields and adds full-precision noise (every bit of the doubles matters in round trips).
inline sy::Entry make_entry(const GridSpec& grid, std::int64_t index, std::mt19937_64& rng, int samples = 16,
                            int nj = 7, int nb = 6) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  sy::Entry e;
  e.grid_index = index;
  e.key = grid.key(index);
  e.status = sy::EntryStatus::Optimal;
  e.seed = rng();
  e.phases = sy::PhaseTimes{15.0, 18.5, 5.0};
  const Eigen::Vector3d wk = e.key.head<3>();

  Eigen::VectorXd q_init(nj), q_pre(nj), q_grasp(nj), q_final(nj);
  for (int j = 0; j < nj; ++j) {
    q_init(j) = 0.3 * std::sin(1.0 + j);
    q_pre(j) = q_init(j) + 0.4 * std::cos(0.7 * j) + 2.0 * wk.dot(Eigen::Vector3d(1, 0.5 * j, -0.2)) + 1e-3 * u(rng);
    q_grasp(j) = q_pre(j) + 0.05 * std::sin(0.3 + j);
    q_final(j) = q_grasp(j) + 0.1 * std::cos(0.2 * j);
  }
  const Eigen::Vector3d r_start(0.8, -0.3, 1.2), r_pre(0.0, 0.0, 0.15), r_grasp(0.0, 0.0, 0.0);
  // The relative rotation rate of E in G follows the tumble (the chaser tracks a rotating G).
  const Eigen::Vector4d a0 = rotation_quaternion(Eigen::Vector3d(0.2, -0.1, 0.3));
  const Eigen::Quaterniond R0(a0[0], a0[1], a0[2], a0[3]);
  e.approach = make_phase(0.0, e.phases.t_f1, samples, r_start, r_pre, -wk, R0, q_init, q_pre);
  const Eigen::Vector4d& a1 = e.approach.quaternion_ge_wxyz.col(samples - 1);
  e.tracking = make_phase(e.phases.t_f1, e.phases.t_f2, std::max(2, samples / 4), r_pre, r_grasp, -wk,
                          Eigen::Quaterniond(a1[0], a1[1], a1[2], a1[3]), q_pre, q_grasp);

  // Rigidization plan: start where tracking ends (at rest there, by the quintic profile), move
  // to q_final; parameters on the Greville abscissae of a blend (linear precision of B-splines).
  sy::RigidizationPlan& p = e.rigidization;
  p.duration = e.phases.t_f3;
  p.q_start = e.tracking.q.col(e.tracking.q.cols() - 1);
  p.qd_start = e.tracking.qd.col(e.tracking.qd.cols() - 1);
  p.parameters.resize(nj, nb);
  const sy::CubicBSplineBasis basis(sy::num_spans_for(nb, sy::EndCondition::Rest));
  for (int i = 0; i < nb; ++i) {
    double s, ds;
    blend(basis.greville_fraction(i + 2), s, ds);
    p.parameters.col(i) = p.q_start + (q_final - p.q_start) * (i == nb - 1 ? 1.0 : s);
  }
  // Check the plan with the synthesizer's spline: starts at q_start, ends at rest at q_final.
  Eigen::MatrixXd cp;
  sy::control_points_from_parameters(p.parameters, p.q_start, p.qd_start, p.duration, sy::EndCondition::Rest, cp);
  const sy::JointSpline spline(cp, p.duration);
  Eigen::VectorXd q(nj), qd(nj);
  spline.evaluate(p.duration, &q, &qd, nullptr);
  if ((q - q_final).norm() > 1e-12 || qd.norm() > 1e-12) throw std::logic_error("make_entry: bad rigidization plan");

  e.approach_stats = {0, 40 + static_cast<int>(rng() % 20), 1.5 + u(rng), 1e-10 * (1 + u(rng)), 2.0 + u(rng)};
  e.tracking_stats = {0, 3500, 0.0, 2e-12, 0.05};
  e.rigidization_stats = {1, 25, 0.7 + 0.1 * u(rng), 5e-11, 0.8};
  e.cost = e.approach_stats.cost + e.rigidization_stats.cost;
  e.max_constraint_violation = std::max(e.approach_stats.max_constraint_violation, 5e-11);
  e.solver_iterations = e.approach_stats.iterations + e.tracking_stats.iterations + e.rigidization_stats.iterations;
  e.wall_time_s = 3.0 + u(rng);
  e.host = "node" + std::to_string(index % 3);
  e.multistart = {8, 5, static_cast<std::int32_t>(rng() % 5), 2,
                  rng() % 2 ? sy::StartKind::Perturbation : sy::StartKind::IkBranch};
  e.target = {150.0, Eigen::Vector3d(20.0, 25.0, 30.0)};
  return e;
}

/// An entry that was planned but failed (no references, NaN cost), for status coverage.
inline sy::Entry make_failed_entry(const GridSpec& grid, std::int64_t index, sy::EntryStatus status,
                                   std::uint64_t seed) {
  sy::Entry e;
  e.grid_index = index;
  e.key = grid.key(index);
  e.status = status;
  e.seed = seed;
  e.max_constraint_violation = 0.25;
  e.solver_iterations = 3000;
  e.approach_stats = {2, 3000, 12.5, 0.25, 40.0};
  e.wall_time_s = 41.0;
  e.multistart = {4, 0, -1, 0, sy::StartKind::None};
  e.failure = std::string("approach: ") + sy::to_string(status) + " (made by the test factory)";
  e.failure_record.phase = sy::FailurePhase::Approach;
  e.failure_record.kind = sy::FailureKind::SolverStatus;
  e.failure_record.index = 3;
  e.failure_record.t = 7.5;
  e.failure_record.value = 1.7;
  e.failure_record.bound = 1.4783;
  e.failure_record.solver_status = "Maximum_Iterations_Exceeded";
  e.failure_record.constraint = "via[5].qd[3]";
  e.target = {150.0, Eigen::Vector3d(20.0, 25.0, 30.0)};
  return e;
}

}  // namespace tumblegrasp::database::testing
