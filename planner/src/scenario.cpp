#include "tumblegrasp/planner/scenario.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <regex>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validator.hpp>

#include "embedded_files.hpp"
#include "ipopt_options.hpp"
#include "tumblegrasp/dynamics/urdf.hpp"
#include "utf8.hpp"

namespace tumblegrasp::planner {

namespace {

constexpr const char* kEmbeddedSource = "<embedded default>";

// The schema's names of HessianMode (the schema has checked the value).
HessianMode hessian_mode(const std::string& name) {
  return name == "limited-memory" ? HessianMode::LimitedMemory
         : name == "gauss-newton" ? HessianMode::GaussNewton
         : name == "structured"   ? HessianMode::Structured
                                  : HessianMode::Difference;
}

std::string embedded_text(std::string_view name) {
  bool found = false;
  const std::string_view text = embedded::find(name, found);
  if (!found) throw Error("no embedded file named '" + std::string(name) + "'");
  return std::string(text);
}

const valijson::Schema& scenario_schema() {
  static const std::unique_ptr<valijson::Schema> schema = [] {
    auto s = std::make_unique<valijson::Schema>();
    const nlohmann::json doc = nlohmann::json::parse(scenario_schema_text());
    valijson::SchemaParser parser;
    valijson::adapters::NlohmannJsonAdapter adapter(doc);
    parser.populateSchema(adapter, *s);
    return s;
  }();
  return *schema;
}

// YAML -> JSON with YAML 1.2 core-schema scalar typing (valijson's yaml-cpp adapter cannot
// check uniqueItems, and JSON keeps numbers and strings apart). Quoted scalars stay strings.
// A key twice in one mapping is an error (YAML 1.2 forbids it; the schema would check one copy
// and the field reader the other).
nlohmann::json yaml_to_json(const YAML::Node& node, const std::string& source) {
  switch (node.Type()) {
    case YAML::NodeType::Null:
    case YAML::NodeType::Undefined:
      return nullptr;
    case YAML::NodeType::Sequence: {
      nlohmann::json a = nlohmann::json::array();
      for (const auto& item : node) a.push_back(yaml_to_json(item, source));
      return a;
    }
    case YAML::NodeType::Map: {
      nlohmann::json o = nlohmann::json::object();
      for (const auto& kv : node) {
        const std::string key = kv.first.as<std::string>();
        if (o.contains(key))
          throw Error(source + ":" + std::to_string(kv.first.Mark().line + 1) + ":" +
                      std::to_string(kv.first.Mark().column + 1) + ": key '" + key +
                      "' appears twice in one mapping (each key once)");
        o[key] = yaml_to_json(kv.second, source);
      }
      return o;
    }
    case YAML::NodeType::Scalar: {
      const std::string& v = node.Scalar();
      if (node.Tag() == "!") return v;  // quoted
      if (v == "true" || v == "True" || v == "TRUE") return true;
      if (v == "false" || v == "False" || v == "FALSE") return false;
      if (v == "null" || v == "~" || v == "Null" || v == "NULL") return nullptr;
      static const std::regex integer(R"([-+]?[0-9]+)");
      static const std::regex real(R"([-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?)");
      if (std::regex_match(v, integer)) {
        try {
          return std::stoll(v);
        } catch (const std::out_of_range&) {
          return std::stod(v);
        }
      }
      if (std::regex_match(v, real)) return std::stod(v);
      return v;
    }
  }
  return nullptr;
}

std::string field_path(const std::vector<std::string>& context) {
  // valijson contexts look like ["<root>", "[phases]", "[approach_s]"].
  std::string path;
  for (const auto& c : context) {
    if (c == "<root>") continue;
    std::string part = c;
    if (part.size() >= 2 && part.front() == '[' && part.back() == ']')
      part = part.substr(1, part.size() - 2);
    const bool index = !part.empty() && std::all_of(part.begin(), part.end(), ::isdigit);
    if (index)
      path += "[" + part + "]";
    else
      path += (path.empty() ? "" : ".") + part;
  }
  return path.empty() ? "(top level)" : path;
}

Eigen::VectorXd read_vector(const YAML::Node& node) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(node.size()));
  for (size_t i = 0; i < node.size(); ++i) v[static_cast<Eigen::Index>(i)] = node[i].as<double>();
  return v;
}

