#include "tumblegrasp/dynamics/free_floating.hpp"

namespace tumblegrasp::dynamics {

namespace {

using V6 = Vector6<double>;
using M6 = Matrix6<double>;

// Matrix of m x (.) for a motion m = [v; w].
M6 motion_cross_matrix(const V6& m) {
  M6 X = M6::Zero();
  const Eigen::Matrix3d W = skew<double>(m.tail<3>()), Vv = skew<double>(m.head<3>());
  X.topLeftCorner<3, 3>() = W;
  X.topRightCorner<3, 3>() = Vv;
  X.bottomRightCorner<3, 3>() = W;
  return X;
}

// Matrix of m x* (.) for a motion m acting on forces: -motion_cross_matrix(m)^T.
M6 force_cross_matrix(const V6& m) {
  M6 X = M6::Zero();
  const Eigen::Matrix3d W = skew<double>(m.tail<3>()), Vv = skew<double>(m.head<3>());
  X.topLeftCorner<3, 3>() = W;
  X.bottomLeftCorner<3, 3>() = Vv;
  X.bottomRightCorner<3, 3>() = W;
  return X;
}

// Matrix of e -> e x* f for a fixed force f = [f; n], as a function of the motion e = [v; w].
M6 dual_cross_matrix(const V6& f) {
  M6 X = M6::Zero();
  const Eigen::Matrix3d Ff = skew<double>(f.head<3>()), Nn = skew<double>(f.tail<3>());
  X.topRightCorner<3, 3>() = -Ff;
  X.bottomLeftCorner<3, 3>() = -Ff;
  X.bottomRightCorner<3, 3>() = -Nn;
  return X;
}

}  // namespace

FreeFloatingData::FreeFloatingData(const Model& model)
    : data(model),
      com_q(3, model.n_joints),
      V(model.n_bodies),
      hb(model.n_bodies),
      H(model.n_bodies),
      V0_q(6, model.n_joints),
      V0_qd(6, model.n_joints),
      psi(model.n_joints),
      A(model.n_bodies),
      F(model.n_bodies),
      tau(model.n_joints),
      M_hat(model.n_joints, model.n_joints),
      tau_q(model.n_joints, model.n_joints),
      tau_qd(model.n_joints, model.n_joints),
      tau_h(model.n_joints, 6),
      Ic(model.n_bodies),
      Bc(model.n_bodies),
      DV(model.n_bodies),
      Fq0(6, model.n_joints),
      Fqd0(6, model.n_joints),
      A0_q(6, model.n_joints),
      A0_qd(6, model.n_joints),
      A0_qdd(6, model.n_joints),
      Mbm(6, model.n_joints),
      partial_q(model.n_joints, model.n_joints),
      partial_qd(model.n_joints, model.n_joints),
      qd(model.n_joints),
      ancestor(static_cast<size_t>(model.n_bodies * model.n_bodies), 0) {
  h.setZero();
  base_twist.setZero();
  base_acceleration.setZero();
  com.setZero();
  // ancestor[a * n_bodies + c]: body a is c or one of its ancestors.
  for (int c = 0; c < model.n_bodies; ++c)
    for (int a = c; a >= 0; a = (a == 0 ? -1 : model.parent[static_cast<size_t>(a)]))
      ancestor[static_cast<size_t>(a * model.n_bodies + c)] = 1;
}

void free_floating_kinematics(const Model& model, FreeFloatingData& d, ConstVectorRef<double> q) {
  Data& data = d.data;
  forward_kinematics(model, data, SE3::Identity(), q);
  crba(model, data);
  center_of_mass(model, data);
  d.Mb_llt.compute(data.M.topLeftCorner<6, 6>());
  d.Mbm = data.M.block(0, 6, 6, model.n_joints);
  d.mass = data.mass;
  d.com = data.com;
  // The linear rows of M_bm are the linear momentum per unit joint rate: m dc/dq.
  d.com_q = d.Mbm.topRows<3>() / d.mass;
  d.stage = FreeFloatingData::kKinematics;
  d.derivatives = false;
}

void free_floating_velocity(const Model& model, FreeFloatingData& d, ConstVectorRef<double> qd,
                            const Vector6<double>& h, bool derivatives) {
  assert(d.stage >= FreeFloatingData::kKinematics);
  const Data& data = d.data;
  const int n = model.n_joints;
  d.qd = qd;
  d.h = h;
  V6 rhs = h;
  rhs.noalias() -= d.Mbm * qd;
  d.base_twist = d.Mb_llt.solve(rhs);
  d.V[0] = d.base_twist;
  for (int b = 1; b < model.n_bodies; ++b) d.V[b] = d.V[model.parent[b]] + data.joint_motion.col(b - 1) * qd[b - 1];
  for (int b = 0; b < model.n_bodies; ++b) {
    d.hb[b] = data.inertia[b] * d.V[b];
    d.H[b] = d.hb[b];
  }
  for (int b = model.n_bodies - 1; b >= 1; --b) d.H[model.parent[b]] += d.H[b];
  d.stage = FreeFloatingData::kVelocity;
  d.derivatives = derivatives;
  if (!derivatives) return;
  // Moving joint j turns its subtree rigidly about S_j: world quantities attached to it change by
  // the Lie action of S_j; velocities also by psi_j = V_parent x S_j (at fixed V_0). The momentum
  // condition then gives the base twist's change.
  d.V0_h = d.Mb_llt.solve(M6::Identity());
  for (int j = 0; j < n; ++j) {
    const int b = j + 1;
    const V6 S = data.joint_motion.col(j);
    d.psi[j] = cross_motion<double>(d.V[model.parent[b]], S);
    const V6 dh = cross_force<double>(S, d.H[b]) + data.composite[b] * d.psi[j];
    d.V0_q.col(j) = -(d.V0_h * dh);
  }
  d.V0_qd.noalias() = (-d.V0_h) * d.Mbm;
}

namespace {

// Joint torques, base acceleration A_0 and the reduced inertia M_hat for the joint accelerations
// qdd (rad/s^2) at the velocity stage's state: accelerations with A_0 = 0 first; A_0 then follows
// from the zero wrench on the base. Body quantities in the inertial frame.
void torque_and_base_acceleration(const Model& model, FreeFloatingData& d, ConstVectorRef<double> qdd) {
  const Data& data = d.data;
  const int n = model.n_joints;
  const int nb = model.n_bodies;
  d.A[0].setZero();
  for (int b = 1; b < nb; ++b) {
    const auto S = data.joint_motion.col(b - 1);
    d.A[b] = d.A[model.parent[b]] + S * qdd[b - 1] + cross_motion<double>(d.V[b], S) * d.qd[b - 1];
  }
  for (int b = 0; b < nb; ++b) d.F[b] = data.inertia[b] * d.A[b] + cross_force<double>(d.V[b], d.hb[b]);
  for (int b = nb - 1; b >= 1; --b) d.F[model.parent[b]] += d.F[b];
  d.base_acceleration = -d.Mb_llt.solve(d.F[0]);
  const V6& A0 = d.base_acceleration;
  for (int b = 0; b < nb; ++b) {
    d.A[b] += A0;
    d.F[b] += data.composite[b] * A0;
  }
  for (int j = 0; j < n; ++j) d.tau[j] = data.joint_motion.col(j).dot(d.F[j + 1]);
  d.A0_qdd = d.Mbm;
  d.Mb_llt.solveInPlace(d.A0_qdd);
  d.A0_qdd = -d.A0_qdd;
  d.M_hat = data.M.bottomRightCorner(n, n);
  d.M_hat.noalias() += d.Mbm.transpose() * d.A0_qdd;
}

// Subtree matrices: composite inertias Ic and B = V x* I - I V x (the velocity derivative of the
// gyroscopic term), and DV_c = dF_c/dV_0 = Bc_c + Ic_c [V_0 x] + (e -> e x* H_c).
void subtree_matrices(const Model& model, FreeFloatingData& d) {
  const Data& data = d.data;
  const int nb = model.n_bodies;
  for (int b = 0; b < nb; ++b) {
    const M6 I = data.inertia[b].matrix();
    d.Bc[b] = force_cross_matrix(d.V[b]) * I - I * motion_cross_matrix(d.V[b]);
  }
  for (int b = nb - 1; b >= 1; --b) d.Bc[model.parent[b]] += d.Bc[b];
  const M6 V0x = motion_cross_matrix(d.V[0]);
  for (int b = 0; b < nb; ++b) {
    d.Ic[b] = data.composite[b].matrix();
    d.DV[b] = d.Bc[b] + d.Ic[b] * V0x + dual_cross_matrix(d.H[b]);
  }
}

// Partial derivatives of the torques at fixed V_0 and A_0 (partial_q, partial_qd; forward
// quantities psi_j, phi_j of joint j; backward sums over the subtree of every body c that joint j
// moves, or the whole subtree of j for its ancestors), and of the base wrench (Fq0, Fqd0).
void partial_derivatives(const Model& model, FreeFloatingData& d) {
  const Data& data = d.data;
  const int n = model.n_joints;
  const int nb = model.n_bodies;
  const auto anc = [&](int a, int c) { return d.ancestor[static_cast<size_t>(a * nb + c)] != 0; };
  for (int j = 0; j < n; ++j) {
    const int b = j + 1;
    const int p = model.parent[b];
    const V6 S = data.joint_motion.col(j);
    const V6& psi = d.psi[j];
    const V6 phi = cross_motion<double>(d.A[p], S);
    const V6 u = phi - cross_motion<double>(psi, d.V[p]);
    const V6 two_psi = 2.0 * psi;
    for (int c = b; c < nb; ++c) {
      if (!anc(b, c)) continue;
      const auto Sc = data.joint_motion.col(c - 1);
      const V6 gq = d.Ic[c] * u + d.Bc[c] * psi + cross_force<double>(psi, d.H[c]);
      const V6 gqd = d.Ic[c] * two_psi + d.Bc[c] * S + cross_force<double>(S, d.H[c]);
      d.partial_q(c - 1, j) = Sc.dot(gq);
      d.partial_qd(c - 1, j) = Sc.dot(gqd);
    }
    const V6 G = cross_force<double>(S, d.F[b]) + d.Ic[b] * u + d.Bc[b] * psi + cross_force<double>(psi, d.H[b]);
    const V6 K = d.Ic[b] * two_psi + d.Bc[b] * S + cross_force<double>(S, d.H[b]);
    for (int c = 1; c < nb; ++c) {
      if (c == b) continue;
      if (anc(c, b)) {
        const auto Sc = data.joint_motion.col(c - 1);
        d.partial_q(c - 1, j) = Sc.dot(G);
        d.partial_qd(c - 1, j) = Sc.dot(K);
      } else if (!anc(b, c)) {
        d.partial_q(c - 1, j) = 0.0;
        d.partial_qd(c - 1, j) = 0.0;
      }
    }
    d.Fq0.col(j) = G;
    d.Fqd0.col(j) = K;
  }
}

// Total derivatives of the torques (tau_q, tau_qd, tau_h): V_0 from the momentum condition, A_0
// from the zero base wrench.
void total_derivatives(const Model& model, FreeFloatingData& d) {
  const Data& data = d.data;
  const int n = model.n_joints;
  const M6& Mb_inv = d.V0_h;
  // (Fq0, Fqd0 become the total base-wrench derivatives but for the A_0 term; products written
  // with noalias into preallocated storage so that nothing allocates.)
  d.Fq0.noalias() += d.DV[0] * d.V0_q;
  d.Fqd0.noalias() += d.DV[0] * d.V0_qd;
  d.A0_q.noalias() = (-Mb_inv) * d.Fq0;
  d.A0_qd.noalias() = (-Mb_inv) * d.Fqd0;
  d.A0_h.noalias() = -(Mb_inv * d.DV[0] * Mb_inv);
  for (int c = 0; c < n; ++c) {
    const auto Sc = data.joint_motion.col(c);
    const Eigen::Matrix<double, 1, 6> rDV = Sc.transpose() * d.DV[c + 1];
    const Eigen::Matrix<double, 1, 6> rI = d.Mbm.col(c).transpose();
    d.tau_q.row(c) = d.partial_q.row(c);
    d.tau_q.row(c).noalias() += rDV * d.V0_q;
    d.tau_q.row(c).noalias() += rI * d.A0_q;
    d.tau_qd.row(c) = d.partial_qd.row(c);
    d.tau_qd.row(c).noalias() += rDV * d.V0_qd;
    d.tau_qd.row(c).noalias() += rI * d.A0_qd;
    d.tau_h.row(c) = rDV * d.V0_h + rI * d.A0_h;
  }
}

}  // namespace

void free_floating_torque(const Model& model, FreeFloatingData& d, ConstVectorRef<double> qdd, bool derivatives) {
  assert(d.stage >= FreeFloatingData::kVelocity);
  assert(!derivatives || d.derivatives);
  torque_and_base_acceleration(model, d, qdd);
  d.stage = FreeFloatingData::kTorque;
  if (!derivatives) return;
  subtree_matrices(model, d);
  partial_derivatives(model, d);
  total_derivatives(model, d);
}

void free_floating_frame(const Model& model, const FreeFloatingData& d, int frame_id, bool derivatives,
                         FrameMotion& out) {
  assert(d.stage >= FreeFloatingData::kVelocity);
  const Data& data = d.data;
  const int n = model.n_joints;
  const int nb = model.n_bodies;
  const int e = model.frames[static_cast<size_t>(frame_id)].body;
  out.pose = data.frame_pose[static_cast<size_t>(frame_id)];
  const Eigen::Vector3d& p = out.pose.p;
  const V6& Ve = d.V[e];
  out.twist.head<3>() = Ve.head<3>() + Ve.tail<3>().cross(p);
  out.twist.tail<3>() = Ve.tail<3>();
  if (!derivatives) return;
  assert(d.derivatives);
  for (int j = 0; j < n; ++j) {
    const int b = j + 1;
    const bool moves = d.ancestor[static_cast<size_t>(b * nb + e)] != 0;
    const V6 S = data.joint_motion.col(j);
    V6 dV = d.V0_q.col(j);
    V6 dVd = d.V0_qd.col(j);
    Eigen::Vector3d dp = Eigen::Vector3d::Zero();
    if (moves) {
      dV += cross_motion<double>(S, Ve) + d.psi[j];
      dVd += S;
      dp = S.head<3>() + S.tail<3>().cross(p);
      out.pose_q.col(j) << dp, S.tail<3>();
    } else {
      out.pose_q.col(j).setZero();
    }
    out.twist_q.col(j) << dV.head<3>() + dV.tail<3>().cross(p) + Ve.tail<3>().cross(dp), dV.tail<3>();
    out.twist_qd.col(j) << dVd.head<3>() + dVd.tail<3>().cross(p), dVd.tail<3>();
  }
  for (int k = 0; k < 6; ++k) {
    const V6 dV = d.V0_h.col(k);
    out.twist_h.col(k) << dV.head<3>() + dV.tail<3>().cross(p), dV.tail<3>();
  }
}

}  // namespace tumblegrasp::dynamics
