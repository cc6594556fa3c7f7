// The scenario's field readers (scenario_fields.hpp): one reader per section of the schema, in the
// order the document is read (the first field that fails names the error).

#include "scenario_fields.hpp"

#include <cmath>
#include <map>
#include <sstream>
#include <utility>
#include <vector>

#include "ipopt_options.hpp"
#include "tracking_steps.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/dynamics/spatial.hpp"

namespace tumblegrasp::planner::detail {

namespace {

// The schema's names of HessianMode (the schema has checked the value).
HessianMode hessian_mode(const std::string& name) {
  return name == "limited-memory" ? HessianMode::LimitedMemory
         : name == "gauss-newton" ? HessianMode::GaussNewton
         : name == "structured"   ? HessianMode::Structured
                                  : HessianMode::Difference;
}

Eigen::VectorXd read_vector(const YAML::Node& node) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(node.size()));
  for (size_t i = 0; i < node.size(); ++i) v[static_cast<Eigen::Index>(i)] = node[i].as<double>();
  return v;
}

dynamics::SE3 read_pose(const YAML::Node& node, const std::string& source, const std::string& field) {
  const Eigen::Vector3d p = read_vector(node["position"]);
  const Eigen::Vector4d q = read_vector(node["quaternion_wxyz"]);
  if (!p.allFinite() || !q.allFinite()) throw Error(source + ": field '" + field + "': expected finite numbers");
  if (std::abs(q.norm() - 1.0) > 1e-6) {
    std::ostringstream s;
    s << source << ": field '" << field << ".quaternion_wxyz': expected a unit quaternion [w, x, y, z], got norm "
      << q.norm();
    throw Error(s.str());
  }
  return dynamics::se3_from_position_quaternion_wxyz(p, q);
}

// name, chaser and target: the models' file names and frames.
void read_bodies(YAML::Node& root, Scenario& s) {
  s.name = root["name"].as<std::string>();
  s.chaser_urdf = root["chaser"]["urdf"].as<std::string>();
  s.end_effector_frame = root["chaser"]["end_effector_frame"].as<std::string>();
  s.target_urdf = root["target"]["urdf"].as<std::string>();
  s.grasp_frame = root["target"]["grasp_frame"].as<std::string>();
}

// initial_state: the base and Target poses, q (deg in the file, rad here) and the Target's velocity.
void read_initial_state(const YAML::Node& init, const std::string& source, Scenario& s) {
  s.H_IB0 = read_pose(init["base_pose"], source, "initial_state.base_pose");
  s.q_init = read_vector(init["q_deg"]) * (M_PI / 180.0);
  s.H_IT0 = read_pose(init["target_pose"], source, "initial_state.target_pose");
  s.target_velocity = read_vector(init["target_velocity"]);
}

// phases and tumble: the phase durations (s) and the largest tumble rate (deg/s in the file, rad/s).
void read_phases_and_tumble(YAML::Node& root, Scenario& s) {
  s.t_approach = root["phases"]["approach_s"].as<double>();
  s.t_tracking = root["phases"]["tracking_s"].as<double>();
  s.t_rigidization = root["phases"]["rigidization_s"].as<double>();
  s.max_tumble_rate = root["tumble"]["max_rate_deg_s"].as<double>() * (M_PI / 180.0);
}

// One axis of grid (deg/s in the file, rad/s here): lower <= upper, and one node exactly when
// lower = upper. `axis` names it in errors.
GridAxis read_grid_axis(const YAML::Node& a, const char* axis, const std::string& source) {
  GridAxis ax{a["lower"].as<double>() * (M_PI / 180.0), a["upper"].as<double>() * (M_PI / 180.0),
              a["count"].as<std::int64_t>()};
  const std::string field = std::string("grid.") + axis;
  if (!(ax.lower <= ax.upper))
    throw Error(source + ": field '" + field + "': lower " + a["lower"].as<std::string>() + " > upper " +
                a["upper"].as<std::string>() + ", expected lower <= upper");
  if (ax.count == 1 && ax.lower != ax.upper)
    throw Error(source + ": field '" + field + ".count': 1 node needs lower = upper (got " +
                a["lower"].as<std::string>() + " and " + a["upper"].as<std::string>() + ")");
  if (ax.count > 1 && ax.lower == ax.upper)
    throw Error(source + ": field '" + field + ".count': " + std::to_string(ax.count) +
                " nodes need lower < upper (both are " + a["lower"].as<std::string>() + ")");
  return ax;
}