dynamics::SE3 read_pose(const YAML::Node& node, const std::string& source, const std::string& field) {
  const Eigen::Vector3d p = read_vector(node["position"]);
  const Eigen::Vector4d q = read_vector(node["quaternion_wxyz"]);
  if (!p.allFinite() || !q.allFinite())
    throw Error(source + ": field '" + field + "': expected finite numbers");
  if (std::abs(q.norm() - 1.0) > 1e-6) {
    std::ostringstream s;
    s << source << ": field '" << field << ".quaternion_wxyz': expected a unit quaternion [w, x, y, z], got norm "
      << q.norm();
    throw Error(s.str());
  }
  return dynamics::se3_from_position_quaternion_wxyz(p, q);
}

}  // namespace

const std::string& scenario_schema_text() {
  static const std::string text = embedded_text("scenario.schema.json");
  return text;
}

namespace {

// parse_scenario's body. A field of the wrong YAML kind or shape that the schema let through (found
// by tests/fuzz/fuzz_scenario_loader) throws YAML::Exception from a conversion; parse_scenario
// turns it into the Error its contract promises.
Scenario parse_scenario_fields(const std::string& text, const std::string& source, const FileResolver& resolve);

}  // namespace

Scenario parse_scenario(const std::string& text, const std::string& source,
                        const FileResolver& resolve) {
  try {
    return parse_scenario_fields(text, source, resolve);
  } catch (const YAML::Exception& e) {
    throw Error(source + ": a field of an unexpected kind or shape: " + e.what());
  }
}

