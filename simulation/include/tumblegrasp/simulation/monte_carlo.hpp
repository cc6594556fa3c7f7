#pragma once
/// \file
/// Seeded Monte Carlo over closed-loop runs (issue 14): each run draws the true tumble state in the
/// database's key box and the plant's model errors within stated bounds, while the controllers
/// keep the nominal models; the camera's noise and outliers are drawn from the run's seed.
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "tumblegrasp/simulation/closed_loop.hpp"

namespace tumblegrasp::simulation {

/// Relative bounds (uniform in [-b, +b]) of the plant's errors against the controllers' models.
struct ModelErrorBounds {
  double target_mass = 0.10;     ///< Target mass
  double target_inertia = 0.10;  ///< each principal moment of the Target, independently
  double bus_mass = 0.10;        ///< chaser bus (base body) mass
  double bus_inertia = 0.10;     ///< chaser bus rotational inertia (scaled as a whole)
  /// Keys: uniform in the grid's box per dimension and within the database's tumble-rate limit
  /// (Table's max_key_norm: the mission's domain; a key beyond it is drawn again); a dimension with
  /// a single node (or a scattered table's box of zero width) is drawn within +- this around it (rad/s).
  double key_spread_rad_s = 0.5 * 3.14159265358979323846 / 180.0;
  /// When > 0 (rad/s), keys are drawn uniformly in the ball of this radius about rest instead of
  /// the box (and within the tumble-rate limit, so the ball's radius is at most the limit's):
  /// the same true tumble states for databases of any grid, e.g. the 2 deg/s mission domain.
  double key_ball_rad_s = 0.0;
  /// CoM offsets (m), uniform in +- this per axis: the plant's Target CoM sits this far from the
  /// frame T the planner and the controllers take for it (its frames, G among them, keep their
  /// initial poses in I), and the plant's bus CoM this far from the nominal one (in B).
  double target_com_offset_m = 0.01;
  double bus_com_offset_m = 0.01;
};

struct MonteCarloRun {
  int index = 0;
  std::uint64_t seed = 0;
  Eigen::Vector3d key = Eigen::Vector3d::Zero();      ///< true tumble state (rad/s)
  Eigen::Vector4d factors = Eigen::Vector4d::Ones();  ///< target mass, target inertia (mean), bus mass, bus inertia
  Eigen::Vector3d target_com_offset = Eigen::Vector3d::Zero();  ///< m, in T
  Eigen::Vector3d bus_com_offset = Eigen::Vector3d::Zero();     ///< m, in B
  RunOutcome outcome;
};

struct MonteCarloSummary {
  int runs = 0, successes = 0;
  double success_rate = 0.0;
  double ci_low = 0.0, ci_high = 0.0;   ///< Wilson score interval at 95%
  std::map<std::string, int> failures;  ///< failure reason -> count
  std::vector<MonteCarloRun> details;
};

/// Throws Error(Config) naming the field if a relative bound is outside [0, 1) or the key spread
/// or the key ball is negative or not finite.
void validate(const ModelErrorBounds& bounds);

/// The names of ModelErrorBounds' fields in their order, comma-separated ("target_mass, ...,
/// bus_com_offset_m"), for messages.
const char* bound_names() noexcept;

/// Sets the field of `b` named `name` (one of bound_names()) to `value`; false, and `b` unchanged,
/// for any other name. The value is not checked: validate() does that.
bool set_bound(ModelErrorBounds& b, std::string_view name, double value) noexcept;

/// Wilson score interval for k successes in n trials at z = 1.96.
void wilson_interval(int k, int n, double& low, double& high);

/// Runs `runs` closed loops from `nominal` (the controllers' models and the scenario), seeds
/// (seed, run index). Throws Error for runs < 1 or negative bounds.
MonteCarloSummary run_monte_carlo(const Scene& nominal, const synthesizer::Table& table, const ClosedLoopConfig& config,
                                  int runs, std::uint64_t seed, const ModelErrorBounds& bounds);

/// The draws of run `index` of the Monte Carlo seeded `seed` without running it: `run` gets the
/// key, factors and offsets (its outcome untouched), `plant` the plant's scene and `run_config`
/// the loop's configuration (the controllers' nominal models, the camera's seed). Depends on
/// (seed, index, bounds, the table's key box and tumble-rate limit) only. Throws Error for a
/// negative index, bounds as validate() does, or a key box without a key within the limit.
void draw_monte_carlo_run(const Scene& nominal, const synthesizer::Table& table, const ClosedLoopConfig& config,
                          std::uint64_t seed, int index, const ModelErrorBounds& bounds, MonteCarloRun& run,
                          Scene& plant, ClosedLoopConfig& run_config);

/// Run `index` (0-based, as `details[].index` of the summary) of the Monte Carlo seeded `seed`,
/// alone and with its whole record: the same draws, hence the same outcome, as in
/// run_monte_carlo(..., runs > index, seed, bounds). `run`, if given, receives the draws and the
/// outcome. Throws Error for a negative index or bounds as validate() does.
RunRecord replay_monte_carlo_run(const Scene& nominal, const synthesizer::Table& table, const ClosedLoopConfig& config,
                                 std::uint64_t seed, int index, const ModelErrorBounds& bounds,
                                 MonteCarloRun* run = nullptr);

/// Writes `path` (JSON): rate, interval, failure counts, and one object per run.
void write_monte_carlo(const MonteCarloSummary& s, const ModelErrorBounds& bounds, std::uint64_t seed,
                       const std::string& path);

}  // namespace tumblegrasp::simulation
