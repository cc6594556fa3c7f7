// tumblegrasp.Entry (one planned maneuver: its record, its references, the replay of its motion)
// and tumblegrasp.Rigidization (the Eq. 16 synthesis started from a measured joint state).
#include <algorithm>
#include <cmath>

#include "bindings.hpp"
#include "tumblegrasp/core/error.hpp"

namespace tumblegrasp::python {
namespace {

py::dict stats_dict(const sy::SolveStats& s) {
  return py::dict(py::arg("solver_status") = s.solver_status, py::arg("iterations") = s.iterations,
                  py::arg("cost") = s.cost, py::arg("max_constraint_violation") = s.max_constraint_violation,
                  py::arg("wall_time_s") = s.wall_time_s);
}

py::dict multistart_dict(const sy::MultiStartStats& s) {
  return py::dict(py::arg("starts") = s.starts, py::arg("feasible_starts") = s.feasible_starts,
                  py::arg("best_start") = s.best_start, py::arg("distinct_minima") = s.distinct_minima,
                  py::arg("best_kind") = sy::to_string(s.best_kind));
}

py::list starts_list(const std::vector<planner::StartRecord>& starts) {
  py::list out;
  for (const planner::StartRecord& s : starts)
    out.append(py::dict(py::arg("kind") = sy::to_string(s.kind), py::arg("source") = s.source,
                        py::arg("status") = sy::to_string(s.status), py::arg("cost") = s.cost,
                        py::arg("iterations") = s.iterations, py::arg("wall_time_s") = s.wall_time_s,
                        py::arg("failure") = s.failure,
                        py::arg("failure_record") = failure_record_dict(s.failure_record)));
  return out;
}

// The columns of Entry.sample(): name -> width; a width of 0 is a 1-D column (one value per time).
struct Columns {
  std::vector<std::pair<const char*, std::size_t>> spec;
  std::vector<py::array_t<double>> arrays;
  std::vector<double*> data;  // each array's buffer, taken once (mutable_data() checks flags per call)
  Columns(std::size_t rows, bool scalar, std::vector<std::pair<const char*, std::size_t>> s) : spec(std::move(s)) {
    for (const auto& [name, width] : spec) {
      (void)name;
      if (width == 0)
        arrays.push_back(scalar ? py::array_t<double>(std::vector<py::ssize_t>{})
                                : py::array_t<double>(std::vector<py::ssize_t>{static_cast<py::ssize_t>(rows)}));
      else
        arrays.push_back(new_array(rows, width, scalar));
      data.push_back(arrays.back().mutable_data());
    }
  }
  double* row(std::size_t column, std::size_t i) const {
    return data[column] + i * std::max<std::size_t>(1, spec[column].second);
  }
  py::dict dict() const {
    py::dict d;
    for (std::size_t c = 0; c < spec.size(); ++c) d[spec[c].first] = arrays[c];
    return d;
  }
};

void put_pose(double* p, double* q, const dynamics::SE3& H) {
  const Eigen::Vector4d w = dynamics::quaternion_wxyz(H.R);
  for (int i = 0; i < 3; ++i) p[i] = H.p[i];
  for (int i = 0; i < 4; ++i) q[i] = w[i];
}

void check_time(double t, double t0, double t1, std::size_t i, bool scalar, const char* what) {
  if (!(t >= t0 && t <= t1))
    throw py::value_error(std::string(what) + ": t" + (scalar ? std::string() : "[" + std::to_string(i) + "]") + " = " +
                          std::to_string(t) + " s is outside [" + std::to_string(t0) + ", " + std::to_string(t1) +
                          "] s");
}

// Entry.sample(t): the replay (planner::ManeuverTrajectory) at every time, one C++ loop.
py::dict sample(const EntryHandle& e, py::handle t_obj) {
  bool scalar = false;
  const std::vector<double> times = read_times(t_obj, scalar, "sample: t");
  std::shared_ptr<const planner::ManeuverTrajectory> traj;
  {
    py::gil_scoped_release release;
    traj = e.slot->get(*e.scenario, *e.entry);
  }
  const std::size_t n = times.size(), nj = static_cast<std::size_t>(traj->num_joints());
  for (std::size_t i = 0; i < n; ++i) check_time(times[i], 0.0, traj->t_end(), i, scalar, "sample");
  Columns c(n, scalar,
            {{"t", 0},
             {"phase", 0},
             {"q", nj},
             {"qd", nj},
             {"base_position", 3},
             {"base_quaternion_wxyz", 4},
             {"base_twist", 6},
             {"ee_position", 3},
             {"ee_quaternion_wxyz", 4},
             {"ee_twist", 6},
             {"target_position", 3},
             {"target_quaternion_wxyz", 4},
             {"target_twist", 6},
             {"grasp_position", 3},
             {"grasp_quaternion_wxyz", 4},
             {"camera_pitch", 0},
             {"camera_depth", 0},
             {"camera_pixel_vx", 0},
             {"camera_pixel_vy", 0}});
  planner::ManeuverSample s = traj->make_sample();
  sy::ReferenceSample scratch = traj->make_scratch();
  for (std::size_t i = 0; i < n; ++i) {
    traj->sample(times[i], s, scratch);
    *c.row(0, i) = s.t;
    *c.row(1, i) = static_cast<double>(static_cast<int>(s.phase));
    std::copy(s.q.data(), s.q.data() + nj, c.row(2, i));
    std::copy(s.qd.data(), s.qd.data() + nj, c.row(3, i));
    put_pose(c.row(4, i), c.row(5, i), s.base);
    std::copy(s.base_twist.data(), s.base_twist.data() + 6, c.row(6, i));
    put_pose(c.row(7, i), c.row(8, i), s.ee);
    std::copy(s.ee_twist.data(), s.ee_twist.data() + 6, c.row(9, i));
    put_pose(c.row(10, i), c.row(11, i), s.target);
    double* tw = c.row(12, i);
    for (int k = 0; k < 3; ++k) tw[k] = s.target_com_velocity[k], tw[3 + k] = s.target_angular_velocity[k];
    put_pose(c.row(13, i), c.row(14, i), s.grasp);
    *c.row(15, i) = s.camera.pitch;
    *c.row(16, i) = s.camera.depth;
    *c.row(17, i) = s.camera.pixel_vx;
    *c.row(18, i) = s.camera.pixel_vy;
  }
  return c.dict();
}

// Entry.reference(t): the stored approach/tracking reference (E relative to G, in G) on [0, t_f2].
py::dict reference(const EntryHandle& e, py::handle t_obj) {
  bool scalar = false;
  const std::vector<double> times = read_times(t_obj, scalar, "reference: t");
  if (!sy::is_usable(e.entry->status))
    throw Error("entry " + std::to_string(e.entry->grid_index) + " is not usable; it has no references",
                ErrorKind::Data);
  const std::size_t n = times.size(), nj = static_cast<std::size_t>(e.entry->num_joints());
  for (std::size_t i = 0; i < n; ++i) check_time(times[i], 0.0, e.entry->phases.t_f2, i, scalar, "reference");
  Columns c(n, scalar,
            {{"t", 0}, {"position_ge", 3}, {"quaternion_ge_wxyz", 4}, {"twist_ge", 6}, {"q", nj}, {"qd", nj}});
  sy::ReferenceSample rs = sy::make_reference_sample(static_cast<int>(nj));
  for (std::size_t i = 0; i < n; ++i) {
    if (!sy::is_ok(e.entry->reference(times[i], rs)))
      throw Error("entry " + std::to_string(e.entry->grid_index) +
                      ": reference evaluation failed at t = " + std::to_string(times[i]),
                  ErrorKind::Data);
    *c.row(0, i) = times[i];
    std::copy(rs.position_ge.data(), rs.position_ge.data() + 3, c.row(1, i));
    std::copy(rs.quaternion_ge_wxyz.data(), rs.quaternion_ge_wxyz.data() + 4, c.row(2, i));
    std::copy(rs.twist_ge.data(), rs.twist_ge.data() + 6, c.row(3, i));
    std::copy(rs.q.data(), rs.q.data() + nj, c.row(4, i));
    std::copy(rs.qd.data(), rs.qd.data() + nj, c.row(5, i));
  }
  return c.dict();
}

// The Eq. 16 synthesis of one entry's plan from a measured joint state (tumblegrasp.Rigidization).
struct RigidizationHandle {
  std::shared_ptr<const void> owner;  // keeps the plan's entry alive
  sy::RigidizationPlan plan;
  std::unique_ptr<sy::RigidizationSynthesizer> synth;
  sy::RigidizationInput input;
  sy::Result started = sy::Result::ErrorNotStarted;
};

const char* limit_kind(sy::LimitKind k) {
  return k == sy::LimitKind::Position ? "position" : k == sy::LimitKind::Velocity ? "velocity" : "acceleration";
}

std::shared_ptr<RigidizationHandle> synthesize(const EntryHandle& e, const py::object& q0m, const py::object& qd0m,
                                               const py::object& t_ri, const py::object& clamp_margin) {
  if (!sy::is_usable(e.entry->status))
    throw Error("entry " + std::to_string(e.entry->grid_index) + " is not usable; it has no rigidization plan",
                ErrorKind::Data);
  const dynamics::Model& chaser = e.scenario->models.chaser;
  auto h = std::make_shared<RigidizationHandle>();
  h->owner = e.owner;
  h->plan = e.entry->rigidization;
  const int nj = h->plan.num_joints();
  if (q0m.is_none() != qd0m.is_none()) throw Error("synthesize: q0m and qd0m go together", ErrorKind::Usage);
  sy::RigidizationConfig cfg;
  cfg.num_joints = nj;
  cfg.max_parameters = std::max(16, h->plan.num_parameters());
  cfg.limits.q_min = chaser.q_min;
  cfg.limits.q_max = chaser.q_max;
  cfg.limits.qd_max = chaser.qd_max;
  if (!clamp_margin.is_none()) {
    cfg.clamp_to_limits = true;
    cfg.clamp_margin = py::cast<double>(clamp_margin);
  }
  h->synth = std::make_unique<sy::RigidizationSynthesizer>(cfg);
  h->input = h->synth->make_input();
  if (q0m.is_none()) {
    h->input.q0m = h->plan.q_start;
    h->input.qd0m = h->plan.qd_start;
  } else {
    // Any length: the synthesizer's validate() names a wrong size.
    const std::vector<double> q = read_vector(q0m, -1, "synthesize: q0m"),
                              qd = read_vector(qd0m, -1, "synthesize: qd0m");
    h->input.q0m = Eigen::Map<const Eigen::VectorXd>(q.data(), static_cast<Eigen::Index>(q.size()));
    h->input.qd0m = Eigen::Map<const Eigen::VectorXd>(qd.data(), static_cast<Eigen::Index>(qd.size()));
  }
  h->input.t_ri = t_ri.is_none() ? e.entry->phases.t_f2 : py::cast<double>(t_ri);
  h->synth->validate(h->plan, h->input);
  h->started = h->synth->start(h->plan, h->input);
  return h;
}

py::dict rigidization_evaluate(const RigidizationHandle& h, py::handle t_obj) {
  bool scalar = false;
  const std::vector<double> times = read_times(t_obj, scalar, "evaluate: t");
  const std::size_t n = times.size(), nj = static_cast<std::size_t>(h.synth->num_joints());
  Columns c(n, scalar, {{"t", 0}, {"q", nj}, {"qd", nj}, {"qdd", nj}});
  sy::JointState js = h.synth->make_output();
  for (std::size_t i = 0; i < n; ++i) {
    const sy::Result r = h.synth->evaluate(times[i], js);
    if (r == sy::Result::ErrorOutOfRange || r == sy::Result::ErrorInvalidInput)
      throw py::value_error("evaluate: t" + (scalar ? std::string() : "[" + std::to_string(i) + "]") + " = " +
                            std::to_string(times[i]) + " s: " + sy::to_string(r) +
                            " (the phase starts at t_ri = " + std::to_string(h.synth->start_time()) + " s)");
    if (!sy::is_ok(r) && r != sy::Result::ErrorLimitViolation)
      throw Error(std::string("evaluate: ") + sy::to_string(r), ErrorKind::Data);
    *c.row(0, i) = times[i];
    std::copy(js.q.data(), js.q.data() + nj, c.row(1, i));
    std::copy(js.qd.data(), js.qd.data() + nj, c.row(2, i));
    std::copy(js.qdd.data(), js.qdd.data() + nj, c.row(3, i));
  }
  return c.dict();
}

py::dict limit_check(const RigidizationHandle& h) {
  const sy::LimitCheck& lc = h.synth->limit_check();
  py::dict d;
  d["violations"] = lc.num_violations;
  if (lc.num_violations > 0)
    d["first"] = py::dict(py::arg("kind") = limit_kind(lc.first.kind), py::arg("joint") = lc.first.joint,
                          py::arg("time") = lc.first.time, py::arg("peak_time") = lc.first.peak_time,
                          py::arg("value") = lc.first.value, py::arg("limit") = lc.first.limit);
  else
    d["first"] = py::none();
  return d;
}

void bind_rigidization(py::module_& m) {
  using R = RigidizationHandle;
  py::class_<R, std::shared_ptr<R>>(m, "Rigidization",
                                    "The rigidization trajectory of Eq. 16 (synthesizer::RigidizationSynthesizer) "
                                    "started from a measured joint state, with its exact limit check.")
      .def_property_readonly(
          "result", [](const R& h) { return sy::to_string(h.started); },
          "start()'s result: 'Ok' or 'ErrorLimitViolation' (see limit_check).")
      .def_property_readonly("ok", [](const R& h) { return h.started == sy::Result::Ok; })
      .def_property_readonly(
          "t_ri", [](const R& h) { return h.synth->start_time(); }, "Start time (s).")
      .def_property_readonly(
          "t_end", [](const R& h) { return h.synth->end_time(); }, "t_ri + t_f3 (s).")
      .def_property_readonly(
          "q0m", [](const R& h) { return Eigen::VectorXd(h.input.q0m); }, "rad")
      .def_property_readonly(
          "qd0m", [](const R& h) { return Eigen::VectorXd(h.input.qd0m); }, "rad/s")
      .def_property_readonly(
          "num_clamped", [](const R& h) { return h.synth->num_clamped(); },
          "Control points the clamp moved into the limits (0 without clamp_margin).")
      .def_property_readonly(
          "control_points",
          [](const R& h) { return Eigen::MatrixXd(h.synth->control_points().leftCols(h.synth->num_spans() + 3)); },
          "n_joints x (N_B + 3) control points of the synthesized spline (rad).")
      .def("limit_check", &limit_check,
           "violations (number of joint/kind pairs leaving their limits) and the first one (kind, joint 0-based, "
           "time, peak_time, value, limit) or None.")
      .def("evaluate", &rigidization_evaluate, py::arg("t"),
           "q (rad), qd (rad/s), qdd (rad/s^2) at time(s) t >= t_ri (s, the caller's clock; after t_end the final "
           "rest state). A scalar t gives 1-D arrays, an array of n times (n, n_joints) arrays. Raises ValueError for "
           "t < t_ri or NaN.");
}

// Entry's lookup properties and methods: how it was found, its references, replay and Eq. 16.
void def_entry_methods(py::class_<EntryHandle>& c) {
  using E = EntryHandle;
  c.def_property_readonly(
       "lookup_result", [](const E& e) { return e.lookup_result; },
       "'Ok' or 'OutsideCoverage' for an entry from Database.lookup, '' otherwise.")
      .def_property_readonly(
          "distance", [](const E& e) { return e.distance; },
          "Key distance of the lookup (scaled metric; NaN if not from a lookup).")
      .def_property_readonly(
          "coverage", [](const E& e) { return e.coverage; }, "'inside' / 'outside' / ''.")
      .def_property_readonly(
          "starts", [](const E& e) { return starts_list(e.starts); },
          "plan_one's record of every start (kind, status, cost, iterations, ...); [] otherwise.")
      .def("sample", &sample, py::arg("t"),
           "The maneuver at maneuver time(s) t in [0, t_f2 + t_f3] s: a dict of arrays, leading axis the times (none "
           "for a scalar t): t, phase (0 approach, 1 tracking, 2 rigidization), q (rad), qd (rad/s), and for the base "
           "B, E, T and G position (m, in I) and quaternion_wxyz (orientation in I), base_twist, ee_twist, "
           "target_twist ([v; w] in I, m/s and rad/s; T's v is its CoM's), camera_pitch (rad), camera_depth (m), "
           "camera_pixel_vx/vy (1/s). The replay is built on the first call (one pass through the dynamics) and "
           "kept. Raises ValueError for a time outside the maneuver or NaN, tumblegrasp.Error for an unusable entry.")
      .def("reference", &reference, py::arg("t"),
           "The stored approach/tracking reference at time(s) t in [0, t_f2]: position_ge (m), quaternion_ge_wxyz, "
           "twist_ge ([v; w]) of E relative to G in G, q (rad), qd (rad/s); as `tumblegrasp lookup --json`'s "
           "references.")
      .def("synthesize", &synthesize, py::arg("q0m") = py::none(), py::arg("qd0m") = py::none(),
           py::arg("t_ri") = py::none(), py::arg("clamp_margin") = py::none(),
           "Eq. 16: the rigidization trajectory from the measured joint state q0m (rad), qd0m (rad/s) at t_ri (s; "
           "default t_f2), checked against the stored chaser's URDF limits; without q0m/qd0m the planned start "
           "state. clamp_margin (rad): clamp the control points into the limits less this margin "
           "(RigidizationConfig::clamp_to_limits; None: Eq. 16 as derived). Raises tumblegrasp.Error for wrong "
           "sizes, NaN or a bad margin (the C++ message).")
      .def("__repr__", [](const E& e) {
        return "<tumblegrasp.Entry grid_index=" + std::to_string(e.entry->grid_index) +
               " status=" + sy::to_string(e.entry->status) + ">";
      });
}

}  // namespace

void bind_entry(py::module_& m) {
  bind_rigidization(m);
  using E = EntryHandle;
  py::class_<E> cls(m, "Entry",
                    "One planned maneuver of a database (or of plan_one): its status and quality record, its phase "
                    "times, its references, and the replay of the motion through the dynamics.");
  cls.def_property_readonly("grid_index", [](const E& e) { return e.entry->grid_index; })
      .def_property_readonly(
          "key", [](const E& e) { return Eigen::VectorXd(e.entry->key); }, "Tumble-state key (SI).")
      .def_property_readonly("status", [](const E& e) { return sy::to_string(e.entry->status); })
      .def_property_readonly("usable", [](const E& e) { return sy::is_usable(e.entry->status); })
      .def_property_readonly(
          "cost", [](const E& e) { return e.entry->cost; }, "Approach + rigidization cost.")
      .def_property_readonly("max_constraint_violation", [](const E& e) { return e.entry->max_constraint_violation; })
      .def_property_readonly("solver_iterations", [](const E& e) { return e.entry->solver_iterations; })
      .def_property_readonly("seed", [](const E& e) { return e.entry->seed; })
      .def_property_readonly("wall_time_s", [](const E& e) { return e.entry->wall_time_s; })
      .def_property_readonly(
          "failure", [](const E& e) { return e.entry->failure; }, "Why it is not usable ('' if usable).")
      .def_property_readonly("failure_record", [](const E& e) { return failure_record_dict(e.entry->failure_record); })
      .def_property_readonly(
          "phases",
          [](const E& e) {
            const auto& p = e.entry->phases;
            return py::dict(py::arg("t_f1") = p.t_f1, py::arg("t_f2") = p.t_f2, py::arg("t_f3") = p.t_f3);
          },
          "t_f1 end of approach, t_f2 end of tracking (s from the start), t_f3 rigidization duration (s).")
      .def_property_readonly(
          "duration", [](const E& e) { return e.entry->phases.t_f2 + e.entry->phases.t_f3; }, "t_f2 + t_f3 (s).")
      .def_property_readonly("stats",
                             [](const E& e) {
                               return py::dict(py::arg("approach") = stats_dict(e.entry->approach_stats),
                                               py::arg("tracking") = stats_dict(e.entry->tracking_stats),
                                               py::arg("rigidization") = stats_dict(e.entry->rigidization_stats));
                             })
      .def_property_readonly("multistart", [](const E& e) { return multistart_dict(e.entry->multistart); })
      .def_property_readonly("target",
                             [](const E& e) {
                               return py::dict(
                                   py::arg("mass") = e.entry->target.mass,
                                   py::arg("principal_inertia") = Eigen::Vector3d(e.entry->target.principal_inertia));
                             })
      .def_property_readonly(
          "rigidization_plan",
          [](const E& e) {
            const auto& p = e.entry->rigidization;
            return py::dict(py::arg("duration") = p.duration, py::arg("q_start") = Eigen::VectorXd(p.q_start),
                            py::arg("qd_start") = Eigen::VectorXd(p.qd_start),
                            py::arg("parameters") = Eigen::MatrixXd(p.parameters));
          },
          "The planned spline: duration t_f3 (s), q_start (rad), qd_start (rad/s), parameters (n_joints x N_B, rad).");
  def_entry_methods(cls);
}

}  // namespace tumblegrasp::python
