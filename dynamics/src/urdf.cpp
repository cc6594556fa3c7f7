#include "tumblegrasp/dynamics/urdf.hpp"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <mutex>
#include <sstream>

namespace tumblegrasp::dynamics {

namespace {

// urdfdom reports parse errors through console_bridge; collect them so our exception carries the
// parser's own explanation instead of a line on stderr.
class CollectingHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) messages += (messages.empty() ? "" : "; ") + text;
  }
  std::string messages;
};

std::mutex& parser_mutex() {
  static std::mutex m;
  return m;
}

SE3 to_se3(const urdf::Pose& pose) {
  Eigen::Quaterniond q(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z);
  return SE3(q.normalized().toRotationMatrix(), Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z));
}

struct Builder {
  std::string source;
  Model model;

  std::string link_where(const urdf::Link& link) const { return source + ": link '" + link.name + "'"; }

  void add_link_inertia(const urdf::Link& link, int body, const SE3& H_body_link) {
    if (!link.inertial) return;
    const urdf::Inertial& in = *link.inertial;
    BodyInertia b;
    b.mass = in.mass;
    const SE3 H_link_com = to_se3(in.origin);
    Eigen::Matrix3d I;
    I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
    b.com = H_link_com.p;
    b.inertia = H_link_com.R * I * H_link_com.R.transpose();
    check_physical(b, link_where(link) + " <inertial>");
    model.bodies[body] = model.bodies[body].mass > 0.0 ? combine(model.bodies[body], transform(H_body_link, b))
                                                       : transform(H_body_link, b);
  }

  void add_link_collisions(const urdf::Link& link, int body, const SE3& H_body_link) {
    int index = 0;
    for (const auto& c : link.collision_array) {
      if (!c || !c->geometry) continue;
      CollisionGeometry g;
      g.source = source;
      g.link = link.name;
      if (const auto parent = link.getParent()) g.parent_link = parent->name;
      g.name = c->name;
      g.index = index++;
      g.body = body;
      g.placement = H_body_link * to_se3(c->origin);
      switch (c->geometry->type) {
        case urdf::Geometry::BOX: {
          const auto& b = static_cast<const urdf::Box&>(*c->geometry);
          g.type = GeometryType::Box;
          g.size = Eigen::Vector3d(b.dim.x, b.dim.y, b.dim.z);
          break;
        }
        case urdf::Geometry::CYLINDER: {
          const auto& y = static_cast<const urdf::Cylinder&>(*c->geometry);
          g.type = GeometryType::Cylinder;
          g.size = Eigen::Vector3d(y.radius, y.length, 0.0);
          break;
        }
        case urdf::Geometry::SPHERE:
          g.type = GeometryType::Sphere;
          g.size = Eigen::Vector3d(static_cast<const urdf::Sphere&>(*c->geometry).radius, 0.0, 0.0);
          break;
        case urdf::Geometry::MESH:
          g.type = GeometryType::Mesh;
          g.mesh_filename = static_cast<const urdf::Mesh&>(*c->geometry).filename;
          break;
        default:
          throw Error(link_where(link) + " <collision> " + std::to_string(g.index) +
                      ": unknown geometry type (use box, cylinder, sphere or mesh)");
      }
      model.collisions.push_back(std::move(g));
    }
  }

