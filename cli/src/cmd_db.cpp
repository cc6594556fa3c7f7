// `tumblegrasp db info|validate|merge|export|diff`: inspection and maintenance of planning
// databases (docs/database.md). Exit codes: sysexits.h for errors (64 usage, 65 bad data,
// 66 no input, 74 I/O, 78 config); `validate` and `merge` exit 65 when they found bad rows;
// `diff` exits 0 when the databases hold the same entries and 1 when they differ (solution content
// only: wall times and host are run statistics, listed with --timings).
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <tuple>

#include "commands.hpp"
#include "distances.hpp"
#include "json_util.hpp"
#include "maneuver.hpp"
#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::cli {

namespace {

namespace sy = synthesizer;
namespace db = database;
using nlohmann::json;

std::string fmt(double v) {
  if (std::isnan(v)) return "nan";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string status_name(const std::optional<sy::EntryStatus>& s) { return s ? sy::to_string(*s) : "-"; }

json grid_json(const db::GridSpec& g) {
  json dims = json::array();
  for (std::size_t d = 0; d < g.dimensions(); ++d)
    dims.push_back({{"name", g.key_spec.names[d]},
                    {"unit", g.key_spec.units[d]},
                    {"lower", g.lower[d]},
                    {"upper", g.upper[d]},
                    {"count", g.counts[d]}});
  return {{"dimensions", dims}, {"size", g.size()}};
}

/// The scenario stored in a database, rebuilt and loaded (for poses and joint limits).
struct StoredScenario {
  planner::Scenario scenario;
  planner::ScenarioModels models;
};

StoredScenario stored_scenario(const db::Metadata& m, const std::string& path) {
  StoredScenario s;
  try {
    s.scenario = planner::scenario_from_bundle(m.scenario.text, path + ":scenario", m.scenario.files);
    s.models = planner::load_models(s.scenario);
  } catch (const Error& e) {
    throw Error(path + ": the stored scenario cannot be rebuilt: " + e.what(), ErrorKind::Data);
  }
  return s;
}

// ---------------------------------------------------------------- info
struct InfoOptions {
  std::string file;
  bool json = false;
  std::string list;
};

int run_info(const InfoOptions& o) {
  const db::Reader r(o.file);
  const db::Metadata& m = r.metadata();
  const db::Progress p = r.progress();
  if (!o.list.empty()) {
    const auto& v = o.list == "done" ? p.done : o.list == "failed" ? p.failed : o.list == "out-of-range" ? p.out_of_range : p.missing;
    std::cout << db::format_ranges(v) << "\n";
    return 0;
  }
  const auto bytes = std::filesystem::file_size(o.file);
  const std::int64_t n = r.count();
  json out = {{"file", o.file},
              {"schema_version", m.schema_version},
              {"application_id", "0x54474442 (TGDB)"},
              {"scenario", {{"source", m.scenario.source}, {"signature", m.scenario.signature},
                            {"files", json::array()}}},
              {"grid", grid_json(m.grid)},
              {"code_version", m.code_version},
              {"dependencies", m.dependencies},
              {"global_seed", m.global_seed},
              {"created_utc", m.created_utc},
              {"entries", n},
              {"done", p.done.size()},
              {"failed", p.failed.size()},
              {"missing", p.missing.size()},
              {"out_of_range", p.out_of_range.size()},
              {"file_bytes", bytes},
              {"bytes_per_entry", n > 0 ? json(static_cast<double>(bytes) / static_cast<double>(n)) : json(nullptr)}};
  for (const auto& [path, text] : m.scenario.files) out["scenario"]["files"].push_back(path);
  if (o.json) {
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  std::cout << o.file << ": tumblegrasp database, schema version " << m.schema_version << "\n"
            << "  scenario    " << m.scenario.source << " (" << m.scenario.signature << ")\n"
            << "  grid        " << m.grid.size() << " nodes:";
  for (std::size_t d = 0; d < m.grid.dimensions(); ++d)
    std::cout << " " << m.grid.key_spec.names[d] << " [" << fmt(m.grid.lower[d]) << ", " << fmt(m.grid.upper[d])
              << "] x" << m.grid.counts[d];
  std::cout << "\n  code        " << m.code_version << "\n  created     " << m.created_utc << "\n  entries     "
            << n << ": " << p.done.size() << " done, " << p.failed.size() << " failed, " << p.missing.size()
            << " missing, " << p.out_of_range.size() << " out of range\n  size        " << bytes << " bytes";
  if (n > 0) std::cout << " (" << fmt(static_cast<double>(bytes) / static_cast<double>(n)) << " per entry)";
  std::cout << "\n";
  return 0;
}

// ---------------------------------------------------------------- validate
struct ValidateOptions {
  std::string file, scenario;
  bool json = false;
};

int run_validate(const ValidateOptions& o) {
  std::optional<std::string> expected;
  if (!o.scenario.empty()) expected = planner::scenario_signature(planner::load_scenario_file(o.scenario));
  db::ValidationReport r = db::validate(o.file, expected);
  // The stored bundle must rebuild to a scenario with the stored signature.
  if (r.problems.empty() || r.problems.front().rfind("integrity_check", 0) != 0) {
    try {
      const db::Reader reader(o.file, {.expected_signature = std::nullopt, .quick_check = false});
      const StoredScenario s = stored_scenario(reader.metadata(), o.file);
      const std::string sig = planner::scenario_signature(s.scenario);
      if (sig != reader.metadata().scenario.signature)
        r.problems.push_back("meta: the stored scenario bundle has signature " + sig + ", the database records " +
                             reader.metadata().scenario.signature);
    } catch (const Error& e) {
      r.problems.push_back(e.what());
    }
  }
  if (o.json) {
    std::cout << json{{"file", o.file}, {"ok", r.ok()}, {"entries", r.entries}, {"usable", r.usable},
                      {"problems", r.problems}}
                     .dump(2)
              << "\n";
  } else {
    for (const auto& p : r.problems) std::cout << o.file << ": " << p << "\n";
    std::cout << o.file << ": " << (r.ok() ? "valid" : "INVALID") << ", " << r.entries << " entries (" << r.usable
              << " usable), " << r.problems.size() << " problems\n";
  }
  return r.ok() ? 0 : 65;
}

// ---------------------------------------------------------------- merge
struct MergeOptions {
  std::string output;
  std::vector<std::string> shards;
  bool json = false;
};

int run_merge(const MergeOptions& o) {
  const db::MergeReport r = db::merge(o.output, o.shards);
  if (o.json) {
    json conflicts = json::array(), rejected = json::array();
    for (const auto& c : r.conflicts)
      conflicts.push_back({{"grid_index", c.grid_index}, {"shard", c.shard}, {"replaced", c.replaced},
                           {"kept_status", sy::to_string(c.kept_status)}, {"kept_cost", js::number(c.kept_cost)},
                           {"other_status", sy::to_string(c.other_status)},
                           {"other_cost", js::number(c.other_cost)}});
    for (const auto& x : r.rejected)
      rejected.push_back({{"grid_index", x.grid_index}, {"shard", x.shard}, {"reason", x.reason}});
    std::cout << json{{"output", o.output}, {"added", r.added}, {"identical", r.identical},
                      {"conflicts", conflicts}, {"rejected", rejected}, {"warnings", r.warnings}}
                     .dump(2)
              << "\n";
  } else {
    for (const auto& w : r.warnings) std::cerr << "warning: " << w << "\n";
    for (const auto& c : r.conflicts)
      std::cout << "conflict grid_index " << c.grid_index << " from " << c.shard << ": kept "
                << sy::to_string(c.kept_status) << " cost " << fmt(c.kept_cost) << " over "
                << sy::to_string(c.other_status) << " cost " << fmt(c.other_cost)
                << (c.replaced ? " (replaced the stored entry)" : " (stored entry kept)") << "\n";
    for (const auto& x : r.rejected)
      std::cout << "rejected grid_index " << x.grid_index << " from " << x.shard << ": " << x.reason << "\n";
    std::cout << o.output << ": merged " << o.shards.size() << " shards: " << r.added << " added, " << r.identical
              << " identical, " << r.conflicts.size() << " conflicts, " << r.rejected.size() << " rejected\n";
  }
  return r.rejected.empty() ? 0 : 65;
}

// ---------------------------------------------------------------- export
struct ExportOptions {
  std::string file, output, format = "sqlite", indices, scenario;
  double rate = 20.0;
  bool every_pair = false;
};

// The collision model of the exported distances: the stored scenario's, or the `collision` section
// of --scenario applied to the stored models (the entries were planned with their geometry and
// kinematics); null without one (no distance fields).
std::shared_ptr<const collision::CollisionModel> export_collision_model(const ExportOptions& o,
                                                                        const StoredScenario& s) {
  if (o.scenario.empty()) return s.models.collision;
  const planner::Scenario f = planner::load_scenario_file(o.scenario);
  if (!f.collision.enabled)
    throw Error(o.scenario + ": field 'collision': expected a collision section with checking enabled "
                "(--scenario gives db export the pairs and margins to report)");
  auto text_of = [](const planner::Scenario& sc, const std::string& path) {
    const auto it = sc.files.find(path);
    return it == sc.files.end() ? std::string() : it->second;
  };
  for (const auto& [what, mine, stored] :
       {std::tuple<const char*, std::string, std::string>{"chaser.urdf", text_of(f, f.chaser_urdf),
                                                          text_of(s.scenario, s.scenario.chaser_urdf)},
        {"target.urdf", text_of(f, f.target_urdf), text_of(s.scenario, s.scenario.target_urdf)}})
    if (mine != stored)
      std::cerr << "db export: warning: " << o.scenario << ": field '" << what
                << "' names a model that differs from the one stored in " << o.file
                << "; the distances use the stored model's geometry\n";
  return std::make_shared<const collision::CollisionModel>(s.models.chaser, s.models.target, f.collision, o.scenario);
}

const char* kGroupNames[kPairGroups] = {"target", "bus", "self"};

double group_margin(const collision::CollisionSettings& cs, int group) {
  return group == 0 ? cs.margin_target : group == 1 ? cs.margin_bus : cs.margin_self;
}

json collision_header(const collision::CollisionModel& cm, const std::string& source) {
  json pairs = json::array();
  for (const auto& p : cm.pairs())
    pairs.push_back({{"name", p.name}, {"group", collision::group_name(p.group)}, {"margin", p.margin},
                     {"near_grasp_allowed", p.near_grasp_allowed}});
  json margins;
  for (int g = 0; g < kPairGroups; ++g) margins[kGroupNames[g]] = group_margin(cm.settings(), g);
  return {{"source", source}, {"margins", margins}, {"nominal_margin_fraction", 0.5}, {"pairs", pairs}};
}

json sample_distances_json(const collision::CollisionModel& cm, const std::array<GroupMinimum, kPairGroups>& groups) {
  json out;
  for (int g = 0; g < kPairGroups; ++g) {
    const GroupMinimum& m = groups[static_cast<std::size_t>(g)];
    out[kGroupNames[g]] = {{"distance", js::number(m.distance)},
                           {"pair", m.pair < 0 ? json(nullptr) : json(cm.pairs()[static_cast<std::size_t>(m.pair)].name)},
                           {"margin", group_margin(cm.settings(), g)}};
  }
  return out;
}

// Per pair its minimum over the entry, and per group the pair with the lowest one.
void entry_distances_json(const collision::CollisionModel& cm, const ManeuverDistances& d, json& je) {
  json pairs = json::array();
  json summary = json::object();
  std::array<int, kPairGroups> best{-1, -1, -1};
  for (std::size_t i = 0; i < d.pairs.size(); ++i) {
    const collision::CollisionPair& p = cm.pairs()[i];
    const PairMinimum& m = d.pairs[i];
    pairs.push_back({{"pair", p.name}, {"group", collision::group_name(p.group)}, {"margin", p.margin},
                     {"near_grasp_allowed", p.near_grasp_allowed}, {"min_distance", js::number(m.distance)},
                     {"t", js::number(m.t)}, {"phase", m.samples > 0 ? json(to_string(m.phase)) : json(nullptr)},
                     {"samples", m.samples}});
    int& b = best[static_cast<std::size_t>(p.group)];
    if (m.samples > 0 && (b < 0 || m.distance < d.pairs[static_cast<std::size_t>(b)].distance)) b = static_cast<int>(i);
  }
  for (int g = 0; g < kPairGroups; ++g) {
    const int b = best[static_cast<std::size_t>(g)];
    if (b < 0) continue;
    const PairMinimum& m = d.pairs[static_cast<std::size_t>(b)];
    summary[kGroupNames[g]] = {{"pair", cm.pairs()[static_cast<std::size_t>(b)].name},
                               {"min_distance", js::number(m.distance)}, {"t", m.t}, {"phase", to_string(m.phase)},
                               {"margin", group_margin(cm.settings(), g)}};
  }
  je["distance_summary"] = summary;
  je["pair_distances"] = pairs;
}

void write_csv_header(std::ostream& out, const db::Metadata& m, int nj, const collision::CollisionModel* cm,
                      bool every_pair) {
  out << "grid_index,status";
  for (const auto& n : m.grid.key_spec.names) out << ",key_" << n;
  out << ",t,phase";
  for (const char* v : {"q", "qd"})
    for (int j = 1; j <= nj; ++j) out << "," << v << j;
  for (const char* p : {"base", "ee", "target", "grasp"})
    for (const char* c : {"px", "py", "pz", "qw", "qx", "qy", "qz"}) out << "," << p << "_" << c;
  out << ",ee_vx,ee_vy,ee_vz,ee_wx,ee_wy,ee_wz,camera_pitch,camera_depth,camera_pixel_vx,camera_pixel_vy";
  if (cm)
    for (const char* g : kGroupNames) out << ",dist_" << g << ",dist_" << g << "_pair,margin_" << g;
  if (cm && every_pair)
    for (const auto& p : cm->pairs()) out << ",pair_" << p.name;
  out << "\n";
}

// The limits the planner imposes (planner/src/approach.cpp, rigidization.cpp), for plots.
json limits_json(const StoredScenario& s) {
  const dynamics::Model& c = s.models.chaser;
  const planner::PlannerSettings& ps = s.scenario.planner;
  const Eigen::VectorXd q_lo = c.q_min.array() + ps.position_margin, q_hi = c.q_max.array() - ps.position_margin;
  const Eigen::VectorXd qd_max = c.qd_max * ps.velocity_fraction;
  return {{"q_min_urdf", js::list(c.q_min)},
          {"q_max_urdf", js::list(c.q_max)},
          {"position_margin", js::number(ps.position_margin)},
          {"q_min", js::list(q_lo)},
          {"q_max", js::list(q_hi)},
          {"qd_max_urdf", js::list(c.qd_max)},
          {"velocity_fraction", js::number(ps.velocity_fraction)},
          {"qd_max", js::list(qd_max)},
          {"pitch_mid", js::number(ps.pitch_mid)},
          {"pitch_delta", js::number(ps.pitch_delta)},
          {"pixel_velocity_max_x", js::number(ps.pixel_velocity_max_x)},
          {"pixel_velocity_max_y", js::number(ps.pixel_velocity_max_y)}};
}

int run_export(const ExportOptions& o) {
  if (o.format == "sqlite") {
    if (!o.scenario.empty() || o.every_pair)
      throw Error(std::string(o.every_pair ? "--every-pair" : "--scenario") +
                      ": only json and csv exports carry distances (got --format sqlite)",
                  ErrorKind::Usage);
    db::export_database(o.file, o.output);
    std::cerr << o.output << ": exported (self-contained, rollback journal)\n";
    return 0;
  }
  if (std::filesystem::exists(o.output))
    throw Error(o.output + ": already exists (export never overwrites)", ErrorKind::Usage);
  const db::Reader reader(o.file);
  const db::Metadata& m = reader.metadata();
  const StoredScenario s = stored_scenario(m, o.file);
  const std::shared_ptr<const collision::CollisionModel> cm = export_collision_model(o, s);
  std::vector<sy::Entry> entries;
  if (o.indices.empty()) {
    entries = reader.read_entries();
  } else {
    for (double v : parse_number_list(o.indices, "--grid-index", -1)) {
      const auto i = static_cast<std::int64_t>(v);
      if (static_cast<double>(i) != v) throw Error("--grid-index: " + fmt(v) + " is not an integer", ErrorKind::Usage);
      auto e = reader.read_entry(i);
      if (!e) throw Error(o.file + ": no entry with grid_index " + std::to_string(i), ErrorKind::Data);
      entries.push_back(std::move(*e));
    }
  }
  const std::string tmp = o.output + ".tmp";
  // Never leave a partial file behind: the output appears only when complete.
  struct RemoveOnError {
    const std::string& path;
    bool done = false;
    ~RemoveOnError() {
      std::error_code ec;
      if (!done) std::filesystem::remove(path, ec);
    }
  } guard{tmp};
  std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
  if (!out) throw Error(o.output + ": cannot open for writing", ErrorKind::IO);
  out.precision(17);
  const int nj = s.models.chaser.n_joints;
  if (o.every_pair && !cm)
    throw Error("--every-pair: " + o.file + " stores a scenario without a collision section; give one with --scenario",
                ErrorKind::Usage);
  if (o.format == "csv") write_csv_header(out, m, nj, cm.get(), o.every_pair);
  if (o.format == "json") {
    json head = {{"format", "tumblegrasp-export"},
                 {"format_version", 1},
                 {"database", o.file},
                 {"scenario", {{"name", s.scenario.name}, {"signature", m.scenario.signature}}},
                 {"code_version", m.code_version},
                 {"key_names", m.grid.key_spec.names},
                 {"key_units", m.grid.key_spec.units},
                 {"joint_names", s.models.chaser.joint_names},
                 {"rate_hz", o.rate},
                 {"limits", limits_json(s)}};
    if (cm) head["collision"] = collision_header(*cm, o.scenario.empty() ? "database" : o.scenario);
    std::string text = head.dump();
    text.pop_back();  // reopen the object to stream the entries
    out << text << ",\"entries\":[\n";
  }
  bool first = true;
  for (const auto& e : entries) {
    std::vector<ManeuverSample> samples;
    if (sy::is_usable(e.status)) samples = replay_maneuver(s.scenario, s.models, e, o.rate);
    ManeuverDistances dist;
    if (cm) dist = maneuver_distances(*cm, s.models.chaser, samples, o.every_pair);
    if (o.format == "json") {
      json je = {{"grid_index", e.grid_index},
                 {"key", js::list(e.key)},
                 {"status", sy::to_string(e.status)},
                 {"cost", js::number(e.cost)},
                 {"max_constraint_violation", js::number(e.max_constraint_violation)},
                 {"seed", e.seed},
                 {"phases", {{"t_f1", e.phases.t_f1}, {"t_f2", e.phases.t_f2}, {"t_f3", e.phases.t_f3}}},
                 {"target", {{"mass", js::number(e.target.mass)}, {"inertia", js::list(e.target.principal_inertia)}}},
                 {"samples", json::array()}};
      if (cm && !samples.empty()) entry_distances_json(*cm, dist, je);
      for (std::size_t k = 0; k < samples.size(); ++k) {
        const ManeuverSample& smp = samples[k];
        je["samples"].push_back({{"t", smp.t},
                                 {"phase", to_string(smp.phase)},
                                 {"q", js::list(smp.q)},
                                 {"qd", js::list(smp.qd)},
                                 {"base_pose", js::pose(smp.base)},
                                 {"ee_pose", js::pose(smp.ee)},
                                 {"target_pose", js::pose(smp.target)},
                                 {"grasp_pose", js::pose(smp.grasp)},
                                 {"ee_twist", js::list(smp.ee_twist)},
                                 {"camera",
                                  {{"pitch", js::number(smp.camera.pitch)},
                                   {"depth", js::number(smp.camera.depth)},
                                   {"pixel_vx", js::number(smp.camera.pixel_vx)},
                                   {"pixel_vy", js::number(smp.camera.pixel_vy)}}}});
        if (cm) je["samples"].back()["distances"] = sample_distances_json(*cm, dist.samples[k]);
        if (o.every_pair) {
          json every = json::array();
          for (const double d : dist.every[k]) every.push_back(js::number(d));
          je["samples"].back()["pair_distances"] = std::move(every);
        }
      }
      out << (first ? "" : ",\n") << je.dump();
    } else {
      for (std::size_t k = 0; k < samples.size(); ++k) {
        const ManeuverSample& smp = samples[k];
        out << e.grid_index << "," << sy::to_string(e.status);
        for (Eigen::Index d = 0; d < e.key.size(); ++d) out << "," << e.key(d);
        out << "," << smp.t << "," << to_string(smp.phase);
        for (Eigen::Index j = 0; j < smp.q.size(); ++j) out << "," << smp.q(j);
        for (Eigen::Index j = 0; j < smp.qd.size(); ++j) out << "," << smp.qd(j);
        for (const auto* H : {&smp.base, &smp.ee, &smp.target, &smp.grasp}) {
          const Eigen::Vector4d qw = dynamics::quaternion_wxyz(H->R);
          out << "," << H->p.x() << "," << H->p.y() << "," << H->p.z() << "," << qw[0] << "," << qw[1] << ","
              << qw[2] << "," << qw[3];
        }
        for (Eigen::Index i = 0; i < 6; ++i) out << "," << smp.ee_twist(i);
        out << "," << smp.camera.pitch << "," << smp.camera.depth << "," << smp.camera.pixel_vx << ","
            << smp.camera.pixel_vy;
        if (cm)
          for (int g = 0; g < kPairGroups; ++g) {
            const GroupMinimum& gm = dist.samples[k][static_cast<std::size_t>(g)];
            out << "," << gm.distance << ","
                << (gm.pair < 0 ? std::string() : cm->pairs()[static_cast<std::size_t>(gm.pair)].name) << ","
                << group_margin(cm->settings(), g);
          }
        if (o.every_pair)
          for (const double d : dist.every[k]) out << "," << d;
        out << "\n";
      }
    }
    first = false;
  }
  if (o.format == "json") out << "\n]}\n";
  out.close();
  if (!out) throw Error(o.output + ": write failed", ErrorKind::IO);
  std::filesystem::rename(tmp, o.output);
  guard.done = true;
  std::cerr << o.output << ": " << entries.size() << " entries exported as " << o.format << " at " << o.rate << " Hz";
  if (cm) std::cerr << " with the signed distances of " << cm->pairs().size() << " collision pairs";
  std::cerr << "\n";
  return 0;
}

// ---------------------------------------------------------------- diff
struct DiffOptions {
  std::string a, b;
  bool json = false;
  bool timings = false;
};

json diff_json(const db::EntryDiff& d) {
  return {{"grid_index", d.grid_index},
          {"status_a", d.status_a ? json(sy::to_string(*d.status_a)) : json(nullptr)},
          {"status_b", d.status_b ? json(sy::to_string(*d.status_b)) : json(nullptr)},
          {"cost_a", js::number(d.cost_a)},
          {"cost_b", js::number(d.cost_b)},
          {"cost_delta", js::number(d.cost_b - d.cost_a)},
          {"violation_a", js::number(d.violation_a)},
          {"violation_b", js::number(d.violation_b)},
          {"violation_delta", js::number(d.violation_b - d.violation_a)}};
}

int run_diff(const DiffOptions& o) {
  const db::DiffReport r = db::diff(o.a, o.b);
  if (o.json) {
    json out = {{"a", o.a}, {"b", o.b}, {"unchanged", r.unchanged}, {"metadata_changes", r.metadata_changes},
                {"added", json::array()}, {"removed", json::array()}, {"changed", json::array()}};
    for (const auto& d : r.added) out["added"].push_back(diff_json(d));
    for (const auto& d : r.removed) out["removed"].push_back(diff_json(d));
    for (const auto& d : r.changed) out["changed"].push_back(diff_json(d));
    if (o.timings) {
      out["run_changes"] = json::array();
      for (const auto& t : r.run_changes)
        out["run_changes"].push_back({{"grid_index", t.grid_index},
                                      {"wall_time_s_a", js::number(t.wall_time_a)},
                                      {"wall_time_s_b", js::number(t.wall_time_b)},
                                      {"host_a", t.host_a},
                                      {"host_b", t.host_b}});
    }
    std::cout << out.dump(2) << "\n";
  } else {
    for (const auto& c : r.metadata_changes) std::cout << "meta    " << c << "\n";
    auto line = [](const char* what, const db::EntryDiff& d) {
      std::cout << what << " " << d.grid_index << ": " << status_name(d.status_a) << " -> " << status_name(d.status_b)
                << ", cost " << fmt(d.cost_a) << " -> " << fmt(d.cost_b) << " (" << fmt(d.cost_b - d.cost_a)
                << "), violation " << fmt(d.violation_a) << " -> " << fmt(d.violation_b) << " ("
                << fmt(d.violation_b - d.violation_a) << ")\n";
    };
    for (const auto& d : r.added) line("added  ", d);
    for (const auto& d : r.removed) line("removed", d);
    for (const auto& d : r.changed) line("changed", d);
    if (o.timings)
      for (const auto& t : r.run_changes)
        std::cout << "timing  " << t.grid_index << ": wall " << fmt(t.wall_time_a) << " s -> " << fmt(t.wall_time_b)
                  << " s, host '" << t.host_a << "' -> '" << t.host_b << "'\n";
    std::cout << r.added.size() << " added, " << r.removed.size() << " removed, " << r.changed.size()
              << " changed, " << r.unchanged << " unchanged";
    if (o.timings) std::cout << ", " << r.run_changes.size() << " with other run statistics";
    std::cout << "\n";
  }
  return r.empty() ? 0 : 1;
}

}  // namespace

Command add_db_command(CLI::App& parent) {
  CLI::App* app = parent.add_subcommand("db", "Inspect, validate, merge, export and compare planning databases");
  app->require_subcommand(1);

  auto info = std::make_shared<InfoOptions>();
  CLI::App* c_info = app->add_subcommand("info", "Scenario, grid, versions, progress and size of a database");
  c_info->add_option("file", info->file, "database file")->required();
  c_info->add_flag("--json", info->json, "print one JSON object");
  c_info->add_option("--list", info->list, "print the done, failed or missing grid indices as ranges (e.g. 0-3,7)")
      ->check(CLI::IsMember({"done", "failed", "missing", "out-of-range"}));

  auto val = std::make_shared<ValidateOptions>();
  CLI::App* c_val = app->add_subcommand("validate", "integrity_check plus semantic checks of every row (exit 65 if bad)");
  c_val->add_option("file", val->file, "database file")->required();
  c_val->add_option("--scenario", val->scenario, "require the database to be planned for this scenario file");
  c_val->add_flag("--json", val->json, "print one JSON object");

  auto mrg = std::make_shared<MergeOptions>();
  CLI::App* c_mrg = app->add_subcommand("merge", "Merge shards into one database (idempotent; better entry wins)");
  c_mrg->add_option("-o,--output", mrg->output, "output database (created if missing)")->required();
  c_mrg->add_option("shards", mrg->shards, "shard databases")->required();
  c_mrg->add_flag("--json", mrg->json, "print one JSON object");

  auto exp = std::make_shared<ExportOptions>();
  CLI::App* c_exp = app->add_subcommand("export", "Self-contained copy for the robot, or JSON/CSV samples for plotting");
  c_exp->add_option("file", exp->file, "database file")->required();
  c_exp->add_option("-o,--output", exp->output, "output file (never overwritten)")->required();
  c_exp->add_option("--format", exp->format, "sqlite (VACUUM INTO), json or csv")
      ->check(CLI::IsMember({"sqlite", "json", "csv"}));
  c_exp->add_option("--rate", exp->rate, "sampling rate of json/csv samples in Hz (default 20)");
  c_exp->add_option("--grid-index", exp->indices, "only these grid indices, comma-separated (json/csv)");
  c_exp->add_option("--scenario", exp->scenario,
                    "json/csv: report the signed distances of this scenario file's collision section (default: the "
                    "stored scenario's, if it has one)");
  c_exp->add_flag("--every-pair", exp->every_pair,
                  "json/csv: also every checked pair's signed distance at every sample (null/nan where it does not "
                  "count)");

  auto dif = std::make_shared<DiffOptions>();
  CLI::App* c_dif = app->add_subcommand("diff", "Entries added, removed and changed from A to B (exit 1 if any)");
  c_dif->add_option("a", dif->a, "old database")->required();
  c_dif->add_option("b", dif->b, "new database")->required();
  c_dif->add_flag("--json", dif->json, "print one JSON object");
  c_dif->add_flag("--timings", dif->timings,
                  "also list entries whose run statistics (wall times, host) differ; never affects the exit code");

  auto cov = std::make_shared<std::pair<std::string, bool>>();
  CLI::App* c_cov = app->add_subcommand(
      "coverage", "Status counts and the failed, missing and out-of-range nodes as ranges (exit 2 if any is missing)");
  c_cov->add_option("file", cov->first, "database file")->required();
  c_cov->add_flag("--json", cov->second, "print one JSON object");

  struct NeighbourArgs {
    std::string file;
    int jobs = 0;
    double tolerance = 1e-3;
    bool json = false;
  };
  auto nb = std::make_shared<NeighbourArgs>();
  CLI::App* c_nb = app->add_subcommand(
      "neighbours", "Re-solve every node from each neighbour's solution and compare with the stored cost (reads only; "
                    "exit 1 if a node improves by more than --tolerance)");
  c_nb->add_option("file", nb->file, "database file")->required();
  c_nb->add_option("--jobs", nb->jobs, "worker processes (default: one per core)")->check(CLI::NonNegativeNumber);
  c_nb->add_option("--tolerance", nb->tolerance, "relative improvement that counts (default 1e-3)")->check(CLI::NonNegativeNumber);
  c_nb->add_flag("--json", nb->json, "print one JSON object");

  return {app, [=] {
            if (c_cov->parsed()) return run_coverage(cov->first, cov->second);
            if (c_nb->parsed()) return run_neighbours(nb->file, nb->jobs, nb->tolerance, nb->json);
            if (c_info->parsed()) return run_info(*info);
            if (c_val->parsed()) return run_validate(*val);
            if (c_mrg->parsed()) return run_merge(*mrg);
            if (c_exp->parsed()) return run_export(*exp);
            if (c_dif->parsed()) return run_diff(*dif);
            return 64;
          }};
}

}  // namespace tumblegrasp::cli