namespace {

Scenario parse_scenario_fields(const std::string& text, const std::string& source,
                               const FileResolver& resolve) {
  if (const auto bad = detail::first_invalid_utf8(text)) {
    const std::string_view head(text.data(), *bad);
    const std::size_t line = static_cast<std::size_t>(std::count(head.begin(), head.end(), '\n')) + 1;
    const std::string_view row = head.substr(head.rfind('\n') == std::string_view::npos ? 0 : head.rfind('\n') + 1);
    const std::size_t column = static_cast<std::size_t>(std::count_if(row.begin(), row.end(), [](char c) {
                                 return (static_cast<unsigned char>(c) & 0xC0) != 0x80;
                               })) + 1;  // characters, not bytes
    char byte[8];
    std::snprintf(byte, sizeof byte, "0x%02X", static_cast<unsigned char>(text[*bad]));
    throw Error(source + ":" + std::to_string(line) + ":" + std::to_string(column) +
                ": not UTF-8 text (byte " + byte + " starts no valid UTF-8 sequence)");
  }
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(source + ":" + std::to_string(e.mark.line + 1) + ":" +
                std::to_string(e.mark.column + 1) + ": not valid YAML: " + e.msg);
  }
  {
    valijson::Validator validator;
    valijson::ValidationResults results;
    const nlohmann::json doc = yaml_to_json(root, source);
    valijson::adapters::NlohmannJsonAdapter adapter(doc);
    if (!validator.validate(scenario_schema(), adapter, &results)) {
      std::string msg = source + ": does not match the scenario schema (schemas/scenario.schema.json):";
      for (const auto& err : results) msg += "\n  field '" + field_path(err.context) + "': " + err.description;
      throw Error(msg);
    }
  }
  Scenario s;
  s.source = source;
  s.text = text;
  s.name = root["name"].as<std::string>();
  s.chaser_urdf = root["chaser"]["urdf"].as<std::string>();
  s.end_effector_frame = root["chaser"]["end_effector_frame"].as<std::string>();
  s.target_urdf = root["target"]["urdf"].as<std::string>();
  s.grasp_frame = root["target"]["grasp_frame"].as<std::string>();
  const YAML::Node init = root["initial_state"];
  s.H_IB0 = read_pose(init["base_pose"], source, "initial_state.base_pose");
  s.q_init = read_vector(init["q_deg"]) * (M_PI / 180.0);
  s.H_IT0 = read_pose(init["target_pose"], source, "initial_state.target_pose");
  s.target_velocity = read_vector(init["target_velocity"]);
  s.t_approach = root["phases"]["approach_s"].as<double>();
  s.t_tracking = root["phases"]["tracking_s"].as<double>();
  s.t_rigidization = root["phases"]["rigidization_s"].as<double>();
  s.max_tumble_rate = root["tumble"]["max_rate_deg_s"].as<double>() * (M_PI / 180.0);
  if (const YAML::Node g = root["grid"]) {
    for (const char* axis : {"omega_x_deg_s", "omega_y_deg_s", "omega_z_deg_s"}) {
      const YAML::Node a = g[axis];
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
      s.grid.push_back(ax);
    }
  }
  {
    const YAML::Node pl = root["planner"];
    PlannerSettings& ps = s.planner;
    constexpr double deg = M_PI / 180.0;
    ps.seed = pl["seed"].as<std::uint64_t>();
    if (pl["starts"]) ps.starts = pl["starts"].as<int>();
    if (const YAML::Node gs = pl["global_search"]) {
      GlobalSearchSettings& g = ps.global_search;
      if (gs["starts"]) g.starts = gs["starts"].as<int>();
      g.min_starts = gs["min_starts"] ? gs["min_starts"].as<int>() : std::min(g.min_starts, g.starts);
      if (gs["prune"]) g.prune = gs["prune"].as<bool>();
      if (gs["duplicate_tolerance"]) g.duplicate_tolerance = gs["duplicate_tolerance"].as<double>();
      if (gs["iteration_factor"]) g.iteration_factor = gs["iteration_factor"].as<double>();
      if (gs["perturbation_deg"]) g.perturbation = gs["perturbation_deg"].as<double>() * deg;
      if (gs["minima_tolerance"]) g.minima_tolerance = gs["minima_tolerance"].as<double>();
      if (gs["max_sweeps"]) g.max_sweeps = gs["max_sweeps"].as<int>();
      if (gs["sweep_tolerance"]) g.sweep_tolerance = gs["sweep_tolerance"].as<double>();
    }
    auto phase = [](const YAML::Node& n) {
      PhaseSettings p{n["free_parameters"].as<int>(), n["via_points"].as<int>(), n["integration_steps"].as<int>()};
      if (n["acceleration_weight"]) p.acceleration_weight = n["acceleration_weight"].as<double>();
      if (n["camera_points"]) p.camera_points = n["camera_points"].as<int>();
      if (n["cost_points_per_span"]) p.cost_points_per_span = n["cost_points_per_span"].as<int>();
      return p;
    };
    ps.approach = phase(pl["approach"]);
    ps.rigidization = phase(pl["rigidization"]);
    ps.pregrasp_standoff = pl["pregrasp_standoff_m"].as<double>();
    ps.homing_duration = pl["homing_duration_s"].as<double>();
    if (pl["tracking_step_s"]) ps.tracking_step = pl["tracking_step_s"].as<double>();
    ps.position_margin = pl["limits"]["position_margin_deg"].as<double>() * deg;
    ps.velocity_fraction = pl["limits"]["velocity_fraction"].as<double>();
    ps.torque_fraction = pl["limits"]["torque_fraction"].as<double>();
    ps.pitch_mid = pl["camera"]["pitch_mid_deg"].as<double>() * deg;
    ps.pitch_delta = pl["camera"]["pitch_delta_deg"].as<double>() * deg;
    ps.pixel_velocity_max_x = pl["camera"]["pixel_velocity_max_x"].as<double>();
    ps.pixel_velocity_max_y = pl["camera"]["pixel_velocity_max_y"].as<double>();
    if (pl["camera"]["via_margin_fraction"]) ps.camera_margin = pl["camera"]["via_margin_fraction"].as<double>();
    ps.tol = pl["solver"]["tol"].as<double>();
    ps.constr_viol_tol = pl["solver"]["constr_viol_tol"].as<double>();
    ps.max_iter = pl["solver"]["max_iter"].as<int>();
    ps.max_wall_time = pl["solver"]["max_wall_time_s"].as<double>();
    if (pl["solver"]["print_level"]) ps.print_level = pl["solver"]["print_level"].as<int>();
    if (pl["solver"]["hessian"]) ps.hessian = hessian_mode(pl["solver"]["hessian"].as<std::string>());
    if (pl["solver"]["hessian_refresh"]) ps.hessian_refresh = pl["solver"]["hessian_refresh"].as<int>();
    if (pl["solver"]["warm_start_hessian_refresh"])
      ps.warm_start_hessian_refresh = pl["solver"]["warm_start_hessian_refresh"].as<int>();
    // Ipopt options by name, checked against Ipopt's registered options.
    auto ipopt_options = [&source](const YAML::Node& io, const std::string& field,
                                   std::map<std::string, std::string>& out) {
      if (!io) return;
      for (const auto& kv : io) {
        const std::string name = kv.first.as<std::string>(), value = kv.second.as<std::string>();
        if (const std::string expected = detail::check_ipopt_option(name, value); !expected.empty())
          throw Error(source + ": field '" + field + "." + name + "': expected " + expected);
        out[name] = value;
      }
    };
    ipopt_options(pl["solver"]["ipopt_options"], "planner.solver.ipopt_options", ps.ipopt_options);
    if (const YAML::Node rh = pl["rigidization"]["hessian"]) ps.rigidization_hessian = hessian_mode(rh.as<std::string>());
    ipopt_options(pl["rigidization"]["ipopt_options"], "planner.rigidization.ipopt_options",
                  ps.rigidization_ipopt_options);
    if (pl["solver"]["acceptable_tol"]) ps.acceptable_tol = pl["solver"]["acceptable_tol"].as<double>();
    if (pl["solver"]["acceptable_iter"]) ps.acceptable_iter = pl["solver"]["acceptable_iter"].as<int>();
    if (pl["solver"]["warm_start_mu_init"]) ps.warm_start_mu_init = pl["solver"]["warm_start_mu_init"].as<double>();
    if (ps.homing_duration > s.t_tracking) {
      std::ostringstream m;
      m << source << ": field 'planner.homing_duration_s': " << ps.homing_duration
        << " s exceeds the tracking phase (phases.tracking_s = " << s.t_tracking << " s)";
      throw Error(m.str());
    }
    if (const GlobalSearchSettings& g = ps.global_search; g.min_starts > g.starts) {
      throw Error(source + ": field 'planner.global_search.min_starts': " + std::to_string(g.min_starts) +
                  " exceeds planner.global_search.starts (" + std::to_string(g.starts) + ")");
    }
    for (const auto& [name, st] : {std::pair<const char*, PhaseSettings>{"approach", ps.approach},
                                   {"rigidization", ps.rigidization}}) {
      if (st.integration_steps % st.via_points != 0) {
        throw Error(source + ": field 'planner." + name + ".integration_steps': " +
                    std::to_string(st.integration_steps) + " must be a multiple of via_points (" +
                    std::to_string(st.via_points) + "), so every via point is an integration node");
      }
    }
    if (const PhaseSettings& a = ps.approach; a.camera_points != 0 &&
        (a.camera_points % a.via_points != 0 || a.integration_steps % a.camera_points != 0)) {
      throw Error(source + ": field 'planner.approach.camera_points': " + std::to_string(a.camera_points) +
                  " must be a multiple of via_points (" + std::to_string(a.via_points) +
                  ") and divide integration_steps (" + std::to_string(a.integration_steps) +
                  "), so every via point is a camera point and every camera point an integration node");
    }
  }
  if (const YAML::Node c = root["collision"]) {
    collision::CollisionSettings& cs = s.collision;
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
  } else {
    s.collision.enabled = false;
  }
  if (!s.q_init.allFinite() || !s.target_velocity.allFinite())
    throw Error(source + ": field 'initial_state': expected finite numbers");
  for (const auto& [field, path] : {std::pair<std::string, std::string>{"chaser.urdf", s.chaser_urdf},
                                    {"target.urdf", s.target_urdf}}) {
    if (s.files.count(path)) continue;
    try {
      auto [file_text, where] = resolve(path);
      s.files[path] = std::move(file_text);
      s.file_sources[path] = std::move(where);
    } catch (const Error& e) {
      throw Error(source + ": field '" + field + "': " + e.what(), e.kind());
    }
  }
  return s;
}

}  // namespace

