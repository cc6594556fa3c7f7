// Sampled approach/tracking references: continuous in value and rate, rate consistent with value,
// quaternion interpolation consistent with the stored angular velocity.
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <random>

using namespace tumblegrasp::synthesizer;
using tumblegrasp::synthesizer::testing::analytic_reference;

namespace {

Eigen::Quaterniond quat(const Eigen::Vector4d& wxyz) {
  return {wxyz(0), wxyz(1), wxyz(2), wxyz(3)};
}

// Spatial angular velocity from two nearby orientations: dR R^T / dt.
Eigen::Vector3d fd_omega(const Eigen::Vector4d& a, const Eigen::Vector4d& b, double dt) {
  const Eigen::AngleAxisd aa(quat(b) * quat(a).conjugate());
  return aa.axis() * aa.angle() / dt;
}

// A reference with random (but dense enough) samples of everything, including random rates that
// are not the derivative of anything: the interpolation must still be C1 and self-consistent.
SampledReference random_reference(std::mt19937_64& rng, int n, int nj) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  SampledReference r;
  r.t.resize(n);
  r.position_ge.resize(3, n);
  r.quaternion_ge_wxyz.resize(4, n);
  r.twist_ge.resize(6, n);
  r.q.resize(nj, n);
  r.qd.resize(nj, n);
  double t = 0.0;
  Eigen::Quaterniond q = Eigen::Quaterniond::UnitRandom();
  for (int k = 0; k < n; ++k) {
    r.t(k) = t;
    t += 0.2 + 0.3 * (U(rng) + 1.0);
    for (int i = 0; i < 3; ++i) r.position_ge(i, k) = U(rng);
    for (int i = 0; i < 6; ++i) r.twist_ge(i, k) = U(rng);
    const Eigen::Vector3d step(0.3 * U(rng), 0.3 * U(rng), 0.3 * U(rng));
    q = (Eigen::Quaterniond(Eigen::AngleAxisd(step.norm(), step.normalized())) * q).normalized();
    if (k > 0 && quat(r.quaternion_ge_wxyz.col(k - 1)).dot(q) < 0) q.coeffs() = -q.coeffs();
    r.quaternion_ge_wxyz.col(k) << q.w(), q.x(), q.y(), q.z();
    for (int j = 0; j < nj; ++j) {
      r.q(j, k) = U(rng);
      r.qd(j, k) = U(rng);
    }
  }
  return r;
}

}  // namespace

TEST(SampledReference, ReproducesSamplesAndRatesAtNodes) {
  std::mt19937_64 rng(31);
  const int nj = 7;
  const SampledReference r = random_reference(rng, 30, nj);
  std::vector<std::string> problems;
  append_problems(r, nj, "ref", problems);
  ASSERT_TRUE(problems.empty()) << problems.front();
  ReferenceSample s = make_reference_sample(nj);
  for (Eigen::Index k = 0; k < r.num_samples(); ++k) {
    ASSERT_EQ(r.evaluate(r.t(k), s), Result::Ok);
    EXPECT_LE((s.position_ge - r.position_ge.col(k)).norm(), 1e-12) << "sample " << k;
    EXPECT_LE((s.twist_ge - r.twist_ge.col(k)).norm(), 1e-11) << "sample " << k;
    EXPECT_LE((s.quaternion_ge_wxyz - r.quaternion_ge_wxyz.col(k)).norm(), 1e-12) << "sample " << k;
    EXPECT_LE((s.q - r.q.col(k)).norm(), 1e-12);
    EXPECT_LE((s.qd - r.qd.col(k)).norm(), 1e-11);
  }
}

TEST(SampledReference, ContinuousAcrossSamplesInValueAndRate) {
  std::mt19937_64 rng(32);
  const int nj = 3;
  const SampledReference r = random_reference(rng, 25, nj);
  ReferenceSample a = make_reference_sample(nj), b = make_reference_sample(nj);
  const double e = 1e-9;
  for (Eigen::Index k = 1; k + 1 < r.num_samples(); ++k) {
    ASSERT_EQ(r.evaluate(r.t(k) - e, a), Result::Ok);
    ASSERT_EQ(r.evaluate(r.t(k) + e, b), Result::Ok);
    EXPECT_LE((a.position_ge - b.position_ge).norm(), 1e-7) << "sample " << k;
    EXPECT_LE((a.quaternion_ge_wxyz - b.quaternion_ge_wxyz).norm(), 1e-7) << "sample " << k;
    EXPECT_LE((a.twist_ge - b.twist_ge).norm(), 1e-6) << "sample " << k;
    EXPECT_LE((a.q - b.q).norm(), 1e-7);
    EXPECT_LE((a.qd - b.qd).norm(), 1e-6);
  }
}

