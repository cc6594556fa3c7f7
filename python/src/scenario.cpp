// tumblegrasp.Scenario: a scenario file with its models (planner::Scenario + ScenarioModels), its
// collision geometry and forward kinematics for drawing.
#include <Eigen/Geometry>

#include "bindings.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"

namespace tumblegrasp::python {
namespace {

const char* geometry_type(dynamics::GeometryType t) {
  switch (t) {
    case dynamics::GeometryType::Box: return "box";
    case dynamics::GeometryType::Cylinder: return "cylinder";
    case dynamics::GeometryType::Sphere: return "sphere";
    case dynamics::GeometryType::Mesh: return "mesh";
  }
  return "?";
}

py::list geometry_list(const ScenarioHandle& s) {
  py::list out;
  auto add = [&](const dynamics::CollisionGeometry& g, bool on_target, const std::string& body_name) {
    py::dict d;
    d["name"] = g.name.empty() ? g.link : g.name;
    d["link"] = g.link;
    d["on_target"] = on_target;
    d["body"] = on_target ? 0 : g.body;
    d["body_name"] = body_name;
    d["type"] = geometry_type(g.type);
    d["size"] = Eigen::Vector3d(g.size);
    d["position"] = Eigen::Vector3d(g.placement.p);
    d["quaternion_wxyz"] = dynamics::quaternion_wxyz(g.placement.R);
    out.append(d);
  };
  const dynamics::Model& c = s.models.chaser;
  for (const auto& g : c.collisions) add(g, false, c.body_names[static_cast<std::size_t>(g.body)]);
  for (const auto& g : s.models.target.collisions) add(g, true, s.models.target.name);
  return out;
}

Eigen::Matrix4d homogeneous(const dynamics::SE3& H) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topLeftCorner<3, 3>() = H.R;
  M.topRightCorner<3, 1>() = H.p;
  return M;
}

// Body poses H_I(body) for each row of q (n x n_joints) and base pose: (n, n_bodies, 4, 4), or
// (n_bodies, 4, 4) for one configuration given as 1-D arrays.
py::array_t<double> body_poses(const ScenarioHandle& s, const py::array_t<double, py::array::forcecast>& q,
                               const py::array_t<double, py::array::forcecast>& base_position,
                               const py::array_t<double, py::array::forcecast>& base_quaternion_wxyz) {
  const dynamics::Model& model = s.models.chaser;
  const bool single = q.ndim() == 1;
  const py::ssize_t n = single ? 1 : q.shape(0);
  auto check = [&](const py::array_t<double, py::array::forcecast>& a, py::ssize_t cols, const char* what) {
    const bool ok =
        single ? (a.ndim() == 1 && a.shape(0) == cols) : (a.ndim() == 2 && a.shape(0) == n && a.shape(1) == cols);
    if (!ok)
      throw py::value_error(std::string("body_poses: ") + what + ": expected shape " +
                            (single ? "(" : "(" + std::to_string(n) + ", ") + std::to_string(cols) + ")");
  };
  check(q, model.n_joints, "q");
  check(base_position, 3, "base_position");
  check(base_quaternion_wxyz, 4, "base_quaternion_wxyz");
  dynamics::Data data(model);
  std::vector<py::ssize_t> shape{n, model.n_bodies, 4, 4};
  if (single) shape.erase(shape.begin());
  py::array_t<double> out(shape);
  double* o = out.mutable_data();
  for (py::ssize_t i = 0; i < n; ++i) {
    const Eigen::Map<const Eigen::VectorXd> qi(q.data() + i * model.n_joints, model.n_joints);
    const Eigen::Vector3d p(base_position.data() + 3 * i);
    const Eigen::Vector4d w(base_quaternion_wxyz.data() + 4 * i);
    if (!qi.allFinite() || !p.allFinite() || !w.allFinite() || std::abs(w.norm() - 1.0) > 1e-6)
      throw py::value_error("body_poses: row " + std::to_string(i) +
                            ": expected finite values and a unit quaternion [w, x, y, z]");
    dynamics::forward_kinematics(model, data, dynamics::se3_from_position_quaternion_wxyz(p, w), qi);
    for (int b = 0; b < model.n_bodies; ++b) {
      const Eigen::Matrix4d M = homogeneous(data.body_pose[static_cast<std::size_t>(b)]);
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) *o++ = M(r, c);
    }
  }
  return out;
}

py::list grid_list(const planner::Scenario& sc) {
  py::list out;
  for (const planner::GridAxis& a : sc.grid)
    out.append(py::dict(py::arg("lower") = a.lower, py::arg("upper") = a.upper, py::arg("count") = a.count));
  return out;
}