// grid (optional): its three axes x, y, z.
void read_grid(const YAML::Node& g, const std::string& source, Scenario& s) {
  if (!g) return;
  for (const char* axis : {"omega_x_deg_s", "omega_y_deg_s", "omega_z_deg_s"})
    s.grid.push_back(read_grid_axis(g[axis], axis, source));
}

// planner.global_search (optional): what is given, the defaults otherwise (min_starts at most starts).
void read_global_search(const YAML::Node& gs, GlobalSearchSettings& g) {
  if (!gs) return;
  constexpr double deg = M_PI / 180.0;
  if (gs["starts"]) g.starts = gs["starts"].as<int>();
  g.min_starts = gs["min_starts"] ? gs["min_starts"].as<int>() : std::min(g.min_starts, g.starts);
  if (gs["prune"]) g.prune = gs["prune"].as<bool>();
  if (gs["duplicate_tolerance"]) g.duplicate_tolerance = gs["duplicate_tolerance"].as<double>();
  if (gs["iteration_factor"]) g.iteration_factor = gs["iteration_factor"].as<double>();
  if (gs["stall_iterations"]) g.stall_iterations = gs["stall_iterations"].as<int>();
  if (gs["perturbation_deg"]) g.perturbation = gs["perturbation_deg"].as<double>() * deg;
  if (gs["minima_tolerance"]) g.minima_tolerance = gs["minima_tolerance"].as<double>();
  if (gs["max_sweeps"]) g.max_sweeps = gs["max_sweeps"].as<int>();
  if (gs["sweep_tolerance"]) g.sweep_tolerance = gs["sweep_tolerance"].as<double>();
}

// planner.approach or planner.rigidization: the spline's size, via points and integration steps,
// and the optional weights and point counts.
PhaseSettings read_phase(const YAML::Node& n) {
  PhaseSettings p{n["free_parameters"].as<int>(), n["via_points"].as<int>(), n["integration_steps"].as<int>()};
  if (n["acceleration_weight"]) p.acceleration_weight = n["acceleration_weight"].as<double>();
  if (n["camera_points"]) p.camera_points = n["camera_points"].as<int>();
  if (n["cost_points_per_span"]) p.cost_points_per_span = n["cost_points_per_span"].as<int>();
  if (n["tracking_rows"]) {
    const auto mode = n["tracking_rows"].as<std::string>();
    if (mode == "none")
      p.tracking_rows = TrackingRows::None;
    else if (mode == "repair")
      p.tracking_rows = TrackingRows::Repair;
    else if (mode == "always")
      p.tracking_rows = TrackingRows::Always;
    else
      throw Error("planner.approach.tracking_rows: '" + mode + "', expected none, repair or always", ErrorKind::Usage);
  }
  if (n["tracking_rate_fraction"]) p.tracking_rate_fraction = n["tracking_rate_fraction"].as<double>();
  if (n["tracking_prediction_step_s"]) p.tracking_prediction_step = n["tracking_prediction_step_s"].as<double>();
  return p;
}

// planner.limits and planner.camera: the joint-limit margins (deg in the file, rad here) and the
// camera's pitch band (deg, rad here), pixel-velocity bounds and via-point margin.
void read_limits_and_camera(const YAML::Node& pl, PlannerSettings& ps) {
  constexpr double deg = M_PI / 180.0;
  ps.position_margin = pl["limits"]["position_margin_deg"].as<double>() * deg;
  ps.velocity_fraction = pl["limits"]["velocity_fraction"].as<double>();
  ps.torque_fraction = pl["limits"]["torque_fraction"].as<double>();
  ps.pitch_mid = pl["camera"]["pitch_mid_deg"].as<double>() * deg;
  ps.pitch_delta = pl["camera"]["pitch_delta_deg"].as<double>() * deg;
  ps.pixel_velocity_max_x = pl["camera"]["pixel_velocity_max_x"].as<double>();
  ps.pixel_velocity_max_y = pl["camera"]["pixel_velocity_max_y"].as<double>();
  if (pl["camera"]["via_margin_fraction"]) ps.camera_margin = pl["camera"]["via_margin_fraction"].as<double>();
}

