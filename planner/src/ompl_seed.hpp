#pragma once
// OMPL seeds for the approach (private to the planner: no OMPL type appears here, so OMPL stays a
// private dependency). A joint-space path from q_in to a pre-grasp IK configuration that keeps
// every checked collision pair apart, planned against the Target frozen at its pose at t_f1 and the
// bus at its initial pose H_IB0 (the base's reaction motion is ignored: the NLP's collision rows
// see it). docs/collision.md ("OMPL seeds") has the measured planner comparison.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::planner::detail {

enum class OmplAlgorithm { RRTConnect, BiTRRT, LazyPRM };
const char* to_string(OmplAlgorithm a);

struct OmplSeedOptions {
  OmplAlgorithm algorithm = OmplAlgorithm::RRTConnect;
  /// Seed of the planner's state sampler (the only random source; see ompl_seed.cpp).
  std::uint64_t seed = 1;
  /// Termination: evaluations of the termination condition (about one per planner iteration). Not
  /// wall time, which would make the result depend on the machine's load.
  int max_iterations = 20000;
  /// A state is valid when every checked pair (allowed_near_grasp ones included) keeps at least
  /// this fraction of its margin: 0.5, the re-check's nominal margin, which the pre-grasp goal meets
  /// (gripper 4.45 cm from the ring against 2.5 cm).
  double margin_fraction = 0.5;
  /// Also require the camera to keep the Target in view as the approach's camera rows do (Eq. 8's
  /// pitch band less planner.camera_margin, the Target's CoM at least 2 kMinDepth in front of E),
  /// against the same frozen poses: without it the path may swing the camera away from the Target
  /// and leave the NLP a start it does not recover from.
  bool keep_in_view = true;
  /// Motion checking resolution as a fraction of the joint space's extent (OMPL's
  /// setStateValidityCheckingResolution): 0.002 of the 13.9 rad diagonal = 0.028 rad, about 3 cm at
  /// the gripper.
  double resolution = 0.002;
};

struct OmplSeedResult {
  bool solved = false;                    ///< an exact path to the goal was found
  std::string failure;                    ///< why not (empty when solved)
  std::vector<Eigen::VectorXd> raw_path;  ///< the planner's path, q_in first, goal last
  std::vector<Eigen::VectorXd> path;      ///< after the deterministic shortcutting
  double raw_length = 0.0, length = 0.0;  ///< joint-space arc length (rad, Euclidean)
  int iterations = 0;                     ///< termination-condition evaluations used
  long validity_checks = 0;               ///< states checked for collision
  double wall_time_s = 0.0;
};

/// Clearance of configuration q: min over the checked pairs of distance - fraction * margin (m),
/// the chaser's base at `H_IB` and the Target at `H_IT`; the pair's name in `which` if not null.
double clearance(const ScenarioModels& models, const Eigen::VectorXd& q, const dynamics::SE3& H_IB,
                 const dynamics::SE3& H_IT, double fraction, std::string* which = nullptr);

/// Plans from scenario.q_init to q_goal within the margin-tightened joint limits (planner.position_margin)
/// against the Target at its t_f1 pose for tumble key omega_T0 and the bus at H_IB0. Needs a
/// collision model (models.collision). Deterministic: same inputs and seed, the same path, in any
/// process.
OmplSeedResult plan_seed_path(const Scenario& scenario, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                              const Eigen::VectorXd& q_goal, const OmplSeedOptions& options);

}  // namespace tumblegrasp::planner::detail
