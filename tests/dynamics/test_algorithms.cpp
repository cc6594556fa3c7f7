// Properties of the free-floating algorithms on the default chaser, each checked against an
// independent computation (CRBA vs RNEA, momentum as a body sum vs rows of M, energy as a body sum
// vs nu^T M nu, J_g vs finite differences of a momentum-conserving motion).
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "test_support.hpp"

namespace tumblegrasp::test {
namespace {

using namespace dynamics;

class Algorithms : public ::testing::Test {
 protected:
  const Model& model = default_chaser();
  Data data{model};
  std::mt19937 rng{20261213};
  int ee = model.frame_id("camera");
};

TEST_F(Algorithms, MassMatrixSymmetricPositiveDefinite) {
  for (int trial = 0; trial < 200; ++trial) {
    const SE3 H = random_pose(rng);
    const Eigen::VectorXd q = random_q(model, rng);
    forward_kinematics(model, data, H, q);
    crba(model, data);
    ASSERT_LT((data.M - data.M.transpose()).cwiseAbs().maxCoeff(), 1e-12) << "trial " << trial;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(data.M);
    ASSERT_GT(es.eigenvalues().minCoeff(), 0.0) << "trial " << trial << " q = " << q.transpose();
  }
}

TEST_F(Algorithms, CrbaAgreesWithRnea) {
  for (int trial = 0; trial < 200; ++trial) {
    const SE3 H = random_pose(rng);
    const Eigen::VectorXd q = random_q(model, rng);
    const Eigen::VectorXd a = random_vector(model.nv(), 1.0, rng);
    forward_kinematics(model, data, H, q);
    crba(model, data);
    rnea(model, data, Eigen::VectorXd::Zero(model.nv()), a);
    const Eigen::VectorXd Ma = data.M * a;
    ASSERT_LT((Ma - data.tau).norm(), 1e-10 * (1.0 + Ma.norm()))
        << "trial " << trial << " q = " << q.transpose() << " a = " << a.transpose();
  }
}

TEST_F(Algorithms, RneaSplitsIntoMassMatrixAndNonlinearEffects) {
  for (int trial = 0; trial < 50; ++trial) {
    const SE3 H = random_pose(rng);
    const Eigen::VectorXd q = random_q(model, rng);
    const Eigen::VectorXd v = random_vector(model.nv(), 0.5, rng);
    const Eigen::VectorXd a = random_vector(model.nv(), 1.0, rng);
    forward_kinematics(model, data, H, q);
    crba(model, data);
    nonlinear_effects(model, data, v);
    rnea(model, data, v, a);
    ASSERT_LT((data.M * a + data.nle - data.tau).norm(), 1e-10 * (1.0 + data.tau.norm()));
    // Forward dynamics inverts it.
    const Eigen::VectorXd tau = data.tau;
    forward_dynamics(model, data, v, tau);
    ASSERT_LT((data.ddq - a).norm(), 1e-9 * (1.0 + a.norm()));
  }
}

TEST_F(Algorithms, MomentumAndEnergyMatchTheMassMatrix) {
  for (int trial = 0; trial < 100; ++trial) {
    const SE3 H = random_pose(rng);
    const Eigen::VectorXd q = random_q(model, rng);
    const Eigen::VectorXd v = random_vector(model.nv(), 0.5, rng);
    forward_kinematics(model, data, H, q);
    crba(model, data);
    momentum(model, data, v);
    const Eigen::Matrix<double, 6, 1> Mv = data.M.topRows(6) * v;  // Eq. 32's left side
    ASSERT_LT((data.momentum - Mv).norm(), 1e-10 * (1.0 + Mv.norm()));
    const double T = kinetic_energy(model, data, v);
    ASSERT_NEAR(T, 0.5 * v.dot(data.M * v), 1e-10 * (1.0 + T));
  }
}

TEST_F(Algorithms, BaseBlockIsTheLockedInertiaAboutTheBaseOrigin) {
  const SE3 H = random_pose(rng);
  forward_kinematics(model, data, H, random_q(model, rng));
  crba(model, data);
  center_of_mass(model, data);
  const Eigen::Matrix3d Mb_lin = data.M.topLeftCorner<3, 3>();
  EXPECT_LT((Mb_lin - data.mass * Eigen::Matrix3d::Identity()).norm(), 1e-10 * data.mass);
  // Coupling block is -m [c - p_b]x: a pure rotation of the base moves the CoM.
  const Eigen::Matrix3d coupling = data.M.block<3, 3>(0, 3);
  EXPECT_LT((coupling + data.mass * skew<double>(Eigen::Vector3d(data.com - H.p))).norm(), 1e-9 * data.mass);
  EXPECT_NEAR(data.mass, model.total_mass(), 1e-12);
}

TEST_F(Algorithms, BaseTwistFromMomentumInvertsMomentum) {
  for (int trial = 0; trial < 50; ++trial) {
    const SE3 H = random_pose(rng);
    const Eigen::VectorXd q = random_q(model, rng);
    const Eigen::VectorXd v = random_vector(model.nv(), 0.5, rng);
    forward_kinematics(model, data, H, q);
    crba(model, data);
    momentum(model, data, v);
    Eigen::Matrix<double, 6, 1> twist;
    base_twist_from_momentum(model, data, data.momentum, v.tail(model.n_joints), twist);
    ASSERT_LT((twist - v.head<6>()).norm(), 1e-9 * (1.0 + v.norm()));
  }
}

TEST_F(Algorithms, FrameJacobianMatchesFiniteDifferences) {
  const double h = 1e-6;
  for (int trial = 0; trial < 20; ++trial) {
    const SE3 H = random_pose(rng);
    const Eigen::VectorXd q = random_q(model, rng);
    forward_kinematics(model, data, H, q);
    frame_jacobian(model, data, ee);
    for (int j = 0; j < model.n_joints; ++j) {
      Eigen::VectorXd qp = q, qm = q;
      qp[j] += h;
      qm[j] -= h;
      forward_kinematics(model, data, H, qp);
      const SE3 Hp = data.frame_pose[ee];
      forward_kinematics(model, data, H, qm);
      const SE3 Hm = data.frame_pose[ee];
      forward_kinematics(model, data, H, q);
      frame_jacobian(model, data, ee);
      const Eigen::Vector3d v_fd = (Hp.p - Hm.p) / (2 * h);
      const Eigen::Vector3d w_fd = log3(Hp.R * Hm.R.transpose()) / (2 * h);
      ASSERT_LT((v_fd - data.J.block<3, 1>(0, 6 + j)).norm(), 1e-7) << "joint " << j;
      ASSERT_LT((w_fd - data.J.block<3, 1>(3, 6 + j)).norm(), 1e-7) << "joint " << j;
    }
    // The 6 base columns, per unit [v_b; w_b] (B's origin velocity and the base angular velocity,
    // both in I): differences of the EE pose when the base is moved along I's axes and rotated
    // about I's axes through B's origin.
    for (int c = 0; c < 6; ++c) {
      const Eigen::Vector3d axis = Eigen::Vector3d::Unit(c % 3);
      auto moved = [&](double s) {
        if (c < 3) return SE3(H.R, H.p + s * axis);
        return SE3(Eigen::AngleAxisd(s, axis).toRotationMatrix() * H.R, H.p);
      };
      forward_kinematics(model, data, moved(h), q);
      const SE3 Hp = data.frame_pose[ee];
      forward_kinematics(model, data, moved(-h), q);
      const SE3 Hm = data.frame_pose[ee];
      forward_kinematics(model, data, H, q);
      frame_jacobian(model, data, ee);
      const Eigen::Vector3d v_fd = (Hp.p - Hm.p) / (2 * h);
      const Eigen::Vector3d w_fd = log3(Hp.R * Hm.R.transpose()) / (2 * h);
      ASSERT_LT((v_fd - data.J.block<3, 1>(0, c)).norm(), 1e-7) << "base column " << c;
      ASSERT_LT((w_fd - data.J.block<3, 1>(3, c)).norm(), 1e-7) << "base column " << c;
      // And the closed form: [I, -[p_E - p_b]x; 0, I].
      const Eigen::Vector3d r = data.frame_pose[ee].p - H.p;
      const Eigen::Vector3d v_exact = c < 3 ? axis : Eigen::Vector3d(axis.cross(r));
      const Eigen::Vector3d w_exact = c < 3 ? Eigen::Vector3d::Zero() : axis;
      ASSERT_LT((v_exact - data.J.block<3, 1>(0, c)).norm(), 1e-12) << "base column " << c;
      ASSERT_LT((w_exact - data.J.block<3, 1>(3, c)).norm(), 1e-12) << "base column " << c;
    }
  }
}

// Integrates the base pose along q(t) = q0 + qd * t with zero total momentum (RK4, the base twist
// from Eq. 32) and returns the EE pose at time t.
SE3 ee_after(const Model& model, Data& data, int ee, const SE3& H0, const Eigen::VectorXd& q0,
             const Eigen::VectorXd& qd, double t) {
  Rhs f = [&](double s, const Eigen::VectorXd& y, Eigen::VectorXd& dy) {
    zero_momentum_base_rate(model, data, y, Eigen::VectorXd(q0 + qd * s), qd, dy);
  };
  Eigen::VectorXd y0(7);
  const Eigen::Quaterniond qb(H0.R);
  y0 << H0.p, qb.w(), qb.x(), qb.y(), qb.z();
  const Eigen::VectorXd y = integrate_rk4(f, y0, 0.0, t, 20);
  forward_kinematics(model, data, base_pose_from_state(y), Eigen::VectorXd(q0 + qd * t));
  return data.frame_pose[ee];
}

TEST_F(Algorithms, GeneralizedJacobianMatchesMomentumConservingMotion) {
  const double h = 1e-4;
  for (int trial = 0; trial < 10; ++trial) {
    const SE3 H = random_pose(rng);
    const Eigen::VectorXd q = random_q(model, rng);
    const Eigen::VectorXd qd = random_vector(model.n_joints, 0.3, rng);
    forward_kinematics(model, data, H, q);
    crba(model, data);
    generalized_jacobian(model, data, ee);
    const Eigen::Matrix<double, 6, 1> twist = data.J_g * qd;
    const SE3 Hp = ee_after(model, data, ee, H, q, qd, h);
    const SE3 Hm = ee_after(model, data, ee, H, q, qd, -h);
    Eigen::Matrix<double, 6, 1> fd;
    fd << (Hp.p - Hm.p) / (2 * h), log3(Hp.R * Hm.R.transpose()) / (2 * h);
    ASSERT_LT((fd - twist).norm(), 1e-6 * (1.0 + twist.norm()))
        << "trial " << trial << "\nfd    " << fd.transpose() << "\nJg qd " << twist.transpose();
    // And J_g differs from the fixed-base Jacobian: the bus reacts.
    ASSERT_GT((data.J.rightCols(model.n_joints) * qd - twist).norm(), 1e-4 * twist.norm());
  }
}

TEST_F(Algorithms, GeneralizedJacobianTendsToFixedBaseAsBusMassGrows) {
  const SE3 H = SE3::Identity();
  const Eigen::VectorXd q = random_q(model, rng);
  std::vector<double> errors;
  for (double k : {1e2, 1e3, 1e4, 1e5}) {
    Model heavy = model;
    heavy.bodies[0].mass *= k;
    heavy.bodies[0].inertia *= k;
    Data d(heavy);
    forward_kinematics(heavy, d, H, q);
    crba(heavy, d);
    generalized_jacobian(heavy, d, ee);
    errors.push_back((d.J_g - d.J.rightCols(heavy.n_joints)).norm());
  }
  for (size_t i = 1; i < errors.size(); ++i) {
    const double ratio = errors[i] / errors[i - 1];
    EXPECT_GT(ratio, 0.08) << "step " << i;
    EXPECT_LT(ratio, 0.12) << "step " << i << ": expected the error to fall as 1/m";
  }
}

TEST_F(Algorithms, GeneralizedInertiaAndDynamicallyConsistentInverse) {
  for (int trial = 0; trial < 20; ++trial) {
    const SE3 H = random_pose(rng);
    const Eigen::VectorXd q = random_q(model, rng);
    forward_kinematics(model, data, H, q);
    crba(model, data);
    generalized_jacobian(model, data, ee);
    // M_hat is the Schur complement of M_b: its inverse is the joint block of M^-1.
    const Eigen::MatrixXd Minv = data.M.inverse();
    const Eigen::MatrixXd Mhat_inv = Minv.bottomRightCorner(model.n_joints, model.n_joints);
    ASSERT_LT((data.M_hat * Mhat_inv - Eigen::MatrixXd::Identity(model.n_joints, model.n_joints)).norm(), 1e-8);
    dynamically_consistent_pinv(model, data);
    // J_g J_g* = 1 and J_g* is M_hat-weighted: J_g* = M_hat^-1 J_g^T Lambda.
    ASSERT_LT((data.J_g * data.J_g_pinv - Eigen::Matrix<double, 6, 6>::Identity()).norm(), 1e-8);
    const Eigen::MatrixXd ref = data.M_hat.inverse() * data.J_g.transpose() *
                                (data.J_g * data.M_hat.inverse() * data.J_g.transpose()).inverse();
    ASSERT_LT((ref - data.J_g_pinv).norm(), 1e-8 * ref.norm());
  }
}

TEST_F(Algorithms, CastToAnotherScalarGivesTheSameResults) {
  const ModelTpl<long double> ml = model.cast<long double>();
  DataTpl<long double> dl(ml);
  const Eigen::VectorXd q = random_q(model, rng);
  forward_kinematics(model, data, SE3::Identity(), q);
  crba(model, data);
  forward_kinematics(ml, dl, SE3Tpl<long double>::Identity(), VectorX<long double>(q.cast<long double>()));
  crba(ml, dl);
  EXPECT_LT((dl.M.cast<double>() - data.M).norm(), 1e-10 * data.M.norm());
}

}  // namespace
}  // namespace tumblegrasp::test