namespace {
std::string read_text_file(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open " + what, ErrorKind::NoInput);
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw Error(path + ": read failed", ErrorKind::IO);
  return ss.str();
}
}  // namespace

Scenario load_scenario_file(const std::string& path) {
  const std::string text = read_text_file(path, "scenario file");
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  return parse_scenario(text, path, [dir](const std::string& rel) {
    const std::string full = (dir / rel).string();
    return std::make_pair(read_text_file(full, "model file"), full);
  });
}

Scenario default_scenario() {
  return parse_scenario(embedded_text("default_scenario.yaml"), kEmbeddedSource,
                        [](const std::string& rel) {
                          return std::make_pair(embedded_text(rel),
                                                std::string(kEmbeddedSource) + "/" + rel);
                        });
}

Scenario scenario_from_bundle(const std::string& text, const std::string& source,
                              const std::map<std::string, std::string>& files) {
  return parse_scenario(text, source, [&](const std::string& rel) {
    const auto it = files.find(rel);
    if (it == files.end())
      throw Error(source + ": the stored scenario bundle has no model file '" + rel + "'",
                  ErrorKind::Data);
    return std::make_pair(it->second, source + "/" + rel);
  });
}

std::string scenario_signature(const Scenario& s) {
  // FNV-1a over length-prefixed fields: identity of the bundle, not a cryptographic hash.
  std::uint64_t h = 1469598103934665603ull;
  auto feed = [&](const std::string& x) {
    const std::string len = std::to_string(x.size()) + ":";
    for (const char c : len + x) {
      h ^= static_cast<unsigned char>(c);
      h *= 1099511628211ull;
    }
  };
  feed(s.text);
  for (const auto& [path, text] : s.files) {
    feed(path);
    feed(text);
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return std::string("fnv1a64:") + buf;
}

namespace {
dynamics::Model load_model_file(const Scenario& s, const std::string& rel) {
  const auto src = s.file_sources.count(rel) ? s.file_sources.at(rel) : rel;
  const auto it = s.files.find(rel);
  if (it == s.files.end()) throw Error(s.source + ": model file '" + rel + "' was not loaded");
  return dynamics::load_urdf_string(it->second, src);
}
}  // namespace

ScenarioModels load_models(const Scenario& s) {
  ScenarioModels m;
  m.chaser = load_model_file(s, s.chaser_urdf);
  const std::string target_source =
      s.file_sources.count(s.target_urdf) ? s.file_sources.at(s.target_urdf) : s.target_urdf;
  m.target = dynamics::target_from_model(load_model_file(s, s.target_urdf), target_source);
  auto frame_error = [&](const std::string& field, const std::exception& e) {
    return Error(s.source + ": field '" + field + "': " + e.what());
  };
  try {
    m.end_effector_frame = m.chaser.frame_id(s.end_effector_frame);
  } catch (const Error& e) {
    throw frame_error("chaser.end_effector_frame", e);
  }
  try {
    m.grasp_frame = m.target.frame_id(s.grasp_frame);
  } catch (const Error& e) {
    throw frame_error("target.grasp_frame", e);
  }
  if (s.q_init.size() != m.chaser.n_joints) {
    throw Error(s.source + ": field 'initial_state.q_deg': expected " +
                std::to_string(m.chaser.n_joints) + " values (one per joint of '" + m.chaser.name +
                "'), got " + std::to_string(s.q_init.size()));
  }
  for (int j = 0; j < m.chaser.n_joints; ++j) {
    if (s.q_init[j] < m.chaser.q_min[j] || s.q_init[j] > m.chaser.q_max[j]) {
      std::ostringstream msg;
      msg << s.source << ": field 'initial_state.q_deg[" << j << "]': " << s.q_init[j] * 180.0 / M_PI
          << " deg is outside joint '" << m.chaser.joint_names[j] << "' limits ["
          << m.chaser.q_min[j] * 180.0 / M_PI << ", " << m.chaser.q_max[j] * 180.0 / M_PI << "] deg";
      throw Error(msg.str());
    }
  }
  if (s.collision.enabled)
    m.collision = std::make_shared<const collision::CollisionModel>(m.chaser, m.target, s.collision, s.source);
  return m;
}

dynamics::TargetState target_initial_state(const Scenario& sc, const Eigen::Vector3d& omega_T0) {
  dynamics::TargetState s;
  s.H_IT = sc.H_IT0;
  s.omega_T = omega_T0;
  s.v_com = sc.target_velocity;
  return s;
}

PlannerSettings PlannerSettings::for_rigidization() const {
  PlannerSettings r = *this;
  if (rigidization_hessian) r.hessian = *rigidization_hessian;
  for (const auto& [name, value] : rigidization_ipopt_options) r.ipopt_options[name] = value;
  return r;
}

JointLimits joint_limits(const dynamics::Model& model, double position_margin, double velocity_fraction,
                         double torque_fraction) {
  return {model.q_min.array() + position_margin, model.q_max.array() - position_margin,
          model.qd_max * velocity_fraction, model.tau_max * torque_fraction};
}

JointLimits planner_joint_limits(const dynamics::Model& model, const PlannerSettings& ps) {
  return joint_limits(model, ps.position_margin, ps.velocity_fraction, ps.torque_fraction);
}

}  // namespace tumblegrasp::planner
