// The approach NLP's initial guesses: IK configurations at the pre-grasp pose (clamped damped least
// squares from several seeds, distinct branches first), blended into spline parameters; paths and
// perturbations for the global search.
#include "approach_impl.hpp"

namespace tumblegrasp::planner {

namespace {

using detail::splitmix_uniform;

// Damped least squares on the fixed-base Jacobian towards the pose P, clamped to [lo, hi] after every
// step; returns the final pose error norm (position m + rotation rad).
double clamped_ik(const dynamics::Model& model, dynamics::Data& d, const SE3& H_IB, int ee, const SE3& P,
                  const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, Eigen::VectorXd& q) {
  const int n = model.n_joints;
  double err = INFINITY;
  for (int it = 0; it < 500; ++it) {
    dynamics::forward_kinematics(model, d, H_IB, q);
    const SE3& E = d.frame_pose[static_cast<size_t>(ee)];
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = P.p - E.p;
    const Eigen::AngleAxisd aa(P.R * E.R.transpose());
    e.tail<3>() = aa.axis() * aa.angle();
    err = e.norm();
    if (err < 1e-10) break;
    dynamics::frame_jacobian(model, d, ee);
    const Eigen::MatrixXd J = d.J.rightCols(n);
    const double lambda = 0.05;
    const Eigen::Matrix<double, 6, 6> A = J * J.transpose() + lambda * lambda * Eigen::Matrix<double, 6, 6>::Identity();
    Eigen::VectorXd dq = J.transpose() * A.ldlt().solve(e);
    const double step = dq.cwiseAbs().maxCoeff();
    if (step > 0.2) dq *= 0.2 / step;
    q = (q + dq).cwiseMax(lo).cwiseMin(hi);
  }
  return err;
}

}  // namespace

Eigen::VectorXd ApproachProblem::initial_guess() const {
  return initial_guesses(1).front();
}

std::vector<Eigen::VectorXd> ApproachProblem::pregrasp_configurations(int count) const {
  const Impl& m = *impl_;
  const dynamics::Model& model = m.models.chaser;
  const SE3 P = pregrasp_pose(m.T);
  dynamics::Data d(model);
  const int ee = m.models.end_effector_frame;
  // IK of the pre-grasp pose at t_f1 with the base held at its initial pose, from q_in and from
  // deterministic pseudo-random starts within the limits (splitmix64 of the scenario seed, so the
  // guesses are the same on every platform): a start from q_in alone often ends on a joint limit
  // when the branch it follows leaves the range. The converged solutions, nearest q_in first, one
  // per configuration (closer than kDistinct rad to an earlier one: the same), are the end points.
  std::uint64_t state = m.scenario.planner.seed;
  auto uniform = [&state]() { return splitmix_uniform(state); };
  constexpr int kStarts = 24;
  constexpr double kConverged = 1e-8;
  constexpr double kDistinct = 0.1;
  struct Candidate {
    Eigen::VectorXd q;
    double err, dist;
  };
  std::vector<Candidate> all;
  for (int start = 0; start <= kStarts; ++start) {
    Eigen::VectorXd q = m.scenario.q_init;
    if (start > 0)
      for (int j = 0; j < m.n; ++j) q[j] = m.limits.q_lo[j] + uniform() * (m.limits.q_hi[j] - m.limits.q_lo[j]);
    const double err = clamped_ik(model, d, m.scenario.H_IB0, ee, P, m.limits.q_lo, m.limits.q_hi, q);
    all.push_back({q, err, (q - m.scenario.q_init).norm()});
  }
  // Converged ones first, nearest q_in first; without any, the least error (stable: start order
  // breaks ties).
  const bool any = std::any_of(all.begin(), all.end(), [&](const Candidate& c) { return c.err < kConverged; });
  std::stable_sort(all.begin(), all.end(), [&](const Candidate& a, const Candidate& b) {
    const bool ca = a.err < kConverged, cb = b.err < kConverged;
    if (ca != cb) return ca;
    return ca ? a.dist < b.dist : a.err < b.err;
  });
  std::vector<Eigen::VectorXd> ends;
  for (const Candidate& c : all) {
    if (static_cast<int>(ends.size()) >= std::max(1, count)) break;
    if (any && !(c.err < kConverged)) break;
    if (std::any_of(ends.begin(), ends.end(), [&](const Eigen::VectorXd& e) { return (e - c.q).norm() < kDistinct; }))
      continue;
    ends.push_back(c.q);
  }
  return ends;
}

Eigen::VectorXd ApproachProblem::blend_to(const Eigen::VectorXd& q_end, const Eigen::VectorXd& bump) const {
  const Impl& m = *impl_;
  // Smooth blend q_in -> q_f with zero start velocity, sampled at the Greville abscissae, plus
  // bump * sin(pi u) (zero at both ends), clamped to the margin-tightened limits.
  Eigen::VectorXd x(m.nvar);
  for (int l = 0; l < m.nb; ++l) {
    const double u = m.basis.greville_fraction(l + 2);
    const double s = u * u * (3.0 - 2.0 * u);
    Eigen::VectorXd c = m.scenario.q_init + s * (q_end - m.scenario.q_init);
    if (bump.size() == m.n) c += std::sin(M_PI * u) * bump;
    for (int j = 0; j < m.n; ++j) x[j * m.nb + l] = std::clamp(c[j], m.limits.q_lo[j], m.limits.q_hi[j]);
  }
  return x;
}

Eigen::VectorXd ApproachProblem::follow_path(const std::vector<Eigen::VectorXd>& waypoints) const {
  const Impl& m = *impl_;
  if (waypoints.empty() ||
      std::any_of(waypoints.begin(), waypoints.end(), [&](const Eigen::VectorXd& w) { return w.size() != m.n; }))
    throw Error("approach problem: follow_path needs waypoints of " + std::to_string(m.n) + " joints",
                ErrorKind::Usage);
  std::vector<double> s{0.0};
  for (size_t i = 1; i < waypoints.size(); ++i) s.push_back(s.back() + (waypoints[i] - waypoints[i - 1]).norm());
  const double L = s.back();
  Eigen::VectorXd x(m.nvar);
  for (int l = 0; l < m.nb; ++l) {
    const double u = m.basis.greville_fraction(l + 2);
    const double at = L * u * u * (3.0 - 2.0 * u);
    size_t k = 1;
    while (k + 1 < s.size() && s[k] < at) ++k;
    // Constructed, not reassigned: GCC 12 reports a false -Wuse-after-free on a reassignment here.
    const bool between = waypoints.size() > 1 && s[k] > s[k - 1];
    const double f = between ? std::clamp((at - s[k - 1]) / (s[k] - s[k - 1]), 0.0, 1.0) : 0.0;
    const Eigen::VectorXd c =
        between ? Eigen::VectorXd(waypoints[k - 1] + f * (waypoints[k] - waypoints[k - 1])) : waypoints.back();
    for (int j = 0; j < m.n; ++j) x[j * m.nb + l] = std::clamp(c[j], m.limits.q_lo[j], m.limits.q_hi[j]);
  }
  return x;
}

Eigen::VectorXd ApproachProblem::perturbed_guess(const Eigen::VectorXd& q_end, double scale, std::uint64_t& rng) const {
  const Impl& m = *impl_;
  // Normal deviates by Box-Muller from the splitmix64 stream.
  auto normal = [&rng]() {
    const double u1 = 1.0 - splitmix_uniform(rng), u2 = splitmix_uniform(rng);
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  };
  Eigen::VectorXd end = q_end, bump(m.n);
  for (int j = 0; j < m.n; ++j)
    end[j] = std::clamp(q_end[j] + 0.5 * scale * normal(), m.limits.q_lo[j], m.limits.q_hi[j]);
  for (int j = 0; j < m.n; ++j) bump[j] = scale * normal();
  return blend_to(end, bump);
}

std::vector<Eigen::VectorXd> ApproachProblem::initial_guesses(int count) const {
  std::vector<Eigen::VectorXd> guesses;
  for (const Eigen::VectorXd& q : pregrasp_configurations(count)) guesses.push_back(blend_to(q));
  return guesses;
}

}  // namespace tumblegrasp::planner