  void visit(const urdf::Link& link, int body, const SE3& H_body_link) {
    model.frames.push_back({link.name, body, H_body_link});
    add_link_inertia(link, body, H_body_link);
    add_link_collisions(link, body, H_body_link);
    for (const auto& joint_ptr : link.child_joints) {
      const urdf::Joint& joint = *joint_ptr;
      const std::string jwhere = source + ": joint '" + joint.name + "'";
      const urdf::LinkConstSharedPtr child_ptr = [&] {
        for (const auto& c : link.child_links)
          if (c->name == joint.child_link_name) return urdf::LinkConstSharedPtr(c);
        return urdf::LinkConstSharedPtr();
      }();
      if (!child_ptr) throw Error(jwhere + ": child link '" + joint.child_link_name + "' not found");
      if (joint.mimic) throw Error(jwhere + ": <mimic> joints are not supported (each joint must be independent)");
      const SE3 X = H_body_link * to_se3(joint.parent_to_joint_origin_transform);
      switch (joint.type) {
        case urdf::Joint::FIXED: visit(*child_ptr, body, X); break;
        case urdf::Joint::REVOLUTE:
        case urdf::Joint::CONTINUOUS:
        case urdf::Joint::PRISMATIC: {
          Eigen::Vector3d axis(joint.axis.x, joint.axis.y, joint.axis.z);
          if (!(axis.norm() > 1e-12)) throw Error(jwhere + ": <axis xyz> must be a non-zero vector");
          axis.normalize();
          const int child = model.n_bodies++;
          const int j = model.n_joints++;
          model.parent.push_back(body);
          model.body_names.push_back(child_ptr->name);
          model.bodies.emplace_back();
          model.joint_names.push_back(joint.name);
          model.joint_type.push_back(joint.type == urdf::Joint::PRISMATIC ? JointType::Prismatic : JointType::Revolute);
          model.joint_placement.push_back(X);
          model.joint_axis.push_back(axis);
          const double inf = std::numeric_limits<double>::infinity();
          double lo = -inf, hi = inf, vel = inf, eff = inf;
          if (joint.limits) {
            if (joint.type != urdf::Joint::CONTINUOUS) {
              lo = joint.limits->lower;
              hi = joint.limits->upper;
            }
            if (joint.limits->velocity > 0) vel = joint.limits->velocity;
            if (joint.limits->effort > 0) eff = joint.limits->effort;
          }
          if (!(lo < hi) && joint.type != urdf::Joint::CONTINUOUS) {
            std::ostringstream s;
            s << jwhere << ": <limit lower upper> must satisfy lower < upper, got lower = " << lo << ", upper = " << hi;
            throw Error(s.str());
          }
          auto grow = [&](Eigen::VectorXd& v, double x) {
            v.conservativeResize(j + 1);
            v[j] = x;
          };
          grow(model.q_min, lo);
          grow(model.q_max, hi);
          grow(model.qd_max, vel);
          grow(model.tau_max, eff);
          visit(*child_ptr, child, SE3::Identity());
          if (!(model.bodies[child].mass > 0.0)) {
            throw Error(jwhere + ": moves link '" + child_ptr->name +
                        "' and everything fixed to it, which has no mass; a massless moving body "
                        "makes the mass matrix singular (give the link an <inertial>)");
          }
          break;
        }
        case urdf::Joint::FLOATING:
          throw Error(jwhere +
                      ": type 'floating' is not supported: the free-floating base is "
                      "added in code; the URDF root link must be the base itself");
        case urdf::Joint::PLANAR:
          throw Error(jwhere +
                      ": type 'planar' is not supported (use revolute, continuous, "
                      "prismatic or fixed)");
        default: throw Error(jwhere + ": unknown joint type (use revolute, continuous, prismatic or fixed)");
      }
    }
  }
};

}  // namespace

Model load_urdf_string(const std::string& xml, const std::string& source_name) {
  urdf::ModelInterfaceSharedPtr urdf_model;
  std::string messages;
  {
    std::lock_guard<std::mutex> lock(parser_mutex());
    CollectingHandler handler;
    console_bridge::useOutputHandler(&handler);
    try {
      urdf_model = urdf::parseURDF(xml);
    } catch (const std::exception& e) {
      handler.messages += std::string(handler.messages.empty() ? "" : "; ") + e.what();
      urdf_model.reset();
    }
    console_bridge::restorePreviousOutputHandler();
    messages = handler.messages;
  }
  if (!urdf_model) {
    throw Error(source_name + ": not a valid URDF" + (messages.empty() ? std::string() : " (" + messages + ")"));
  }
  const urdf::LinkConstSharedPtr root = urdf_model->getRoot();
  if (!root) throw Error(source_name + ": URDF has no root link");

  Builder b;
  b.source = source_name;
  b.model.name = urdf_model->getName();
  b.model.parent = {-1};
  b.model.body_names = {root->name};
  b.model.bodies.emplace_back();
  b.visit(*root, 0, SE3::Identity());
  if (!(b.model.bodies[0].mass > 0.0)) {
    throw Error(source_name + ": root link '" + root->name +
                "' is the free-floating base and must carry its real <inertial> (mass and "
                "inertia); a 'world' link or floating joint is not expected");
  }
  validate(b.model);
  return b.model;
}

Model load_urdf_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open URDF file", ErrorKind::NoInput);
  std::ostringstream ss;
  ss << in.rdbuf();
  return load_urdf_string(ss.str(), path);
}

}  // namespace tumblegrasp::dynamics
