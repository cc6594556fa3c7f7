// The tracking phase (inverse differential kinematics with J_g, homing-in): the EE follows the
// relative reference and ends on G with G's twist, momentum stays zero, the stored reference is
// valid in the synthesizer's conventions, limits are checked and reported, bad input throws, and
// the output is deterministic. Key results are recomputed independently from the stored states.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "fixture.hpp"
#include "tracking_law.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/tracking.hpp"

namespace tumblegrasp::planner {
namespace {

using test::Fixture;
using test::mechanics_fixture;
using Vec6 = Eigen::Matrix<double, 6, 1>;

constexpr double kDeg = M_PI / 180.0;

struct Case {
  TrackingStart start;
  Eigen::VectorXd q_pref;
};

// EE pose error [p_P - p_E; Log(R_P R_E^T)] (in I) for the base at H_IB.
Vec6 pose_error(const ScenarioModels& m, dynamics::Data& d, const dynamics::SE3& H_IB, const Eigen::VectorXd& q,
                const dynamics::SE3& P) {
  dynamics::forward_kinematics(m.chaser, d, H_IB, q);
  const dynamics::SE3& E = d.frame_pose[static_cast<size_t>(m.end_effector_frame)];
  const Eigen::AngleAxisd aa(P.R * E.R.transpose());
  Vec6 e;
  e << P.p - E.p, aa.axis() * aa.angle();
  return e;
}

// Smallest distance of q to a joint limit (rad).
double limit_margin(const dynamics::Model& model, const Eigen::VectorXd& q) {
  return (model.q_max - q).cwiseMin(q - model.q_min).minCoeff();
}

// A start that realizes the pre-grasp pose exactly, at rest (qd = 0, base at its initial pose, so the
// momentum is zero): damped least-squares IK from q_1in with a null-space pull to the middle of the
// joint ranges, angles wrapped into (-pi, pi], then Gauss-Newton to machine precision. Of this
// solution and its wrist flip (q5 + pi, -q6, q7 + pi: the same flange pose) the one farther from the
// joint limits is taken. (The approach's initial guess clamps its IK to the limits and does not
// converge for every key, so it is not used here.)
Case rest_start(const Scenario& sc, const ScenarioModels& models, const Eigen::Vector3d& key) {
  const dynamics::Model& model = models.chaser;
  const int n = model.n_joints;
  ApproachProblem p(sc, models, key);
  const dynamics::SE3 P = p.pregrasp_pose(sc.t_approach);
  dynamics::Data d(model);
  const Eigen::VectorXd mid = 0.5 * (model.q_min + model.q_max);
  const Eigen::VectorXd range = model.q_max - model.q_min;
  auto jacobian = [&]() {
    dynamics::frame_jacobian(model, d, models.end_effector_frame);
    return Eigen::MatrixXd(d.J.rightCols(n));
  };
  auto refine = [&](Eigen::VectorXd q) {
    for (int it = 0; it < 100; ++it) {
      const Vec6 e = pose_error(models, d, sc.H_IB0, q, P);
      if (e.norm() < 1e-14) break;
      const Eigen::MatrixXd J = jacobian();
      q += J.transpose() * (J * J.transpose()).ldlt().solve(e);
    }
    return q;
  };
  Eigen::VectorXd q = sc.q_init;
  for (int it = 0; it < 2000; ++it) {
    const Vec6 e = pose_error(models, d, sc.H_IB0, q, P);
    const Eigen::MatrixXd J = jacobian();
    const Eigen::MatrixXd Jp = J.transpose() * (J * J.transpose() + 1e-4 * Eigen::MatrixXd::Identity(6, 6)).inverse();
    const Eigen::VectorXd z = -(q - mid).cwiseQuotient(range.cwiseProduct(range));
    Eigen::VectorXd dq = Jp * e + 0.5 * (Eigen::MatrixXd::Identity(n, n) - Jp * J) * z;
    const double step = dq.cwiseAbs().maxCoeff();
    if (step > 0.1) dq *= 0.1 / step;
    q += dq;
    for (int j = 0; j < n; ++j) q[j] = std::remainder(q[j], 2 * M_PI);
  }
  q = refine(q);
  Eigen::VectorXd flip = q;
  flip[4] = std::remainder(q[4] + M_PI, 2 * M_PI);
  flip[5] = -q[5];
  flip[6] = std::remainder(q[6] + M_PI, 2 * M_PI);
  flip = refine(flip);
  if (limit_margin(model, flip) > limit_margin(model, q)) q = flip;
  Case c;
  c.start.H_IB = sc.H_IB0;
  c.start.q = q;
  c.start.qd = Eigen::VectorXd::Zero(n);
  c.q_pref = q;
  const Vec6 e = pose_error(models, d, sc.H_IB0, q, P);
  EXPECT_LT(e.head<3>().norm(), 1e-12) << "IK start is not at the pre-grasp pose";
  EXPECT_LT(e.tail<3>().norm(), 1e-12);
  // 3 deg: at the pre-grasp pose at rest the elbow (joint 4) bends about 116 deg of its 120.
  EXPECT_GT(limit_margin(model, q), 3 * kDeg) << "IK start too close to a joint limit: " << q.transpose();
  return c;
}

std::vector<Eigen::Vector3d> keys() {
  return {Eigen::Vector3d::Zero(), Eigen::Vector3d(1 * kDeg, 0, 0), Eigen::Vector3d(2 * kDeg, 0, 0)};
}

dynamics::TargetState target_at(const Scenario& sc, const ScenarioModels& m, const Eigen::Vector3d& key, double t) {
  dynamics::TargetState s0;
  s0.H_IT = sc.H_IT0;
  s0.omega_T = key;
  s0.v_com = sc.target_velocity;
  return dynamics::propagate_target(m.target, s0, t);
}

// Commanded ^g r^{ge} at sample i, recomputed here from the scenario (the doubled node at the end of
// homing is the sample whose time equals t_f1 + T_h; it still belongs to homing and is at G).
Eigen::Vector3d commanded(const Scenario& sc, double t) {
  const double tau = t - sc.t_approach;
  const double Th = sc.planner.homing_duration;
  Eigen::Vector3d r = Eigen::Vector3d::Zero();
  // The quintic rest-to-rest homing profile of tracking.hpp.
  const double u = tau / Th;
  if (tau < Th) r.z() = -sc.planner.pregrasp_standoff * (1.0 - u * u * u * (6.0 * u * u - 15.0 * u + 10.0));
  return r;
}

TEST(Tracking, FollowsRelativeReference) {
  Fixture& f = mechanics_fixture();
  for (const Eigen::Vector3d& key : keys()) {
    const Case c = rest_start(f.sc, f.models, key);
    const auto t0 = std::chrono::steady_clock::now();
    const TrackingResult r = track(f.sc, f.models, key, c.start, c.q_pref);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_EQ(r.status, TrackingStatus::Ok) << "key " << key.transpose() << ": " << r.first_violation.joint_name;
    ASSERT_GT(r.times.size(), 300);
    EXPECT_DOUBLE_EQ(r.times(0), f.sc.t_approach);
    EXPECT_DOUBLE_EQ(r.times(r.times.size() - 1), f.sc.t_approach + f.sc.t_tracking);
    double worst_p = 0.0, worst_o = 0.0;
    for (Eigen::Index i = 0; i < r.times.size(); ++i) {
      // Independent: H_ge from the stored inertial poses against the profile computed here.
      const dynamics::SE3 H_ge = r.H_IG[static_cast<size_t>(i)].inverse() * r.H_IE[static_cast<size_t>(i)];
      const double ep = (H_ge.p - commanded(f.sc, r.times(i))).norm();
      const double eo = Eigen::AngleAxisd(H_ge.R).angle();
      EXPECT_NEAR(ep, r.position_error(i), 1e-12);
      EXPECT_NEAR(eo, r.orientation_error(i), 1e-9);
      if (r.times(i) < f.sc.t_approach + 0.5) continue;
      worst_p = std::max(worst_p, ep);
      worst_o = std::max(worst_o, eo);
    }
    EXPECT_LE(worst_p, 1e-3) << "key " << key.transpose();
    EXPECT_LE(worst_o, 0.1 * kDeg) << "key " << key.transpose();
    std::printf(
        "key (%.1f, %.1f, %.1f) deg/s: %d steps, max error after 0.5 s %.3g m / %.3g rad, overall %.3g m / "
        "%.3g rad, min sigma(J_g) %.3f, start velocity step %.3f rad/s, max |tau|/tau_max %.3g, %.1f ms\n",
        key.x() / kDeg, key.y() / kDeg, key.z() / kDeg, r.iterations, worst_p, worst_o, r.max_position_error,
        r.max_orientation_error, r.min_singular_value, r.start_velocity_step, r.max_torque_fraction, ms);
    // The first sample is the pre-grasp pose.
    EXPECT_LT((r.reference.position_ge.col(0) - Eigen::Vector3d(0, 0, -f.sc.planner.pregrasp_standoff)).norm(), 1e-8);
    EXPECT_TRUE(r.tau.allFinite());
  }
}

TEST(Tracking, FeedbackClosesAStartError) {
  Fixture& f = mechanics_fixture();
  const Eigen::Vector3d key(2 * kDeg, 0, 0);
  Case c = rest_start(f.sc, f.models, key);
  c.start.q[1] += 0.01;
  c.start.q[3] -= 0.01;
  const TrackingResult r = track(f.sc, f.models, key, c.start, c.q_pref);
  EXPECT_GT(r.position_error(0), 5e-3);  // a real error to close
  for (Eigen::Index i = 0; i < r.times.size(); ++i) {
    if (r.times(i) < f.sc.t_approach + 0.5) continue;
    EXPECT_LE(r.position_error(i), 1e-3) << "t = " << r.times(i);
    EXPECT_LE(r.orientation_error(i), 0.1 * kDeg) << "t = " << r.times(i);
  }
}

// From the state an approach actually ends in (the approach's deterministic initial guess, sampled at
// t_f1: base moved and turned, joints moving, zero momentum): the Target and grasp frame agree with
// the approach's bit for bit, and the feedback closes the guess's terminal error.
TEST(Tracking, StartsFromAnApproachState) {
  Fixture& f = mechanics_fixture();
  const Eigen::Vector3d key(1 * kDeg, 0, 0);
  ApproachProblem p(f.sc, f.models, key);
  const Eigen::VectorXd x = p.initial_guess();
  const ApproachSample a = p.sample(x, {f.sc.t_approach})[0];
  TrackingStart st{a.H_IB, a.q, a.qd};
  const Eigen::MatrixXd C = p.control_points(x);
  const TrackingResult r = track(f.sc, f.models, key, st, C.col(C.cols() - 1));
  ASSERT_NE(r.status, TrackingStatus::NumericalFailure);
  EXPECT_TRUE(r.H_IG[0].R == a.H_IG.R && r.H_IG[0].p == a.H_IG.p) << "grasp frame differs from the approach's";
  EXPECT_LE((r.grasp_twist.col(0) - a.grasp_twist).norm(), 0.0);
  EXPECT_LE((r.H_IB[0].p - a.H_IB.p).norm(), 1e-12);
  EXPECT_LE((r.H_IE[0].p - a.H_IE.p).norm(), 1e-12);
  double worst = 0.0;
  for (Eigen::Index i = 0; i < r.times.size(); ++i)
    if (r.times(i) >= f.sc.t_approach + 0.5) worst = std::max(worst, r.position_error(i));
  std::printf(
      "from the approach guess: error at t_f1 %.3g m / %.3g rad, after 0.5 s <= %.3g m; status %s, "
      "start velocity step %.3f rad/s\n",
      r.position_error(0), r.orientation_error(0), worst, to_string(r.status), r.start_velocity_step);
  EXPECT_LE(worst, 1e-3);
}

// The approach's tracking rows predict tracking with detail::TrackingPredictor. At track()'s own
// step, from a start on the pre-grasp pose (where holding the initial pose error changes nothing),
// it gives track()'s joint rates at every node; at the rows' coarser step it stays close to them,
// which is the accuracy the rows' margin (tracking_rate_fraction < 1) has to cover.
TEST(Tracking, ThePredictorOfTheTrackingRowsIsTheLaw) {
  Fixture& f = mechanics_fixture();
  const dynamics::Model& model = f.models.chaser;
  for (const Eigen::Vector3d& key : keys()) {
    const Case c = rest_start(f.sc, f.models, key);
    const Eigen::VectorXd q_pref = detail::preferred_posture(model, f.sc.planner, c.start.q);
    TrackingOptions o;
    o.nominal_limits = true;  // as plan_entry tracks; the saturation keeps the planner's bounds either way
    const TrackingResult r = track(f.sc, f.models, key, c.start, q_pref, o);
    ASSERT_EQ(r.status, TrackingStatus::Ok);
    dynamics::Data d(model);
    dynamics::forward_kinematics(model, d, c.start.H_IB, c.start.q);
    dynamics::center_of_mass(model, d);
    const dynamics::TargetState tgt = target_at(f.sc, f.models, key, f.sc.t_approach);
    detail::TrackingPredictor fine(f.sc, f.models, tgt, d.com, f.sc.planner.tracking_step);
    Eigen::MatrixXd qd;
    ASSERT_TRUE(fine.run(c.start.H_IB.R, c.start.q, c.start.qd, qd));
    ASSERT_EQ(qd.cols(), r.qd.cols());
    ASSERT_EQ(fine.nodes(), r.qd.cols());
    EXPECT_LE((qd - r.qd).cwiseAbs().maxCoeff(), 1e-9) << "key " << key.transpose();
    // The same predictor again (restart): the same rates.
    Eigen::MatrixXd again;
    ASSERT_TRUE(fine.run(c.start.H_IB.R, c.start.q, c.start.qd, again));
    EXPECT_EQ((again - qd).cwiseAbs().maxCoeff(), 0.0);
    // The coarse step: every node of its plan is a node of track()'s (the steps divide the phases).
    const double step = 0.1;
    detail::TrackingPredictor coarse(f.sc, f.models, tgt, d.com, step);
    Eigen::MatrixXd qc;
    ASSERT_TRUE(coarse.run(c.start.H_IB.R, c.start.q, c.start.qd, qc));
    double worst = 0.0, top = 0.0;
    const int per = static_cast<int>(std::lround(step / f.sc.planner.tracking_step));
    const int homing = static_cast<int>(std::lround(f.sc.planner.homing_duration / step));
    for (Eigen::Index k = 0; k < qc.cols(); ++k) {
      // Homing nodes 0..homing at k * per; the doubled node and the dwell's nodes after it.
      const Eigen::Index i = k <= homing ? k * per : homing * per + 1 + (k - homing - 1) * per;
      ASSERT_LT(i, r.qd.cols());
      ASSERT_NEAR(r.times(i), f.sc.t_approach + (k <= homing ? k * step : homing * step + (k - homing - 1) * step),
                  2e-6);
      worst = std::max(worst, (qc.col(k) - r.qd.col(i)).cwiseQuotient(model.qd_max).cwiseAbs().maxCoeff());
      top = std::max(top, r.qd.col(i).cwiseQuotient(model.qd_max).cwiseAbs().maxCoeff());
    }
    std::printf(
        "key (%.1f, %.1f, %.1f) deg/s: predictor at %.2f s steps within %.2e of track()'s rates "
        "(fractions of the velocity limits; the largest rate is %.3f of its limit)\n",
        key.x() / kDeg, key.y() / kDeg, key.z() / kDeg, step, worst, top);
    EXPECT_LT(worst, 0.01);
  }
}

// Damping engages where asked (here everywhere, by a threshold above every singular value): the
// result stays finite, tracks less exactly, and is still close.
TEST(Tracking, DampedPseudoInverseStaysBounded) {
  Fixture& f = mechanics_fixture();
  const Eigen::Vector3d key(2 * kDeg, 0, 0);
  const Case c = rest_start(f.sc, f.models, key);
  TrackingOptions o;
  o.singular_threshold = 10.0;
  const TrackingResult damped = track(f.sc, f.models, key, c.start, c.q_pref, o);
  const TrackingResult exact = track(f.sc, f.models, key, c.start, c.q_pref);
  ASSERT_NE(damped.status, TrackingStatus::NumericalFailure);
  EXPECT_TRUE(damped.q.allFinite() && damped.qd.allFinite());
  EXPECT_GT(damped.max_position_error, 10 * exact.max_position_error);
  EXPECT_LT(damped.max_position_error, 5e-3);
  std::printf("damped everywhere: max error %.3g m / %.3g rad (undamped %.3g m)\n", damped.max_position_error,
              damped.max_orientation_error, exact.max_position_error);
}

TEST(Tracking, EndsOnGraspFrameWithItsTwist) {
  Fixture& f = mechanics_fixture();
  const dynamics::Model& model = f.models.chaser;
  for (const Eigen::Vector3d& key : keys()) {
    const Case c = rest_start(f.sc, f.models, key);
    const TrackingResult r = track(f.sc, f.models, key, c.start, c.q_pref);
    const TrackingFinalState& fs = r.final_state;
    const double t2 = f.sc.t_approach + f.sc.t_tracking;
    EXPECT_DOUBLE_EQ(fs.t, t2);
    // The Target state matches one propagation from t = 0 (the approach's way).
    const dynamics::TargetState tgt = target_at(f.sc, f.models, key, t2);
    EXPECT_LT((tgt.H_IT.R - fs.target.H_IT.R).norm(), 1e-9);
    EXPECT_LT((tgt.H_IT.p - fs.target.H_IT.p).norm(), 1e-9);
    EXPECT_LT((tgt.omega_T - fs.target.omega_T).norm(), 1e-9);
    dynamics::SE3 H_IG;
    Vec6 tw_G;
    dynamics::target_frame_motion(f.models.target, tgt, f.models.grasp_frame, H_IG, tw_G);
    // EE pose and twist recomputed from the final state with the base where track() put it.
    dynamics::Data d(model);
    dynamics::forward_kinematics(model, d, fs.H_IB, fs.q);
    dynamics::crba(model, d);
    dynamics::generalized_jacobian(model, d, f.models.end_effector_frame);
    const dynamics::SE3& E = d.frame_pose[static_cast<size_t>(f.models.end_effector_frame)];
    const Vec6 tw_E = d.J_g * fs.qd;
    EXPECT_LE((E.p - H_IG.p).norm(), 1e-3) << "key " << key.transpose();
    EXPECT_LE(Eigen::AngleAxisd(E.R.transpose() * H_IG.R).angle(), 0.1 * kDeg);
    EXPECT_LE((tw_E - tw_G).norm(), 1e-4) << "key " << key.transpose() << ": " << (tw_E - tw_G).transpose();
    EXPECT_LE((tw_E - r.ee_twist.col(r.ee_twist.cols() - 1)).norm(), 1e-12);
    // The base twist handed on has zero momentum.
    Eigen::VectorXd nu(model.nv());
    nu << fs.base_twist, fs.qd;
    dynamics::momentum(model, d, nu);
    EXPECT_LE(d.momentum.norm(), 1e-9);
  }
}

TEST(Tracking, MomentumStaysZero) {
  Fixture& f = mechanics_fixture();
  const dynamics::Model& model = f.models.chaser;
  const Eigen::Vector3d key(2 * kDeg, 0, 0);
  const Case c = rest_start(f.sc, f.models, key);
  const TrackingResult r = track(f.sc, f.models, key, c.start, c.q_pref);
  dynamics::Data d(model);
  dynamics::forward_kinematics(model, d, c.start.H_IB, c.start.q);
  dynamics::center_of_mass(model, d);
  const Eigen::Vector3d c0 = d.com;
  Eigen::VectorXd nu(model.nv());
  double worst_L = 0.0, worst_L_fd = 0.0, worst_fd = 0.0, worst_com = 0.0, scale = 0.0;
  const Eigen::Index K = r.times.size();
  for (Eigen::Index i = 0; i < K; ++i) {
    const dynamics::SE3& B = r.H_IB[static_cast<size_t>(i)];
    dynamics::forward_kinematics(model, d, B, r.q.col(i));
    dynamics::crba(model, d);
    dynamics::center_of_mass(model, d);
    worst_com = std::max(worst_com, (d.com - c0).norm());
    nu << r.base_twist.col(i), r.qd.col(i);
    dynamics::momentum(model, d, nu);
    worst_L = std::max(worst_L, d.momentum.norm());
    // Scale: the momentum of the arm motion alone, base held.
    Eigen::VectorXd nu_arm = nu;
    nu_arm.head<6>().setZero();
    scale = std::max(scale, (d.M.topRows(6) * nu_arm).norm());
    // Independent: the base twist from central differences of the stored base poses, inside a
    // smooth piece (equal spacing on both sides, away from the rate steps).
    if (i == 0 || i + 1 >= K) continue;
    const double ha = r.times(i) - r.times(i - 1), hb = r.times(i + 1) - r.times(i);
    if (std::abs(ha - hb) > 1e-9 || ha < 1e-3) continue;
    if (std::abs(r.times(i) - (f.sc.t_approach + f.sc.planner.homing_duration)) < 2 * ha) continue;
    const dynamics::SE3& Bm = r.H_IB[static_cast<size_t>(i - 1)];
    const dynamics::SE3& Bp = r.H_IB[static_cast<size_t>(i + 1)];
    Vec6 fd;
    fd.head<3>() = (Bp.p - Bm.p) / (2 * ha);
    const Eigen::AngleAxisd aa(Bp.R * Bm.R.transpose());
    fd.tail<3>() = aa.axis() * aa.angle() / (2 * ha);
    worst_fd = std::max(worst_fd, (fd - r.base_twist.col(i)).norm());
    nu << fd, r.qd.col(i);
    dynamics::momentum(model, d, nu);
    worst_L_fd = std::max(worst_L_fd, d.momentum.norm());
  }
  std::printf(
      "momentum: |L| <= %.3g (arm-only scale %.3g), with the differenced base twist %.3g, |CoM drift| "
      "<= %.3g m, base twist vs finite differences <= %.3g\n",
      worst_L, scale, worst_L_fd, worst_com, worst_fd);
  ASSERT_GT(scale, 0.1);  // kg m/s: there is arm motion whose momentum the base must cancel
  EXPECT_LE(worst_L, 1e-9 * scale);
  EXPECT_LE(worst_com, 1e-12);
  // Central differences over 10 ms carry O(h^2) errors of the quintic homing's jerk (up to
  // 60 s / T_h^3 = 0.75 m/s^3 at the default 0.10 m, 2 s): about 1e-5 in the twist.
  EXPECT_LE(worst_fd, 1e-4);
  EXPECT_LE(worst_L_fd, 5e-4 * scale);  // the differenced twist times the bus inertia
}

// The reported joint torques are consistent with the energy: within each smooth piece the work of
// the joint torques equals the change of the system's kinetic energy (no other force does work).
TEST(Tracking, TorquesDoTheWorkOfTheKineticEnergy) {
  Fixture& f = mechanics_fixture();
  const dynamics::Model& model = f.models.chaser;
  const Eigen::Vector3d key(2 * kDeg, 0, 0);
  const Case c = rest_start(f.sc, f.models, key);
  const TrackingResult r = track(f.sc, f.models, key, c.start, c.q_pref);
  dynamics::Data d(model);
  auto energy = [&](Eigen::Index i) {
    dynamics::forward_kinematics(model, d, r.H_IB[static_cast<size_t>(i)], r.q.col(i));
    Eigen::VectorXd nu(model.nv());
    nu << r.base_twist.col(i), r.qd.col(i);
    return dynamics::kinetic_energy(model, d, nu);
  };
  const double ts = f.sc.t_approach + f.sc.planner.homing_duration;
  Eigen::Index split = 0;
  while (split + 1 < r.times.size() && r.times(split) < ts - 1e-12) ++split;  // the homing piece ends here
  for (auto [a, b] : {std::pair<Eigen::Index, Eigen::Index>{0, split}, {split + 1, r.times.size() - 1}}) {
    double work = 0.0;
    for (Eigen::Index i = a; i < b; ++i)
      work +=
          0.5 * (r.times(i + 1) - r.times(i)) * (r.tau.col(i).dot(r.qd.col(i)) + r.tau.col(i + 1).dot(r.qd.col(i + 1)));
    const double dE = energy(b) - energy(a);
    std::printf("piece [%.2f, %.2f] s: work %.6g J, kinetic energy change %.6g J\n", r.times(a), r.times(b), work, dE);
    // O(h^2) of the 3-point qdd and the trapezoid: 1.3e-3 relative on the quintic homing at h = 10 ms.
    EXPECT_NEAR(work, dE, 3e-3 * std::abs(dE) + 1e-9);
  }
}

TEST(Tracking, ReferenceIsValidAndInterpolatesConsistently) {
  Fixture& f = mechanics_fixture();
  const int n = f.models.chaser.n_joints;
  const Eigen::Vector3d key(2 * kDeg, 0, 0);
  const Case c = rest_start(f.sc, f.models, key);
  const TrackingResult r = track(f.sc, f.models, key, c.start, c.q_pref);
  const synthesizer::SampledReference& ref = r.reference;
  std::vector<std::string> problems;
  synthesizer::append_problems(ref, n, "tracking", problems);
  EXPECT_TRUE(problems.empty()) << problems.front();
  EXPECT_NEAR(ref.t_begin(), f.sc.t_approach, 1e-9);
  EXPECT_NEAR(ref.t_end(), f.sc.t_approach + f.sc.t_tracking, 1e-9);
  synthesizer::ReferenceSample s = synthesizer::make_reference_sample(n);
  for (Eigen::Index i = 0; i < ref.num_samples(); ++i) {
    ASSERT_EQ(ref.evaluate(ref.t(i), s), synthesizer::Result::Ok);
    EXPECT_LE((s.position_ge - ref.position_ge.col(i)).norm(), 1e-12) << i;
    EXPECT_LE((s.quaternion_ge_wxyz - ref.quaternion_ge_wxyz.col(i)).norm(), 1e-12) << i;
    EXPECT_LE((s.twist_ge - ref.twist_ge.col(i)).norm(), 1e-10) << i;
    EXPECT_LE((s.q - ref.q.col(i)).norm(), 1e-12) << i;
    EXPECT_LE((s.qd - ref.qd.col(i)).norm(), 1e-10) << i;
  }
  // The stored twist is the derivative of the stored pose in the documented conventions:
  // ^g v^{ge} = d/dt ^g r^{ge}, dR_ge/dt = [^g w^{ge}]x R_ge (central differences inside pieces).
  double worst_v = 0.0, worst_w = 0.0;
  for (Eigen::Index i = 1; i + 1 < ref.num_samples(); ++i) {
    const double ha = ref.t(i) - ref.t(i - 1), hb = ref.t(i + 1) - ref.t(i);
    if (std::abs(ha - hb) > 1e-9 || ha < 1e-3) continue;
    if (std::abs(ref.t(i) - (f.sc.t_approach + f.sc.planner.homing_duration)) < 2 * ha) continue;
    const Eigen::Vector3d v = (ref.position_ge.col(i + 1) - ref.position_ge.col(i - 1)) / (2 * ha);
    auto quat = [&](Eigen::Index k) {
      return Eigen::Quaterniond(ref.quaternion_ge_wxyz(0, k), ref.quaternion_ge_wxyz(1, k),
                                ref.quaternion_ge_wxyz(2, k), ref.quaternion_ge_wxyz(3, k));
    };
    const Eigen::AngleAxisd aa(quat(i + 1).toRotationMatrix() * quat(i - 1).toRotationMatrix().transpose());
    const Eigen::Vector3d w = aa.axis() * aa.angle() / (2 * ha);
    worst_v = std::max(worst_v, (v - ref.twist_ge.block<3, 1>(0, i)).norm());
    worst_w = std::max(worst_w, (w - ref.twist_ge.block<3, 1>(3, i)).norm());
  }
  // O(h^2) errors of central differences on the quintic homing (see MomentumStaysZero).
  EXPECT_LE(worst_v, 1e-4);
  EXPECT_LE(worst_w, 1e-4);
  // During homing the relative velocity follows the quintic profile s sigma'(u) / T_h along z_G
  // (computed here), starting and ending at rest; at rest at G afterwards.
  const double s_h = f.sc.planner.pregrasp_standoff, T_h = f.sc.planner.homing_duration;
  const double ts = f.sc.t_approach + T_h;
  double worst_profile = 0.0;
  for (Eigen::Index i = 0; i < ref.num_samples(); ++i) {
    if (ref.t(i) > ts + 1e-12) break;
    const double u = (ref.t(i) - f.sc.t_approach) / T_h;
    worst_profile =
        std::max(worst_profile, std::abs(ref.twist_ge(2, i) - s_h * 30.0 * u * u * (1 - u) * (1 - u) / T_h));
  }
  EXPECT_LE(worst_profile, 1e-6);
  EXPECT_NEAR(ref.twist_ge.col(0).norm(), 0.0, 1e-6);
  EXPECT_NEAR(ref.twist_ge.col(ref.num_samples() - 1).norm(), 0.0, 1e-6);
  // The doubled node at the end of homing, where the law changes piece: both samples at rest, 1 us
  // apart, their positions agree.
  Eigen::Index k = -1;
  for (Eigen::Index i = 0; i < ref.num_samples(); ++i)
    if (std::abs(ref.t(i) - ts) < 1e-12) k = i;
  ASSERT_GE(k, 0) << "no sample at the end of homing";
  EXPECT_NEAR(ref.t(k + 1) - ref.t(k), 1e-6, 1e-12);
  EXPECT_NEAR(ref.twist_ge(2, k), 0.0, 1e-6);
  EXPECT_NEAR(ref.twist_ge(2, k + 1), 0.0, 1e-6);
  EXPECT_LE((ref.position_ge.col(k + 1) - ref.position_ge.col(k)).norm(), 1e-9);
  // The entry-level record.
  const synthesizer::SolveStats st = tracking_stats(r);
  EXPECT_EQ(st.solver_status, 0);
  EXPECT_EQ(st.iterations, r.iterations);
  EXPECT_EQ(r.iterations, ref.num_samples() - 1);
}

TEST(Tracking, RespectsLimitsAndReportsViolations) {
  Fixture& f = mechanics_fixture();
  const dynamics::Model& model = f.models.chaser;
  const PlannerSettings& ps = f.sc.planner;
  for (const Eigen::Vector3d& key : keys()) {
    const Case c = rest_start(f.sc, f.models, key);
    const TrackingResult r = track(f.sc, f.models, key, c.start, c.q_pref);
    EXPECT_EQ(r.status, TrackingStatus::Ok);
    EXPECT_EQ(r.max_violation, 0.0);
    EXPECT_EQ(r.first_violation.kind, LimitKind::None);
    double worst_q = -1e9, worst_qd = 0.0;
    for (Eigen::Index i = 0; i < r.times.size(); ++i)
      for (int j = 0; j < model.n_joints; ++j) {
        worst_q = std::max({worst_q, r.q(j, i) - (model.q_max[j] - ps.position_margin),
                            (model.q_min[j] + ps.position_margin) - r.q(j, i)});
        worst_qd = std::max(worst_qd, std::abs(r.qd(j, i)) / (model.qd_max[j] * ps.velocity_fraction));
      }
    EXPECT_LT(worst_q, 0.0);
    EXPECT_LT(worst_qd, 1.0);
    std::printf("key (%.1f, %.1f, %.1f) deg/s: closest to a position bound %.3f rad, max |qd|/limit %.3f\n",
                key.x() / kDeg, key.y() / kDeg, key.z() / kDeg, -worst_q, worst_qd);
  }
  // An absurdly small velocity fraction: the homing motion itself exceeds it at once.
  Scenario sc = f.sc;
  sc.planner.velocity_fraction = 1e-4;
  const Eigen::Vector3d key(1 * kDeg, 0, 0);
  const Case c = rest_start(f.sc, f.models, key);
  const TrackingResult r = track(sc, f.models, key, c.start, c.q_pref);
  EXPECT_EQ(r.status, TrackingStatus::LimitViolated);
  EXPECT_EQ(r.first_violation.kind, LimitKind::Velocity);
  ASSERT_GE(r.first_violation.joint, 0);
  ASSERT_LT(r.first_violation.joint, model.n_joints);
  EXPECT_EQ(r.first_violation.joint_name, model.joint_names[static_cast<size_t>(r.first_violation.joint)]);
  EXPECT_FALSE(r.first_violation.joint_name.empty());
  EXPECT_DOUBLE_EQ(r.first_violation.time, sc.t_approach);
  const int j = r.first_violation.joint;
  EXPECT_DOUBLE_EQ(r.first_violation.value, r.qd(j, 0));
  EXPECT_DOUBLE_EQ(std::abs(r.first_violation.limit), model.qd_max[j] * 1e-4);
  EXPECT_GT(std::abs(r.first_violation.value), std::abs(r.first_violation.limit));
  EXPECT_GT(r.max_violation, 0.0);
  EXPECT_EQ(tracking_stats(r).max_constraint_violation, r.max_violation);
  std::printf("velocity_fraction 1e-4: first violation %s of %s at t = %.3f s (%.4g vs %.4g), max %.4g\n",
              to_string(r.first_violation.kind), r.first_violation.joint_name.c_str(), r.first_violation.time,
              r.first_violation.value, r.first_violation.limit, r.max_violation);
  // A position margin that the start itself violates.
  sc = f.sc;
  sc.planner.position_margin = 1.5;  // rad: leaves almost nothing of the joint ranges
  const TrackingResult rp = track(sc, f.models, key, c.start, c.q_pref);
  EXPECT_EQ(rp.status, TrackingStatus::LimitViolated);
  EXPECT_EQ(rp.first_violation.kind, LimitKind::Position);
  EXPECT_DOUBLE_EQ(rp.first_violation.time, sc.t_approach);
  // With nominal_limits the same motion is held to the URDF limits only, which it keeps: the option
  // changes the check, not the law.
  // Without saturation, so that the absurd margin does not shape the motion.
  TrackingOptions planner_check, nominal;
  planner_check.saturate_limits = false;
  nominal.saturate_limits = false;
  nominal.nominal_limits = true;
  const TrackingResult rf = track(sc, f.models, key, c.start, c.q_pref, planner_check);
  EXPECT_EQ(rf.status, TrackingStatus::LimitViolated);
  const TrackingResult rn = track(sc, f.models, key, c.start, c.q_pref, nominal);
  EXPECT_EQ(rn.status, TrackingStatus::Ok)
      << to_string(rn.first_violation.kind) << " " << rn.first_violation.joint_name;
  EXPECT_EQ(rn.max_violation, 0.0);
  EXPECT_TRUE(rn.q == rf.q) << "nominal_limits changed the joint trajectory";
}

// Saturation in the null space: a position limit of joint 1 that the unsaturated law crosses during
// tracking (but the start keeps) is kept by the saturated law, which still realizes the task, with
// joint 1 riding its bound. (Joint 1, the shoulder yaw, can be replaced by the elbow's self-motion;
// a joint the task needs, such as the wrist roll near a straight wrist, cannot.)
TEST(Tracking, SaturationKeepsTheLimitsAndTheTask) {
  Fixture& f = mechanics_fixture();
  const Eigen::Vector3d key(2 * kDeg, 0, 0);
  const Case c = rest_start(f.sc, f.models, key);
  TrackingOptions free_law;
  free_law.saturate_limits = false;
  const TrackingResult r0 = track(f.sc, f.models, key, c.start, c.q_pref, free_law);
  ASSERT_EQ(r0.status, TrackingStatus::Ok);
  const int j = 0;
  const double q_start = r0.q(j, 0), q_hi = r0.q.row(j).maxCoeff(), q_lo = r0.q.row(j).minCoeff();
  const bool up = q_hi - q_start > q_start - q_lo;
  const double excursion = up ? q_hi - q_start : q_start - q_lo;
  ASSERT_GT(excursion, 0.05) << "joint 1 hardly moves: nothing to saturate";
  // The planner bound (URDF limit less the margin) halfway through joint 1's excursion.
  ScenarioModels models = f.models;
  const double margin = f.sc.planner.position_margin;
  const double bound = q_start + (up ? 0.5 : -0.5) * excursion;
  if (up)
    models.chaser.q_max[j] = bound + margin;
  else
    models.chaser.q_min[j] = bound - margin;
  const TrackingResult r1 = track(f.sc, models, key, c.start, c.q_pref, free_law);
  EXPECT_EQ(r1.status, TrackingStatus::LimitViolated);
  EXPECT_EQ(r1.first_violation.kind, LimitKind::Position);
  EXPECT_EQ(r1.first_violation.joint, j);
  const TrackingResult r2 = track(f.sc, models, key, c.start, c.q_pref);
  EXPECT_EQ(r2.status, TrackingStatus::Ok) << to_string(r2.first_violation.kind) << " limit of "
                                           << r2.first_violation.joint_name << " at t = " << r2.first_violation.time;
  double closest = 1e9;
  for (Eigen::Index i = 0; i < r2.times.size(); ++i)
    closest = std::min(closest, up ? bound - r2.q(j, i) : r2.q(j, i) - bound);
  EXPECT_GE(closest, 0.0);
  EXPECT_LT(closest, 1e-3) << "the saturated joint should ride its bound";
  // The task holds as without saturation (the error left by the start decays within 0.5 s).
  double worst = 0.0, worst_free = 0.0;
  for (Eigen::Index i = 0; i < r2.times.size(); ++i)
    if (r2.times[i] >= f.sc.t_approach + 0.5) {
      worst = std::max(worst, r2.position_error[i]);
      worst_free = std::max(worst_free, r0.position_error[i]);
    }
  EXPECT_LT(worst, 1e-6);
  std::printf(
      "joint 1 bound halfway through its unsaturated excursion of %.4f rad: saturated it stays %.2e rad "
      "inside; task error %.2e m (unsaturated %.2e m)\n",
      excursion, closest, worst, worst_free);
}

// The RKMK4 integration converges at 4th order: halving the step divides the change of the final
// state by about 16.
TEST(Tracking, IntegratorIsFourthOrder) {
  Fixture& f = mechanics_fixture();
  const Eigen::Vector3d key(2 * kDeg, 0, 0);
  const Case c = rest_start(f.sc, f.models, key);
  Scenario sc = f.sc;
  std::vector<TrackingFinalState> finals;
  for (double h : {0.02, 0.01, 0.005}) {
    sc.planner.tracking_step = h;
    finals.push_back(track(sc, f.models, key, c.start, c.q_pref).final_state);
  }
  const double d1 = (finals[1].q - finals[0].q).norm() + (finals[1].H_IB.R - finals[0].H_IB.R).norm();
  const double d2 = (finals[2].q - finals[1].q).norm() + (finals[2].H_IB.R - finals[1].H_IB.R).norm();
  std::printf("step halving: change of the final state %.3g then %.3g (ratio %.1f)\n", d1, d2, d1 / d2);
  EXPECT_GT(d1 / d2, 12.0);
  EXPECT_LT(d2, 1e-7);
}

TEST(Tracking, RejectsBadInput) {
  Fixture& f = mechanics_fixture();
  const Eigen::Vector3d key(1 * kDeg, 0, 0);
  const Case c = rest_start(f.sc, f.models, key);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto expect_error = [&](const Scenario& sc, const Eigen::Vector3d& w, const TrackingStart& st,
                          const Eigen::VectorXd& qp, const std::string& names) {
    try {
      (void)track(sc, f.models, w, st, qp);
      ADD_FAILURE() << "no Error for " << names;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(names), std::string::npos) << e.what();
      EXPECT_EQ(e.kind(), ErrorKind::Usage);
    }
  };
  TrackingStart s = c.start;
  s.q[2] = nan;
  expect_error(f.sc, key, s, c.q_pref, "start.q");
  s = c.start;
  s.q.conservativeResize(6);
  expect_error(f.sc, key, s, c.q_pref, "start.q");
  s = c.start;
  s.qd.resize(8);
  s.qd.setZero();
  expect_error(f.sc, key, s, c.q_pref, "start.qd");
  s = c.start;
  s.H_IB.p.x() = nan;
  expect_error(f.sc, key, s, c.q_pref, "start.H_IB");
  s = c.start;
  s.H_IB.R(0, 0) = 1.1;
  expect_error(f.sc, key, s, c.q_pref, "start.H_IB.R");
  expect_error(f.sc, Eigen::Vector3d(nan, 0, 0), c.start, c.q_pref, "omega_T0");
  expect_error(f.sc, key, c.start, Eigen::VectorXd::Zero(3), "q_preferred");
  Eigen::VectorXd qp = c.q_pref;
  qp[0] = std::numeric_limits<double>::infinity();
  expect_error(f.sc, key, c.start, qp, "q_preferred");
  Scenario sc = f.sc;
  sc.planner.tracking_step = 0.0;
  expect_error(sc, key, c.start, c.q_pref, "planner.tracking_step");
  sc = f.sc;
  sc.planner.homing_duration = nan;
  expect_error(sc, key, c.start, c.q_pref, "planner.homing_duration");
  sc = f.sc;
  sc.t_tracking = -1.0;
  expect_error(sc, key, c.start, c.q_pref, "t_tracking");
  for (double gain : {0.0, nan}) {
    TrackingOptions o;
    o.limit_gain = gain;
    try {
      (void)track(f.sc, f.models, key, c.start, c.q_pref, o);
      ADD_FAILURE() << "no Error for limit_gain " << gain;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("options.limit_gain"), std::string::npos) << e.what();
    }
  }
}

