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

void free_floating_terms(const dynamics::Model& model, dynamics::Data& data, int frame_id, const MeasuredState& s,
                         Eigen::VectorXd& nu, Eigen::VectorXd& h) noexcept {
  const int n = model.n_joints;
  dynamics::forward_kinematics(model, data, s.H_IB, s.q);
  dynamics::crba(model, data);
  dynamics::generalized_jacobian(model, data, frame_id);
  Vector6d vb;
  dynamics::base_twist_from_momentum(model, data, s.momentum, s.qd, vb);
  nu.head<6>() = vb;
  nu.tail(n) = s.qd;
  dynamics::nonlinear_effects(model, data, nu);
  h = data.nle.tail(n);
  h.noalias() -= data.Mb_inv_Mbm.transpose() * data.nle.head<6>();
}

}  // namespace tumblegrasp::control
