// `tumblegrasp plan-one`: plans one tumble state (approach NLP, tracking, rigidization NLP) by the
// generator's global search (or, with --first-usable, the first usable deterministic start) and
// writes the entry into a one-node database. Progress and a
// solver summary go to stderr, a summary (JSON with --json) to stdout.
// Exit codes: 0 usable entry (Optimal or Acceptable), 65 Infeasible, 70 SolverFailed (in both
// cases the entry is written with its status), sysexits.h for errors (64 usage, 66 missing input,
// 74 I/O, 78 bad configuration).
#include <unistd.h>

#include <algorithm>
#include <iostream>
#include <optional>

#include "commands.hpp"
#include "json_util.hpp"
#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/planner/plan.hpp"
#include "tumblegrasp/planner/plan_one.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::cli {

namespace {

namespace sy = synthesizer;
using nlohmann::json;

struct Options {
  std::string scenario, key, db, ipopt_log, warm_start;
  bool json = false, global = false, first_usable = false;
};

// --warm-start DB[:INDEX]: the entry at INDEX, or the usable entry whose key is nearest --key.
sy::Entry warm_start_entry(const std::string& spec, const Eigen::Vector3d& key) {
  std::string path = spec;
  std::optional<std::int64_t> index;
  const auto colon = spec.rfind(':');
  if (colon != std::string::npos && colon + 1 < spec.size() &&
      spec.find_first_not_of("0123456789", colon + 1) == std::string::npos) {
    path = spec.substr(0, colon);
    index = std::stoll(spec.substr(colon + 1));
  }
  const database::Reader reader(path);
  if (index) {
    const auto e = reader.read_entry(*index);
    if (!e)
      throw Error("--warm-start: " + path + " has no entry at grid index " + std::to_string(*index), ErrorKind::Data);
    return *e;
  }
  std::optional<sy::Entry> best;
  for (sy::Entry& e : reader.read_entries())
    if (sy::is_usable(e.status) && (!best || (e.key - key).norm() < (best->key - key).norm())) best = std::move(e);
  if (!best) throw Error("--warm-start: " + path + " holds no usable entry", ErrorKind::Data);
  return *best;
}

// The metadata of a one-node database at key k (rad/s) planned for `sc`.
database::Metadata one_node_metadata(const planner::Scenario& sc, const std::vector<double>& k) {
  database::Metadata meta;
  meta.scenario.text = sc.text;
  meta.scenario.source = sc.source;
  meta.scenario.files = sc.files;
  meta.scenario.signature = planner::scenario_signature(sc);
  meta.grid.lower = k;
  meta.grid.upper = k;
  meta.grid.counts = {1, 1, 1};
  // The scenario's tumble-rate limit, as a generated grid has it (lookups beyond it are refused),
  // widened to the planned key when that lies beyond it (run() warns).
  if (sc.max_tumble_rate > 0.0)
    meta.grid.max_key_norm = std::max(sc.max_tumble_rate, Eigen::Vector3d(k[0], k[1], k[2]).norm());
  meta.global_seed = sc.planner.seed;
  return meta;
}

// One NLP's solver figures.
json solve_json(const planner::SolveResult& s) {
  return json{{"status", s.stats.ipopt_status_name},
              {"ipopt_status", s.stats.solver_status},
              {"iterations", s.stats.iterations},
              {"cost", js::number(s.stats.cost)},
              {"max_violation", js::number(s.stats.max_constraint_violation)},
              {"worst_constraint", s.stats.worst_constraint},
              {"wall_time_s", s.stats.wall_time_s},
              {"hessian_evaluations", s.stats.hessian_evaluations}};
}

json starts_json(const planner::PlanResult& r) {
  json starts = json::array();
  for (const planner::StartRecord& s : r.starts)
    starts.push_back({{"kind", sy::to_string(s.kind)},
                      {"source", s.source},
                      {"status", sy::to_string(s.status)},
                      {"cost", js::number(s.cost)},
                      {"iterations", s.iterations},
                      {"wall_time_s", s.wall_time_s},
                      {"failure", s.failure},
                      {"failure_record", js::failure_record(s.failure_record)}});
  return starts;
}

// The --json summary of the planned entry `e` (the result's, with its host) at key k.
json summary_json(const Options& o, const planner::PlanResult& r, const sy::Entry& e, const std::vector<double>& k) {
  return {{"db", o.db},
          {"starts", starts_json(r)},
          {"multistart",
           {{"starts", e.multistart.starts},
            {"usable_starts", e.multistart.feasible_starts},
            {"best_start", e.multistart.best_start},
            {"best_kind", sy::to_string(e.multistart.best_kind)},
            {"distinct_minima", e.multistart.distinct_minima}}},
          {"key", k},
          {"status", sy::to_string(e.status)},
          {"failure", r.failure},
          {"failure_record", js::failure_record(e.failure_record)},
          {"cost", js::number(e.cost)},
          {"max_constraint_violation", js::number(e.max_constraint_violation)},
          {"wall_time_s", e.wall_time_s},
          {"approach", solve_json(r.approach)},
          {"approach_recheck",
           {{"samples", r.approach_recheck.samples},
            {"max_violation", r.approach_recheck.max_violation},
            {"worst", r.approach_recheck.worst}}},
          {"tracking",
           {{"status", planner::to_string(r.tracking.status)},
            {"steps", r.tracking.iterations},
            {"max_position_error_m", r.tracking.max_position_error},
            {"max_orientation_error_rad", r.tracking.max_orientation_error}}},
          {"rigidization", solve_json(r.rigidization)},
          {"rigidization_recheck",
           {{"samples", r.rigidization_recheck.samples},
            {"max_violation", r.rigidization_recheck.max_violation},
            {"worst", r.rigidization_recheck.worst}}}};
}

int run(const Options& o) {
  const planner::Scenario sc =
      o.scenario.empty() ? planner::default_scenario() : planner::load_scenario_file(o.scenario);
  const planner::ScenarioModels models = planner::load_models(sc);
  const std::vector<double> k = parse_number_list(o.key, "--key", 3);
  const Eigen::Vector3d key(k[0], k[1], k[2]);
  if (key.norm() > sc.max_tumble_rate * (1.0 + 1e-12))
    std::cerr << "plan-one: warning: |key| = " << key.norm() << " rad/s exceeds the scenario's max_tumble_rate "
              << sc.max_tumble_rate << " rad/s\n";
  // The warm start's source is read first, so a wrong one leaves --db untouched; then the database
  // is opened (or created) before planning, so a wrong file fails in milliseconds.
  std::optional<sy::Entry> from;
  planner::WarmStart warm;
  if (!o.warm_start.empty()) {
    from = warm_start_entry(o.warm_start, key);
    warm = planner::warm_start_from_entry(sc, models, *from);
  }
  database::Writer writer(o.db, one_node_metadata(sc, k));

  std::cerr << "plan-one: scenario '" << sc.name << "' (" << sc.source << "), key [" << k[0] << ", " << k[1] << ", "
            << k[2] << "] rad/s\n";
  planner::PlanOptions po;
  po.progress = [](const std::string& line) { std::cerr << "plan-one: " << line << "\n"; };
  po.log_prefix = o.ipopt_log;
  if (from) {
    po.warm_start = &warm;
    std::cerr << "plan-one: warm start from entry " << from->grid_index << " (key [" << from->key.transpose()
              << "] rad/s) of " << o.warm_start << "\n";
  }
  // The generator's global search for this key, unless --first-usable asks for the quick mode.
  const planner::PlanResult r = planner::plan_one(sc, models, key, !o.first_usable, po);
  sy::Entry e = r.entry;
  e.host = host_name();  // a run statistic: stored apart from the solution content
  writer.write(e);
  std::cerr << "plan-one: wrote entry 0 (" << sy::to_string(e.status) << ") to " << o.db << "\n";

  if (o.json) {
    std::cout << summary_json(o, r, e, k).dump(2) << "\n";
  } else {
    std::cout << sy::to_string(e.status) << " cost " << e.cost << " J^2 s, max violation " << e.max_constraint_violation
              << ", " << e.solver_iterations << " iterations, " << e.wall_time_s << " s -> " << o.db << "\n";
    if (!sy::is_usable(e.status))
      std::cout << "failure: " << e.failure << "\nfailure record: " << sy::describe(e.failure_record) << "\n";
  }
  if (sy::is_usable(e.status)) return 0;
  return e.status == sy::EntryStatus::Infeasible ? 65 : 70;
}

}  // namespace

