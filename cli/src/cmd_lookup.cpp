// `tumblegrasp lookup`: what the controller would get for one tumble state: the selected entry,
// its approach/tracking references, and the rigidization trajectory (Eq. 16) for a measured joint
// state, or the planned one. Times are maneuver time: s from the start of the approach;
// rigidization starts at t_ri = t_f2. Exit codes: 0 on Ok or OutsideCoverage (a warning on
// stderr), 65 when no usable entry is near enough or the synthesized trajectory leaves the joint
// limits (the JSON is still printed, with the violation), sysexits.h otherwise.
#include <cmath>
#include <iostream>

#include "commands.hpp"
#include "db_common.hpp"
#include "json_util.hpp"
#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/planner/scenario.hpp"
#include "tumblegrasp/synthesizer/synthesizer.hpp"

namespace tumblegrasp::cli {

namespace {

namespace sy = synthesizer;
using nlohmann::json;

struct Options {
  std::string db, key, q0, qd0, scenario;
  double t = std::numeric_limits<double>::quiet_NaN();
  double rate = 100.0;
  double clamp_margin_deg = std::numeric_limits<double>::quiet_NaN();  // NaN: no clamp
  bool json = false;
};

std::vector<double> sample_times(double t0, double t1, double rate) {
  std::vector<double> out;
  for (long k = 0;; ++k) {
    const double t = t0 + static_cast<double>(k) / rate;
    if (t > t1 - 1e-12) break;
    out.push_back(t);
  }
  out.push_back(t1);
  return out;
}

const char* kind_name(sy::LimitKind k) {
  switch (k) {
    case sy::LimitKind::Position: return "position";
    case sy::LimitKind::Velocity: return "velocity";
    case sy::LimitKind::Acceleration: return "acceleration";
  }
  return "?";
}

// The times of a series over [t0, t1] (s): every 1 / rate from t0 and t1, or only --t when it lies
// in the interval (none when it does not).
std::vector<double> series_times(const Options& o, double t0, double t1) {
  if (std::isnan(o.t)) return sample_times(t0, t1, o.rate);
  if (o.t >= t0 && o.t <= t1) return {o.t};
  return {};
}

json entry_json(const sy::Entry& e) {
  return {{"grid_index", e.grid_index},
          {"key", js::list(e.key)},
          {"status", sy::to_string(e.status)},
          {"cost", js::number(e.cost)},
          {"max_constraint_violation", js::number(e.max_constraint_violation)},
          {"seed", e.seed},
          {"phases", {{"t_f1", e.phases.t_f1}, {"t_f2", e.phases.t_f2}, {"t_f3", e.phases.t_f3}}}};
}

// The approach and tracking references of `e` at `times` (maneuver time, s). Throws Error(Data)
// when the entry cannot evaluate one.
json references_json(const Options& o, const sy::Entry& e, const std::vector<double>& times) {
  sy::ReferenceSample rs = sy::make_reference_sample(e.num_joints());
  json refs = {{"frames", "pose and twist of E relative to G, expressed in G; twist [v; w]"},
               {"t", json::array()},
               {"position_ge", json::array()},
               {"quaternion_ge_wxyz", json::array()},
               {"twist_ge", json::array()},
               {"q", json::array()},
               {"qd", json::array()}};
  for (double t : times) {
    if (!sy::is_ok(e.reference(t, rs)))
      throw Error(o.db + ": reference evaluation failed at t = " + std::to_string(t), ErrorKind::Data);
    refs["t"].push_back(t);
    refs["position_ge"].push_back(js::list(rs.position_ge));
    refs["quaternion_ge_wxyz"].push_back(js::list(rs.quaternion_ge_wxyz));
    refs["twist_ge"].push_back(js::list(rs.twist_ge));
    refs["q"].push_back(js::list(rs.q));
    refs["qd"].push_back(js::list(rs.qd));
  }
  return refs;
}

// The synthesizer's configuration: the stored scenario's chaser limits, for nj joints. Throws
// Error(Data) when the scenario cannot be rebuilt or its chaser has another joint count.
sy::RigidizationConfig rigidization_config(const Options& o, const database::Metadata& meta, int nj,
                                           const sy::Selection& sel) {
  const planner::ScenarioModels models = stored_scenario(meta, o.db).models;
  if (models.chaser.n_joints != nj)
    throw Error(o.db + ": entries have " + std::to_string(nj) + " joints, the stored chaser " +
                    std::to_string(models.chaser.n_joints),
                ErrorKind::Data);
  sy::RigidizationConfig cfg;
  cfg.num_joints = nj;
  cfg.max_parameters = std::max(16, sel.plan().num_parameters());
  cfg.limits.q_min = models.chaser.q_min;
  cfg.limits.q_max = models.chaser.q_max;
  cfg.limits.qd_max = models.chaser.qd_max;
  if (!std::isnan(o.clamp_margin_deg)) {
    cfg.clamp_to_limits = true;
    cfg.clamp_margin = o.clamp_margin_deg * M_PI / 180.0;
  }
  return cfg;
}

// The synthesizer of `cfg`; its own check of the clamp margin is reported as --clamp-margin-deg's.
sy::RigidizationSynthesizer make_synthesizer(const Options& o, const sy::RigidizationConfig& cfg) {
  try {
    return sy::RigidizationSynthesizer(cfg);
  } catch (const Error& e) {
    if (!cfg.clamp_to_limits) throw;
    throw Error("--clamp-margin-deg " + std::to_string(o.clamp_margin_deg) + ": " + e.what(), ErrorKind::Usage);
  }
}

// The Eq. 16 start from --q0/--qd0 (measured) or the plan's own start, at t_ri = t_f2.
sy::RigidizationInput rigidization_input(const Options& o, const sy::RigidizationSynthesizer& synth,
                                         const sy::Selection& sel, int nj) {
  sy::RigidizationInput in = synth.make_input();
  if (!o.q0.empty()) {
    in.q0m = Eigen::Map<const Eigen::VectorXd>(parse_number_list(o.q0, "--q0", nj).data(), nj);
    in.qd0m = Eigen::Map<const Eigen::VectorXd>(parse_number_list(o.qd0, "--qd0", nj).data(), nj);
  } else {
    in.q0m = sel.plan().q_start;
    in.qd0m = sel.plan().qd_start;
  }
  in.t_ri = sel.entry->phases.t_f2;
  return in;
}

// The started synthesizer's trajectory at `times` and its limit check. Throws Error(Data) when
// an evaluation fails.
json rigidization_json(const Options& o, sy::RigidizationSynthesizer& synth, const sy::RigidizationInput& in,
                       bool blended, sy::Result started, const std::vector<double>& times) {
  sy::JointState js = synth.make_output();
  json rig = {
      {"source", o.q0.empty() ? "planned" : "synthesized"},
      {"blended", blended},
      {"t_ri", in.t_ri},
      {"q0m", js::list(in.q0m)},
      {"qd0m", js::list(in.qd0m)},
      {"result", sy::to_string(started)},
      {"clamp_margin", std::isnan(o.clamp_margin_deg) ? json(nullptr) : json(o.clamp_margin_deg * M_PI / 180.0)},
      {"num_clamped", synth.num_clamped()},
      {"t", json::array()},
      {"q", json::array()},
      {"qd", json::array()},
      {"qdd", json::array()}};
  const sy::LimitCheck& lc = synth.limit_check();
  rig["limit_check"] = {{"violations", lc.num_violations}};
  if (lc.num_violations > 0)
    rig["limit_check"]["first"] = {{"kind", kind_name(lc.first.kind)},
                                   {"joint", lc.first.joint},
                                   {"time", lc.first.time},
                                   {"value", lc.first.value},
                                   {"limit", lc.first.limit}};
  for (double t : times) {
    const sy::Result r = synth.evaluate(t, js);
    if (r != sy::Result::Ok && r != sy::Result::Finished && r != sy::Result::ErrorLimitViolation)
      throw Error(o.db + ": rigidization evaluation failed: " + sy::to_string(r), ErrorKind::Data);
    rig["t"].push_back(t);
    rig["q"].push_back(js::list(js.q));
    rig["qd"].push_back(js::list(js.qd));
    rig["qdd"].push_back(js::list(js.qdd));
  }
  return rig;
}

// The summary for people (without --json).
void print_summary(const sy::Selection& sel, const json& out, std::size_t ref_samples, std::size_t rig_samples,
                   sy::Result started) {
  const sy::Entry& e = *sel.entry;
  std::cout << "entry grid_index " << e.grid_index << " (" << sy::to_string(e.status) << ", cost " << e.cost
            << "), distance " << sel.distance << ", " << out["coverage"].get<std::string>() << "\n"
            << "phases: approach 0-" << e.phases.t_f1 << " s, tracking -" << e.phases.t_f2 << " s, rigidization "
            << e.phases.t_f3 << " s\n"
            << "references: " << ref_samples << " samples; rigidization ("
            << out["rigidization"]["source"].get<std::string>() << "): " << rig_samples << " samples, "
            << sy::to_string(started) << "\n"
            << "(use --json for the samples)\n";
}

// Exit 65 (with the JSON under --json) when the lookup found no usable entry; -1 otherwise.
int refuse_lookup(const Options& o, const database::Metadata& meta, sy::Result res, const json& out) {
  if (res == sy::Result::ErrorBeyondTumbleLimit)
    std::cerr << "tumblegrasp lookup: the key's norm exceeds the tumble-rate limit the database was planned for ("
              << meta.grid.max_key_norm << " rad/s): " << sy::to_string(res) << "\n";
  else if (!sy::is_ok(res))
    std::cerr << "tumblegrasp lookup: no usable entry for the key: " << sy::to_string(res) << "\n";
  else
    return -1;
  if (o.json) std::cout << out.dump(2) << "\n";
  return 65;
}

int run(const Options& o) {
  std::optional<std::string> expected;
  if (!o.scenario.empty()) expected = planner::scenario_signature(planner::load_scenario_file(o.scenario));
  const database::Reader reader(o.db, {.expected_signature = expected});
  const database::Metadata& meta = reader.metadata();
  const sy::Table table = reader.load_table();
  const int nk = static_cast<int>(table.key_size());
  const std::vector<double> key = parse_number_list(o.key, "--key", nk);
  if (o.q0.empty() != o.qd0.empty()) throw Error("--q0 and --qd0 go together", ErrorKind::Usage);
  if (!std::isnan(o.t) && !std::isfinite(o.t)) throw Error("--t: expected a finite time in s", ErrorKind::Usage);
  if (!(o.rate > 0.0)) throw Error("--rate: expected a positive rate in Hz", ErrorKind::Usage);

  sy::Selection sel = table.make_selection();
  const sy::Result res = table.select(key.data(), sel);
  json out = {
      {"db", o.db},
      {"scenario_signature", meta.scenario.signature},
      {"query", {{"key", key}, {"key_names", meta.grid.key_spec.names}, {"key_units", meta.grid.key_spec.units}}},
      {"result", sy::to_string(res)}};
  if (const int code = refuse_lookup(o, meta, res, out); code >= 0) return code;
  const sy::Entry& e = *sel.entry;
  const int nj = e.num_joints();
  if (res == sy::Result::OutsideCoverage)
    std::cerr << "tumblegrasp lookup: warning: the key lies outside the covered region (distance " << sel.distance
              << "); the nearest usable entry is returned\n";
  out["coverage"] = sel.coverage == sy::Coverage::Inside ? "inside" : "outside";
  out["distance"] = sel.distance;
  out["entry"] = entry_json(e);
  const std::vector<double> ref_times = series_times(o, 0.0, e.phases.t_f2);
  out["references"] = references_json(o, e, ref_times);

  sy::RigidizationSynthesizer synth = make_synthesizer(o, rigidization_config(o, meta, nj, sel));
  const sy::RigidizationInput in = rigidization_input(o, synth, sel, nj);
  synth.validate(sel.plan(), in);
  const sy::Result started = synth.start(sel.plan(), in);
  const std::vector<double> rig_times = series_times(o, synth.start_time(), synth.end_time());
  out["rigidization"] = rigidization_json(o, synth, in, sel.blended, started, rig_times);

  if (o.json)
    std::cout << out.dump(2) << "\n";
  else
    print_summary(sel, out, ref_times.size(), rig_times.size(), started);
  if (started == sy::Result::ErrorLimitViolation) {
    const sy::LimitCheck& lc = synth.limit_check();
    std::cerr << "tumblegrasp lookup: the rigidization trajectory leaves the " << kind_name(lc.first.kind)
              << " limit of joint " << lc.first.joint << " at t = " << lc.first.time << " s (value " << lc.first.value
              << ", limit " << lc.first.limit << ")\n";
    return 65;
  }
  if (!sy::is_ok(started))
    throw Error(o.db + ": rigidization start failed: " + sy::to_string(started), ErrorKind::Data);
  return 0;
}

}  // namespace

Command add_lookup_command(CLI::App& parent) {
  auto opt = std::make_shared<Options>();
  CLI::App* app = parent.add_subcommand(
      "lookup", "Select the entry for a tumble state and print its references and rigidization trajectory");
  app->add_option("--db", opt->db, "database file")->required();
  app->add_option("--key", opt->key, "tumble-state key, comma-separated, SI (default key: w_x,w_y,w_z in rad/s)")
      ->required();
  app->add_option("--q0", opt->q0, "measured joint positions at the grasp (rad), comma-separated");
  app->add_option("--qd0", opt->qd0, "measured joint velocities at the grasp (rad/s), comma-separated");
  auto* t = app->add_option("--t", opt->t, "evaluate at this maneuver time only (s)");
  auto* rate = app->add_option("--rate", opt->rate, "sampling rate in Hz over the whole maneuver (default 100)");
  t->excludes(rate);
  app->add_option("--clamp-margin-deg", opt->clamp_margin_deg,
                  "clamp the rigidization's control points into the joint limits less this margin (deg; default: "
                  "Eq. 16 as derived, no clamp)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--scenario", opt->scenario, "require the database to be planned for this scenario file");
  app->add_flag("--json", opt->json, "print one JSON object");
  return {app, [opt] { return run(*opt); }};
}

}  // namespace tumblegrasp::cli
