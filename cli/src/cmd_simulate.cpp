// tumblegrasp simulate: one closed-loop run of a database entry (simulation/closed_loop.hpp).
// Thin: load the database and its stored scenario, build the scene, call the library, print.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "db_common.hpp"
#include "tumblegrasp/core/number_text.hpp"
#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/online/refiner.hpp"
#include "tumblegrasp/planner/scenario.hpp"
#include "tumblegrasp/simulation/closed_loop.hpp"
#include "tumblegrasp/simulation/monte_carlo.hpp"
#include "tumblegrasp/synthesizer/synthesizer.hpp"

namespace tumblegrasp::cli {

namespace {

struct Options {
  std::string db, key, out;
  bool no_noise = false;
  double outliers = 0.02;
  std::uint64_t seed = 1;
  bool allow_outside = false;
  int random = 0;
  int replay = -1;  // --run I: replay run I of the --random Monte Carlo with its record
  std::string errors;
  std::string controller;
  bool refine = false;       // --refine: online refinement of the looked-up entry (online/)
  double refine_lead = 2.0;  // --refine-lead S: before t = 0, also the refinement's deadline (s)
};

// A JSON object read from `path`; `what` names the file's role in the errors.
nlohmann::json read_json_object(const std::string& path, const std::string& what) {
  std::ifstream f(path);
  if (!f) throw Error(path + ": cannot open the " + what + " file", ErrorKind::NoInput);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(f);
  } catch (const std::exception& e) {
    throw Error(path + ": not JSON: " + e.what(), ErrorKind::Config);
  }
  if (!j.is_object()) throw Error(path + ": expected a JSON object", ErrorKind::Config);
  return j;
}

// --controller FILE: JSON object of controller gains (docs/control.md); every field optional.
void read_controller(const std::string& path, simulation::ClosedLoopConfig& cfg) {
  const nlohmann::json j = read_json_object(path, "controller");
  control::CartesianImpedanceConfig& im = cfg.impedance;
  for (const auto& [k, v] : j.items()) {
    if (k == "rigidization_clamp") {
      if (!v.is_boolean()) throw Error(path + ": " + k + ": expected true or false", ErrorKind::Config);
      cfg.rigidization_clamp = v.get<bool>();
      continue;
    }
    if (!v.is_number()) throw Error(path + ": " + k + ": expected a number", ErrorKind::Config);
    const double x = v.get<double>();
    if (!(x >= 0.0) || !std::isfinite(x))
      throw Error(path + ": " + k + ": expected a finite value >= 0, got " + std::to_string(x), ErrorKind::Config);
    if (k == "nullspace_stiffness")
      im.nullspace_stiffness = x;
    else if (k == "nullspace_damping")
      im.nullspace_damping = x;
    else if (k == "limit_activation_deg")
      im.limit_activation = x * M_PI / 180.0;
    else if (k == "limit_stiffness")
      im.limit_stiffness = x;
    else if (k == "limit_damping")
      im.limit_damping = x;
    else if (k == "limit_priority_distance_deg")
      im.limit_priority_distance = x * M_PI / 180.0;
    else if (k == "limit_hold_distance_deg")
      im.limit_hold_distance = x * M_PI / 180.0;
    else if (k == "limit_priority_bandwidth")
      im.limit_priority_bandwidth = x;
    else if (k == "limit_priority_lookahead_s")
      im.limit_priority_lookahead = x;
    else if (k == "max_position_error_m")
      im.max_position_error = x;
    else if (k == "max_angle_error_deg")
      im.max_angle_error = x * M_PI / 180.0;
    else if (k == "limit_tolerance")
      cfg.limit_tolerance = x;
    else if (k == "rigidization_clamp_margin_deg")
      cfg.rigidization_clamp_margin = x * M_PI / 180.0;
    else
      throw Error(
          path + ": unknown field '" + k +
              "' (known: nullspace_stiffness, nullspace_damping, "
              "limit_activation_deg, limit_stiffness, limit_damping, limit_priority_distance_deg, "
              "limit_hold_distance_deg, "
              "limit_priority_bandwidth, limit_priority_lookahead_s, max_position_error_m, max_angle_error_deg, "
              "limit_tolerance, rigidization_clamp, rigidization_clamp_margin_deg)",
          ErrorKind::Config);
  }
}

// --errors FILE: JSON object of model-error bounds and camera noise (docs/control.md).
void read_errors(const std::string& path, simulation::ModelErrorBounds& b, simulation::CameraConfig& cam) {
  const nlohmann::json j = read_json_object(path, "error");
  for (const auto& item : j.items()) {
    // Named, not a structured binding: clang before 16 cannot capture those in the lambda below.
    const std::string& k = item.key();
    const nlohmann::json& v = item.value();
    if (!v.is_number()) throw Error(path + ": " + k + ": expected a number", ErrorKind::Config);
    const double x = v.get<double>();
    auto nonneg = [&](double& dst) {
      if (!(x >= 0.0) || !std::isfinite(x))
        throw Error(path + ": " + k + ": expected a finite value >= 0, got " + std::to_string(x), ErrorKind::Config);
      dst = x;
    };
    if (k == "key_spread_deg_s" || k == "key_ball_deg_s") {  // the library's *_rad_s fields, in deg/s here
      double deg_s = 0;
      nonneg(deg_s);
      simulation::set_bound(b, k.substr(0, k.size() - 6) + "_rad_s", deg_s * M_PI / 180.0);
    } else if (k.find("_rad_s") == std::string::npos && simulation::set_bound(b, k, x)) {
      // a relative bound or a CoM offset, checked by validate() below
    } else if (k == "camera_position_sigma_m")
      nonneg(cam.position_sigma_m);
    else if (k == "camera_angle_sigma_deg")
      nonneg(cam.angle_sigma_deg);
    else if (k == "camera_position_variance_m2") {
      double var = 0;
      nonneg(var);
      cam.position_sigma_m = std::sqrt(var);
    } else if (k == "camera_angle_variance_deg2") {
      double var = 0;
      nonneg(var);
      cam.angle_sigma_deg = std::sqrt(var);
    } else if (k == "outlier_probability") {
      if (!(x >= 0.0 && x <= 1.0))
        throw Error(path + ": outlier_probability: expected [0, 1], got " + std::to_string(x), ErrorKind::Config);
      cam.outlier_probability = x;
    } else {
      throw Error(
          path + ": unknown field '" + k +
              "' (known: target_mass, target_inertia, bus_mass, bus_inertia, "
              "key_spread_deg_s, key_ball_deg_s, target_com_offset_m, bus_com_offset_m, camera_position_sigma_m, "
              "camera_angle_sigma_deg, camera_position_variance_m2, "
              "camera_angle_variance_deg2, outlier_probability)",
          ErrorKind::Config);
    }
  }
  try {
    simulation::validate(b);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what(), ErrorKind::Config);
  }
}

