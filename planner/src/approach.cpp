// The approach NLP's public interface (approach_impl.hpp lists the files of its other jobs),
// the least-squares fit of stored samples, and sampling a solution.
#include "approach_impl.hpp"

namespace tumblegrasp::planner {

template class NlpProblem<ApproachProblem>;

ApproachProblem::ApproachProblem(const Scenario& scenario, const ScenarioModels& models,
                                 const Eigen::Vector3d& omega_T0)
    : NlpProblem(scenario, models, omega_T0) {}
ApproachProblem::~ApproachProblem() = default;

double ApproachProblem::duration() const {
  return impl_->T;
}

Eigen::VectorXd ApproachProblem::fit_parameters(const Eigen::VectorXd& t, const Eigen::MatrixXd& q) const {
  const Impl& m = *impl_;
  if (q.rows() != m.n || q.cols() != t.size() || t.size() < m.nb)
    throw Error("approach problem: fit_parameters needs n x K samples with K >= " + std::to_string(m.nb) + " (got " +
                    std::to_string(q.rows()) + " x " + std::to_string(q.cols()) + ", " + std::to_string(t.size()) +
                    " times)",
                ErrorKind::Usage);
  // q(t) is affine in x and each joint depends on its own parameters only.
  const auto K = t.size();
  Eigen::VectorXd qq, qd, qdd;
  const Eigen::MatrixXd C0 = m.control_points(Eigen::VectorXd::Zero(m.nvar));
  Eigen::MatrixXd offset(m.n, K);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(K, m.nb);
  for (Eigen::Index k = 0; k < K; ++k) {
    const double tk = std::clamp(t[k], 0.0, m.T);
    const auto b = m.joint_state(C0, tk, qq, qd, qdd);
    offset.col(k) = qq;
    for (int i = 0; i < 4; ++i) {
      const int p = m.param_of(b.first + i);
      if (p >= 0) A(k, p) += b.w[0][i];
    }
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  Eigen::VectorXd x(m.nvar);
  for (int j = 0; j < m.n; ++j) {
    const Eigen::VectorXd rhs = (q.row(j) - offset.row(j)).transpose();
    x.segment(j * m.nb, m.nb) = qr.solve(rhs);
  }
  return x;
}

bool ApproachProblem::structured_hessian(const Eigen::VectorXd& x, double obj_factor, const Eigen::VectorXd& lambda,
                                         Eigen::MatrixXd& H) {
  if (x.size() != impl_->nvar || lambda.size() != impl_->ncon)
    throw Error("approach problem: structured_hessian needs x of " + std::to_string(impl_->nvar) + " and lambda of " +
                    std::to_string(impl_->ncon) + " entries, got " + std::to_string(x.size()) + " and " +
                    std::to_string(lambda.size()),
                ErrorKind::Usage);
  impl_->structured_hessian(workspace_->data(), x, obj_factor, lambda, H);
  return H.allFinite();
}

Eigen::MatrixXd ApproachProblem::control_points(const Eigen::VectorXd& x) const {
  return impl_->control_points(x);
}

dynamics::SE3 ApproachProblem::pregrasp_pose(double t) const {
  const TargetState s0 = target_initial_state(impl_->scenario, impl_->omega_T0);
  return impl_->pregrasp(dynamics::propagate_target(impl_->models.target, s0, t));
}

ApproachTrajectory ApproachProblem::trajectory(const Eigen::VectorXd& x) const& {
  return ApproachTrajectory(*this, x);
}

std::vector<ApproachSample> ApproachProblem::sample(const Eigen::VectorXd& x, const std::vector<double>& times) const {
  return trajectory(x).sample(times);
}

ApproachTrajectory::ApproachTrajectory(const ApproachProblem& problem, const Eigen::VectorXd& x)
    : problem_(&problem), x_(x) {
  const ApproachProblem::Impl& m = *problem.impl_;
  C_ = m.control_points(x);
  detail::Evaluators ev(m.models.chaser, m.models.end_effector_frame);
  Eigen::VectorXd q, qd, qdd;
  // The same midpoint rule as evaluate() (Impl::integrate_base), every node kept.
  auto rate = [&](const Eigen::Matrix3d&, const Eigen::MatrixXd*, Eigen::MatrixXd*) { return ev.base_rate(q, qd); };
  Eigen::Matrix3d R = m.scenario.H_IB0.R;
  R_node_.reserve(static_cast<size_t>(m.steps) + 1);
  R_node_.push_back(R);
  for (int k = 0; k < m.steps; ++k) {
    m.joint_state(C_, (k + 0.5) * m.h, q, qd, qdd);
    so3::midpoint_step(R, nullptr, m.h, false, rate);
    R_node_.push_back(R);
  }
}

double ApproachTrajectory::duration() const {
  return problem_->duration();
}

std::vector<ApproachSample> ApproachTrajectory::sample(const std::vector<double>& times) const {
  const ApproachProblem::Impl& m = *problem_->impl_;
  detail::Evaluators ev(m.models.chaser, m.models.end_effector_frame);  // this call's scratch
  const TargetState s0 = target_initial_state(m.scenario, m.omega_T0);
  Eigen::VectorXd q, qd, qdd;
  auto rate = [&](const Eigen::Matrix3d&, const Eigen::MatrixXd*, Eigen::MatrixXd*) { return ev.base_rate(q, qd); };
  std::vector<ApproachSample> out;
  out.reserve(times.size());
  // The Target from the previous sample on when the times ascend (from s0 otherwise): one
  // propagation over the phase instead of one from 0 per sample.
  TargetState tgt = s0;
  double t_tgt = 0.0;
  for (double t : times) {
    if (!(t >= -1e-9 && t <= m.T + 1e-9))
      throw Error("approach problem: sample time " + std::to_string(t) + " s is outside the phase [0, " +
                      std::to_string(m.T) + "] s",
                  ErrorKind::Usage);
    t = std::clamp(t, 0.0, m.T);
    // The last node at or before t (within 1e-12 s), then a partial midpoint step to t.
    const int k = std::clamp(static_cast<int>(std::floor((t + 1e-12) / m.h)), 0, m.steps);
    Eigen::Matrix3d R = R_node_[static_cast<size_t>(k)];
    const double rest = t - k * m.h;
    if (rest > 1e-12) {
      m.joint_state(C_, k * m.h + 0.5 * rest, q, qd, qdd);
      so3::midpoint_step(R, nullptr, rest, false, rate);
    }
    ApproachSample smp;
    smp.t = t;
    m.joint_state(C_, t, smp.q, smp.qd, smp.qdd);
    if (t < t_tgt) {
      tgt = s0;
      t_tgt = 0.0;
    }
    tgt = dynamics::propagate_target(m.models.target, tgt, t - t_tgt);
    t_tgt = t;
    detail::PointOutputs po;
    ev.point_outputs(R, m.c0, smp.q, smp.qd, smp.qdd, tgt, m.scenario.planner.pitch_mid, m.pregrasp(tgt), nullptr, po);
    smp.tau = po.tau;
    smp.H_IB = po.H_IB;
    smp.H_IE = po.H_IE;
    smp.ee_twist = po.ee_twist;
    smp.H_IT = tgt.H_IT;
    dynamics::target_frame_motion(m.models.target, tgt, m.models.grasp_frame, smp.H_IG, smp.grasp_twist);
    smp.pitch = po.pitch;
    smp.depth = po.depth;
    smp.pixel_vx = po.pixel_vx;
    smp.pixel_vy = po.pixel_vy;
    out.push_back(smp);
  }
  return out;
}

}  // namespace tumblegrasp::planner
