// `tumblegrasp generate`: plans every in-range node of a scenario's grid with the global search in a
// pool of worker processes, resumably, then runs the neighbour-consistency sweep (generator/). On a
// terminal one status line updates in place; otherwise one log line per node and a status line every
// 60 s. A final summary goes to stdout (one JSON object with --json).
// Exit codes: 0 the run ended normally (every node planned or recorded with its reason, or
// --max-nodes reached: the summary says what remains); 130 / 143 stopped by SIGINT / SIGTERM (the
// database is valid; the same command resumes); 75 another process is writing the database (its
// writer lock; the message names the holder); sysexits.h for errors (64 usage, 65 a database of
// another scenario or grid, 66 missing input, 74 I/O: a read-only target, refused before planning,
// or a failed write such as a full disk, naming the file and the cause; 78 bad configuration).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <map>
#include <sstream>

#include "commands.hpp"
#include "json_util.hpp"
#include "test_hooks.hpp"  // generator/src: the workers' test faults
#include "tumblegrasp/core/number_text.hpp"
#include "tumblegrasp/generator/generate.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::cli {

namespace {

namespace sy = synthesizer;
using nlohmann::json;

volatile std::sig_atomic_t g_stop = 0;
volatile std::sig_atomic_t g_signal = 0;

extern "C" void on_stop_signal(int sig) {
  g_signal = sig;
  g_stop = g_stop >= 1 ? 2 : 1;
}

struct Options {
  std::string scenario, db, shard;
  int jobs = 0;
  bool retry_failed = false, quiet = false, json = false, no_sweep = false;
  std::int64_t max_nodes = -1;
  double node_time_limit = 0.0;
  double sweep_frontier_tolerance = 1e-6;
};

std::string duration(double s) {
  if (s < 0) return "?";
  std::ostringstream os;
  const long t = std::lround(s);
  if (t >= 3600)
    os << t / 3600 << "h" << (t % 3600) / 60 << "m";
  else if (t >= 60)
    os << t / 60 << "m" << t % 60 << "s";
  else
    os << t << "s";
  return os.str();
}

std::string status_line(const generator::RunStatus& s) {
  std::ostringstream os;
  os << s.phase << ": " << s.finished << "/" << s.total << " done (" << s.usable << " usable, " << s.failed << " failed"
     << (s.phase.rfind("sweep", 0) == 0 ? ", " + std::to_string(s.improved) + " improved" : std::string()) << "), "
     << s.running << " running, " << s.out_of_range << " out of range, " << s.skipped << " skipped, "
     << std::lround(s.nodes_per_hour) << " nodes/h, ETA " << duration(s.eta_s);
  return os.str();
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string quote(const std::string& s) {
  if (!s.empty() && s.find_first_of(" '\"\\$`") == std::string::npos) return s;
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string resume_command(const Options& o) {
  std::string c = "tumblegrasp generate";
  if (!o.scenario.empty()) c += " --scenario " + quote(o.scenario);
  c += " --db " + quote(o.db);
  if (o.jobs > 0) c += " --jobs " + std::to_string(o.jobs);
  if (!o.shard.empty()) c += " --shard " + o.shard;
  if (o.retry_failed) c += " --retry-failed";
  if (o.no_sweep) c += " --no-sweep";
  if (o.sweep_frontier_tolerance != 1e-6) {
    c += " --sweep-frontier-tolerance " + number_text(o.sweep_frontier_tolerance, kDigitsExact);
  }
  return c;
}

// The GenerateOptions field names in generate()'s Error(Usage) messages, and the flags they are
// set by: the user is told the flag.
const std::pair<const char*, const char*> kFlagOfField[] = {
    {"GenerateOptions.jobs", "--jobs"},
    {"GenerateOptions.db", "--db"},
    {"GenerateOptions.max_nodes", "--max-nodes"},
    {"GenerateOptions.node_time_limit_s", "--node-time-limit"},
    {"GenerateOptions.sweep_frontier_tolerance", "--sweep-frontier-tolerance"}};

// generator::generate with an Error(Usage) that names a GenerateOptions field rethrown naming its
// flag instead; every other error passes unchanged.
generator::GenerateReport generate_naming_flags(const planner::Scenario& sc, const generator::GenerateOptions& go) {
  try {
    return generator::generate(sc, go);
  } catch (const Error& e) {
    const std::string what = e.what();
    if (e.kind() == ErrorKind::Usage)
      for (const auto& [field, flag] : kFlagOfField)
        if (what.rfind(std::string(field) + ":", 0) == 0)
          throw Error(flag + what.substr(std::strlen(field)), ErrorKind::Usage);
    throw;
  }
}

// The test hooks of tests/cli/test_cli_generate.cpp, read from the environment here in the CLI
// only (docs/design.md, "Test hooks"): TUMBLEGRASP_TEST_ABORT_NODE / _ABORT_ONCE / _HANG_NODE.
void set_worker_faults_from_environment() {
  auto node = [](const char* var) -> std::int64_t {
    const char* v = std::getenv(var);
    return v != nullptr && *v != '\0' ? std::strtoll(v, nullptr, 10) : -1;
  };
  generator::test_hooks::WorkerFaults& f = generator::test_hooks::worker_faults;
  f.abort_node = node("TUMBLEGRASP_TEST_ABORT_NODE");
  const char* once = std::getenv("TUMBLEGRASP_TEST_ABORT_ONCE");
  f.abort_once_file = once != nullptr ? once : "";
  f.hang_node = node("TUMBLEGRASP_TEST_HANG_NODE");
}

// The progress output on stderr (none with --quiet): one line per event; the status line updated
// in place on a terminal, else printed every 60 s. `line_shown`: a status line is on screen.
void set_progress_output(const Options& o, generator::GenerateOptions& go, bool& line_shown) {
  if (o.quiet) return;
  const bool tty = ::isatty(STDERR_FILENO) == 1;
  go.log = [&line_shown](const std::string& line) {
    if (line_shown) std::cerr << "\r\033[K";
    line_shown = false;
    std::cerr << "generate: " << line << "\n";
  };
  go.status = [&line_shown, tty,
               last_summary = std::chrono::steady_clock::now()](const generator::RunStatus& s) mutable {
    if (tty) {
      std::cerr << "\r\033[K" << status_line(s) << std::flush;
      line_shown = true;
    } else if (std::chrono::steady_clock::now() - last_summary > std::chrono::seconds(60)) {
      std::cerr << "generate: " << status_line(s) << "\n";
      last_summary = std::chrono::steady_clock::now();
    }
  };
}

generator::GenerateOptions generate_options(const Options& o) {
  generator::GenerateOptions go;
  go.db = o.db;
  go.jobs = o.jobs;
  if (!o.shard.empty()) go.shard = generator::parse_shard(o.shard, "--shard");
  go.retry_failed = o.retry_failed;
  go.max_nodes = o.max_nodes;
  go.node_time_limit_s = o.node_time_limit;
  go.sweep = !o.no_sweep;
  go.sweep_frontier_tolerance = o.sweep_frontier_tolerance;
  go.host = host_name();
  go.stop = &g_stop;
  return go;
}

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

// What the summary says of the nodes planned in this run.
struct NodeSummary {
  std::map<std::string, int> statuses, kinds;  // count per status, per winning start kind
  std::vector<double> times, iterations;
  double cost_min = INFINITY, cost_max = -INFINITY;  // over the usable nodes
  double worst_time = NAN, worst_iterations = NAN;
};

NodeSummary summarize(const std::vector<generator::NodeRecord>& nodes) {
  NodeSummary s;
  for (const generator::NodeRecord& n : nodes) {
    ++s.statuses[sy::to_string(n.status)];
    s.times.push_back(n.wall_time_s);
    s.iterations.push_back(n.iterations);
    if (sy::is_usable(n.status)) {
      ++s.kinds[sy::to_string(n.best_kind)];
      s.cost_min = std::min(s.cost_min, n.cost);
      s.cost_max = std::max(s.cost_max, n.cost);
    }
  }
  if (!s.times.empty()) s.worst_time = *std::max_element(s.times.begin(), s.times.end());
  if (!s.iterations.empty()) s.worst_iterations = *std::max_element(s.iterations.begin(), s.iterations.end());
  return s;
}

void print_json_summary(const Options& o, const generator::GenerateReport& r, const NodeSummary& s) {
  const database::Progress& p = r.progress;
  json out = {{"db", o.db},
              {"grid_size", r.grid_size},
              {"in_range", r.in_range},
              {"out_of_range", r.out_of_range},
              {"in_shard", r.in_shard},
              {"skipped", r.skipped},
              {"planned", r.nodes.size()},
              {"abandoned", r.abandoned},
              {"not_started", r.not_started},
              {"statuses", s.statuses},
              {"best_start_kinds", s.kinds},
              {"median_wall_time_s", js::number(median(s.times))},
              {"worst_wall_time_s", js::number(s.worst_time)},
              {"median_iterations", js::number(median(s.iterations))},
              {"worst_iterations", js::number(s.worst_iterations)},
              {"cost_min", js::number(s.cost_min)},
              {"cost_max", js::number(s.cost_max)},
              {"sweeps", r.sweeps},
              {"first_sweep", r.first_sweep},
              {"sweep_converged", r.sweep_converged},
              {"sweep_improved", r.sweep_improved},
              {"sweep_note", r.sweep_note},
              {"stopped", r.stopped},
              {"complete", r.complete},
              {"database",
               {{"done", p.done.size()},
                {"failed", p.failed.size()},
                {"missing", p.missing.size()},
                {"out_of_range", p.out_of_range.size()}}},
              {"wall_time_s", r.wall_time_s}};
  std::cout << out.dump(2) << "\n";
}

void print_text_summary(const Options& o, const generator::GenerateReport& r, const NodeSummary& s) {
  const database::Progress& p = r.progress;
  std::cout << "generate: " << r.nodes.size() << " nodes planned in " << duration(r.wall_time_s) << " (";
  bool first = true;
  for (const auto& [k, v] : s.statuses) {
    std::cout << (first ? "" : ", ") << v << " " << k;
    first = false;
  }
  std::cout << (first ? "none" : "") << "), " << r.skipped << " skipped\n";
  if (!r.nodes.empty()) {
    std::cout << "  per node: median " << median(s.times) << " s / " << median(s.iterations) << " iterations, worst "
              << s.worst_time << " s / " << s.worst_iterations << " iterations\n";
    if (s.cost_min <= s.cost_max) std::cout << "  cost range [" << s.cost_min << ", " << s.cost_max << "] J^2 s\n";
    std::cout << "  winning starts:";
    for (const auto& [k, v] : s.kinds) std::cout << " " << k << " " << v;
    std::cout << "\n";
  }
  std::cout << "  sweep: "
            << (r.sweeps > 0 ? std::to_string(r.sweeps) + " sweeps, " + std::to_string(r.sweep_improved) +
                                   " entries improved, " + (r.sweep_converged ? "converged" : "not converged")
                             : r.sweep_note)
            << "\n  database " << o.db << ": " << p.done.size() << " usable, " << p.failed.size() << " failed, "
            << p.missing.size() << " missing, " << p.out_of_range.size() << " out of range\n";
}

int run(const Options& o) {
  const planner::Scenario sc =
      o.scenario.empty() ? planner::default_scenario() : planner::load_scenario_file(o.scenario);
  generator::GenerateOptions go = generate_options(o);
  bool line_shown = false;
  set_progress_output(o, go, line_shown);
  install_stop_handlers();
  set_worker_faults_from_environment();
  const generator::GenerateReport r = generate_naming_flags(sc, go);
  if (line_shown) std::cerr << "\n";

  const NodeSummary s = summarize(r.nodes);
  if (o.json)
    print_json_summary(o, r, s);
  else
    print_text_summary(o, r, s);
  if (r.stopped) {
    std::cerr << "generate: stopped by " << (g_signal == SIGTERM ? "SIGTERM" : "SIGINT") << "; " << o.db
              << " is valid; resume with:\n  " << resume_command(o) << "\n";
    return g_signal == SIGTERM ? 143 : 130;
  }
  if (r.not_started > 0)
    std::cerr << "generate: " << r.not_started << " nodes left for a later run (--max-nodes); continue with:\n  "
              << resume_command(o) << "\n";
  return 0;
}

}  // namespace

Command add_generate_command(CLI::App& parent) {
  auto opt = std::make_shared<Options>();
  CLI::App* app = parent.add_subcommand(
      "generate", "Plan every node of the scenario's grid (global search per node, worker processes, resumable)");
  app->add_option("--scenario", opt->scenario,
                  "scenario file with a grid section; default: the bundled default scenario");
  app->add_option("--db", opt->db, "output database (created, or resumed if it exists)")->required();
  app->add_option("--jobs", opt->jobs, "worker processes (default: one per core)")->check(CLI::NonNegativeNumber);
  app->add_option("--shard", opt->shard,
                  "i/n: plan only the nodes whose grid index is i mod n (0 <= i < n), for db merge");
  app->add_flag("--retry-failed", opt->retry_failed, "plan again nodes stored Infeasible or SolverFailed");
  app->add_option("--max-nodes", opt->max_nodes, "plan at most K nodes in this run (then exit; rerun to continue)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--node-time-limit", opt->node_time_limit,
                  "kill a worker after this many seconds (default (2 S + 1) x planner.solver.max_wall_time_s)")
      ->check(CLI::NonNegativeNumber);
  app->add_flag("--no-sweep", opt->no_sweep, "skip the neighbour-consistency sweep after the pass");
  app->add_option("--sweep-frontier-tolerance", opt->sweep_frontier_tolerance,
                  "relative cost improvement a sweep re-solve must exceed to put the node's neighbours on the next "
                  "sweep (default 1e-6)");
  app->add_flag("--quiet", opt->quiet, "no progress output");
  app->add_flag("--json", opt->json, "print the final summary as one JSON object");
  app->footer(
      "Exit codes: 0 done (or --max-nodes reached), 130/143 stopped by SIGINT/SIGTERM (resumable), 64 usage, "
      "65 database of another scenario or grid, 66 missing input, 74 I/O error (read-only target, failed write), "
      "75 another process is writing the database, 78 bad configuration.");
  return {app, [opt] { return run(*opt); }};
}

}  // namespace tumblegrasp::cli
