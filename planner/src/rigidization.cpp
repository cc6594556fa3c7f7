// The rigidization NLP's public interface (rigidization_impl.hpp lists the files of its other
// jobs), the plan to store, the initial guess and sampling a solution.
#include <algorithm>
#include <sstream>

#include "rigidization_impl.hpp"

namespace tumblegrasp::planner {

std::string detail::num(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

using detail::num;

NlpProblem<RigidizationProblem>::Workspace::Data::Data(const Impl& m) : EvaluationScratch(m, m.compound) {}

template class NlpProblem<RigidizationProblem>;

RigidizationProblem::RigidizationProblem(const Scenario& scenario, const ScenarioModels& models,
                                         const RigidizationStart& start)
    : NlpProblem(scenario, models, start) {}
RigidizationProblem::~RigidizationProblem() = default;

double RigidizationProblem::duration() const {
  return impl_->T;
}
const RigidizationStart& RigidizationProblem::start() const {
  return impl_->start;
}
const dynamics::Model& RigidizationProblem::compound_model() const {
  return impl_->compound;
}
int RigidizationProblem::end_effector_frame() const {
  return impl_->ee;
}
const dynamics::SE3& RigidizationProblem::target_in_end_effector() const {
  return impl_->H_ET;
}

Eigen::Matrix<double, 6, 1> RigidizationProblem::total_momentum() const {
  Eigen::Matrix<double, 6, 1> m;
  m << impl_->momentum.P, impl_->L_O;
  return m;
}

void RigidizationProblem::Impl::check_x(const Eigen::VectorXd& x) const {
  if (x.size() != nvar)
    throw Error(
        "rigidization problem: x has " + std::to_string(x.size()) + " entries, expected " + std::to_string(nvar),
        ErrorKind::Usage);
}

void RigidizationProblem::Impl::check_evaluation(const Eigen::VectorXd& x, bool own_workspace,
                                                 bool outputs_missing) const {
  check_x(x);
  if (!own_workspace)
    throw Error("rigidization problem: the workspace was made from another problem", ErrorKind::Usage);
  if (outputs_missing) throw Error("rigidization problem: derivative outputs missing", ErrorKind::Usage);
}

bool RigidizationProblem::structured_hessian(const Eigen::VectorXd& x, double obj_factor, const Eigen::VectorXd& lambda,
                                             Eigen::MatrixXd& H) {
  if (x.size() != impl_->nvar || lambda.size() != impl_->ncon)
    throw Error("rigidization problem: structured_hessian needs x of " + std::to_string(impl_->nvar) +
                    " and lambda of " + std::to_string(impl_->ncon) + " entries, got " + std::to_string(x.size()) +
                    " and " + std::to_string(lambda.size()),
                ErrorKind::Usage);
  impl_->structured_hessian(workspace_->data(), x, obj_factor, lambda, H);
  return H.allFinite();
}

Eigen::MatrixXd RigidizationProblem::control_points(const Eigen::VectorXd& x) const {
  impl_->check_x(x);
  return impl_->control_points(x);
}

synthesizer::RigidizationPlan RigidizationProblem::plan(const Eigen::VectorXd& x) const {
  const Impl& m = *impl_;
  m.check_x(x);
  synthesizer::RigidizationPlan p;
  p.duration = m.T;
  p.q_start = m.start.q;
  p.qd_start = m.start.qd;
  p.parameters.resize(m.n, m.nb);
  for (int j = 0; j < m.n; ++j) p.parameters.row(j) = x.segment(j * m.nb, m.nb).transpose();
  return p;
}

Eigen::VectorXd RigidizationProblem::initial_guess() const {
  const Impl& m = *impl_;
  Eigen::VectorXd x(m.nvar);
  for (int l = 0; l < m.nb; ++l) {
    const double u = m.basis.greville_fraction(l + 2);
    const double s = 1.0 - (1.0 - u) * (1.0 - u);
    const Eigen::VectorXd c =
        (m.start.q + (0.5 * m.T * s) * m.start.qd).cwiseMax(m.limits.q_lo).cwiseMin(m.limits.q_hi);
    for (int j = 0; j < m.n; ++j) x[j * m.nb + l] = c[j];
  }
  return x;
}

std::vector<RigidizationSample> RigidizationProblem::sample(const Eigen::VectorXd& x,
                                                            const std::vector<double>& times) const {
  const Impl& m = *impl_;
  const Eigen::MatrixXd C = control_points(x);
  detail::MomentumEvaluators ev(m.compound);  // this call's scratch
  Impl::Trajectory tr;
  m.integrate(C, false, tr, ev);
  dynamics::Data d(m.compound);
  std::vector<RigidizationSample> out;
  out.reserve(times.size());
  for (double t : times) {
    if (!(t >= -1e-12 && t <= m.T + 1e-12))
      throw Error("rigidization problem: sample time " + num(t) + " s is outside the phase [0, " + num(m.T) + "] s",
                  ErrorKind::Usage);
    t = std::clamp(t, 0.0, m.T);
    RigidizationSample smp;
    smp.t = t;
    m.joint_state(C, t, smp.q, smp.qd, smp.qdd);
    Eigen::Matrix3d R;
    m.attitude_at(tr, t, false, R, nullptr);
    Eigen::Matrix<double, 6, 1> tw_B;
    smp.tau = ev.torque(R, smp.q, smp.qd, smp.qdd, m.momentum, &tw_B);
    dynamics::forward_kinematics(m.compound, d, SE3::Identity(), smp.q);
    dynamics::center_of_mass(m.compound, d);
    const Eigen::Vector3d c = m.c0 + (t / m.mass) * m.momentum.P;
    smp.H_IB = SE3(R, c - R * d.com);
    dynamics::forward_kinematics(m.compound, d, smp.H_IB, smp.q);
    smp.H_IE = d.frame_pose[static_cast<size_t>(m.ee)];
    smp.H_IT = smp.H_IE * m.H_ET;
    smp.base_twist << R * tw_B.head<3>(), R * tw_B.tail<3>();
    out.push_back(std::move(smp));
  }
  return out;
}

}  // namespace tumblegrasp::planner
