#include "tumblegrasp/dynamics/model.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <sstream>

namespace tumblegrasp::dynamics {

namespace {
std::string fmt3(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s.precision(6);
  s << v[0] << ", " << v[1] << ", " << v[2];
  return s.str();
}
}  // namespace

void check_physical(const BodyInertia& body, const std::string& where) {
  if (!std::isfinite(body.mass) || body.mass <= 0.0) {
    std::ostringstream s;
    s << where << ": mass must be finite and > 0 kg, got " << body.mass;
    throw Error(s.str());
  }
  if (!body.com.allFinite() || !body.inertia.allFinite())
    throw Error(where + ": centre of mass and inertia must be finite");
  const Eigen::Matrix3d& I = body.inertia;
  const double scale = std::max(I.cwiseAbs().maxCoeff(), 1e-300);
  if ((I - I.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale)
    throw Error(where + ": inertia tensor is not symmetric");
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(I);
  const Eigen::Vector3d e = es.eigenvalues();  // ascending
  if (e[0] <= 1e-12 * scale) {
    throw Error(where + ": inertia is not positive definite: principal moments " + fmt3(e) +
                " kg m^2, expected all > 0");
  }
  const double tol = 1e-9 * e.sum();
  if (e[2] > e[0] + e[1] + tol) {
    throw Error(where + ": inertia violates the triangle inequality: principal moments " + fmt3(e) +
                " kg m^2, expected the largest <= the sum of the other two");
  }
}

void validate(const Model& m) {
  const auto nb = static_cast<size_t>(m.n_bodies);
  const auto nj = static_cast<size_t>(m.n_joints);
  auto fail = [&](const std::string& what) { throw Error("model '" + m.name + "': " + what); };
  if (m.n_bodies != m.n_joints + 1) fail("n_bodies must equal n_joints + 1");
  if (m.parent.size() != nb || m.bodies.size() != nb || m.body_names.size() != nb)
    fail("per-body arrays must have n_bodies entries");
  if (m.joint_names.size() != nj || m.joint_type.size() != nj || m.joint_placement.size() != nj ||
      m.joint_axis.size() != nj)
    fail("per-joint arrays must have n_joints entries");
  if (m.q_min.size() != m.n_joints || m.q_max.size() != m.n_joints || m.qd_max.size() != m.n_joints ||
      m.tau_max.size() != m.n_joints)
    fail("limit vectors must have n_joints entries");
  if (m.parent[0] != -1) fail("body 0 (the base) must have parent -1");
  for (int i = 1; i < m.n_bodies; ++i)
    if (m.parent[i] < 0 || m.parent[i] >= i)
      fail("body '" + m.body_names[i] + "': parent index must be in [0, " + std::to_string(i) + ")");
  for (int j = 0; j < m.n_joints; ++j) {
    const std::string jn = "joint '" + m.joint_names[j] + "'";
    if (std::abs(m.joint_axis[j].norm() - 1.0) > 1e-9) fail(jn + ": axis must be a unit vector");
    if (!(m.q_min[j] <= m.q_max[j])) fail(jn + ": lower position limit exceeds upper");
    if (!(m.qd_max[j] > 0.0)) fail(jn + ": velocity limit must be > 0");
    if (!(m.tau_max[j] > 0.0)) fail(jn + ": effort limit must be > 0");
  }
  for (int i = 0; i < m.n_bodies; ++i)
    check_physical(m.bodies[i], "model '" + m.name + "': body '" + m.body_names[i] + "'");
  for (const auto& f : m.frames)
    if (f.body < 0 || f.body >= m.n_bodies) fail("frame '" + f.name + "': body index out of range");
}

}  // namespace tumblegrasp::dynamics