Command add_plan_one_command(CLI::App& parent) {
  auto opt = std::make_shared<Options>();
  CLI::App* app = parent.add_subcommand(
      "plan-one", "Plan one tumble state (approach, tracking, rigidization) and write its entry to a database");
  app->add_option("--scenario", opt->scenario, "scenario file (YAML or JSON); default: the bundled default scenario");
  app->add_option("--key", opt->key, "Target body angular velocity at t = 0, w_x,w_y,w_z in rad/s (in T)")->required();
  app->add_option("--db", opt->db, "database file to create or update (a one-node grid at --key)")->required();
  app->add_option("--ipopt-log", opt->ipopt_log,
                  "write Ipopt's iteration logs to <PREFIX>approach.log and <PREFIX>rigidization.log "
                  "(later starts: <PREFIX>start2.approach.log, ...)");
  app->add_option("--warm-start", opt->warm_start,
                  "DB[:INDEX]: start from the solution stored at grid index INDEX of DB (default: its usable entry "
                  "nearest --key); the deterministic starts remain as fallbacks");
  app->add_flag("--global", opt->global,
                "the generator's global search (planner.global_search: the starts run, pruned and stopped as "
                "the generator's are, the cheapest usable is stored); the default");
  app->add_flag("--first-usable", opt->first_usable,
                "quick mode, not the generator's search: the first usable of planner.starts deterministic starts "
                "is stored, not the cheapest")
      ->excludes("--global");
  app->add_flag("--json", opt->json, "print the summary as one JSON object");
  app->footer(
      "Exit codes: 0 usable entry, 65 infeasible, 70 solver failed (the entry is written in all three "
      "cases), 64 usage, 66 missing input, 74 I/O error, 78 bad configuration.");
  return {app, [opt] { return run(*opt); }};
}

}  // namespace tumblegrasp::cli
