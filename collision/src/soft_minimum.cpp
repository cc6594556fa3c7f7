// The soft minimum over a pair group (collision.hpp): every counted pair, the pruned group of the
// pairs that can matter, and the frozen group that the NLPs' differenced Hessians replay; and the
// pairs that can come within a threshold of their margins.
#include <algorithm>
#include <cmath>

#include "pair_distance.hpp"
#include "tumblegrasp/collision/collision.hpp"

namespace tumblegrasp::collision {

double group_soft_minimum(const CollisionModel& model, CollisionData& data, const dynamics::Data& fk,
                          const dynamics::SE3& H_IB, const TargetPlacement& target, const std::vector<char>& counted,
                          double sharpness, bool gradients, Eigen::VectorXd* weights, GroupStats* stats) {
  const detail::Placement pl = detail::place(fk, H_IB, target);
  const size_t np = model.pairs().size();
  // Pairs in ascending order of their lower bound's excess over the margin.
  std::vector<std::pair<double, size_t>>& order = data.order;
  order.clear();
  for (size_t k = 0; k < np && k < counted.size(); ++k) {
    if (!counted[k]) continue;
    const auto [H_Ia, H_Ib] = detail::body_poses(model, k, fk, H_IB, pl);
    order.emplace_back(detail::pair_lower_bound(model, k, H_Ia, H_Ib) - model.pairs()[k].margin, k);
  }
  std::sort(order.begin(), order.end());
  // Exact distances until the next lower bound exceeds the least excess so far by kPruneWeights /
  // sharpness: every pair after it has weight below exp(-kPruneWeights) relative to the minimum's.
  std::vector<char>& computed = data.computed;
  computed.assign(np, 0);
  double e_min = INFINITY;
  int exact = 0;
  for (const auto& [bound, k] : order) {
    if (bound > e_min + detail::kPruneWeights / sharpness) break;
    detail::pair_distance(model, data, k, fk, H_IB, pl, gradients);
    computed[k] = 1;
    ++exact;
    e_min = std::min(e_min, data.pairs[k].distance - model.pairs()[k].margin);
  }
  if (stats) {
    stats->counted = static_cast<int>(order.size());
    stats->computed = exact;
  }
  return soft_minimum(model, data, computed, sharpness, weights);
}

double distances_below(const CollisionModel& model, CollisionData& data, const dynamics::Data& fk,
                       const dynamics::SE3& H_IB, const TargetPlacement& target, double fraction, double threshold,
                       const std::vector<char>& counted) {
  const detail::Placement pl = detail::place(fk, H_IB, target);
  const size_t np = model.pairs().size();
  data.computed.assign(np, 0);
  double least = INFINITY;
  bool nan = false;
  for (size_t k = 0; k < np; ++k) {
    if (!counted.empty() && (k >= counted.size() || !counted[k])) continue;
    const double allowance = fraction * model.pairs()[k].margin;
    const auto [H_Ia, H_Ib] = detail::body_poses(model, k, fk, H_IB, pl);
    if (detail::pair_lower_bound(model, k, H_Ia, H_Ib) - allowance >= threshold) continue;
    data.pairs[k] = shape_distance(model, model.pairs()[k].a, H_Ia, model.pairs()[k].b, H_Ib);
    data.computed[k] = 1;
    const double e = data.pairs[k].distance - allowance;
    nan |= std::isnan(e);
    if (e < least) least = e;
  }
  return nan ? NAN : least;  // a NaN distance: a state nothing can be said of
}

double distances_below(const CollisionModel& model, CollisionData& data, const dynamics::Data& fk,
                       const dynamics::SE3& H_IB, const dynamics::SE3& H_IT, double fraction, double threshold,
                       const std::vector<char>& counted) {
  return distances_below(model, data, fk, H_IB, TargetPlacement{H_IT, -1, dynamics::SE3::Identity()}, fraction,
                         threshold, counted);
}

void freeze_group(const CollisionModel& model, const CollisionData& data, const dynamics::Data& fk,
                  const dynamics::SE3& H_IB, const TargetPlacement& target, FrozenGroup& out) {
  const detail::Placement pl = detail::place(fk, H_IB, target);
  out.pairs.clear();
  for (size_t k = 0; k < data.computed.size(); ++k) {
    if (!data.computed[k]) continue;
    const auto [H_Ia, H_Ib] = detail::body_poses(model, k, fk, H_IB, pl);
    const PairDistance& r = data.pairs[k];
    FrozenGroup::Pair f;
    f.pair = k;
    f.local_a = H_Ia.inverse().act(r.point_a);
    f.local_b = H_Ib.inverse().act(r.point_b);
    f.normal = r.normal;
    f.offset = r.distance - r.normal.dot(r.point_b - r.point_a);
    f.separated = r.distance > 0.0;
    out.pairs.push_back(f);
  }
}

double frozen_group_soft_minimum(const CollisionModel& model, CollisionData& data, const FrozenGroup& frozen,
                                 const dynamics::Data& fk, const dynamics::SE3& H_IB, const TargetPlacement& target,
                                 double sharpness, bool gradients, Eigen::VectorXd* weights) {
  const detail::Placement pl = detail::place(fk, H_IB, target);
  data.computed.assign(model.pairs().size(), 0);
  for (const FrozenGroup::Pair& f : frozen.pairs) {
    const auto [H_Ia, H_Ib] = detail::body_poses(model, f.pair, fk, H_IB, pl);
    PairDistance& r = data.pairs[f.pair];
    if (f.separated) {
      const CollisionPair& pair = model.pairs()[f.pair];
      const auto& ga = model.shapes()[static_cast<size_t>(pair.a)].geometry;
      const auto& gb = model.shapes()[static_cast<size_t>(pair.b)].geometry;
      r = detail::refine_witnesses(ga, H_Ia * ga.placement, gb, H_Ib * gb.placement, H_Ia.act(f.local_a),
                                   H_Ib.act(f.local_b));
    } else {
      r.point_a = H_Ia.act(f.local_a);
      r.point_b = H_Ib.act(f.local_b);
      r.normal = f.normal;
      r.distance = f.normal.dot(r.point_b - r.point_a) + f.offset;
    }
    data.computed[f.pair] = 1;
    if (gradients) detail::pair_gradients(model, data, f.pair, fk, H_IB, pl);
  }
  return soft_minimum(model, data, data.computed, sharpness, weights);
}

double soft_minimum(const CollisionModel& model, const CollisionData& data, const std::vector<char>& counted,
                    double sharpness, Eigen::VectorXd* weights) {
  const size_t np = model.pairs().size();
  if (weights) weights->setZero(static_cast<Eigen::Index>(np));
  double e_min = INFINITY;
  for (size_t i = 0; i < np && i < counted.size(); ++i)
    if (counted[i]) e_min = std::min(e_min, data.pairs[i].distance - model.pairs()[i].margin);
  if (!std::isfinite(e_min)) return e_min;
  double sum = 0.0;
  for (size_t i = 0; i < np && i < counted.size(); ++i) {
    if (!counted[i]) continue;
    const double w = std::exp(-sharpness * (data.pairs[i].distance - model.pairs()[i].margin - e_min));
    sum += w;
    if (weights) (*weights)[static_cast<Eigen::Index>(i)] = w;
  }
  if (weights) *weights /= sum;
  return e_min - std::log(sum) / sharpness;
}

}  // namespace tumblegrasp::collision
