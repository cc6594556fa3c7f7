#pragma once
// Builders of consistent entries for the synthesizer tests and benchmarks.

#include <tumblegrasp/synthesizer/synthesizer.hpp>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace tumblegrasp::synthesizer::testing {

// Quaternion [w x y z] of the rotation Exp(w t) R0 with R0 = identity.
inline Eigen::Vector4d constant_rate_quaternion(const Eigen::Vector3d& w, double t) {
  const Eigen::Vector3d phi = w * t;
  const double a = phi.norm();
  Eigen::Quaterniond q = a > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(a, phi / a)) : Eigen::Quaterniond::Identity();
  return {q.w(), q.x(), q.y(), q.z()};
}

// A reference sampled from smooth analytic motions: r(t) = r0 + v t + 0.01 sin(t) (1, 2, 3) m,
// R(t) = Exp(w t), q_j(t) = 0.1 j + 0.3 sin(0.2 t + j) rad.
inline SampledReference analytic_reference(double t0, double t1, int samples, int nj,
                                           const Eigen::Vector3d& w = Eigen::Vector3d(0.01, -0.02, 0.03)) {
  SampledReference r;
  r.t = Eigen::VectorXd::LinSpaced(samples, t0, t1);
  r.position_ge.resize(3, samples);
  r.quaternion_ge_wxyz.resize(4, samples);
  r.twist_ge.resize(6, samples);
  r.q.resize(nj, samples);
  r.qd.resize(nj, samples);
  const Eigen::Vector3d r0(0.3, -0.1, 0.5), v(-0.01, 0.005, -0.02), s(0.01, 0.02, 0.03);
  for (int k = 0; k < samples; ++k) {
    const double t = r.t(k);
    r.position_ge.col(k) = r0 + v * t + s * std::sin(t);
    r.twist_ge.col(k).head<3>() = v + s * std::cos(t);
    r.twist_ge.col(k).tail<3>() = w;
    r.quaternion_ge_wxyz.col(k) = constant_rate_quaternion(w, t);
    for (int j = 0; j < nj; ++j) {
      r.q(j, k) = 0.1 * j + 0.3 * std::sin(0.2 * t + j);
      r.qd(j, k) = 0.06 * std::cos(0.2 * t + j);
    }
  }
  return r;
}

// A usable entry with key `key`; the rigidization plan varies smoothly (linearly) with the key so
// that neighbouring grid entries are compatible, plus `branch` rad on every parameter (to make an
// incompatible local minimum).
inline Entry make_entry(const Eigen::VectorXd& key, int nj = 7, int nb = 6, double branch = 0.0, int samples = 4) {
  Entry e;
  e.key = key;
  e.status = EntryStatus::Optimal;
  e.cost = 1.0 + key.squaredNorm();
  e.max_constraint_violation = 1e-9;
  e.solver_iterations = 42;
  e.seed = 7;
  e.phases = PhaseTimes{};
  e.approach = analytic_reference(0.0, e.phases.t_f1, samples, nj);
  e.tracking = analytic_reference(e.phases.t_f1, e.phases.t_f2, samples, nj);
  RigidizationPlan& p = e.rigidization;
  p.duration = e.phases.t_f3;
  p.q_start.resize(nj);
  p.qd_start.resize(nj);
  p.parameters.resize(nj, nb);
  const double ks = key.sum();
  for (int j = 0; j < nj; ++j) {
    p.q_start(j) = 0.2 * std::sin(1.0 + j) + 0.5 * ks;
    p.qd_start(j) = 0.05 * std::cos(2.0 + j) + 0.2 * ks;
    for (int i = 0; i < nb; ++i)
      p.parameters(j, i) = p.q_start(j) + 0.02 * (i + 1) * std::cos(j + 0.3 * i) + 0.3 * ks + branch;
  }
  return e;
}

// Limits loosely modelled on the iiwa (REFERENCE.md) but scaled so that test plans fit.
inline JointLimits wide_limits(int nj) {
  JointLimits l;
  l.q_min = Eigen::VectorXd::Constant(nj, -2.9);
  l.q_max = Eigen::VectorXd::Constant(nj, 2.9);
  l.qd_max = Eigen::VectorXd::Constant(nj, 1.5);
  return l;
}

// Full grid of n0 x n1 x n2 keys on [lo, hi]^3 (rad/s), first dimension fastest.
inline std::vector<Eigen::VectorXd> grid_keys(int n0, int n1, int n2, double lo, double hi) {
  std::vector<Eigen::VectorXd> keys;
  auto at = [&](int i, int n) { return n > 1 ? lo + (hi - lo) * i / (n - 1) : lo; };
  for (int c = 0; c < n2; ++c)
    for (int b = 0; b < n1; ++b)
      for (int a = 0; a < n0; ++a) keys.push_back(Eigen::Vector3d(at(a, n0), at(b, n1), at(c, n2)));
  return keys;
}

// Brute-force nearest usable entry in the table's scaled metric, ties to the smallest index.
inline std::size_t brute_force_nearest(const Table& table, const double* key, double& dist) {
  const auto& scale = table.options().key_scale;
  std::size_t best = Selection::npos;
  double best2 = INFINITY;
  for (std::size_t i = 0; i < table.size(); ++i) {
    const Entry& e = table.entries()[i];
    if (!is_usable(e.status)) continue;
    double d2 = 0.0;
    for (std::size_t d = 0; d < table.key_size(); ++d) {
      const double diff = key[d] * (1.0 / scale[d]) - e.key(static_cast<Eigen::Index>(d)) * (1.0 / scale[d]);
      d2 += diff * diff;
    }
    if (d2 < best2) {
      best2 = d2;
      best = i;
    }
  }
  dist = std::sqrt(best2);
  return best;
}

}  // namespace tumblegrasp::synthesizer::testing