std::string fmt_key(const Eigen::VectorXd& k) {
  return "(" + number_text(k[0], kDigitsShort) + ", " + number_text(k[1], kDigitsShort) + ", " +
         number_text(k[2], kDigitsShort) + ")";
}

// The outcome of one run, as the single-run command and --run print it.
void print_outcome(const simulation::RunOutcome& oc, std::int64_t grid_index, const std::string& out) {
  const double deg = 180.0 / M_PI;
  std::cout << (oc.success ? "success" : "failure: " + oc.failure_detail) << "\n"
            << "  key estimate error " << (oc.key_estimate - oc.key_true).norm() * deg << " deg/s, selected "
            << (grid_index >= 0 ? "grid index " + std::to_string(grid_index) : std::string("node"))
            << (oc.key_selected.size() == 3 ? " at " + fmt_key(oc.key_selected) + " rad/s" : std::string()) << "\n"
            << (oc.refine.empty() ? std::string() : "  refine: " + oc.refine + "\n")
            << "  grasp: " << oc.grasp_position_error * 1e3 << " mm, " << oc.grasp_angle_error * deg
            << " deg, relative " << oc.grasp_relative_speed * 1e3 << " mm/s, " << oc.grasp_relative_rate * deg
            << " deg/s\n"
            << "  tracking (E against G composed with the reference): max " << oc.max_tracking_position_error * 1e3
            << " mm, " << oc.max_tracking_angle_error * deg << " deg\n"
            << "  end: max |qd| " << oc.final_joint_rate << " rad/s; max |tau|/tau_max " << oc.max_torque_ratio
            << "; max |qd|/qd_max " << oc.max_joint_rate_ratio << "\n"
            << "  camera: " << oc.frames << " frames, " << oc.applied << " applied, " << oc.rejected_outliers
            << " rejected as outliers, " << oc.dropped << " dropped near contact"
            << (oc.ekf_reinitializations ? ", EKF restarted " + std::to_string(oc.ekf_reinitializations) + " times"
                                         : std::string())
            << "\n"
            << "  record: " << out << "/record.csv, " << out << "/summary.json\n";
}

