#include "tumblegrasp/simulation/monte_carlo.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <utility>

#include "json_text.hpp"
#include "tumblegrasp/core/error.hpp"

namespace tumblegrasp::simulation {

void wilson_interval(int k, int n, double& low, double& high) {
  if (n <= 0) {
    low = 0.0;
    high = 1.0;
    return;
  }
  const double z = 1.96, p = double(k) / n, z2 = z * z;
  const double c = (p + z2 / (2 * n)) / (1 + z2 / n);
  const double w = z * std::sqrt(p * (1 - p) / n + z2 / (4.0 * n * n)) / (1 + z2 / n);
  low = std::max(0.0, c - w);
  high = std::min(1.0, c + w);
}

void validate(const ModelErrorBounds& b) {
  const std::pair<const char*, double> rel[] = {{"target_mass", b.target_mass},
                                                {"target_inertia", b.target_inertia},
                                                {"bus_mass", b.bus_mass},
                                                {"bus_inertia", b.bus_inertia}};
  for (const auto& [name, v] : rel)
    if (!(v >= 0.0 && v < 1.0))
      throw Error(
          std::string("ModelErrorBounds.") + name + ": expected a relative bound in [0, 1), got " + std::to_string(v),
          ErrorKind::Config);
  for (const auto& [name, v] : {std::pair<const char*, double>{"target_com_offset_m", b.target_com_offset_m},
                                {"bus_com_offset_m", b.bus_com_offset_m}})
    if (!(v >= 0.0 && v < 1.0))
      throw Error(
          std::string("ModelErrorBounds.") + name + ": expected an offset bound in [0, 1) m, got " + std::to_string(v),
          ErrorKind::Config);
  for (const auto& [name, v] :
       {std::pair<const char*, double>{"key_spread_rad_s", b.key_spread_rad_s}, {"key_ball_rad_s", b.key_ball_rad_s}})
    if (!(v >= 0.0) || !std::isfinite(v))
      throw Error(std::string("ModelErrorBounds.") + name + ": expected a finite value >= 0, got " + std::to_string(v),
                  ErrorKind::Config);
}

namespace {

struct BoundField {
  const char* name;
  double ModelErrorBounds::*field;
};
constexpr BoundField kBoundFields[] = {
    {"target_mass", &ModelErrorBounds::target_mass},
    {"target_inertia", &ModelErrorBounds::target_inertia},
    {"bus_mass", &ModelErrorBounds::bus_mass},
    {"bus_inertia", &ModelErrorBounds::bus_inertia},
    {"key_spread_rad_s", &ModelErrorBounds::key_spread_rad_s},
    {"key_ball_rad_s", &ModelErrorBounds::key_ball_rad_s},
    {"target_com_offset_m", &ModelErrorBounds::target_com_offset_m},
    {"bus_com_offset_m", &ModelErrorBounds::bus_com_offset_m},
};

}  // namespace

const char* bound_names() noexcept {
  static const std::string names = [] {
    std::string s;
    for (const BoundField& f : kBoundFields) s += (s.empty() ? "" : ", ") + std::string(f.name);
    return s;
  }();
  return names.c_str();
}

bool set_bound(ModelErrorBounds& b, std::string_view name, double value) noexcept {
  for (const BoundField& f : kBoundFields)
    if (name == f.name) {
      b.*f.field = value;
      return true;
    }
  return false;
}

namespace {

// The box the keys are drawn in: the cube around the key ball if there is one, else the grid's, or
// the usable entries' for a scattered table; a dimension of zero width gets +- key_spread around it.
void key_box(const synthesizer::Table& table, const ModelErrorBounds& b, Eigen::Vector3d& lo, Eigen::Vector3d& hi) {
  if (table.key_size() != 3) throw Error("Monte Carlo: the table's key must be the 3-D body rate", ErrorKind::Data);
  if (b.key_ball_rad_s > 0.0) {
    lo.setConstant(-b.key_ball_rad_s);
    hi.setConstant(b.key_ball_rad_s);
    return;
  }
  if (table.is_regular_grid()) {
    for (int d = 0; d < 3; ++d) {
      lo[d] = table.grid().lower[d];
      hi[d] = table.grid().lower[d] + table.grid().spacing[d] * double(table.grid().counts[d] - 1);
    }
  } else {
    lo.setConstant(1e300);
    hi.setConstant(-1e300);
    for (const auto& e : table.entries())
      if (synthesizer::is_usable(e.status)) {
        lo = lo.cwiseMin(Eigen::Vector3d(e.key.head<3>()));
        hi = hi.cwiseMax(Eigen::Vector3d(e.key.head<3>()));
      }
  }
  for (int d = 0; d < 3; ++d)
    if (hi[d] - lo[d] < 1e-12) {
      lo[d] -= b.key_spread_rad_s;
      hi[d] += b.key_spread_rad_s;
    }
}

// The largest key norm drawn: the tumble-rate limit, or the key ball's radius if that is smaller.
double key_norm_bound(const synthesizer::Table& table, const ModelErrorBounds& b) {
  const double limit = table.options().max_key_norm;
  return b.key_ball_rad_s > 0.0 ? std::min(limit, b.key_ball_rad_s) : limit;
}

// Run i of the Monte Carlo seeded `seed`: its draws (in `r`), the plant's scene and the loop's
// configuration. Depends on (seed, i) only, so one run can be replayed alone.
// The key is uniform in the box and within the database's tumble-rate limit (|key| <= max_norm):
// a key beyond it is drawn again from a stream of its own, so that the runs whose first key lies
// within the limit draw everything else as they did before the limit was applied.
void draw_run(const Scene& nominal, const ClosedLoopConfig& config, const Eigen::Vector3d& lo,
              const Eigen::Vector3d& hi, double max_norm, std::uint64_t seed, int i, const ModelErrorBounds& b,
              MonteCarloRun& r, Scene& sc, ClosedLoopConfig& cfg) {
  r.index = i;
  const auto s0 = static_cast<std::uint32_t>(seed), s1 = static_cast<std::uint32_t>(seed >> 32);
  std::seed_seq seq{s0, s1, static_cast<std::uint32_t>(i)};
  std::mt19937_64 rng(seq);
  r.seed = rng();
  std::uniform_real_distribution<double> u(-1.0, 1.0), unit(0.0, 1.0);
  for (int d = 0; d < 3; ++d) r.key[d] = lo[d] + (hi[d] - lo[d]) * unit(rng);
  if (r.key.norm() > max_norm) {
    std::seed_seq kseq{s0, s1, static_cast<std::uint32_t>(i), 0x6b6579u};
    std::mt19937_64 krng(kseq);
    int tries = 0;
    do {
      if (++tries > 100000)
        throw Error("Monte Carlo: the key box holds no tumble state within the database's tumble-rate limit (" +
                        std::to_string(max_norm) + " rad/s)",
                    ErrorKind::Data);
      for (int d = 0; d < 3; ++d) r.key[d] = lo[d] + (hi[d] - lo[d]) * unit(krng);
    } while (r.key.norm() > max_norm);
  }
  sc = nominal;
  sc.target0.omega_T = r.key;
  const double fm = 1.0 + b.target_mass * u(rng);
  const Eigen::Vector3d fi(1.0 + b.target_inertia * u(rng), 1.0 + b.target_inertia * u(rng),
                           1.0 + b.target_inertia * u(rng));
  const double fbm = 1.0 + b.bus_mass * u(rng), fbi = 1.0 + b.bus_inertia * u(rng);
  sc.target.mass *= fm;
  sc.target.principal_inertia = sc.target.principal_inertia.cwiseProduct(fi);
  sc.chaser.bodies[0].mass *= fbm;
  sc.chaser.bodies[0].inertia *= fbi;
  r.factors << fm, fi.mean(), fbm, fbi;
  // CoM offsets, drawn last so that the draws above do not depend on them. The plant's Target
  // turns about a CoM `target_com_offset` (in T) from T's origin: the frame at the true CoM is T
  // shifted by it, the Target's frames are placed from there so that they start where they were.
  const Eigen::Vector3d dT(u(rng), u(rng), u(rng)), dB(u(rng), u(rng), u(rng));
  r.target_com_offset = b.target_com_offset_m * dT;
  r.bus_com_offset = b.bus_com_offset_m * dB;
  sc.target0.H_IT.p += sc.target0.H_IT.R * r.target_com_offset;
  for (dynamics::Frame& fr : sc.target.frames) fr.placement.p -= r.target_com_offset;
  for (dynamics::CollisionGeometry& cg : sc.target.collisions) cg.placement.p -= r.target_com_offset;
  sc.chaser.bodies[0].com += r.bus_com_offset;
  cfg = config;
  cfg.controller_chaser = nominal.chaser;
  cfg.controller_target = nominal.target;
  cfg.camera.seed = r.seed;
}

}  // namespace

void draw_monte_carlo_run(const Scene& nominal, const synthesizer::Table& table, const ClosedLoopConfig& config,
                          std::uint64_t seed, int index, const ModelErrorBounds& b, MonteCarloRun& run, Scene& plant,
                          ClosedLoopConfig& run_config) {
  if (index < 0)
    throw Error("draw_monte_carlo_run: index: expected a run index >= 0, got " + std::to_string(index),
                ErrorKind::Usage);
  validate(b);
  Eigen::Vector3d lo, hi;
  key_box(table, b, lo, hi);
  draw_run(nominal, config, lo, hi, key_norm_bound(table, b), seed, index, b, run, plant, run_config);
}

MonteCarloSummary run_monte_carlo(const Scene& nominal, const synthesizer::Table& table, const ClosedLoopConfig& config,
                                  int runs, std::uint64_t seed, const ModelErrorBounds& b) {
  if (runs < 1)
    throw Error("run_monte_carlo: runs: expected at least 1 run, got " + std::to_string(runs), ErrorKind::Usage);
  validate(b);
  validate(nominal, config);  // a bad configuration fails here, not as an error in every run
  Eigen::Vector3d lo, hi;
  key_box(table, b, lo, hi);
  MonteCarloSummary s;
  s.runs = runs;
  for (int i = 0; i < runs; ++i) {
    MonteCarloRun r;
    Scene sc;
    ClosedLoopConfig cfg;
    draw_run(nominal, config, lo, hi, key_norm_bound(table, b), seed, i, b, r, sc, cfg);
    try {
      r.outcome = run_closed_loop(sc, table, cfg).outcome;
    } catch (const Error& e) {
      r.outcome.success = false;
      r.outcome.failure = std::string("error: ") + e.what();
      r.outcome.failure_detail = r.outcome.failure;
    }
    if (r.outcome.success)
      ++s.successes;
    else
      ++s.failures[r.outcome.failure];
    std::fprintf(stderr, "run %d/%d: %s\n", i + 1, runs,
                 r.outcome.success ? "success" : r.outcome.failure_detail.c_str());
    s.details.push_back(std::move(r));
  }
  s.success_rate = double(s.successes) / runs;
  wilson_interval(s.successes, runs, s.ci_low, s.ci_high);
  return s;
}

RunRecord replay_monte_carlo_run(const Scene& nominal, const synthesizer::Table& table, const ClosedLoopConfig& config,
                                 std::uint64_t seed, int index, const ModelErrorBounds& b, MonteCarloRun* run) {
  MonteCarloRun r;
  Scene sc;
  ClosedLoopConfig cfg;
  draw_monte_carlo_run(nominal, table, config, seed, index, b, r, sc, cfg);
  RunRecord rec = run_closed_loop(sc, table, cfg);
  if (run) {
    r.outcome = rec.outcome;
    *run = std::move(r);
  }
  return rec;
}

namespace {

using detail::Json;

// One run of monte_carlo.json: its draws and the figures of its outcome.
Json run_json(const MonteCarloRun& r) {
  const RunOutcome& o = r.outcome;
  Json j = {{"index", r.index},
            {"seed", r.seed},
            {"key_rad_s", detail::list_json(r.key)},
            {"factors", detail::list_json(r.factors)},
            {"target_com_offset_m", detail::list_json(r.target_com_offset)},
            {"bus_com_offset_m", detail::list_json(r.bus_com_offset)},
            {"success", o.success},
            {"failure", o.failure},
            {"failure_detail", o.failure_detail},
            {"joint_limit_breach", detail::breach_json(o.limit_breach)},
            {"joint_limit_margins", detail::margins_json(o)},
            {"grasp_position_error_m", o.grasp_position_error},
            {"grasp_angle_error_rad", o.grasp_angle_error},
            {"key_distance", o.key_distance},
            {"key_selected_rad_s", o.key_selected.size() == 3 ? detail::list_json(o.key_selected) : Json::array()},
            {"final_joint_rate_rad_s", o.final_joint_rate},
            {"max_joint_rate_ratio", o.max_joint_rate_ratio},
            {"ekf_reinitializations", o.ekf_reinitializations}};
  if (!o.refine.empty()) j["refine"] = o.refine;  // runs with ClosedLoopConfig::refine
  return j;
}

}  // namespace

void write_monte_carlo(const MonteCarloSummary& s, const ModelErrorBounds& b, std::uint64_t seed,
                       const std::string& path) {
  std::ofstream j(path);
  if (!j) throw Error(path + ": cannot open for writing", ErrorKind::IO);
  Json doc = {{"runs", s.runs},
              {"successes", s.successes},
              {"success_rate", s.success_rate},
              {"wilson_95", {s.ci_low, s.ci_high}},
              {"seed", seed},
              {"bounds",
               {{"target_mass", b.target_mass},
                {"target_inertia", b.target_inertia},
                {"bus_mass", b.bus_mass},
                {"bus_inertia", b.bus_inertia},
                {"key_spread_rad_s", b.key_spread_rad_s},
                {"key_ball_rad_s", b.key_ball_rad_s},
                {"target_com_offset_m", b.target_com_offset_m},
                {"bus_com_offset_m", b.bus_com_offset_m}}},
              {"failures", Json::object()},
              {"details", Json::array()}};
  for (const auto& [k, v] : s.failures) doc["failures"][k] = v;
  for (const MonteCarloRun& r : s.details) doc["details"].push_back(run_json(r));
  detail::write_document(j, doc);
  if (!j) throw Error(path + ": write failed", ErrorKind::IO);
}

}  // namespace tumblegrasp::simulation
