// `tumblegrasp db export`: a self-contained SQLite copy for the robot (VACUUM INTO), or the entries'
// samples as JSON or CSV for plotting, with the signed distances of a collision section
// (docs/database.md, docs/collision.md).
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <tuple>

#include "commands.hpp"
#include "db_common.hpp"
#include "distances.hpp"
#include "json_util.hpp"
#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/database/write_target.hpp"

namespace tumblegrasp::cli {

namespace sy = synthesizer;
namespace db = database;
using nlohmann::json;

namespace {

// The collision model of the exported distances: the stored scenario's, or the `collision` section
// of --scenario applied to the stored models (the entries were planned with their geometry and
// kinematics); null without one (no distance fields).
std::shared_ptr<const collision::CollisionModel> export_collision_model(const ExportOptions& o,
                                                                        const StoredScenario& s) {
  if (o.scenario.empty()) return s.models.collision;
  const planner::Scenario f = planner::load_scenario_file(o.scenario);
  if (!f.collision.enabled)
    throw Error(o.scenario +
                ": field 'collision': expected a collision section with checking enabled "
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
    pairs.push_back({{"name", p.name},
                     {"group", collision::group_name(p.group)},
                     {"margin", p.margin},
                     {"near_grasp_allowed", p.near_grasp_allowed}});
  json margins;
  for (int g = 0; g < kPairGroups; ++g) margins[kGroupNames[g]] = group_margin(cm.settings(), g);
  return {{"source", source}, {"margins", margins}, {"nominal_margin_fraction", 0.5}, {"pairs", pairs}};
}

json sample_distances_json(const collision::CollisionModel& cm, const std::array<GroupMinimum, kPairGroups>& groups) {
  json out;
  for (int g = 0; g < kPairGroups; ++g) {
    const GroupMinimum& m = groups[static_cast<std::size_t>(g)];
    out[kGroupNames[g]] = {
        {"distance", js::number(m.distance)},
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
    pairs.push_back({{"pair", p.name},
                     {"group", collision::group_name(p.group)},
                     {"margin", p.margin},
                     {"near_grasp_allowed", p.near_grasp_allowed},
                     {"min_distance", js::number(m.distance)},
                     {"t", js::number(m.t)},
                     {"phase", m.samples > 0 ? json(to_string(m.phase)) : json(nullptr)},
                     {"samples", m.samples}});
    int& b = best[static_cast<std::size_t>(p.group)];
    if (m.samples > 0 && (b < 0 || m.distance < d.pairs[static_cast<std::size_t>(b)].distance)) b = static_cast<int>(i);
  }
  for (int g = 0; g < kPairGroups; ++g) {
    const int b = best[static_cast<std::size_t>(g)];
    if (b < 0) continue;
    const PairMinimum& m = d.pairs[static_cast<std::size_t>(b)];
    summary[kGroupNames[g]] = {{"pair", cm.pairs()[static_cast<std::size_t>(b)].name},
                               {"min_distance", js::number(m.distance)},
                               {"t", m.t},
                               {"phase", to_string(m.phase)},
                               {"margin", group_margin(cm.settings(), g)}};
  }
  je["distance_summary"] = summary;
  je["pair_distances"] = pairs;
}

// Writes the header; returns the number of per-sample columns (from t to the last distance).
int write_csv_header(std::ostream& out, const db::Metadata& m, int nj, const collision::CollisionModel* cm,
                     bool every_pair) {
  std::vector<std::string> sample{"t", "phase"};
  for (const char* v : {"q", "qd"})
    for (int j = 1; j <= nj; ++j) sample.push_back(v + std::to_string(j));
  for (const char* p : {"base", "ee", "target", "grasp"})
    for (const char* c : {"px", "py", "pz", "qw", "qx", "qy", "qz"}) sample.push_back(std::string(p) + "_" + c);
  for (const char* c : {"ee_vx", "ee_vy", "ee_vz", "ee_wx", "ee_wy", "ee_wz", "camera_pitch", "camera_depth",
                        "camera_pixel_vx", "camera_pixel_vy"})
    sample.push_back(c);
  if (cm)
    for (const std::string g : kGroupNames)
      for (const std::string& c : {"dist_" + g, "dist_" + g + "_pair", "margin_" + g}) sample.push_back(c);
  if (cm && every_pair)
    for (const auto& p : cm->pairs()) sample.push_back("pair_" + p.name);
  out << "grid_index,status";
  for (const auto& n : m.grid.key_spec.names) out << ",key_" << n;
  for (const std::string& c : sample) out << "," << c;
  out << ",failure_phase,failure_kind,failure_index,failure_t,failure_value,failure_bound,failure_solver_status,"
         "failure_constraint\n";
  return static_cast<int>(sample.size());
}

// One CSV field: quoted (with doubled quotes) when it holds a comma, a quote or a line break.
std::string csv_field(const std::string& v) {
  if (v.find_first_of(",\"\n\r") == std::string::npos) return v;
  std::string q = "\"";
  for (char c : v) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// The failure columns: empty for a usable entry; numbers in their shortest exact text.
void write_csv_failure(std::ostream& out, const sy::FailureRecord& f) {
  if (f.empty()) {
    out << ",,,,,,,,";
    return;
  }
  out << "," << sy::to_string(f.phase) << "," << sy::to_string(f.kind) << ",";
  if (f.index >= 0) out << f.index;
  for (const double v : {f.t, f.value, f.bound}) {
    out << ",";
    char buf[32];
    if (!std::isnan(v)) out.write(buf, std::to_chars(buf, buf + sizeof buf, v).ptr - buf);
  }
  out << "," << csv_field(f.solver_status) << "," << csv_field(f.constraint);
}

// The limits the planner imposes (planner/src/approach.cpp, rigidization.cpp), for plots.
json limits_json(const StoredScenario& s) {
  const dynamics::Model& c = s.models.chaser;
  const planner::PlannerSettings& ps = s.scenario.planner;
  const planner::JointLimits lim = planner::planner_joint_limits(c, ps);
  const Eigen::VectorXd &q_lo = lim.q_lo, &q_hi = lim.q_hi, &qd_max = lim.qd_max;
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

// A failed write of the export's temporary file: names the output, the file written and the
// operating system's cause (ENOSPC, EFBIG, EROFS, EACCES, ...).
[[noreturn]] void export_write_failed(const std::string& output, const std::string& tmp, int err) {
  throw Error(output + ": write failed (writing " + tmp + "): " + (err != 0 ? std::strerror(err) : "unknown cause") +
                  "; nothing was exported",
              ErrorKind::IO);
}

// `db export --format sqlite`: the self-contained copy (distances are not part of it).
int export_sqlite(const ExportOptions& o) {
  if (!o.scenario.empty() || o.every_pair)
    throw Error(std::string(o.every_pair ? "--every-pair" : "--scenario") +
                    ": only json and csv exports carry distances (got --format sqlite)",
                ErrorKind::Usage);
  db::export_database(o.file, o.output);
  std::cerr << o.output << ": exported (self-contained, rollback journal)\n";
  return 0;
}

// The entries to export: all, or those of --grid-index (Usage for a non-integer, Data for a
// missing one).
std::vector<sy::Entry> export_entries(const ExportOptions& o, const db::Reader& reader) {
  if (o.indices.empty()) return reader.read_entries();
  std::vector<sy::Entry> entries;
  for (double v : parse_number_list(o.indices, "--grid-index", -1)) {
    const auto i = static_cast<std::int64_t>(v);
    if (static_cast<double>(i) != v) throw Error("--grid-index: " + fmt(v) + " is not an integer", ErrorKind::Usage);
    auto e = reader.read_entry(i);
    if (!e) throw Error(o.file + ": no entry with grid_index " + std::to_string(i), ErrorKind::Data);
    entries.push_back(std::move(*e));
  }
  return entries;
}

// Removes `path` on destruction unless `done`: the output appears only when complete.
struct RemoveOnError {
  const std::string& path;
  bool done = false;
  ~RemoveOnError() {
    std::error_code ec;
    if (!done) std::filesystem::remove(path, ec);
  }
};

// The JSON export's header object, left open for the streamed "entries" array.
void write_json_head(std::ostream& out, const ExportOptions& o, const db::Metadata& m, const StoredScenario& s,
                     const collision::CollisionModel* cm) {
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

json sample_json(const ManeuverSample& smp) {
  return {{"t", smp.t},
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
            {"pixel_vy", js::number(smp.camera.pixel_vy)}}}};
}

// One entry of the JSON export: its record, the distances (with a collision model) and samples.
json entry_json(const sy::Entry& e, const std::vector<ManeuverSample>& samples, const ManeuverDistances& dist,
                const collision::CollisionModel* cm, bool every_pair) {
  json je = {{"grid_index", e.grid_index},
             {"key", js::list(e.key)},
             {"status", sy::to_string(e.status)},
             {"failure", e.failure},
             {"failure_record", js::failure_record(e.failure_record)},
             {"cost", js::number(e.cost)},
             {"max_constraint_violation", js::number(e.max_constraint_violation)},
             {"seed", e.seed},
             {"phases", {{"t_f1", e.phases.t_f1}, {"t_f2", e.phases.t_f2}, {"t_f3", e.phases.t_f3}}},
             {"target", {{"mass", js::number(e.target.mass)}, {"inertia", js::list(e.target.principal_inertia)}}},
             {"samples", json::array()}};
  if (cm && !samples.empty()) entry_distances_json(*cm, dist, je);
  for (std::size_t k = 0; k < samples.size(); ++k) {
    je["samples"].push_back(sample_json(samples[k]));
    if (cm) je["samples"].back()["distances"] = sample_distances_json(*cm, dist.samples[k]);
    if (every_pair) {
      json every = json::array();
      for (const double d : dist.every[k]) every.push_back(js::number(d));
      je["samples"].back()["pair_distances"] = std::move(every);
    }
  }
  return je;
}

// The CSV columns of sample k from t on (no line break): the sample, the group distances and
// every pair's.
void write_csv_sample(std::ostream& out, const ManeuverSample& smp, const ManeuverDistances& dist, std::size_t k,
                      const collision::CollisionModel* cm, bool every_pair) {
  out << "," << smp.t << "," << to_string(smp.phase);
  for (Eigen::Index j = 0; j < smp.q.size(); ++j) out << "," << smp.q(j);
  for (Eigen::Index j = 0; j < smp.qd.size(); ++j) out << "," << smp.qd(j);
  for (const auto* H : {&smp.base, &smp.ee, &smp.target, &smp.grasp}) {
    const Eigen::Vector4d qw = dynamics::quaternion_wxyz(H->R);
    out << "," << H->p.x() << "," << H->p.y() << "," << H->p.z() << "," << qw[0] << "," << qw[1] << "," << qw[2] << ","
        << qw[3];
  }
  for (Eigen::Index i = 0; i < 6; ++i) out << "," << smp.ee_twist(i);
  out << "," << smp.camera.pitch << "," << smp.camera.depth << "," << smp.camera.pixel_vx << "," << smp.camera.pixel_vy;
  if (cm)
    for (int g = 0; g < kPairGroups; ++g) {
      const GroupMinimum& gm = dist.samples[k][static_cast<std::size_t>(g)];
      out << "," << gm.distance << ","
          << (gm.pair < 0 ? std::string() : cm->pairs()[static_cast<std::size_t>(gm.pair)].name) << ","
          << group_margin(cm->settings(), g);
    }
  if (every_pair)
    for (const double d : dist.every[k]) out << "," << d;
}

// The CSV rows of one entry: one per sample, or for an unusable entry one with its failure
// record and empty sample columns.
void write_csv_entry(std::ostream& out, const sy::Entry& e, const std::vector<ManeuverSample>& samples,
                     const ManeuverDistances& dist, const collision::CollisionModel* cm, bool every_pair,
                     int csv_sample_columns) {
  auto key_columns = [&] {
    out << e.grid_index << "," << sy::to_string(e.status);
    for (Eigen::Index d = 0; d < e.key.size(); ++d) out << "," << e.key(d);
  };
  if (samples.empty()) {
    key_columns();
    out << std::string(static_cast<std::size_t>(csv_sample_columns), ',');
    write_csv_failure(out, e.failure_record);
    out << "\n";
  }
  for (std::size_t k = 0; k < samples.size(); ++k) {
    key_columns();
    write_csv_sample(out, samples[k], dist, k, cm, every_pair);
    write_csv_failure(out, e.failure_record);
    out << "\n";
  }
}

}  // namespace

int run_export(const ExportOptions& o) {
  if (o.format == "sqlite") return export_sqlite(o);
  if (std::filesystem::exists(o.output))
    throw Error(o.output + ": already exists (export never overwrites)", ErrorKind::Usage);
  db::check_writable(o.output);
  const db::Reader reader(o.file);
  const db::Metadata& m = reader.metadata();
  const StoredScenario s = stored_scenario(m, o.file);
  const std::shared_ptr<const collision::CollisionModel> cm = export_collision_model(o, s);
  const std::vector<sy::Entry> entries = export_entries(o, reader);
  const std::string tmp = o.output + ".tmp";
  RemoveOnError guard{tmp};
  std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
  if (!out) export_write_failed(o.output, tmp, errno);
  out.precision(17);
  const int nj = s.models.chaser.n_joints;
  if (o.every_pair && !cm)
    throw Error("--every-pair: " + o.file + " stores a scenario without a collision section; give one with --scenario",
                ErrorKind::Usage);
  const int csv_sample_columns = o.format == "csv" ? write_csv_header(out, m, nj, cm.get(), o.every_pair) : 0;
  if (o.format == "json") write_json_head(out, o, m, s, cm.get());
  bool first = true;
  for (const auto& e : entries) {
    std::vector<ManeuverSample> samples;
    if (sy::is_usable(e.status)) samples = replay_maneuver(s.scenario, s.models, e, o.rate);
    ManeuverDistances dist;
    if (cm) dist = maneuver_distances(*cm, s.models.chaser, samples, o.every_pair);
    if (o.format == "json")
      out << (first ? "" : ",\n") << entry_json(e, samples, dist, cm.get(), o.every_pair).dump();
    else
      write_csv_entry(out, e, samples, dist, cm.get(), o.every_pair, csv_sample_columns);
    first = false;
    out.flush();
    if (!out) export_write_failed(o.output, tmp, errno);  // stop at the first failed write
  }
  if (o.format == "json") out << "\n]}\n";
  errno = 0;
  out.close();
  if (!out) export_write_failed(o.output, tmp, errno);
  std::filesystem::rename(tmp, o.output);
  guard.done = true;
  std::cerr << o.output << ": " << entries.size() << " entries exported as " << o.format << " at " << o.rate << " Hz";
  if (cm) std::cerr << " with the signed distances of " << cm->pairs().size() << " collision pairs";
  std::cerr << "\n";
  return 0;
}

}  // namespace tumblegrasp::cli