// planner.solver: tolerances, iteration and time limits, print level and the Hessian settings.
void read_solver(const YAML::Node& so, PlannerSettings& ps) {
  ps.tol = so["tol"].as<double>();
  ps.constr_viol_tol = so["constr_viol_tol"].as<double>();
  ps.max_iter = so["max_iter"].as<int>();
  ps.max_wall_time = so["max_wall_time_s"].as<double>();
  if (so["print_level"]) ps.print_level = so["print_level"].as<int>();
  if (so["hessian"]) ps.hessian = hessian_mode(so["hessian"].as<std::string>());
  if (so["hessian_refresh"]) ps.hessian_refresh = so["hessian_refresh"].as<int>();
  if (so["warm_start_hessian_refresh"]) ps.warm_start_hessian_refresh = so["warm_start_hessian_refresh"].as<int>();
}

// Ipopt options by name (optional mapping `io` at `field`), checked against Ipopt's registered options.
void read_ipopt_options(const YAML::Node& io, const std::string& field, const std::string& source,
                        std::map<std::string, std::string>& out) {
  if (!io) return;
  for (const auto& kv : io) {
    const std::string name = kv.first.as<std::string>(), value = kv.second.as<std::string>();
    if (const std::string expected = check_ipopt_option(name, value); !expected.empty())
      throw Error(source + ": field '" + field + "." + name + "': expected " + expected);
    out[name] = value;
  }
}

// The solver's Ipopt options, then the rigidization's own Hessian mode and Ipopt options.
void read_ipopt_settings(const YAML::Node& pl, const std::string& source, PlannerSettings& ps) {
  read_ipopt_options(pl["solver"]["ipopt_options"], "planner.solver.ipopt_options", source, ps.ipopt_options);
  if (const YAML::Node rh = pl["rigidization"]["hessian"]) ps.rigidization_hessian = hessian_mode(rh.as<std::string>());
  read_ipopt_options(pl["rigidization"]["ipopt_options"], "planner.rigidization.ipopt_options", source,
                     ps.rigidization_ipopt_options);
}

// planner.solver's acceptable-level and warm-start settings (optional).
void read_solver_acceptance(const YAML::Node& so, PlannerSettings& ps) {
  if (so["acceptable_tol"]) ps.acceptable_tol = so["acceptable_tol"].as<double>();
  if (so["acceptable_iter"]) ps.acceptable_iter = so["acceptable_iter"].as<int>();
  if (so["warm_start_mu_init"]) ps.warm_start_mu_init = so["warm_start_mu_init"].as<double>();
}

// The planner's settings against each other and the tracking phase's duration t_tracking (s):
// homing within tracking, min_starts <= starts, and every via point an integration node (and with
// camera points, a camera point).
void check_planner(const PlannerSettings& ps, double t_tracking, const std::string& source) {
  if (ps.homing_duration > t_tracking) {
    std::ostringstream m;
    m << source << ": field 'planner.homing_duration_s': " << ps.homing_duration
      << " s exceeds the tracking phase (phases.tracking_s = " << t_tracking << " s)";
    throw Error(m.str());
  }
  if (const GlobalSearchSettings& g = ps.global_search; g.min_starts > g.starts) {
    throw Error(source + ": field 'planner.global_search.min_starts': " + std::to_string(g.min_starts) +
                " exceeds planner.global_search.starts (" + std::to_string(g.starts) + ")");
  }
  for (const auto& [name, st] :
       {std::pair<const char*, PhaseSettings>{"approach", ps.approach}, {"rigidization", ps.rigidization}}) {
    if (st.integration_steps % st.via_points != 0) {
      throw Error(source + ": field 'planner." + name + ".integration_steps': " + std::to_string(st.integration_steps) +
                  " must be a multiple of via_points (" + std::to_string(st.via_points) +
                  "), so every via point is an integration node");
    }
  }
  if (const std::string why = detail::tracking_rows_problem(ps, t_tracking); !why.empty())
    throw Error(source + ": " + why);
  if (const PhaseSettings& a = ps.approach;
      a.camera_points != 0 && (a.camera_points % a.via_points != 0 || a.integration_steps % a.camera_points != 0)) {
    throw Error(source + ": field 'planner.approach.camera_points': " + std::to_string(a.camera_points) +
                " must be a multiple of via_points (" + std::to_string(a.via_points) +
                ") and divide integration_steps (" + std::to_string(a.integration_steps) +
                "), so every via point is a camera point and every camera point an integration node");
  }
}

