#include "tumblegrasp/planner/scenario.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validator.hpp>

#include "embedded_files.hpp"
#include "scenario_fields.hpp"
#include "tumblegrasp/dynamics/urdf.hpp"
#include "utf8.hpp"

namespace tumblegrasp::planner {

namespace {

constexpr const char* kEmbeddedSource = "<embedded default>";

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
    case YAML::NodeType::Undefined: return nullptr;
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
    if (part.size() >= 2 && part.front() == '[' && part.back() == ']') part = part.substr(1, part.size() - 2);
    const bool index = !part.empty() && std::all_of(part.begin(), part.end(), ::isdigit);
    if (index)
      path += "[" + part + "]";
    else
      path += (path.empty() ? "" : ".") + part;
  }
  return path.empty() ? "(top level)" : path;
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

Scenario parse_scenario(const std::string& text, const std::string& source, const FileResolver& resolve) {
  try {
    return parse_scenario_fields(text, source, resolve);
  } catch (const YAML::Exception& e) {
    throw Error(source + ": a field of an unexpected kind or shape: " + e.what());
  }
}

namespace {

// Throws Error naming line and column (characters, 1-based) of the first byte of `text` that starts
// no valid UTF-8 sequence.
void check_utf8(const std::string& text, const std::string& source) {
  const auto bad = detail::first_invalid_utf8(text);
  if (!bad) return;
  const std::string_view head(text.data(), *bad);
  const std::size_t line = static_cast<std::size_t>(std::count(head.begin(), head.end(), '\n')) + 1;
  const std::string_view row = head.substr(head.rfind('\n') == std::string_view::npos ? 0 : head.rfind('\n') + 1);
  const std::size_t column =
      static_cast<std::size_t>(std::count_if(row.begin(), row.end(),
                                             [](char c) { return (static_cast<unsigned char>(c) & 0xC0) != 0x80; })) +
      1;  // characters, not bytes
  char byte[8];
  std::snprintf(byte, sizeof byte, "0x%02X", static_cast<unsigned char>(text[*bad]));
  throw Error(source + ":" + std::to_string(line) + ":" + std::to_string(column) + ": not UTF-8 text (byte " + byte +
              " starts no valid UTF-8 sequence)");
}

// The YAML document of `text`; Error naming line and column if it is not valid YAML.
YAML::Node load_yaml(const std::string& text, const std::string& source) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(source + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) +
                ": not valid YAML: " + e.msg);
  }
}

// Throws Error listing every field of `root` that the scenario schema refuses, and why.
void check_schema(const YAML::Node& root, const std::string& source) {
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

Scenario parse_scenario_fields(const std::string& text, const std::string& source, const FileResolver& resolve) {
  check_utf8(text, source);
  YAML::Node root = load_yaml(text, source);
  check_schema(root, source);
  return detail::scenario_from_yaml(root, text, source, resolve);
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
  return parse_scenario(embedded_text("default_scenario.yaml"), kEmbeddedSource, [](const std::string& rel) {
    return std::make_pair(embedded_text(rel), std::string(kEmbeddedSource) + "/" + rel);
  });
}

Scenario scenario_from_bundle(const std::string& text, const std::string& source,
                              const std::map<std::string, std::string>& files) {
  return parse_scenario(text, source, [&](const std::string& rel) {
    const auto it = files.find(rel);
    if (it == files.end())
      throw Error(source + ": the stored scenario bundle has no model file '" + rel + "'", ErrorKind::Data);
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
    throw Error(s.source + ": field 'initial_state.q_deg': expected " + std::to_string(m.chaser.n_joints) +
                " values (one per joint of '" + m.chaser.name + "'), got " + std::to_string(s.q_init.size()));
  }
  for (int j = 0; j < m.chaser.n_joints; ++j) {
    if (s.q_init[j] < m.chaser.q_min[j] || s.q_init[j] > m.chaser.q_max[j]) {
      std::ostringstream msg;
      msg << s.source << ": field 'initial_state.q_deg[" << j << "]': " << s.q_init[j] * 180.0 / M_PI
          << " deg is outside joint '" << m.chaser.joint_names[j] << "' limits [" << m.chaser.q_min[j] * 180.0 / M_PI
          << ", " << m.chaser.q_max[j] * 180.0 / M_PI << "] deg";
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