TEST(Tracking, Deterministic) {
  Fixture& f = mechanics_fixture();
  const Eigen::Vector3d key(0.8 * kDeg, -1.1 * kDeg, 1.2 * kDeg);
  const Case c = rest_start(f.sc, f.models, key);
  const TrackingResult a = track(f.sc, f.models, key, c.start, c.q_pref);
  const TrackingResult b = track(f.sc, f.models, key, c.start, c.q_pref);
  auto same = [](const auto& x, const auto& y) {
    return x.rows() == y.rows() && x.cols() == y.cols() &&
           std::memcmp(x.data(), y.data(), sizeof(double) * static_cast<size_t>(x.size())) == 0;
  };
  EXPECT_TRUE(same(a.times, b.times));
  EXPECT_TRUE(same(a.q, b.q));
  EXPECT_TRUE(same(a.qd, b.qd));
  EXPECT_TRUE(same(a.base_twist, b.base_twist));
  EXPECT_TRUE(same(a.ee_twist, b.ee_twist));
  EXPECT_TRUE(same(a.tau, b.tau));
  EXPECT_TRUE(same(a.reference.position_ge, b.reference.position_ge));
  EXPECT_TRUE(same(a.reference.quaternion_ge_wxyz, b.reference.quaternion_ge_wxyz));
  EXPECT_TRUE(same(a.reference.twist_ge, b.reference.twist_ge));
  EXPECT_TRUE(same(a.position_error, b.position_error));
  ASSERT_EQ(a.H_IB.size(), b.H_IB.size());
  for (size_t i = 0; i < a.H_IB.size(); ++i) {
    EXPECT_TRUE(same(a.H_IB[i].R, b.H_IB[i].R) && same(a.H_IB[i].p, b.H_IB[i].p));
    EXPECT_TRUE(same(a.H_IE[i].R, b.H_IE[i].R) && same(a.H_IE[i].p, b.H_IE[i].p));
  }
  EXPECT_TRUE(same(a.final_state.target.H_IT.R, b.final_state.target.H_IT.R));
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.status, b.status);
}

