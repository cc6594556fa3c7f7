#pragma once
/// \file
/// The constant description of a free-floating multibody system (pinocchio-style Model/Data split).
///
/// Structure: body 0 is the floating base B (the chaser bus), attached to the inertial frame I by
/// a 6-DOF free joint that the code adds (it is not in the URDF). Every other body is attached to
/// its parent by one revolute or prismatic joint. URDF links connected by fixed joints are merged
/// into their movable ancestor; every URDF link stays available as a `Frame`.
///
/// Generalized coordinates: the base pose `H_IB` plus the joint positions `q` (n). Generalized
/// velocity `nu = [v_b; w_b; qd]` (6 + n): `v_b` is the velocity of B's origin and `w_b` the
/// angular velocity of B, both expressed in I; `qd` the joint rates (rad/s or m/s).
/// Generalized forces are `[f_b; n_b; tau]`: the force on B and the moment about B's origin, in I,
/// then the joint torques/forces.

#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/dynamics/spatial.hpp"

namespace tumblegrasp::dynamics {

enum class JointType { Revolute, Prismatic };

/// A named frame rigidly attached to a body (every URDF link is one; so are added payload frames).
template <typename S>
struct FrameTpl {
  std::string name;
  int body = 0;         ///< index of the body it is fixed to
  SE3Tpl<S> placement;  ///< pose of the frame in the body frame
};

/// Shape of a URDF `<collision>` element.
enum class GeometryType { Box, Cylinder, Sphere, Mesh };

/// One URDF `<collision>` element, kept as data (the dynamics never use it; the collision
/// component builds its distance queries from it).
struct CollisionGeometry {
  std::string source;        ///< the file (or text source) it was read from, for error messages
  std::string link;          ///< URDF link that carries it
  std::string parent_link;   ///< URDF parent link of `link` ("" for the root): adjacency
  std::string name;          ///< the element's `name` attribute; "" if none
  int index = 0;             ///< position among the link's `<collision>` elements
  int body = 0;              ///< body the link is fixed to
  SE3Tpl<double> placement;  ///< pose of the geometry in the body frame
  GeometryType type = GeometryType::Box;
  /// Box: full side lengths x, y, z (m). Cylinder (axis z): radius, length, 0. Sphere: radius, 0, 0.
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  std::string mesh_filename;  ///< Mesh only, as written in the URDF
};

/// Inertial parameters of one rigid body in its own frame.
template <typename S>
struct BodyInertiaTpl {
  S mass = S(0);                            ///< kg
  Vector3<S> com = Vector3<S>::Zero();      ///< centre of mass in the body frame (m)
  Matrix3<S> inertia = Matrix3<S>::Zero();  ///< rotational inertia about the CoM, body axes (kg m^2)

  template <typename T>
  BodyInertiaTpl<T> cast() const {
    return {T(mass), com.template cast<T>(), inertia.template cast<T>()};
  }
};

/// Combines two bodies expressed in one frame (parallel-axis theorem).
template <typename S>
BodyInertiaTpl<S> combine(const BodyInertiaTpl<S>& a, const BodyInertiaTpl<S>& b) {
  BodyInertiaTpl<S> r;
  r.mass = a.mass + b.mass;
  if (r.mass <= S(0)) return r;
  r.com = (a.mass * a.com + b.mass * b.com) / r.mass;
  auto shift = [&](const BodyInertiaTpl<S>& x) {
    const Vector3<S> d = x.com - r.com;
    return Matrix3<S>(x.inertia + x.mass * (d.dot(d) * Matrix3<S>::Identity() - d * d.transpose()));
  };
  r.inertia = shift(a) + shift(b);
  return r;
}

/// Expresses a body given in frame c in frame a, where `H_ac` is the pose of c in a.
template <typename S>
BodyInertiaTpl<S> transform(const SE3Tpl<S>& H_ac, const BodyInertiaTpl<S>& body_c) {
  return {body_c.mass, H_ac.act(body_c.com), H_ac.R * body_c.inertia * H_ac.R.transpose()};
}

template <typename S>
struct ModelTpl {
  std::string name;
  int n_joints = 0;  ///< n: number of 1-DOF joints (7 for the chaser arm)
  int n_bodies = 1;  ///< 1 + n (body 0 is the base)

