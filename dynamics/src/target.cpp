#include "tumblegrasp/dynamics/target.hpp"

#include <cmath>

#include "tumblegrasp/dynamics/urdf.hpp"

namespace tumblegrasp::dynamics {

int TargetModel::frame_id(const std::string& frame_name) const {
  for (size_t k = 0; k < frames.size(); ++k)
    if (frames[k].name == frame_name) return static_cast<int>(k);
  std::string known;
  for (const auto& f : frames) known += (known.empty() ? "" : ", ") + f.name;
  throw Error("target '" + name + "': no frame named '" + frame_name + "' (frames: " + known + ")");
}

BodyInertia TargetModel::body() const {
  return {mass, Eigen::Vector3d::Zero(), principal_inertia.asDiagonal()};
}

TargetModel target_from_model(const Model& model, const std::string& source) {
  if (model.n_joints != 0) {
    throw Error(source + ": the Target must be one rigid body (fixed joints only), found " +
                std::to_string(model.n_joints) + " movable joint(s) (first: '" + model.joint_names[0] + "')");
  }
  const BodyInertia& b = model.bodies[0];
  const double scale = b.inertia.diagonal().cwiseAbs().maxCoeff();
  if (b.com.norm() > 1e-9) {
    throw Error(source + ": root link '" + model.body_names[0] +
                "' must be the Target frame T at its centre of mass; the merged CoM is at (" +
                std::to_string(b.com.x()) + ", " + std::to_string(b.com.y()) + ", " + std::to_string(b.com.z()) +
                ") m, expected (0, 0, 0)");
  }
  const Eigen::Matrix3d off = b.inertia - Eigen::Matrix3d(b.inertia.diagonal().asDiagonal());
  if (off.cwiseAbs().maxCoeff() > 1e-9 * scale) {
    throw Error(source + ": root link '" + model.body_names[0] +
                "' axes must be the Target's principal axes: the merged inertia has off-diagonal "
                "terms (largest " +
                std::to_string(off.cwiseAbs().maxCoeff()) + " kg m^2), expected a diagonal tensor");
  }
  TargetModel t;
  t.name = model.name;
  t.mass = b.mass;
  t.principal_inertia = b.inertia.diagonal();
  t.frames = model.frames;
  t.collisions = model.collisions;
  return t;
}

TargetModel load_target_urdf(const std::string& path) {
  return target_from_model(load_urdf_file(path), path);
}

Eigen::Vector3d euler_rhs(const Eigen::Vector3d& I, const Eigen::Vector3d& w) {
  return (-(w.cross(I.cwiseProduct(w)))).cwiseQuotient(I);
}

Eigen::Vector3d scaled_euler_parameters(const Eigen::Vector3d& I) {
  return {(I.y() - I.z()) / I.x(), (I.z() - I.x()) / I.y(), (I.x() - I.y()) / I.z()};
}

Eigen::Vector3d scaled_euler_rhs(const Eigen::Vector3d& p, const Eigen::Vector3d& w) {
  return {p.x() * w.y() * w.z(), p.y() * w.x() * w.z(), p.z() * w.x() * w.y()};
}

namespace {
using Vec7 = Eigen::Matrix<double, 7, 1>;  // [q_w, q_x, q_y, q_z, w_x, w_y, w_z]

Vec7 rotational_rhs(const Eigen::Vector3d& I, const Vec7& y) {
  const Eigen::Quaterniond q(y[0], y[1], y[2], y[3]);
  const Eigen::Vector3d w = y.tail<3>();
  // dq/dt = q * [0, w] / 2 for the body-frame angular velocity.
  const Eigen::Quaterniond dq = q * Eigen::Quaterniond(0.0, w.x(), w.y(), w.z());
  Vec7 d;
  d << 0.5 * dq.w(), 0.5 * dq.x(), 0.5 * dq.y(), 0.5 * dq.z(), euler_rhs(I, w);
  return d;
}
}  // namespace

TargetState propagate_target(const TargetModel& target, const TargetState& initial, double t, double max_step) {
  if (!(t >= 0.0) || !std::isfinite(t)) throw Error("propagate_target: time must be finite and >= 0");
  if (!(max_step > 0.0)) throw Error("propagate_target: max_step must be > 0");
  TargetState s = initial;
  s.H_IT.p = initial.H_IT.p + initial.v_com * t;
  if (t == 0.0) return s;
  const Eigen::Quaterniond q0(initial.H_IT.R);
  Vec7 y;
  y << q0.w(), q0.x(), q0.y(), q0.z(), initial.omega_T;
  const long steps = static_cast<long>(std::ceil(t / max_step));
  const double h = t / static_cast<double>(steps);
  const Eigen::Vector3d& I = target.principal_inertia;
  for (long k = 0; k < steps; ++k) {
    const Vec7 k1 = rotational_rhs(I, y);
    const Vec7 k2 = rotational_rhs(I, y + 0.5 * h * k1);
    const Vec7 k3 = rotational_rhs(I, y + 0.5 * h * k2);
    const Vec7 k4 = rotational_rhs(I, y + h * k3);
    y += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    y.head<4>().normalize();
  }
  s.H_IT.R = Eigen::Quaterniond(y[0], y[1], y[2], y[3]).toRotationMatrix();
  s.omega_T = y.tail<3>();
  return s;
}

void target_frame_motion(const TargetModel& target, const TargetState& state, int frame_id, SE3& H_I_frame,
                         Eigen::Matrix<double, 6, 1>& twist_I) {
  const Frame& f = target.frames.at(static_cast<size_t>(frame_id));
  H_I_frame = state.H_IT * f.placement;
  const Eigen::Vector3d w_I = state.H_IT.R * state.omega_T;
  twist_I.head<3>() = state.v_com + w_I.cross(H_I_frame.p - state.H_IT.p);
  twist_I.tail<3>() = w_I;
}

Eigen::Vector3d target_angular_momentum(const TargetModel& target, const TargetState& state) {
  return state.H_IT.R * target.principal_inertia.cwiseProduct(state.omega_T);
}

double target_rotational_energy(const TargetModel& target, const TargetState& state) {
  return 0.5 * state.omega_T.dot(target.principal_inertia.cwiseProduct(state.omega_T));
}

}  // namespace tumblegrasp::dynamics