// With a collision section every node's distances are checked against half the margin: the
// default geometry keeps them (the closest pair is reported), and a margin no pose can keep makes
// the phase CollisionViolated at its first node, naming the pair.
TEST(Tracking, ChecksTheCollisionPairsAtEveryNode) {
  const Fixture& f = mechanics_fixture();
  const std::string section =
      "collision: {allowed_pairs: [[iiwa_link_5, iiwa_link_7]], allowed_near_grasp: [[gripper, adapter_ring]]";
  const Scenario sc = scenario_from_bundle(f.sc.text + section + "}\n", "collision_scenario.yaml", f.sc.files);
  const ScenarioModels models = load_models(sc);
  ASSERT_NE(models.collision, nullptr);
  const Eigen::Vector3d key(0.5 * kDeg, 0, 1 * kDeg);
  const Case c = rest_start(sc, models, key);
  const TrackingResult r = track(sc, models, key, c.start, c.q_pref);
  EXPECT_EQ(r.status, TrackingStatus::Ok) << r.first_collision.pair << " at " << r.first_collision.time;
  EXPECT_TRUE(r.first_collision.pair.empty());
  ASSERT_FALSE(r.closest_pair.pair.empty());
  EXPECT_GE(r.closest_pair.distance, r.closest_pair.bound);
  EXPECT_GE(models.collision->pair_id("gripper", "adapter_ring"), 0);
  EXPECT_NE(r.closest_pair.pair, "gripper/adapter_ring");  // allowed near the grasp: not checked here
  std::printf("tracking: closest pair %s (%s) %.4f m at t = %.3f s (nominal margin %.3f m)\n",
              r.closest_pair.pair.c_str(), r.closest_pair.group.c_str(), r.closest_pair.distance, r.closest_pair.time,
              r.closest_pair.bound);

  const Scenario tight =
      scenario_from_bundle(f.sc.text + section + ", margin_self_m: 4.0}\n", "tight_scenario.yaml", f.sc.files);
  const ScenarioModels tm = load_models(tight);
  const TrackingResult v = track(tight, tm, key, c.start, c.q_pref);
  EXPECT_EQ(v.status, TrackingStatus::CollisionViolated);
  EXPECT_EQ(v.first_collision.group, "self");
  EXPECT_DOUBLE_EQ(v.first_collision.time, sc.t_approach);
  EXPECT_LT(v.first_collision.distance, v.first_collision.bound);
  EXPECT_DOUBLE_EQ(v.first_collision.bound, 2.0);
  EXPECT_GE(tm.collision->pair_id(v.first_collision.pair.substr(0, v.first_collision.pair.find('/')),
                                  v.first_collision.pair.substr(v.first_collision.pair.find('/') + 1)),
            0);
  // The motion is the same: the check does not change the law.
  EXPECT_EQ(v.q, r.q);
}

}  // namespace
}  // namespace tumblegrasp::planner
