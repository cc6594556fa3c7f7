#include "distances.hpp"

#include "tumblegrasp/dynamics/algorithms.hpp"

namespace tumblegrasp::cli {

bool pair_counts(const collision::CollisionPair& pair, Phase phase) {
  return phase == Phase::Approach || !pair.near_grasp_allowed;
}

ManeuverDistances maneuver_distances(const collision::CollisionModel& model, const dynamics::Model& chaser,
                                     const std::vector<ManeuverSample>& samples, bool every_pair) {
  const std::vector<collision::CollisionPair>& pairs = model.pairs();
  ManeuverDistances out;
  out.samples.resize(samples.size());
  out.pairs.resize(pairs.size());
  if (every_pair) out.every.assign(samples.size(), std::vector<double>(pairs.size(), NAN));
  collision::CollisionData data(model);
  dynamics::Data fk(chaser);
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const ManeuverSample& s = samples[k];
    // compute_distances wants the chaser's poses relative to B (base at the identity).
    dynamics::forward_kinematics(chaser, fk, dynamics::SE3::Identity(), s.q);
    collision::compute_distances(model, data, fk, s.base, s.target, false);
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      if (!pair_counts(pairs[i], s.phase)) continue;
      const double d = data.pairs[i].distance;
      if (every_pair) out.every[k][i] = d;
      GroupMinimum& g = out.samples[k][static_cast<std::size_t>(pairs[i].group)];
      if (d < g.distance) g = {d, static_cast<int>(i)};
      PairMinimum& p = out.pairs[i];
      ++p.samples;
      if (d < p.distance) {
        p.distance = d;
        p.t = s.t;
        p.phase = s.phase;
      }
    }
  }
  return out;
}

}  // namespace tumblegrasp::cli
