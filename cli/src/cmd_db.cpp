// `tumblegrasp db info|validate|merge|export|diff`: inspection and maintenance of planning
// databases (docs/database.md); export is in cmd_db_export.cpp, coverage and neighbours in
// cmd_db_grid.cpp. Exit codes: sysexits.h for errors (64 usage, 65 bad data,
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
#include "db_common.hpp"
#include "json_util.hpp"
#include "tumblegrasp/core/number_text.hpp"
#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/database/write_target.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::cli {

std::string fmt(double v) {
  return number_text(v, kDigitsShort);
}

StoredScenario stored_scenario(const database::Metadata& m, const std::string& path) {
  StoredScenario s;
  try {
    s.scenario = planner::scenario_from_bundle(m.scenario.text, path + ":scenario", m.scenario.files);
    s.models = planner::load_models(s.scenario);
  } catch (const Error& e) {
    throw Error(path + ": the stored scenario cannot be rebuilt: " + e.what(), ErrorKind::Data);
  }
  return s;
}

namespace {

namespace sy = synthesizer;
namespace db = database;
using nlohmann::json;

std::string status_name(const std::optional<sy::EntryStatus>& s) {
  return s ? sy::to_string(*s) : "-";
}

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
    const auto& v = o.list == "done"           ? p.done
                    : o.list == "failed"       ? p.failed
                    : o.list == "out-of-range" ? p.out_of_range
                                               : p.missing;
    std::cout << db::format_ranges(v) << "\n";
    return 0;
  }
  const auto bytes = std::filesystem::file_size(o.file);
  const std::int64_t n = r.count();
  json out = {
      {"file", o.file},
      {"schema_version", m.schema_version},
      {"application_id", "0x54474442 (TGDB)"},
      {"scenario", {{"source", m.scenario.source}, {"signature", m.scenario.signature}, {"files", json::array()}}},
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
  std::cout << "\n  code        " << m.code_version << "\n  created     " << m.created_utc << "\n  entries     " << n
            << ": " << p.done.size() << " done, " << p.failed.size() << " failed, " << p.missing.size() << " missing, "
            << p.out_of_range.size() << " out of range\n  size        " << bytes << " bytes";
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
    std::cout << json{{"file", o.file},
                      {"ok", r.ok()},
                      {"entries", r.entries},
                      {"usable", r.usable},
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
  db::check_writable(o.output);
  const db::WriterLock lock(o.output, "db merge");  // one writer per database (generate holds it too)
  const db::MergeReport r = db::merge(o.output, o.shards);
  if (o.json) {
    json conflicts = json::array(), rejected = json::array();
    for (const auto& c : r.conflicts)
      conflicts.push_back({{"grid_index", c.grid_index},
                           {"shard", c.shard},
                           {"replaced", c.replaced},
                           {"kept_status", sy::to_string(c.kept_status)},
                           {"kept_cost", js::number(c.kept_cost)},
                           {"other_status", sy::to_string(c.other_status)},
                           {"other_cost", js::number(c.other_cost)}});
    for (const auto& x : r.rejected)
      rejected.push_back({{"grid_index", x.grid_index}, {"shard", x.shard}, {"reason", x.reason}});
    std::cout << json{{"output", o.output},     {"added", r.added},     {"identical", r.identical},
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
    json out = {{"a", o.a},
                {"b", o.b},
                {"unchanged", r.unchanged},
                {"metadata_changes", r.metadata_changes},
                {"added", json::array()},
                {"removed", json::array()},
                {"changed", json::array()}};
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
    std::cout << r.added.size() << " added, " << r.removed.size() << " removed, " << r.changed.size() << " changed, "
              << r.unchanged << " unchanged";
    if (o.timings) std::cout << ", " << r.run_changes.size() << " with other run statistics";
    std::cout << "\n";
  }
  return r.empty() ? 0 : 1;
}

// `db export` and its options, read into `exp`.
CLI::App* add_export(CLI::App* app, const std::shared_ptr<ExportOptions>& exp) {
  CLI::App* c_exp =
      app->add_subcommand("export", "Self-contained copy for the robot, or JSON/CSV samples for plotting");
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
  return c_exp;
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
  CLI::App* c_val =
      app->add_subcommand("validate", "integrity_check plus semantic checks of every row (exit 65 if bad)");
  c_val->add_option("file", val->file, "database file")->required();
  c_val->add_option("--scenario", val->scenario, "require the database to be planned for this scenario file");
  c_val->add_flag("--json", val->json, "print one JSON object");

  auto mrg = std::make_shared<MergeOptions>();
  CLI::App* c_mrg = app->add_subcommand("merge", "Merge shards into one database (idempotent; better entry wins)");
  c_mrg->add_option("-o,--output", mrg->output, "output database (created if missing)")->required();
  c_mrg->add_option("shards", mrg->shards, "shard databases")->required();
  c_mrg->add_flag("--json", mrg->json, "print one JSON object");

  auto exp = std::make_shared<ExportOptions>();
  CLI::App* c_exp = add_export(app, exp);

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
      "neighbours",
      "Re-solve every node from each neighbour's solution and compare with the stored cost (reads only; "
      "exit 1 if a node improves by more than --tolerance)");
  c_nb->add_option("file", nb->file, "database file")->required();
  c_nb->add_option("--jobs", nb->jobs, "worker processes (default: one per core)")->check(CLI::NonNegativeNumber);
  c_nb->add_option("--tolerance", nb->tolerance, "relative improvement that counts (default 1e-3)")
      ->check(CLI::NonNegativeNumber);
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
