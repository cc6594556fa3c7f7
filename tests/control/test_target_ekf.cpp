// The Target EKF against the torque-free truth of dynamics::propagate_target: convergence without
// noise, consistency with noise (NEES), the outlier gate, a dropout, a delayed measurement, and the
// camera-to-Target measurement mapping.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "tumblegrasp/control/target_ekf.hpp"

namespace tumblegrasp::control {
namespace {

using namespace testing;

constexpr double kDeg = M_PI / 180.0;

dynamics::TargetState truth0() {
  dynamics::TargetState s;
  s.H_IT = dynamics::SE3(Eigen::AngleAxisd(0.6, Eigen::Vector3d(1, -1, 2).normalized()).toRotationMatrix(),
                         Eigen::Vector3d(2.0, 0.0, 0.8));
  s.omega_T = Eigen::Vector3d(1.2, -0.8, 1.5) * kDeg;  // rad/s, about 2.1 deg/s
  s.v_com = Eigen::Vector3d(1e-3, -5e-4, 2e-4);
  return s;
}

// Truth sampled every `dt` up to `t_end` (propagate_target from the previous sample).
std::vector<dynamics::TargetState> truth_series(double dt, double t_end) {
  std::vector<dynamics::TargetState> out{truth0()};
  const int n = static_cast<int>(std::lround(t_end / dt));
  for (int k = 0; k < n; ++k) out.push_back(dynamics::propagate_target(target(), out.back(), dt, 1e-3));
  return out;
}

TargetEkfConfig ekf_config() {
  TargetEkfConfig c;
  c.principal_inertia = target().principal_inertia;
  return c;
}

// Error state [a; dr; domega; dv] of an estimate against the truth (same parameterization).
Vector12d error_of(const TargetEstimate& e, const dynamics::TargetState& t) {
  Vector12d x;
  const Eigen::Quaterniond qe(e.quaternion_wxyz[0], e.quaternion_wxyz[1], e.quaternion_wxyz[2], e.quaternion_wxyz[3]);
  Eigen::Quaterniond dq = qe.conjugate() * Eigen::Quaterniond(t.H_IT.R);
  if (dq.w() < 0) dq.coeffs() = -dq.coeffs();
  x.head<3>() = 4.0 * dq.vec() / (1.0 + dq.w());
  x.segment<3>(3) = t.H_IT.p - e.position;
  x.segment<3>(6) = t.omega_T - e.omega_T;
  x.segment<3>(9) = t.v_com - e.velocity;
  return x;
}

double nees(const TargetEstimate& e, const dynamics::TargetState& t) {
  const Vector12d x = error_of(e, t);
  return x.dot(e.covariance.ldlt().solve(x));
}

TargetEstimate initial_guess(std::mt19937& rng, const Eigen::Matrix<double, 12, 1>& sigma) {
  // Draw the initial error from the initial covariance so that NEES is meaningful from the start.
  std::normal_distribution<double> nd(0.0, 1.0);
  const dynamics::TargetState t = truth0();
  Vector12d x;
  for (int i = 0; i < 12; ++i) x[i] = sigma[i] * nd(rng);
  TargetEstimate e;
  const Eigen::Quaterniond qt(t.H_IT.R);
  const double a2 = x.head<3>().squaredNorm();
  const Eigen::Quaterniond dq((16 - a2) / (16 + a2), 8 * x[0] / (16 + a2), 8 * x[1] / (16 + a2), 8 * x[2] / (16 + a2));
  const Eigen::Quaterniond qe = qt * dq.conjugate();
  e.quaternion_wxyz << qe.w(), qe.x(), qe.y(), qe.z();
  e.position = t.H_IT.p - x.segment<3>(3);
  e.omega_T = t.omega_T - x.segment<3>(6);
  e.velocity = t.v_com - x.segment<3>(9);
  e.covariance = sigma.cwiseAbs2().asDiagonal();
  return e;
}

Eigen::Matrix<double, 12, 1> default_sigma() {
  Eigen::Matrix<double, 12, 1> s;
  s << Eigen::Vector3d::Constant(3 * kDeg), Eigen::Vector3d::Constant(0.02), Eigen::Vector3d::Constant(1 * kDeg),
      Eigen::Vector3d::Constant(2e-3);
  return s;
}

// A measurement of the truth with noise of standard deviations (sp m, sa rad).
TargetPoseMeasurement measure(const dynamics::TargetState& t, double time, double sp, double sa, std::mt19937* rng) {
  TargetPoseMeasurement m;
  m.t_capture = time;
  Eigen::Vector3d dp = Eigen::Vector3d::Zero(), da = Eigen::Vector3d::Zero();
  if (rng) {
    std::normal_distribution<double> nd(0.0, 1.0);
    for (int i = 0; i < 3; ++i) dp[i] = sp * nd(*rng);
    for (int i = 0; i < 3; ++i) da[i] = sa * nd(*rng);
  }
  m.position = t.H_IT.p + dp;
  const Eigen::Quaterniond q =
      Eigen::Quaterniond(t.H_IT.R) * (da.norm() > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(da.norm(), da.normalized()))
                                                    : Eigen::Quaterniond::Identity());
  m.quaternion_wxyz << q.w(), q.x(), q.y(), q.z();
  m.covariance.setZero();
  m.covariance.diagonal() << Eigen::Vector3d::Constant(sp * sp), Eigen::Vector3d::Constant(sa * sa);
  return m;
}

TEST(TargetEkf, GateIsTheChiSquareQuantile) {
  EXPECT_NEAR(chi_square_6_quantile(0.999), 22.4577, 1e-3);  // tables
  EXPECT_NEAR(chi_square_6_quantile(0.95), 12.5916, 1e-3);
  EXPECT_NEAR(chi_square_6_quantile(0.5), 5.3481, 1e-3);
  EXPECT_NEAR(TargetEkf(ekf_config()).gate(), 22.4577, 1e-3);
}

TEST(TargetEkf, ConvergesOnNoiseFreeData) {
  const double dt = 0.05;  // 20 Hz camera
  const auto truth = truth_series(dt, 10.0);
  std::mt19937 rng(1);
  TargetEkf ekf(ekf_config());
  ASSERT_EQ(ekf.initialize(initial_guess(rng, default_sigma())), Result::Ok);
  TargetEstimate e;
  for (size_t k = 1; k < truth.size(); ++k) {
    ASSERT_EQ(ekf.predict(k * dt, e), Result::Ok);
    // Noise-free data, but a small stated covariance (1 mm, 0.1 deg) so the filter stays well posed.
    TargetPoseMeasurement m = measure(truth[k], k * dt, 0.0, 0.0, nullptr);
    m.covariance.diagonal() << Eigen::Vector3d::Constant(1e-6), Eigen::Vector3d::Constant(std::pow(0.1 * kDeg, 2));
    ASSERT_EQ(ekf.update(m), Result::Ok) << "k = " << k;
  }
  ekf.estimate(e);
  const Vector12d x = error_of(e, truth.back());
  std::printf("noise-free, 10 s at 20 Hz: attitude %.2e rad, position %.2e m, rate %.2e rad/s, velocity %.2e m/s\n",
              x.head<3>().norm(), x.segment<3>(3).norm(), x.segment<3>(6).norm(), x.segment<3>(9).norm());
  EXPECT_LT(x.head<3>().norm(), 1e-4);
  EXPECT_LT(x.segment<3>(3).norm(), 1e-5);
  EXPECT_LT(x.segment<3>(6).norm(), 1e-5);
  EXPECT_LT(x.segment<3>(9).norm(), 1e-6);
  EXPECT_EQ(ekf.rejected_outliers(), 0);
}

// Monte Carlo NEES: the average over runs of x^T P^-1 x must lie in the two-sided 99% interval of
// chi2(12 N) / N. Noise 3 mm and 0.5 deg at 20 Hz; the initial error is drawn from P0. The truth
// is exactly torque-free, so the filter's process noise is set near zero here (with the default
// 1e-10 the filter is conservative after 20 s: NEES 8.9).
TEST(TargetEkf, ConsistentOnNoisyData) {
  const double dt = 0.05;
  const auto truth = truth_series(dt, 20.0);
  const int runs = 40;
  const std::vector<int> check_steps = {20, 100, 200, 400};  // 1, 5, 10, 20 s
  std::vector<double> sum(check_steps.size(), 0.0);
  long rejected = 0, applied = 0;
  TargetEkfConfig config = ekf_config();
  config.angular_acceleration_psd = 1e-14;
  config.linear_acceleration_psd = 1e-14;
  for (int run = 0; run < runs; ++run) {
    std::mt19937 rng(100 + run);
    TargetEkf ekf(config);
    ASSERT_EQ(ekf.initialize(initial_guess(rng, default_sigma())), Result::Ok);
    TargetEstimate e;
    size_t c = 0;
    for (size_t k = 1; k < truth.size(); ++k) {
      ASSERT_EQ(ekf.predict(k * dt, e), Result::Ok);
      const Result r = ekf.update(measure(truth[k], k * dt, 3e-3, 0.5 * kDeg, &rng));
      ASSERT_TRUE(r == Result::Ok || r == Result::RejectedOutlier);
      if (c < check_steps.size() && static_cast<int>(k) == check_steps[c]) {
        ekf.posterior(e);
        sum[c++] += nees(e, truth[k]);
      }
    }
    rejected += ekf.rejected_outliers();
    applied += ekf.applied();
  }
  // chi2(480) 0.5% and 99.5% quantiles / 40 (Wilson-Hilferty): 10.1 and 14.1.
  for (size_t c = 0; c < check_steps.size(); ++c) {
    const double avg = sum[c] / runs;
    std::printf("NEES at t = %.1f s: %.2f (12 expected, 99%% interval [10.1, 14.1])\n", check_steps[c] * dt, avg);
    EXPECT_GT(avg, 10.1) << "t = " << check_steps[c] * dt;
    EXPECT_LT(avg, 14.1) << "t = " << check_steps[c] * dt;
  }
  // Clean measurements fail the 0.999 gate at its rate: 0.1% of 16000, binomial 99.9% bound 30.
  std::printf("clean measurements rejected: %ld of %ld\n", rejected, rejected + applied);
  EXPECT_LE(rejected, 30);
}

TEST(TargetEkf, RejectsInjectedOutliers) {
  const double dt = 0.05;
  const auto truth = truth_series(dt, 15.0);
  long injected = 0, injected_accepted = 0, clean_rejected = 0, clean = 0;
  for (int run = 0; run < 10; ++run) {
    std::mt19937 rng(200 + run);
    TargetEkf ekf(ekf_config());
    ASSERT_EQ(ekf.initialize(initial_guess(rng, default_sigma())), Result::Ok);
    TargetEstimate e;
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (size_t k = 1; k < truth.size(); ++k) {
      ASSERT_EQ(ekf.predict(k * dt, e), Result::Ok);
      TargetPoseMeasurement m = measure(truth[k], k * dt, 3e-3, 0.5 * kDeg, &rng);
      // After 2 s (P has shrunk from P0), every 7th measurement is an outlier: 10 cm off, or
      // turned by 10 deg (the tracker locked on the wrong edge).
      const bool outlier = k > 40 && k % 7 == 0;
      if (outlier) {
        if (k % 2) {
          m.position += 0.10 * Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
        } else {
          const Eigen::Quaterniond q(m.quaternion_wxyz[0], m.quaternion_wxyz[1], m.quaternion_wxyz[2],
                                     m.quaternion_wxyz[3]);
          const Eigen::Quaterniond qo = q * Eigen::Quaterniond(Eigen::AngleAxisd(
                                                10 * kDeg, Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized()));
          m.quaternion_wxyz << qo.w(), qo.x(), qo.y(), qo.z();
        }
      }
      EkfUpdateInfo info;
      const Result r = ekf.update(m, &info);
      if (outlier) {
        ++injected;
        if (r == Result::Ok) ++injected_accepted;
        EXPECT_EQ(r, Result::RejectedOutlier) << "run " << run << " k " << k << " d2 " << info.mahalanobis2;
      } else {
        ++clean;
        if (r == Result::RejectedOutlier) ++clean_rejected;
      }
    }
    ekf.estimate(e);
    EXPECT_LT(error_of(e, truth.back()).segment<3>(3).norm(), 0.01) << "outliers did not pull the estimate";
    EXPECT_EQ(ekf.reinitializations(), 0) << "a filter that keeps its track must not restart (run " << run << ")";
  }
  std::printf("outliers: %ld injected, %ld accepted; clean rejected %ld of %ld\n", injected, injected_accepted,
              clean_rejected, clean);
  EXPECT_EQ(injected_accepted, 0);
  EXPECT_LE(clean_rejected, 10);  // 0.1% of ~2700 is 2.7
}

// 2 s without measurements near "contact": the output keeps coming at 1 kHz, continuous, with an
// error its covariance covers; measurements afterwards are accepted again.
TEST(TargetEkf, BridgesADropout) {
  const double dt = 0.05;
  const auto truth = truth_series(dt, 14.0);
  int nees_ok = 0;
  const int runs = 20;
  for (int run = 0; run < runs; ++run) {
    std::mt19937 rng(300 + run);
    TargetEkf ekf(ekf_config());
    ASSERT_EQ(ekf.initialize(initial_guess(rng, default_sigma())), Result::Ok);
    TargetEstimate e, prev;
    double max_jump = 0.0;
    ekf.estimate(prev);
    for (int ms = 1; ms <= 14000; ++ms) {
      const double t = ms * 1e-3;
      ASSERT_EQ(ekf.predict(t, e), Result::Ok);
      if (ms > 10000 && ms <= 12000) max_jump = std::max(max_jump, (e.position - prev.position).norm());
      prev = e;
      if (ms % 50 == 0) {
        const size_t k = ms / 50;
        if (ms <= 10000 || ms > 12000) {
          const Result r = ekf.update(measure(truth[k], t, 3e-3, 0.5 * kDeg, &rng));
          EXPECT_TRUE(r == Result::Ok || r == Result::RejectedOutlier);
          ekf.estimate(prev);
        }
        if (ms == 12000) {
          // End of the dropout: the predicted error is covered by the predicted covariance.
          if (nees(e, truth[k]) < 32.9) ++nees_ok;  // chi2(12) 0.999 quantile
          EXPECT_GT(e.covariance.diagonal().segment<3>(3).maxCoeff(), 0.0);
        }
      }
    }
    EXPECT_LT(max_jump, 1e-5) << "the output moves at the Target's speed (mm/s) during the dropout, no jumps";
    EXPECT_LT(error_of(e, truth.back()).segment<3>(3).norm(), 0.01);
  }
  EXPECT_GE(nees_ok, runs - 1);
}

// A measurement that arrives 80 ms late is applied at its capture time: the result equals that of
// a filter which got it on time and then predicted the same 80 ms.
TEST(TargetEkf, DelayedMeasurementIsAppliedAtItsCaptureTime) {
  const double dt = 0.05;
  const auto truth = truth_series(dt, 3.0);
  std::mt19937 rng_a(7), rng_b(7);
  TargetEkf on_time(ekf_config()), late(ekf_config());
  std::mt19937 init_rng(5);
  const TargetEstimate init = initial_guess(init_rng, default_sigma());
  ASSERT_EQ(on_time.initialize(init), Result::Ok);
  ASSERT_EQ(late.initialize(init), Result::Ok);
  TargetEstimate a, b;
  for (size_t k = 2; k < truth.size(); k += 2) {  // 10 Hz: the next capture comes after the delay
    const double t = k * dt;
    const TargetPoseMeasurement ma = measure(truth[k], t, 3e-3, 0.5 * kDeg, &rng_a);
    const TargetPoseMeasurement mb = measure(truth[k], t, 3e-3, 0.5 * kDeg, &rng_b);
    ASSERT_EQ(on_time.predict(t, a), Result::Ok);
    ASSERT_EQ(on_time.update(ma), Result::Ok);
    ASSERT_EQ(on_time.predict(t + 0.08, a), Result::Ok);
    // The late filter's clock is already 80 ms past the capture when the measurement comes.
    ASSERT_EQ(late.predict(t + 0.08, b), Result::Ok);
    ASSERT_EQ(late.update(mb), Result::Ok);
    late.estimate(b);
    ASSERT_LT((a.position - b.position).norm(), 1e-9) << "k " << k;
    ASSERT_LT((a.quaternion_wxyz - b.quaternion_wxyz).norm(), 1e-9);
    ASSERT_LT((a.omega_T - b.omega_T).norm(), 1e-9);
    ASSERT_LT((a.covariance - b.covariance).norm(), 1e-9 * a.covariance.norm());
  }
  // A measurement older than the last applied one is stale.
  TargetPoseMeasurement old = measure(truth[10], 10 * dt, 3e-3, 0.5 * kDeg, nullptr);
  ASSERT_GT(late.posterior_time(), 10 * dt);
  EXPECT_EQ(late.update(old), Result::RejectedStale);
  EXPECT_EQ(late.rejected_stale(), 1);
  // One from the future is an error.
  old.t_capture = 100.0;
  EXPECT_EQ(late.update(old), Result::ErrorInvalidInput);
}

// Constructing a filter from `c` throws Error whose message names `field`.
void expect_error_mentions(const TargetEkfConfig& c, const std::string& field) {
  try {
    TargetEkf ekf(c);
    ADD_FAILURE() << "no error for a bad " << field;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(TargetEkf, RejectsBadInput) {
  TargetEkf ekf(ekf_config());
  TargetEstimate e;
  EXPECT_EQ(ekf.predict(1.0, e), Result::ErrorNotInitialized);
  e.covariance(3, 3) = -1.0;
  EXPECT_EQ(ekf.initialize(e), Result::ErrorInvalidInput);
  e.covariance = Matrix12d::Identity();
  EXPECT_EQ(ekf.initialize(e), Result::Ok);
  EXPECT_EQ(ekf.predict(std::nan(""), e), Result::ErrorInvalidInput);
  EXPECT_EQ(ekf.predict(1.0, e), Result::Ok);
  EXPECT_EQ(ekf.predict(0.5, e), Result::ErrorInvalidInput) << "time goes backwards";
  TargetPoseMeasurement m;
  m.t_capture = 0.5;
  m.covariance(0, 0) = 0.0;
  EXPECT_EQ(ekf.update(m), Result::ErrorInvalidInput) << "covariance not positive definite";
  TargetEkfConfig c = ekf_config();
  c.gate_probability = 1.0;
  EXPECT_THROW(TargetEkf{c}, Error);
  c = ekf_config();
  c.angular_acceleration_psd = -1.0;
  EXPECT_THROW(TargetEkf{c}, Error);
  c = ekf_config();
  c.principal_inertia[1] = 0.0;
  EXPECT_THROW(TargetEkf{c}, Error);
  c = ekf_config();
  c.reinitialize_after = -1;
  expect_error_mentions(c, "reinitialize_after");
  c = ekf_config();
  c.initial_omega_sigma = 0.0;
  expect_error_mentions(c, "initial_omega_sigma");
  TargetEkf fresh(ekf_config());
  TargetPoseMeasurement bad = measure(truth0(), 0.0, 1e-3, 1e-3, nullptr);
  bad.position[1] = std::nan("");
  EXPECT_EQ(fresh.initialize_from(bad), Result::ErrorInvalidInput);
  EXPECT_FALSE(fresh.initialized());
  EXPECT_EQ(fresh.initialize_from(measure(truth0(), 0.0, 1e-3, 1e-3, nullptr), Eigen::Vector3d(0, std::nan(""), 0)),
            Result::ErrorInvalidInput);
}

// A filter that lost the track: 10 cm off with a wrong CoM velocity and a covariance that
// believes neither (what a first frame that is an outlier followed by a few accepted frames did
// in the closed loop's Monte Carlo: 558 clean frames rejected in a row). Every clean frame fails
// the gate; without the restart the filter stays lost for the whole 10 s, with it the 10th
// rejected frame restarts it (default initial_* covariance) and it converges, its error covered
// by its covariance.
TEST(TargetEkf, RestartsAfterLosingTheTrack) {
  const double dt = 0.05;
  const auto truth = truth_series(dt, 10.0);
  for (const int after : {0, 10}) {
    TargetEkfConfig c = ekf_config();
    c.reinitialize_after = after;
    TargetEkf ekf(c);
    // Lost: 10 cm off, a CoM velocity 2 cm/s wrong, and a covariance that believes neither error.
    TargetEstimate lost;
    lost.t = 0.0;
    lost.position = truth[0].H_IT.p + Eigen::Vector3d(0.06, -0.06, 0.05);
    const Eigen::Quaterniond q0(truth[0].H_IT.R);
    lost.quaternion_wxyz << q0.w(), q0.x(), q0.y(), q0.z();
    lost.omega_T = truth[0].omega_T;
    lost.velocity = truth[0].v_com + Eigen::Vector3d(0.02, 0.0, 0.0);
    lost.covariance.setZero();
    lost.covariance.diagonal() << Eigen::Vector3d::Constant(std::pow(0.3 * kDeg, 2)), Eigen::Vector3d::Constant(4e-6),
        Eigen::Vector3d::Constant(std::pow(0.05 * kDeg, 2)), Eigen::Vector3d::Constant(1e-8);
    ASSERT_EQ(ekf.initialize(lost), Result::Ok);
    std::mt19937 rng(7);
    TargetEstimate e;
    long restarts = 0, rejected = 0;
    int first_restart = -1;
    for (size_t k = 1; k < truth.size(); ++k) {
      ASSERT_EQ(ekf.predict(k * dt, e), Result::Ok);
      const Result r = ekf.update(measure(truth[k], k * dt, 2e-3, 0.3 * kDeg, &rng));
      if (r == Result::Reinitialized) {
        ++restarts;
        if (first_restart < 0) first_restart = static_cast<int>(k);
      }
      if (r == Result::RejectedOutlier) ++rejected;
    }
    ekf.estimate(e);
    const Vector12d x = error_of(e, truth.back());
    std::printf(
        "reinitialize_after %d: %ld restarts (first at frame %d), %ld rejected of %zu, final position error "
        "%.4f m, NEES %.1f\n",
        after, restarts, first_restart, rejected, truth.size() - 1, x.segment<3>(3).norm(), nees(e, truth.back()));
    EXPECT_EQ(ekf.reinitializations(), restarts);
    if (after == 0) {
      EXPECT_EQ(restarts, 0);
      EXPECT_EQ(rejected, static_cast<long>(truth.size()) - 1) << "the lost filter accepted a frame";
      EXPECT_GT(x.segment<3>(3).norm(), 0.1);
    } else {
      EXPECT_EQ(restarts, 1);
      EXPECT_EQ(first_restart, after) << "the restart comes with the 10th rejection in a row";
      EXPECT_EQ(rejected, after - 1);
      EXPECT_LT(x.segment<3>(3).norm(), 3e-3);
      EXPECT_LT(x.segment<3>(6).norm(), 0.05 * kDeg);
      EXPECT_LT(nees(e, truth.back()), 32.9) << "chi2(12) at 99.9%";
    }
  }
}

// The covariance mapping of target_pose_from_camera against sampling: perturb H_EG by draws from
// covariance_E and compare the sample covariance of the resulting [dr; a] with the mapped one.
TEST(TargetEkf, CameraMeasurementCovarianceMatchesSampling) {
  const dynamics::SE3 H_IE(Eigen::AngleAxisd(0.4, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix(),
                           Eigen::Vector3d(1.2, 0.1, 0.5));
  const dynamics::SE3 H_EG(Eigen::AngleAxisd(0.2, Eigen::Vector3d(1, 0, 0)).toRotationMatrix(),
                           Eigen::Vector3d(0.01, 0.02, 0.3));
  const dynamics::SE3 H_TG = target().frames[target().frame_id("grasp")].placement;
  Matrix6d cov = Matrix6d::Zero();
  cov.diagonal() << 1e-6, 2e-6, 4e-6, std::pow(0.3 * kDeg, 2), std::pow(0.2 * kDeg, 2), std::pow(0.5 * kDeg, 2);
  TargetPoseMeasurement nominal;
  ASSERT_EQ(target_pose_from_camera(H_IE, H_EG, cov, H_TG, 1.0, nominal), Result::Ok);
  const Eigen::Quaterniond qn(nominal.quaternion_wxyz[0], nominal.quaternion_wxyz[1], nominal.quaternion_wxyz[2],
                              nominal.quaternion_wxyz[3]);
  std::mt19937 rng(9);
  std::normal_distribution<double> nd(0.0, 1.0);
  const Matrix6d L = cov.llt().matrixL();
  Matrix6d sample = Matrix6d::Zero();
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    Vector6d z;
    for (int j = 0; j < 6; ++j) z[j] = nd(rng);
    const Vector6d d = L * z;
    const Eigen::Vector3d th = d.tail<3>();
    const dynamics::SE3 H_EG_p(Eigen::AngleAxisd(th.norm(), th.normalized()).toRotationMatrix() * H_EG.R,
                               H_EG.p + d.head<3>());
    TargetPoseMeasurement m;
    ASSERT_EQ(target_pose_from_camera(H_IE, H_EG_p, cov, H_TG, 1.0, m), Result::Ok);
    Vector6d y;
    y.head<3>() = m.position - nominal.position;
    const Eigen::Quaterniond qm(m.quaternion_wxyz[0], m.quaternion_wxyz[1], m.quaternion_wxyz[2], m.quaternion_wxyz[3]);
    Eigen::Quaterniond dq = qn.conjugate() * qm;
    if (dq.w() < 0) dq.coeffs() = -dq.coeffs();
    y.tail<3>() = 4.0 * dq.vec() / (1.0 + dq.w());
    sample += y * y.transpose();
  }
  sample /= n;
  // Sampling error of a covariance entry ~ sqrt(2/n) of the scale: 1% at n = 20000; allow 5%.
  const Eigen::VectorXd scale = nominal.covariance.diagonal().cwiseSqrt();
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j)
      EXPECT_NEAR(sample(i, j), nominal.covariance(i, j), 0.05 * scale[i] * scale[j]) << i << "," << j;
}

}  // namespace
}  // namespace tumblegrasp::control