// The scene of the database's stored scenario with the Target tumbling at `key` (rad/s, in T).
simulation::Scene scene_of(const StoredScenario& s, const std::vector<double>& key) {
  simulation::Scene scene;
  scene.chaser = s.models.chaser;
  scene.ee_frame = s.scenario.end_effector_frame;
  scene.target = s.models.target;
  scene.grasp_frame = s.scenario.grasp_frame;
  scene.H_IB0 = s.scenario.H_IB0;
  scene.q0 = s.scenario.q_init;
  scene.target0.H_IT = s.scenario.H_IT0;
  scene.target0.v_com = s.scenario.target_velocity;
  scene.target0.omega_T = Eigen::Vector3d(key[0], key[1], key[2]);
  return scene;
}

// Writes the record of a run refused before it started (failure "refused: ..."; key_true: the
// requested key or zero) into `out`.
void write_refusal(const std::string& failure, const Eigen::Vector3d& key_true, const simulation::ClosedLoopConfig& cfg,
                   const std::string& out) {
  simulation::RunRecord refused;
  refused.outcome.failure = failure;
  refused.outcome.failure_detail = refused.outcome.failure;
  refused.outcome.key_true = key_true;
  refused.events.push_back({0.0, "refused", refused.outcome.failure});
  simulation::write_record(refused, cfg, out);
}

// The loop's configuration from the options, and the model-error bounds of --errors (a refused
// error file is recorded in --out before its Error is rethrown).
simulation::ClosedLoopConfig loop_config(const Options& o, simulation::ModelErrorBounds& bounds) {
  simulation::ClosedLoopConfig cfg;
  cfg.camera.noise = !o.no_noise;
  cfg.camera.outlier_probability = o.no_noise ? 0.0 : o.outliers;
  cfg.camera.seed = o.seed;
  if (!o.controller.empty()) read_controller(o.controller, cfg);
  if (!o.errors.empty()) {
    try {
      read_errors(o.errors, bounds, cfg.camera);
    } catch (const Error& e) {
      write_refusal(std::string("refused: ") + e.what(), Eigen::Vector3d::Zero(), cfg, o.out);
      throw;
    }
    if (o.no_noise) cfg.camera.outlier_probability = 0.0;
  }
  return cfg;
}

// --refine: the loop's refinement hook on online::refine with the stored scenario's nominal models
// (what the planner plans with), the deadline --refine-lead; `stored` must outlive the runs.
void add_refinement(const Options& o, const StoredScenario& stored, simulation::ClosedLoopConfig& cfg) {
  if (!(o.refine_lead > 0.0 && o.refine_lead < cfg.observation_s))
    throw Error("--refine-lead: expected seconds in (0, " + fmt(cfg.observation_s) + "), got " + fmt(o.refine_lead),
                ErrorKind::Usage);
  online::RefineSettings settings;
  settings.deadline_s = o.refine_lead;
  cfg.refine.lead_s = o.refine_lead;
  cfg.refine.run = [&stored, settings](const synthesizer::Entry& looked_up, const Eigen::Vector3d& estimate,
                                       synthesizer::Entry& out, std::string& note) {
    const online::RefineReport r = online::refine(stored.scenario, stored.models, settings, looked_up, estimate, out);
    const std::string figures = fmt(r.wall_time_s) + " s wall, " + fmt(r.cpu_time_s) + " s CPU, " +
                                std::to_string(r.approach_iterations) + " + " +
                                std::to_string(r.rigidization_iterations) + " iterations";
    note = r.outcome == online::RefineOutcome::Refined ? figures : r.reason + " (" + figures + ")";
    return r.outcome == online::RefineOutcome::Refined;
  };
}

