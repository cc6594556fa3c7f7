// plan_one (planner::plan_one), simulate (simulation::run_closed_loop) and monte_carlo
// (simulation::run_monte_carlo), each with the GIL released while the C++ code runs.
#include <cmath>
#include <filesystem>

#include "bindings.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/planner/plan_one.hpp"
#include "tumblegrasp/simulation/closed_loop.hpp"
#include "tumblegrasp/simulation/monte_carlo.hpp"

namespace tumblegrasp::python {
namespace {

Eigen::Vector3d read_key3(py::handle obj, const char* what) {
  const std::vector<double> k = read_vector(obj, 3, what);
  return Eigen::Vector3d(k[0], k[1], k[2]);
}

EntryHandle plan_one(const ScenarioPtr& scenario, py::handle key_obj, bool global, const EntryHandle* warm) {
  const Eigen::Vector3d key = read_key3(key_obj, "plan_one: key");
  auto result = std::make_shared<planner::PlanResult>();
  {
    py::gil_scoped_release release;
    planner::PlanOptions po;
    planner::WarmStart ws;
    if (warm) {
      ws = planner::warm_start_from_entry(scenario->scenario, scenario->models, *warm->entry);
      po.warm_start = &ws;
    }
    *result = planner::plan_one(scenario->scenario, scenario->models, key, global, po);
  }
  EntryHandle e;
  e.owner = result;
  e.entry = &result->entry;
  e.scenario = scenario;
  e.slot = std::make_shared<TrajectorySlot>();
  e.starts = result->starts;
  return e;
}

// The plant's scene at t = 0 from the database's stored scenario, the Target tumbling at `key`
// (as `tumblegrasp simulate` builds it).
simulation::Scene make_scene(const ScenarioHandle& s, const Eigen::Vector3d& key) {
  simulation::Scene scene;
  scene.chaser = s.models.chaser;
  scene.ee_frame = s.scenario.end_effector_frame;
  scene.target = s.models.target;
  scene.grasp_frame = s.scenario.grasp_frame;
  scene.H_IB0 = s.scenario.H_IB0;
  scene.q0 = s.scenario.q_init;
  scene.target0.H_IT = s.scenario.H_IT0;
  scene.target0.v_com = s.scenario.target_velocity;
  scene.target0.omega_T = key;
  return scene;
}

simulation::ClosedLoopConfig loop_config(bool noise, double outliers, std::uint64_t seed) {
  if (!(outliers >= 0.0 && outliers <= 1.0))
    throw Error("outliers: expected a probability in [0, 1], got " + std::to_string(outliers), ErrorKind::Usage);
  simulation::ClosedLoopConfig cfg;
  cfg.camera.noise = noise;
  cfg.camera.outlier_probability = noise ? outliers : 0.0;
  cfg.camera.seed = seed;
  return cfg;
}

py::dict outcome_dict(const simulation::RunOutcome& o) {
  py::dict d;
  d["success"] = o.success;
  d["failure"] = o.failure;
  d["failure_detail"] = o.failure_detail;
  d["key_true"] = Eigen::Vector3d(o.key_true);
  d["key_estimate"] = Eigen::Vector3d(o.key_estimate);
  d["key_selected"] = Eigen::VectorXd(o.key_selected);
  d["key_distance"] = o.key_distance;
  d["grasp_position_error_m"] = o.grasp_position_error;
  d["grasp_angle_error_rad"] = o.grasp_angle_error;
  d["grasp_relative_speed_m_s"] = o.grasp_relative_speed;
  d["grasp_relative_rate_rad_s"] = o.grasp_relative_rate;
  d["max_tracking_position_error_m"] = o.max_tracking_position_error;
  d["max_tracking_angle_error_rad"] = o.max_tracking_angle_error;
  d["final_joint_rate_rad_s"] = o.final_joint_rate;
  d["max_torque_ratio"] = o.max_torque_ratio;
  d["max_joint_rate_ratio"] = o.max_joint_rate_ratio;
  d["torque_saturated_steps"] = o.torque_saturated_steps;
  d["frames"] = o.frames;
  d["applied"] = o.applied;
  d["rejected_outliers"] = o.rejected_outliers;
  d["dropped"] = o.dropped;
  d["ekf_reinitializations"] = o.ekf_reinitializations;
  d["joint_limit_breach"] = py::module_::import("json").attr("loads")(simulation::limit_breach_json(o.limit_breach));
  d["joint_limit_margins"] = py::module_::import("json").attr("loads")(simulation::limit_margins_json(o));
  return d;
}

// The record's rows as arrays (leading axis the rows), names as record.csv's groups.
py::dict record_arrays(const std::vector<simulation::RecordRow>& rows) {
  const std::size_t n = rows.size(), nj = rows.empty() ? 0 : static_cast<std::size_t>(rows[0].q.size());
  std::vector<std::pair<const char*, std::size_t>> spec{{"t", 1},
                                                        {"phase", 1},
                                                        {"q", nj},
                                                        {"q_ref", nj},
                                                        {"qd", nj},
                                                        {"tau", nj},
                                                        {"ee_position", 3},
                                                        {"ee_quaternion_wxyz", 4},
                                                        {"grasp_position", 3},
                                                        {"grasp_quaternion_wxyz", 4},
                                                        {"grasp_estimate_position", 3},
                                                        {"grasp_estimate_quaternion_wxyz", 4},
                                                        {"omega_true", 3},
                                                        {"omega_estimate", 3},
                                                        {"vision_position_error", 1},
                                                        {"ekf_position_error", 1},
                                                        {"chi2", 1},
                                                        {"ee_error_position", 1},
                                                        {"ee_error_angle", 1}};
  py::dict d;
  for (std::size_t c = 0; c < spec.size(); ++c) {
    const std::size_t w = spec[c].second;
    py::array_t<double> a =
        w == 1 ? py::array_t<double>(std::vector<py::ssize_t>{static_cast<py::ssize_t>(n)}) : new_array(n, w, false);
    double* o = a.mutable_data();
    for (const simulation::RecordRow& r : rows) {
      auto vec = [&](const auto& v) { o = std::copy(v.data(), v.data() + v.size(), o); };
      switch (c) {
        case 0: *o++ = r.t; break;
        case 1: *o++ = r.phase; break;
        case 2: vec(r.q); break;
        case 3: vec(r.q_ref); break;
        case 4: vec(r.qd); break;
        case 5: vec(r.tau); break;
        case 6: vec(r.H_IE.p); break;
        case 7: vec(dynamics::quaternion_wxyz(r.H_IE.R)); break;
        case 8: vec(r.H_IG_true.p); break;
        case 9: vec(dynamics::quaternion_wxyz(r.H_IG_true.R)); break;
        case 10: vec(r.H_IG_est.p); break;
        case 11: vec(dynamics::quaternion_wxyz(r.H_IG_est.R)); break;
        case 12: vec(r.omega_true); break;
        case 13: vec(r.omega_est); break;
        case 14: *o++ = r.vision_position_error; break;
        case 15: *o++ = r.ekf_position_error; break;
        case 16: *o++ = r.chi2; break;
        case 17: *o++ = r.ee_error_position; break;
        default: *o++ = r.ee_error_angle; break;
      }
    }
    d[spec[c].first] = a;
  }
  return d;
}

py::dict simulate(const std::shared_ptr<DatabaseHandle>& db, py::handle key_obj, bool noise, double outliers,
                  std::uint64_t seed, bool allow_outside, const py::object& out) {
  const Eigen::Vector3d key = read_key3(key_obj, "simulate: key");
  if (!key.allFinite()) throw Error("simulate: key: expected finite values (rad/s)", ErrorKind::Usage);
  const simulation::ClosedLoopConfig cfg = loop_config(noise, outliers, seed);
  const simulation::Scene scene = make_scene(*db->scenario, key);
  // Refuse a key the database does not cover, as `tumblegrasp simulate` does.
  sy::Selection sel = db->table.make_selection();
  const sy::Result r = db->table.select(Eigen::VectorXd(key), sel);
  if (r != sy::Result::Ok && !(r == sy::Result::OutsideCoverage && allow_outside))
    throw Error(db->path + ": refused: " + sy::to_string(r) + " for key " + std::to_string(key[0]) + "," +
                    std::to_string(key[1]) + "," + std::to_string(key[2]) +
                    (r == sy::Result::OutsideCoverage ? " (use allow_outside=True to run anyway)" : ""),
                ErrorKind::Usage);
  const std::string out_dir = out.is_none() ? std::string() : py::str(out).cast<std::string>();
  simulation::RunRecord rec;
  {
    py::gil_scoped_release release;  // no Python object may be touched in here
    rec = simulation::run_closed_loop(scene, db->table, cfg);
    if (!out_dir.empty()) simulation::write_record(rec, cfg, out_dir);
  }
  py::list events;
  for (const simulation::Event& ev : rec.events)
    events.append(py::dict(py::arg("t") = ev.t, py::arg("kind") = ev.kind, py::arg("detail") = ev.detail));
  py::dict d;
  d["outcome"] = outcome_dict(rec.outcome);
  d["events"] = events;
  d["record"] = record_arrays(rec.rows);
  d["grid_index"] = sel.entry ? sel.entry->grid_index : -1;
  return d;
}

// ModelErrorBounds from a dict of its field names (the keys of --errors for the model errors).
simulation::ModelErrorBounds read_bounds(const py::object& obj) {
  simulation::ModelErrorBounds b;
  if (obj.is_none()) return b;
  for (const auto& [k, v] : py::cast<py::dict>(obj)) {
    const std::string key = py::cast<std::string>(k);
    if (!simulation::set_bound(b, key, py::cast<double>(v)))
      throw Error("bounds: unknown field '" + key + "' (known: " + simulation::bound_names() + ")", ErrorKind::Config);
  }
  simulation::validate(b);
  return b;
}

py::dict monte_carlo(const std::shared_ptr<DatabaseHandle>& db, int runs, std::uint64_t seed, bool noise,
                     double outliers, const py::object& bounds_obj, const py::object& out) {
  const simulation::ModelErrorBounds bounds = read_bounds(bounds_obj);
  const simulation::ClosedLoopConfig cfg =
      loop_config(noise, outliers, seed);  // the CLI seeds the camera with --seed too
  const simulation::Scene scene = make_scene(*db->scenario, Eigen::Vector3d::Zero());
  const std::string out_dir = out.is_none() ? std::string() : py::str(out).cast<std::string>();
  simulation::MonteCarloSummary mc;
  {
    py::gil_scoped_release release;  // no Python object may be touched in here
    mc = simulation::run_monte_carlo(scene, db->table, cfg, runs, seed, bounds);
    if (!out_dir.empty()) {
      std::filesystem::create_directories(out_dir);
      simulation::write_monte_carlo(mc, bounds, seed, out_dir + "/monte_carlo.json");
    }
  }
  py::list details;
  for (const simulation::MonteCarloRun& r : mc.details) {
    py::dict d = outcome_dict(r.outcome);
    d["index"] = r.index;
    d["seed"] = r.seed;
    d["key"] = Eigen::Vector3d(r.key);
    d["factors"] = Eigen::Vector4d(r.factors);
    d["target_com_offset_m"] = Eigen::Vector3d(r.target_com_offset);
    d["bus_com_offset_m"] = Eigen::Vector3d(r.bus_com_offset);
    details.append(d);
  }
  py::dict d;
  d["runs"] = mc.runs;
  d["successes"] = mc.successes;
  d["success_rate"] = mc.success_rate;
  d["ci_low"] = mc.ci_low;
  d["ci_high"] = mc.ci_high;
  d["failures"] = mc.failures;
  d["details"] = details;
  return d;
}

}  // namespace

void bind_simulate(py::module_& m) {
  m.def(
      "plan_one",
      [](const std::shared_ptr<ScenarioHandle>& s, py::handle key, bool global_search, const EntryHandle* warm_start) {
        return plan_one(s, key, global_search, warm_start);
      },
      py::arg("scenario"), py::arg("key"), py::arg("global_search") = true, py::arg("warm_start") = py::none(),
      "Plans one tumble state (key: the Target's body rate at t = 0 in T, rad/s) as `tumblegrasp plan-one` does: "
      "with global_search (default) the generator's global search (every start of planner.global_search, the "
      "cheapest usable kept, as `plan-one`), otherwise the first usable of planner.starts (`plan-one --first-usable`). "
      "warm_start: an "
      "Entry whose solution is tried first. Returns the Entry with its status (never raises for a solver "
      "outcome) and `starts`. Deterministic. Releases the GIL; takes seconds to minutes.");
  m.def("simulate", &simulate, py::arg("database"), py::arg("key"), py::arg("noise") = true, py::arg("outliers") = 0.02,
        py::arg("seed") = 1, py::arg("allow_outside") = false, py::arg("out") = py::none(),
        "One closed-loop run (`tumblegrasp simulate --key`): the Target's true body rate `key` (rad/s), camera "
        "noise and `outliers` per frame unless noise=False, the camera seeded `seed`. Returns a dict: outcome "
        "(success, failure, grasp errors, ...), events, record (arrays over the rows at 100 Hz: t, phase 0-3, q, "
        "q_ref, qd, tau, ee/grasp/grasp_estimate position and quaternion_wxyz in I, omega_true, omega_estimate, "
        "errors) and the selected grid_index. With `out`, also writes out/record.csv and out/summary.json. Raises "
        "tumblegrasp.Error for a key the database does not cover (unless allow_outside for OutsideCoverage). "
        "Releases the GIL.");
  m.def("monte_carlo", &monte_carlo, py::arg("database"), py::arg("runs"), py::arg("seed") = 1, py::arg("noise") = true,
        py::arg("outliers") = 0.02, py::arg("bounds") = py::none(), py::arg("out") = py::none(),
        "The seeded Monte Carlo (`tumblegrasp simulate --random N --seed S`): `bounds` a dict of "
        "simulation::ModelErrorBounds fields (target_mass, target_inertia, bus_mass, bus_inertia: relative; "
        "key_spread_rad_s, key_ball_rad_s; target_com_offset_m, bus_com_offset_m). Returns runs, successes, "
        "success_rate, the 95% "
        "Wilson interval ci_low/ci_high, failures (reason -> count) and details (one dict per run). With `out`, "
        "also writes out/monte_carlo.json. Releases the GIL.");
}

}  // namespace tumblegrasp::python
