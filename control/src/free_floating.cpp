#include "tumblegrasp/control/free_floating.hpp"

namespace tumblegrasp::control {

MeasuredState make_measured_state(int num_joints) {
  MeasuredState s;
  s.q = Eigen::VectorXd::Zero(num_joints);
  s.qd = Eigen::VectorXd::Zero(num_joints);
  return s;
}

bool all_finite(const MeasuredState& s, int n) noexcept {
  return s.q.size() == n && s.qd.size() == n && s.q.allFinite() && s.qd.allFinite() && s.momentum.allFinite() &&
         s.H_IB.R.allFinite() && s.H_IB.p.allFinite();
}

bool saturate_torques(const Eigen::VectorXd& tau_max, Eigen::VectorXd& tau) noexcept {
  bool saturated = false;
  for (Eigen::Index i = 0; i < tau.size(); ++i) {
    const double lim = tau_max[i];
    if (tau[i] > lim || tau[i] < -lim) {
      tau[i] = tau[i] > 0 ? lim : -lim;
      saturated = true;
    }
  }
  return saturated;
}

FreeFloatingTerms::FreeFloatingTerms(const dynamics::Model& model)
    : core(model),
      frame(model.n_joints),
      nu(Eigen::VectorXd::Zero(6 + model.n_joints)),
      h(Eigen::VectorXd::Zero(model.n_joints)),
      J_g(dynamics::Matrix6X<double>::Zero(6, model.n_joints)),
      zero(Eigen::VectorXd::Zero(model.n_joints)) {}

void free_floating_terms(const dynamics::Model& model, int frame_id, const MeasuredState& s,
                         FreeFloatingTerms& t) noexcept {
  const int n = model.n_joints;
  const Eigen::Matrix3d& R = s.H_IB.R;
  // The core works in B: the momentum [p; L about B's origin] from I into B.
  Vector6d h_B;
  h_B.head<3>().noalias() = R.transpose() * s.momentum.head<3>();
  h_B.tail<3>().noalias() = R.transpose() * s.momentum.tail<3>();
  const bool with_frame = frame_id >= 0;
  dynamics::free_floating_kinematics(model, t.core, s.q);
  // The velocity derivatives only for J_g (= d twist / d qd of the frame).
  dynamics::free_floating_velocity(model, t.core, s.qd, h_B, with_frame);
  dynamics::free_floating_torque(model, t.core, t.zero, false);
  // Back into I. The base twist [v_b; w_b] is about B's origin in B, i.e. v_b is its origin's velocity.
  const Vector6d& V0 = t.core.base_twist;
  t.nu.head<3>().noalias() = R * V0.head<3>();
  t.nu.segment<3>(3).noalias() = R * V0.tail<3>();
  t.nu.tail(n) = s.qd;
  t.h = t.core.tau;
  if (!with_frame) return;
  dynamics::free_floating_frame(model, t.core, frame_id, true, t.frame);
  t.J_g.topRows<3>().noalias() = R * t.frame.twist_qd.topRows<3>();
  t.J_g.bottomRows<3>().noalias() = R * t.frame.twist_qd.bottomRows<3>();
  t.H_IF = s.H_IB * t.frame.pose;
  t.twist.head<3>().noalias() = R * t.frame.twist.head<3>();
  t.twist.tail<3>().noalias() = R * t.frame.twist.tail<3>();
}

}  // namespace tumblegrasp::control
