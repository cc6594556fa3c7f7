#pragma once
// An outside re-check of a stored entry, for the end-to-end tests: it reads the entry as the robot
// would get it (from the database file, or an Entry decoded from one), samples what is stored (the
// approach and tracking references through the synthesizer's interpolation, the rigidization
// B-spline through the synthesizer's spline), recomputes the motion with the dynamics alone (base
// attitude integrated by RK4 from zero momentum before the grasp and from the Target's momentum
// on the compound after it; torques of the free-floating motion) and checks every limit against
// the URDF, the camera band and pixel bounds (planner/camera.hpp), and the terminal poses (E at the
// pre-grasp pose at t_f1, at G at t_f2). Nothing of the planner's problems, samples or flags is
// used; from the planner it takes only the scenario (configuration and models) and camera_view.

#include <cstdint>
#include <string>
#include <vector>

#include "tumblegrasp/planner/scenario.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"

namespace tumblegrasp::test {

struct RecheckOptions {
  /// Samples per via-point interval of the B-spline phases (rigidization) and at least this many
  /// per approach via interval; the sampled references are also evaluated at
  /// `points_per_stored_interval` points of each interval between stored samples.
  int via_density = 10;
  int points_per_stored_interval = 4;
  double limit_tolerance = 1e-6;               ///< allowed excess over a bound (its own units)
  double position_tolerance = 1e-3;            ///< m, E at the pre-grasp pose at t_f1 (the NLP's terminal constraint)
  double angle_tolerance = 1.745329251994e-3;  ///< rad (0.1 deg), the same
  /// E at G at t_f2, the end of the (unoptimized) tracking law: a capture envelope of 2 cm / 1 deg,
  /// not the NLP's 1 mm. Measured (the former test_plan_keys, now test_plan_acceptance): <= 0.05 mm for rest and 8
  /// keys, 1.2 mm at 2 deg/s about (1,-2,0.5), 15.4 mm / 0.19 deg at 2 deg/s about y.
  double grasp_position_tolerance = 0.02;
  double grasp_angle_tolerance = 1.745329251994e-2;
  /// Stored H_GE against the motion its joint trajectory produces (m, rad): only the integration
  /// error of the planner's base attitude separates them (2.5e-5 m / 1.6e-5 rad at rest, 3.5e-5 m /
  /// 2.1e-5 rad at 2 deg/s about (1,1,1)); a Target 1% off in one principal inertia shows as
  /// 5e-4 m / 1e-3 rad at that key.
  double reference_position_tolerance = 2e-4;
  double reference_angle_tolerance = 2e-4;
  double max_step = 1e-3;    ///< s, RK4 step of the base attitude
  bool check_camera = true;  ///< Eqs. 8-10 during the approach (t > 0)
  bool check_poses = true;   ///< terminal poses and stored H_GE against the dynamics
};

/// One value against its bound: excess = how far outside [lo, hi] (<= 0: inside, by that margin).
struct RecheckFinding {
  std::string phase;  ///< approach, tracking, rigidization, terminal
  std::string what;   ///< e.g. "q[3]", "tau[1]", "fov_pitch", "pixel_velocity_x", "pregrasp_position"
  double t = 0.0;     ///< maneuver time (s)
  double value = 0.0, lo = 0.0, hi = 0.0;
  double excess = -1e300;
};

struct EntryRecheck {
  int samples = 0;                         ///< instants checked (all phases)
  double min_sample_spacing = 0.0;         ///< s, the finest spacing used (for the density check)
  std::vector<RecheckFinding> violations;  ///< every finding with excess > tolerance (first 200)
  int violation_count = 0;                 ///< all of them
  RecheckFinding worst;                    ///< largest excess over all checks (may be a margin)
  // Terminal and consistency errors (m, rad).
  double pregrasp_position_error = 0.0, pregrasp_angle_error = 0.0;    ///< E vs pre-grasp pose at t_f1
  double grasp_position_error = 0.0, grasp_angle_error = 0.0;          ///< E vs G at t_f2
  double reference_position_error = 0.0, reference_angle_error = 0.0;  ///< stored H_GE vs dynamics, max
  double rigidization_start_error = 0.0;  ///< |rigidization (q, qd) start - tracking end| (rad, rad/s)
  double rigidization_end_speed = 0.0;    ///< |qd| at the end of rigidization (rad/s)
  /// Largest joint-velocity step across a doubled node of a sampled reference (two samples < 1e-4 s
  /// apart, e.g. the tracking law's end of homing), rad/s, and where. Reported, not a violation:
  /// the torques are checked on each side of it, never across.
  double max_velocity_step = 0.0, velocity_step_time = 0.0;

  bool ok() const { return violation_count == 0; }
  /// One line per violation (at most 20) plus the worst finding, for test messages.
  std::string summary() const;
  /// Has a violation of `what` (exact name) in `phase`.
  bool caught(const std::string& phase, const std::string& what) const;
};

/// Re-checks `entry` against `scenario` and its models (loaded by the caller from the same bundle).
EntryRecheck recheck_entry(const planner::Scenario& scenario, const planner::ScenarioModels& models,
                           const synthesizer::Entry& entry, const RecheckOptions& options = {});

/// Writes `entry` as grid index 0 of a new one-node database at `path` for `scenario` (as
/// `tumblegrasp plan-one` does), so that a test can re-check it from the file.
void write_single_entry_database(const std::string& path, const planner::Scenario& scenario,
                                 const synthesizer::Entry& entry);

/// Reads `grid_index` back from the database file `path` (database::Reader, full checks), rebuilds
/// the scenario from the bundle the file stores, and re-checks the entry. Throws if it is missing.
EntryRecheck recheck_stored_entry(const std::string& path, std::int64_t grid_index, const RecheckOptions& options = {});

}  // namespace tumblegrasp::test