// Scenario's frames, placements and the geometry and pose queries.
void def_scenario_frames(py::class_<ScenarioHandle, std::shared_ptr<ScenarioHandle>>& c) {
  using S = ScenarioHandle;
  c.def_property_readonly(
       "initial_base_pose", [](const S& s) { return pose_dict(s.scenario.H_IB0); }, "H_IB at t = 0.")
      .def_property_readonly(
          "initial_target_pose", [](const S& s) { return pose_dict(s.scenario.H_IT0); }, "H_IT at t = 0.")
      .def_property_readonly("end_effector_frame", [](const S& s) { return s.scenario.end_effector_frame; })
      .def_property_readonly("grasp_frame", [](const S& s) { return s.scenario.grasp_frame; })
      .def_property_readonly(
          "end_effector_placement",
          [](const S& s) {
            const auto& f = s.models.chaser.frames[static_cast<std::size_t>(s.models.end_effector_frame)];
            py::dict d = pose_dict(f.placement);
            d["body"] = f.body;
            return d;
          },
          "E in its body's frame: position, quaternion_wxyz, body index.")
      .def_property_readonly(
          "grasp_placement",
          [](const S& s) {
            return pose_dict(s.models.target.frames[static_cast<std::size_t>(s.models.grasp_frame)].placement);
          },
          "H_TG: the grasp frame G in T.")
      .def("geometry", &geometry_list,
           "The URDFs' collision shapes: list of dicts with name, link, on_target, body (chaser body index; 0 = T for "
           "the Target), type ('box': size = full side lengths; 'cylinder': radius, length along z; 'sphere': radius), "
           "and the shape's placement in its body (position m, quaternion_wxyz).")
      .def(
          "body_poses", &body_poses, py::arg("q"), py::arg("base_position"), py::arg("base_quaternion_wxyz"),
          "Chaser body poses H_I(body) as 4x4 matrices for joints q (rad) and base pose: arrays (n, n_joints), (n, 3), "
          "(n, 4) give (n, n_bodies, 4, 4); 1-D arrays give (n_bodies, 4, 4). Raises ValueError for wrong shapes, "
          "non-finite values or a quaternion that is not unit.");
}

}  // namespace

void bind_scenario(py::module_& m) {
  using S = ScenarioHandle;
  py::class_<S, std::shared_ptr<S>> cls(m, "Scenario",
                                        "A scenario (YAML/JSON file) with its chaser and Target models loaded and "
                                        "cross-checked. Units SI; angles in rad.");
  cls.def_static(
         "load", [](const std::string& path) { return std::const_pointer_cast<S>(load_scenario(path)); },
         py::arg("path"), "Reads and validates a scenario file; raises tumblegrasp.Error naming the file and field.")
      .def_static(
          "default",
          [] {
            auto h = std::make_shared<S>();
            h->scenario = planner::default_scenario();
            h->models = planner::load_models(h->scenario);
            return h;
          },
          "The bundled default scenario (compiled in).")
      .def_property_readonly("name", [](const S& s) { return s.scenario.name; })
      .def_property_readonly(
          "source", [](const S& s) { return s.scenario.source; }, "Where it was read from.")
      .def_property_readonly(
          "text", [](const S& s) { return s.scenario.text; }, "The full scenario text.")
      .def_property_readonly(
          "signature", [](const S& s) { return planner::scenario_signature(s.scenario); },
          "The signature databases store and compare.")
      .def_property_readonly("joint_names", [](const S& s) { return s.models.chaser.joint_names; })
      .def_property_readonly(
          "body_names", [](const S& s) { return s.models.chaser.body_names; },
          "Chaser bodies; body 0 is the base (bus) B.")
      .def_property_readonly(
          "q_init", [](const S& s) { return Eigen::VectorXd(s.scenario.q_init); }, "q_1in (rad).")
      .def_property_readonly(
          "q_min", [](const S& s) { return Eigen::VectorXd(s.models.chaser.q_min); }, "URDF (rad).")
      .def_property_readonly(
          "q_max", [](const S& s) { return Eigen::VectorXd(s.models.chaser.q_max); }, "URDF (rad).")
      .def_property_readonly(
          "qd_max", [](const S& s) { return Eigen::VectorXd(s.models.chaser.qd_max); }, "URDF (rad/s).")
      .def_property_readonly(
          "tau_max", [](const S& s) { return Eigen::VectorXd(s.models.chaser.tau_max); }, "URDF (N m).")
      .def_property_readonly(
          "phases",
          [](const S& s) {
            const auto& c = s.scenario;
            return py::dict(py::arg("t_f1") = c.t_approach, py::arg("t_f2") = c.t_approach + c.t_tracking,
                            py::arg("t_f3") = c.t_rigidization);
          },
          "Phase times (s): t_f1 end of approach, t_f2 end of tracking, t_f3 rigidization duration.")
      .def_property_readonly(
          "max_tumble_rate", [](const S& s) { return s.scenario.max_tumble_rate; }, "rad/s.")
      .def_property_readonly(
          "grid", [](const S& s) { return grid_list(s.scenario); },
          "Grid axes omega_x, omega_y, omega_z (rad/s): lower, upper, count; empty without a grid.");
  def_scenario_frames(cls);
}

}  // namespace tumblegrasp::python