// --run I: run I of the --random Monte Carlo alone, with its record; exit 0 when it grasped.
int replay_run(const Options& o, const simulation::Scene& scene, const synthesizer::Table& table,
               const simulation::ClosedLoopConfig& cfg, const simulation::ModelErrorBounds& bounds) {
  simulation::MonteCarloRun draws;
  const simulation::RunRecord rec =
      simulation::replay_monte_carlo_run(scene, table, cfg, o.seed, o.replay, bounds, &draws);
  simulation::write_record(rec, cfg, o.out);
  const auto& f = draws.factors;
  std::cout << "run " << o.replay << " of the Monte Carlo seeded " << o.seed << ": key " << draws.key.transpose()
            << " rad/s; factors Target mass " << f[0] << ", inertia (mean) " << f[1] << ", bus mass " << f[2]
            << ", bus inertia " << f[3] << "; CoM offsets Target " << 1e3 * draws.target_com_offset.transpose()
            << " mm, bus " << 1e3 * draws.bus_com_offset.transpose() << " mm\n";
  print_outcome(rec.outcome, -1, o.out);
  return rec.outcome.success ? 0 : 1;
}

// --random N: the Monte Carlo into --out/monte_carlo.json; exit 0 when every run grasped.
int monte_carlo(const Options& o, const simulation::Scene& scene, const synthesizer::Table& table,
                const simulation::ClosedLoopConfig& cfg, const simulation::ModelErrorBounds& bounds) {
  if (o.random < 1) throw Error("--random: expected at least 1 run, got " + std::to_string(o.random), ErrorKind::Usage);
  std::filesystem::create_directories(o.out);
  const simulation::MonteCarloSummary mc = simulation::run_monte_carlo(scene, table, cfg, o.random, o.seed, bounds);
  simulation::write_monte_carlo(mc, bounds, o.seed, o.out + "/monte_carlo.json");
  std::cout << mc.successes << " of " << mc.runs << " runs grasped and ended at rest: " << 100.0 * mc.success_rate
            << "% (95% Wilson interval " << 100.0 * mc.ci_low << "-" << 100.0 * mc.ci_high << "%)\n"
            << "  bounds (uniform): Target mass +-" << 100 * bounds.target_mass << "%, principal inertias +-"
            << 100 * bounds.target_inertia << "%, bus mass +-" << 100 * bounds.bus_mass << "%, bus inertia +-"
            << 100 * bounds.bus_inertia << "%, Target and bus CoM +-" << 1000 * bounds.target_com_offset_m << " / "
            << 1000 * bounds.bus_com_offset_m << " mm per axis; keys uniform in the\n"
            << (bounds.key_ball_rad_s > 0.0
                    ? "  ball of " + number_text(bounds.key_ball_rad_s * 180.0 / M_PI, kDigitsShort) +
                          " deg/s about rest (within the database's tumble-rate limit)"
                    : "  database's key box (+-" + number_text(bounds.key_spread_rad_s * 180.0 / M_PI, kDigitsShort) +
                          " deg/s on single-node axes)")
            << "; camera noise and " << cfg.camera.outlier_probability << " outliers per frame\n";
  for (const auto& [reason, count] : mc.failures) std::cout << "  failure " << reason << ": " << count << "\n";
  if (o.refine) {
    const auto refined = std::count_if(mc.details.begin(), mc.details.end(), [](const simulation::MonteCarloRun& r) {
      return r.outcome.refine == "refined";
    });
    std::cout << "  refined: " << refined << " of " << mc.runs
              << " runs flew a refined entry (the others the lookup)\n";
  }
  std::cout << "  summary: " << o.out << "/monte_carlo.json\n";
  return mc.successes == mc.runs ? 0 : 1;
}

// --key: one run, refused (and recorded) for a key the database does not cover unless
// --allow-outside; exit 0 when it grasped.
int single_run(const Options& o, const simulation::Scene& scene, const synthesizer::Table& table,
               const simulation::ClosedLoopConfig& cfg) {
  synthesizer::Selection sel = table.make_selection();
  const synthesizer::Result r = table.select(Eigen::VectorXd(scene.target0.omega_T), sel);
  if (r != synthesizer::Result::Ok && !(r == synthesizer::Result::OutsideCoverage && o.allow_outside)) {
    const std::string failure =
        std::string("refused: ") + synthesizer::to_string(r) + " for key " + o.key +
        (r == synthesizer::Result::OutsideCoverage ? " (use --allow-outside to run anyway)" : "");
    write_refusal(failure, scene.target0.omega_T, cfg, o.out);
    throw Error(o.db + ": " + failure, ErrorKind::Usage);
  }
  const simulation::RunRecord rec = simulation::run_closed_loop(scene, table, cfg);
  simulation::write_record(rec, cfg, o.out);
  print_outcome(rec.outcome, sel.entry ? sel.entry->grid_index : -1, o.out);
  return rec.outcome.success ? 0 : 1;
}