// planner: seed and starts, the global search, the two NLPs' phases, the homing and tracking
// settings, limits, camera and solver, checked against each other (`t_tracking`: phases.tracking_s).
void read_planner(const YAML::Node& pl, double t_tracking, const std::string& source, PlannerSettings& ps) {
  ps.seed = pl["seed"].as<std::uint64_t>();
  if (pl["starts"]) ps.starts = pl["starts"].as<int>();
  read_global_search(pl["global_search"], ps.global_search);
  ps.approach = read_phase(pl["approach"]);
  ps.rigidization = read_phase(pl["rigidization"]);
  ps.pregrasp_standoff = pl["pregrasp_standoff_m"].as<double>();
  ps.homing_duration = pl["homing_duration_s"].as<double>();
  if (pl["tracking_step_s"]) ps.tracking_step = pl["tracking_step_s"].as<double>();
  read_limits_and_camera(pl, ps);
  read_solver(pl["solver"], ps);
  read_ipopt_settings(pl, source, ps);
  read_solver_acceptance(pl["solver"], ps);
  check_planner(ps, t_tracking, source);
}

// collision (optional; without it checking is off): enabled, the margins (m, finite and >= 0) and
// the allowed pair lists.
void read_collision(const YAML::Node& c, const std::string& source, collision::CollisionSettings& cs) {
  if (!c) {
    cs.enabled = false;
    return;
  }
  cs.enabled = c["enabled"] ? c["enabled"].as<bool>() : true;
  for (const auto& [key, value] : {std::pair<const char*, double*>{"margin_target_m", &cs.margin_target},
                                   {"margin_bus_m", &cs.margin_bus},
                                   {"margin_self_m", &cs.margin_self}}) {
    if (!c[key]) continue;
    *value = c[key].as<double>();
    if (!(*value >= 0.0) || !std::isfinite(*value)) {
      throw Error(source + ": field 'collision." + key + "': expected a finite margin >= 0 m, got " +
                  c[key].as<std::string>());
    }
  }
  for (const auto& [key, list] :
       {std::pair<const char*, std::vector<std::pair<std::string, std::string>>*>{"allowed_pairs", &cs.allowed},
        {"allowed_near_grasp", &cs.allowed_near_grasp}}) {
    if (!c[key]) continue;
    for (const auto& item : c[key]) list->emplace_back(item[0].as<std::string>(), item[1].as<std::string>());
  }
}

// The chaser's and Target's model files, fetched with `resolve` into s.files and s.file_sources;
// a resolver's Error is re-thrown naming the field.
void resolve_model_files(Scenario& s, const std::string& source, const FileResolver& resolve) {
  for (const auto& [field, path] :
       {std::pair<std::string, std::string>{"chaser.urdf", s.chaser_urdf}, {"target.urdf", s.target_urdf}}) {
    if (s.files.count(path)) continue;
    try {
      auto [file_text, where] = resolve(path);
      s.files[path] = std::move(file_text);
      s.file_sources[path] = std::move(where);
    } catch (const Error& e) {
      throw Error(source + ": field '" + field + "': " + e.what(), e.kind());
    }
  }
}

}  // namespace

Scenario scenario_from_yaml(YAML::Node& root, const std::string& text, const std::string& source,
                            const FileResolver& resolve) {
  Scenario s;
  s.source = source;
  s.text = text;
  read_bodies(root, s);
  read_initial_state(root["initial_state"], source, s);
  read_phases_and_tumble(root, s);
  read_grid(root["grid"], source, s);
  read_planner(root["planner"], s.t_tracking, source, s.planner);
  read_collision(root["collision"], source, s.collision);
  if (!s.q_init.allFinite() || !s.target_velocity.allFinite())
    throw Error(source + ": field 'initial_state': expected finite numbers");
  resolve_model_files(s, source, resolve);
  return s;
}

}  // namespace tumblegrasp::planner::detail
