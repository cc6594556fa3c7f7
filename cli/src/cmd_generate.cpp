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
#include <iostream>
#include <map>
#include <sstream>

#include "commands.hpp"
#include "json_util.hpp"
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
  if (t >= 3600) os << t / 3600 << "h" << (t % 3600) / 60 << "m";
  else if (t >= 60) os << t / 60 << "m" << t % 60 << "s";
  else os << t << "s";
  return os.str();
}

std::string status_line(const generator::RunStatus& s) {
  std::ostringstream os;
  os << s.phase << ": " << s.finished << "/" << s.total << " done (" << s.usable << " usable, " << s.failed
     << " failed" << (s.phase.rfind("sweep", 0) == 0 ? ", " + std::to_string(s.improved) + " improved" : std::string())
     << "), " << s.running << " running, " << s.out_of_range << " out of range, " << s.skipped
     << " skipped, " << std::lround(s.nodes_per_hour) << " nodes/h, ETA " << duration(s.eta_s);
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
    char t[32];
    std::snprintf(t, sizeof t, "%.17g", o.sweep_frontier_tolerance);
    c += std::string(" --sweep-frontier-tolerance ") + t;
  }
  return c;
}

int run(const Options& o) {
  const planner::Scenario sc = o.scenario.empty() ? planner::default_scenario() : planner::load_scenario_file(o.scenario);
  generator::GenerateOptions go;
  go.db = o.db;
  go.jobs = o.jobs;
  if (!o.shard.empty()) go.shard = generator::parse_shard(o.shard);
  go.retry_failed = o.retry_failed;
  go.max_nodes = o.max_nodes;
  go.node_time_limit_s = o.node_time_limit;
  go.sweep = !o.no_sweep;
  go.sweep_frontier_tolerance = o.sweep_frontier_tolerance;
  go.host = host_name();
  go.stop = &g_stop;

  const bool tty = ::isatty(STDERR_FILENO) == 1;
  bool line_shown = false;
  auto last_summary = std::chrono::steady_clock::now();
  if (!o.quiet) {
    go.log = [&](const std::string& line) {
      if (line_shown) std::cerr << "\r\033[K";
      line_shown = false;
      std::cerr << "generate: " << line << "\n";
    };
    go.status = [&](const generator::RunStatus& s) {
      if (tty) {
        std::cerr << "\r\033[K" << status_line(s) << std::flush;
        line_shown = true;
      } else if (std::chrono::steady_clock::now() - last_summary > std::chrono::seconds(60)) {
        std::cerr << "generate: " << status_line(s) << "\n";
        last_summary = std::chrono::steady_clock::now();
      }
    };
  }
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  const generator::GenerateReport r = generator::generate(sc, go);
  if (line_shown) std::cerr << "\n";

  // Summary.
  std::map<std::string, int> statuses, kinds;
  std::vector<double> times, iterations;
  double cost_min = INFINITY, cost_max = -INFINITY;
  for (const generator::NodeRecord& n : r.nodes) {
    ++statuses[sy::to_string(n.status)];
    times.push_back(n.wall_time_s);
    iterations.push_back(n.iterations);
    if (sy::is_usable(n.status)) {
      ++kinds[sy::to_string(n.best_kind)];
      cost_min = std::min(cost_min, n.cost);
      cost_max = std::max(cost_max, n.cost);
    }
  }
  const double worst_time = times.empty() ? NAN : *std::max_element(times.begin(), times.end());
  const double worst_it = iterations.empty() ? NAN : *std::max_element(iterations.begin(), iterations.end());
  const database::Progress& p = r.progress;
  if (o.json) {
    json out = {{"db", o.db},
                {"grid_size", r.grid_size},
                {"in_range", r.in_range},
                {"out_of_range", r.out_of_range},
                {"in_shard", r.in_shard},
                {"skipped", r.skipped},
                {"planned", r.nodes.size()},
                {"abandoned", r.abandoned},
                {"not_started", r.not_started},
                {"statuses", statuses},
                {"best_start_kinds", kinds},
                {"median_wall_time_s", js::number(median(times))},
                {"worst_wall_time_s", js::number(worst_time)},
                {"median_iterations", js::number(median(iterations))},
                {"worst_iterations", js::number(worst_it)},
                {"cost_min", js::number(cost_min)},
                {"cost_max", js::number(cost_max)},
                {"sweeps", r.sweeps},
                {"first_sweep", r.first_sweep},
                {"sweep_converged", r.sweep_converged},
                {"sweep_improved", r.sweep_improved},
                {"sweep_note", r.sweep_note},
                {"stopped", r.stopped},
                {"complete", r.complete},
                {"database", {{"done", p.done.size()}, {"failed", p.failed.size()}, {"missing", p.missing.size()},
                              {"out_of_range", p.out_of_range.size()}}},
                {"wall_time_s", r.wall_time_s}};
    std::cout << out.dump(2) << "\n";
  } else {
    std::cout << "generate: " << r.nodes.size() << " nodes planned in " << duration(r.wall_time_s) << " (";
    bool first = true;
    for (const auto& [k, v] : statuses) {
      std::cout << (first ? "" : ", ") << v << " " << k;
      first = false;
    }
    std::cout << (first ? "none" : "") << "), " << r.skipped << " skipped\n";
    if (!r.nodes.empty()) {
      std::cout << "  per node: median " << median(times) << " s / " << median(iterations) << " iterations, worst "
                << worst_time << " s / " << worst_it << " iterations\n";
      if (cost_min <= cost_max) std::cout << "  cost range [" << cost_min << ", " << cost_max << "] J^2 s\n";
      std::cout << "  winning starts:";
      for (const auto& [k, v] : kinds) std::cout << " " << k << " " << v;
      std::cout << "\n";
    }
    std::cout << "  sweep: " << (r.sweeps > 0 ? std::to_string(r.sweeps) + " sweeps, " + std::to_string(r.sweep_improved) + " entries improved, " + (r.sweep_converged ? "converged" : "not converged")
                                              : r.sweep_note)
              << "\n  database " << o.db << ": " << p.done.size() << " usable, " << p.failed.size() << " failed, "
              << p.missing.size() << " missing, " << p.out_of_range.size() << " out of range\n";
  }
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
  app->add_option("--scenario", opt->scenario, "scenario file with a grid section; default: the bundled default scenario");
  app->add_option("--db", opt->db, "output database (created, or resumed if it exists)")->required();
  app->add_option("--jobs", opt->jobs, "worker processes (default: one per core)")->check(CLI::NonNegativeNumber);
  app->add_option("--shard", opt->shard, "i/n: plan only the nodes whose grid index is i mod n (0 <= i < n), for db merge");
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
  app->footer("Exit codes: 0 done (or --max-nodes reached), 130/143 stopped by SIGINT/SIGTERM (resumable), 64 usage, "
              "65 database of another scenario or grid, 66 missing input, 74 I/O error (read-only target, failed write), "
              "75 another process is writing the database, 78 bad configuration.");
  return {app, [opt] { return run(*opt); }};
}

}  // namespace tumblegrasp::cli