int run(const Options& o) {
  if (o.key.empty() == (o.random == 0))
    throw Error("simulate: give exactly one of --key wx,wy,wz and --random N", ErrorKind::Usage);
  const std::vector<double> key = o.random ? std::vector<double>{0, 0, 0} : parse_number_list(o.key, "--key", 3);
  if (!(o.outliers >= 0.0 && o.outliers <= 1.0))
    throw Error("--outliers: expected a probability in [0, 1], got " + std::to_string(o.outliers), ErrorKind::Usage);
  database::Reader reader(o.db);
  const StoredScenario stored = stored_scenario(reader.metadata(), o.db);
  const simulation::Scene scene = scene_of(stored, key);
  const synthesizer::Table table = reader.load_table();
  simulation::ModelErrorBounds bounds;
  simulation::ClosedLoopConfig cfg = loop_config(o, bounds);
  if (o.refine) add_refinement(o, stored, cfg);
  try {
    simulation::validate(scene, cfg);
  } catch (const Error& e) {  // before any run; only the controller file sets what the CLI does not check
    throw Error((o.controller.empty() ? std::string() : o.controller + ": ") + e.what(), ErrorKind::Config);
  }
  if (o.replay >= 0 && o.random == 0)
    throw Error("--run I: replays run I of a Monte Carlo, give it with --random N", ErrorKind::Usage);
  if (o.replay >= o.random && o.random > 0)
    throw Error("--run: expected a run index in [0, " + std::to_string(o.random) + ") for --random " +
                    std::to_string(o.random) + ", got " + std::to_string(o.replay),
                ErrorKind::Usage);
  if (o.replay >= 0) return replay_run(o, scene, table, cfg, bounds);
  if (o.random) return monte_carlo(o, scene, table, cfg, bounds);
  return single_run(o, scene, table, cfg);
}

}  // namespace

Command add_simulate_command(CLI::App& parent) {
  auto opt = std::make_shared<Options>();
  CLI::App* app = parent.add_subcommand(
      "simulate",
      "Closed-loop simulation of one maneuver: camera, EKF, lookup, servo + impedance, grasp, Eq. 16 + PD+");
  app->add_option("--db", opt->db, "database file")->required();
  app->add_option("--key", opt->key, "the Target's true body rate at t = 0, w_x,w_y,w_z in rad/s");
  app->add_option("--random", opt->random, "seeded Monte Carlo of N runs with model errors (instead of --key)");
  app->add_option("--out", opt->out, "output directory (record.csv, summary.json)")->required();
  app->add_flag("--no-noise", opt->no_noise, "exact camera poses (no noise, no outliers)");
  app->add_option("--outliers", opt->outliers, "outlier probability per camera frame (default 0.02)");
  app->add_option("--seed", opt->seed,
                  "seed of the camera noise (--key) or of the whole Monte Carlo (--random); default 1");
  app->add_option("--errors", opt->errors,
                  "JSON file of model-error bounds and camera noise (docs/control.md), e.g. {\"target_inertia\": 0.1}");
  app->add_option("--controller", opt->controller,
                  "JSON file of controller gains (docs/control.md), e.g. {\"limit_stiffness\": 0} for the law without "
                  "the joint-limit repulsion");
  app->add_option("--run", opt->replay,
                  "with --random N: replay only run I (0-based, details[].index of monte_carlo.json) and write its "
                  "whole record")
      ->check(CLI::NonNegativeNumber);
  app->add_flag("--allow-outside", opt->allow_outside, "run a key outside the database's coverage");
  app->add_flag("--refine", opt->refine,
                "refine the looked-up entry for the EKF's estimate before the approach (online refinement, "
                "docs/online.md); the lookup's entry is flown when it falls back");
  app->add_option("--refine-lead", opt->refine_lead,
                  "with --refine: seconds before t = 0 at which it starts, also its deadline (default 2)");
  return {app, [opt] { return run(*opt); }};
}

}  // namespace tumblegrasp::cli