TEST(SampledReference, RatesAreDerivativesOfValues) {
  std::mt19937_64 rng(33);
  const int nj = 2;
  const SampledReference r = random_reference(rng, 20, nj);
  ReferenceSample a = make_reference_sample(nj), b = make_reference_sample(nj), m = make_reference_sample(nj);
  const double dt = 1e-6;
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int trial = 0; trial < 500; ++trial) {
    const double t = r.t_begin() + dt + (r.t_end() - r.t_begin() - 2 * dt) * U(rng);
    ASSERT_EQ(r.evaluate(t - dt, a), Result::Ok);
    ASSERT_EQ(r.evaluate(t + dt, b), Result::Ok);
    ASSERT_EQ(r.evaluate(t, m), Result::Ok);
    const Eigen::Vector3d v_fd = (b.position_ge - a.position_ge) / (2 * dt);
    const Eigen::Vector3d w_fd = fd_omega(a.quaternion_ge_wxyz, b.quaternion_ge_wxyz, 2 * dt);
    EXPECT_LE((v_fd - m.twist_ge.head<3>()).norm(), 1e-6 * (1 + v_fd.norm())) << "t = " << t;
    EXPECT_LE((w_fd - m.twist_ge.tail<3>()).norm(), 1e-6 * (1 + w_fd.norm())) << "t = " << t;
    EXPECT_LE(((b.q - a.q) / (2 * dt) - m.qd).norm(), 1e-6 * (1 + m.qd.norm())) << "t = " << t;
    EXPECT_NEAR(m.quaternion_ge_wxyz.norm(), 1.0, 1e-14);
  }
}

TEST(SampledReference, ConstantRateRotationReproducedExactly) {
  const Eigen::Vector3d w(0.2, -0.4, 0.3);  // rad/s, large enough to matter
  const SampledReference r = analytic_reference(0.0, 10.0, 11, 1, w);
  ReferenceSample s = make_reference_sample(1);
  for (int i = 0; i <= 1000; ++i) {
    const double t = 10.0 * i / 1000.0;
    ASSERT_EQ(r.evaluate(t, s), Result::Ok);
    const Eigen::Vector4d expected = tumblegrasp::synthesizer::testing::constant_rate_quaternion(w, t);
    EXPECT_LE(quat(s.quaternion_ge_wxyz).angularDistance(quat(expected)), 1e-12) << "t = " << t;
    EXPECT_LE((s.twist_ge.tail<3>() - w).norm(), 1e-12) << "t = " << t;
  }
}

TEST(SampledReference, StatusCodesOutsideRangeAndForBadInput) {
  const SampledReference r = analytic_reference(1.0, 2.0, 3, 2);
  ReferenceSample s = make_reference_sample(2);
  EXPECT_EQ(r.evaluate(0.999, s), Result::ErrorOutOfRange);
  EXPECT_EQ(r.evaluate(2.001, s), Result::ErrorOutOfRange);
  EXPECT_EQ(r.evaluate(std::nan(""), s), Result::ErrorInvalidInput);
  EXPECT_EQ(r.evaluate(INFINITY, s), Result::ErrorInvalidInput);
  ReferenceSample wrong = make_reference_sample(3);
  EXPECT_EQ(r.evaluate(1.5, wrong), Result::ErrorInvalidInput);
  EXPECT_EQ(r.evaluate(1.0, s), Result::Ok);
  EXPECT_EQ(r.evaluate(2.0, s), Result::Ok);
}

TEST(SampledReference, ValidationNamesTheProblem) {
  auto first_problem = [](const SampledReference& r) {
    std::vector<std::string> p;
    append_problems(r, 2, "approach", p);
    return p.empty() ? std::string() : p.front();
  };
  SampledReference r = analytic_reference(0.0, 2.0, 5, 2);
  EXPECT_EQ(first_problem(r), "");
  SampledReference bad = r;
  bad.t(2) = bad.t(1);
  EXPECT_NE(first_problem(bad).find("approach.t: not strictly increasing at sample 2"), std::string::npos);
  bad = r;
  bad.quaternion_ge_wxyz(0, 3) *= 1.01;
  EXPECT_NE(first_problem(bad).find("sample 3 has norm"), std::string::npos);
  bad = r;
  bad.quaternion_ge_wxyz.col(4) *= -1.0;
  EXPECT_NE(first_problem(bad).find("opposite hemispheres"), std::string::npos);
  bad = r;
  bad.q(1, 1) = std::nan("");
  EXPECT_NE(first_problem(bad).find("NaN"), std::string::npos);
  bad = r;
  bad.qd.resize(3, 5);
  EXPECT_NE(first_problem(bad).find("approach.qd: is 3 x 5, expected 2 x 5"), std::string::npos);
}