  // Per body i (index 0 = base). For i >= 1, parent[i] < i (topological order).
  std::vector<int> parent;
  std::vector<std::string> body_names;
  std::vector<BodyInertiaTpl<S>> bodies;

  // Per joint j = i - 1 (joint j moves body i; velocity index 6 + j).
  std::vector<std::string> joint_names;
  std::vector<JointType> joint_type;
  std::vector<SE3Tpl<S>> joint_placement;  ///< pose of body i's frame in its parent's at q_j = 0
  std::vector<Vector3<S>> joint_axis;      ///< unit axis in body i's frame

  // Limits (always double: they are data, not differentiated).
  Eigen::VectorXd q_min, q_max;  ///< rad or m
  Eigen::VectorXd qd_max;        ///< rad/s or m/s (symmetric bound)
  Eigen::VectorXd tau_max;       ///< N m or N (symmetric bound)

  std::vector<FrameTpl<S>> frames;
  /// Every URDF `<collision>` element, in URDF link order (data only; see CollisionGeometry).
  std::vector<CollisionGeometry> collisions;

  int nv() const { return 6 + n_joints; }

  /// Index of the frame called `frame_name`; throws `Error` naming the model and the frames it has.
  int frame_id(std::string_view frame_name) const {
    for (size_t k = 0; k < frames.size(); ++k)
      if (frames[k].name == frame_name) return static_cast<int>(k);
    std::string known;
    for (const auto& f : frames) known += (known.empty() ? "" : ", ") + f.name;
    throw Error("model '" + name + "': no frame named '" + std::string(frame_name) + "' (frames: " + known + ")");
  }

  /// Index of the joint called `joint_name`, -1 if none.
  int joint_id(std::string_view joint_name) const {
    for (size_t k = 0; k < joint_names.size(); ++k)
      if (joint_names[k] == joint_name) return static_cast<int>(k);
    return -1;
  }

  /// Total mass (kg).
  S total_mass() const {
    S m(0);
    for (const auto& b : bodies) m += b.mass;
    return m;
  }

  /// The same model with another scalar type (e.g. an automatic-differentiation scalar).
  template <typename T>
  ModelTpl<T> cast() const {
    ModelTpl<T> r;
    r.name = name;
    r.n_joints = n_joints;
    r.n_bodies = n_bodies;
    r.parent = parent;
    r.body_names = body_names;
    r.joint_names = joint_names;
    r.joint_type = joint_type;
    r.q_min = q_min;
    r.q_max = q_max;
    r.qd_max = qd_max;
    r.tau_max = tau_max;
    for (const auto& b : bodies) r.bodies.push_back(b.template cast<T>());
    for (const auto& X : joint_placement) r.joint_placement.push_back(X.template cast<T>());
    for (const auto& a : joint_axis) r.joint_axis.push_back(a.template cast<T>());
    for (const auto& f : frames) r.frames.push_back({f.name, f.body, f.placement.template cast<T>()});
    r.collisions = collisions;
    return r;
  }
};

using Model = ModelTpl<double>;
using Frame = FrameTpl<double>;
using BodyInertia = BodyInertiaTpl<double>;

/// Checks that a body's inertia is physical: mass > 0, symmetric, positive definite rotational
/// inertia satisfying the triangle inequalities (each principal moment <= sum of the other two).
/// Throws `Error` naming `where` and the offending values. Tolerance is relative (1e-9).
void check_physical(const BodyInertia& body, const std::string& where);

/// Checks a whole model: sizes consistent, axes unit, topological order, limits ordered, every
/// body physical. Throws `Error` naming the field.
void validate(const Model& model);

}  // namespace tumblegrasp::dynamics
