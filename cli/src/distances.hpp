#pragma once
// Signed distances of the checked collision pairs along a replayed maneuver (for `db export
// --format json|csv`): per sample the closest pair of each group (Target, bus, self), per pair its
// minimum over the whole entry.
//
// Which pairs count where: the rule of the planner's re-check (planner/src/plan.cpp,
// CollisionRecheck): every checked pair in the approach (t < t_f1); pairs `near_grasp_allowed`
// (the gripper closing on the ring) not from the homing-in on, i.e. not in the tracking phase
// (t_f1 <= t <= t_f2, the homing-in and the grasp) nor in the rigidization. Pairs the scenario
// allows outright are not in CollisionModel::pairs() at all.

#include <array>
#include <cmath>
#include <vector>

#include "tumblegrasp/collision/collision.hpp"
#include "tumblegrasp/dynamics/model.hpp"
#include "tumblegrasp/planner/maneuver.hpp"

namespace tumblegrasp::cli {

// The maneuver replay lives in the planner (tumblegrasp/planner/maneuver.hpp).
using Phase = planner::ManeuverPhase;
using planner::ManeuverSample;
using planner::replay_maneuver;

/// Number of pair groups (collision::PairGroup: Target, Bus, Self, in this order).
inline constexpr int kPairGroups = 3;

/// The closest counted pair of one group at one sample.
struct GroupMinimum {
  double distance = INFINITY;  ///< signed distance (m); +inf when no pair of the group counts
  int pair = -1;               ///< index in CollisionModel::pairs(), -1 when no pair counts
};

/// The minimum of one pair over an entry (over the samples where it counts).
struct PairMinimum {
  double distance = INFINITY;  ///< signed distance (m); +inf when it counts at no sample
  double t = NAN;              ///< maneuver time of the minimum (s), the first one on a tie
  Phase phase = Phase::Approach;
  int samples = 0;  ///< samples at which the pair counts
};

struct ManeuverDistances {
  /// One per sample, indexed by collision::PairGroup.
  std::vector<std::array<GroupMinimum, kPairGroups>> samples;
  /// One per CollisionModel::pairs().
  std::vector<PairMinimum> pairs;
  /// With `every_pair`: samples x pairs, each pair's signed distance (m), NaN where it does not count.
  std::vector<std::vector<double>> every;
};

/// Whether `pair` counts in `phase` (see the file comment).
bool pair_counts(const collision::CollisionPair& pair, Phase phase);

/// Distances at every sample of `samples` (from replay_maneuver): the chaser `chaser` at the
/// sample's q and base pose H_IB, the Target at the sample's H_IT (after the grasp it moves with
/// the gripper). collision::compute_distances without gradients. `every_pair` also keeps every
/// pair's distance at every sample (ManeuverDistances::every).
ManeuverDistances maneuver_distances(const collision::CollisionModel& model, const dynamics::Model& chaser,
                                     const std::vector<ManeuverSample>& samples, bool every_pair = false);

}  // namespace tumblegrasp::cli
