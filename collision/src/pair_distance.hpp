#pragma once
// One pair's distance, gradients and bounds (collision.cpp), shared with the soft minima
// (soft_minimum.cpp). Private to the component.
#include <cstddef>
#include <utility>

#include "tumblegrasp/collision/collision.hpp"

namespace tumblegrasp::collision::detail {

// group_soft_minimum leaves out the pairs whose weight in the soft minimum is below exp(-40) = 4e-18
// relative to the closest pair's: below double precision in the value and its derivatives.
constexpr double kPruneWeights = 40.0;

// Where the Target is: free at H_IT (moving with time only) or, with attached_body >= 0, fixed to
// that chaser body at H_body_T.
struct Placement {
  dynamics::SE3 H_IT;
  int attached_body = -1;
  dynamics::SE3 H_body_T;
};

// The Target's placement in I for the chaser at H_IB with body poses fk; Error (Usage) for an
// attached body the chaser does not have.
Placement place(const dynamics::Data& fk, const dynamics::SE3& H_IB, const TargetPlacement& target);

// Poses in I of the bodies carrying pair k's shapes.
std::pair<dynamics::SE3, dynamics::SE3> body_poses(const CollisionModel& model, std::size_t k, const dynamics::Data& fk,
                                                   const dynamics::SE3& H_IB, const Placement& pl);

// Pair k's rows of d_q and d_base from its witness points and normal in data.pairs[k], the points
// held fixed in their bodies.
void pair_gradients(const CollisionModel& model, CollisionData& data, std::size_t k, const dynamics::Data& fk,
                    const dynamics::SE3& H_IB, const Placement& pl);

// Pair k's distance (GJK, then refine_witnesses) and, with gradients, its rows of d_q and d_base.
void pair_distance(const CollisionModel& model, CollisionData& data, std::size_t k, const dynamics::Data& fk,
                   const dynamics::SE3& H_IB, const Placement& pl, bool gradients);

// The closest pair of two separated shapes (placed at Ha, Hb in I, their elements' own poses) by
// alternating exact projections from the points pa on a and pb on b.
PairDistance refine_witnesses(const dynamics::CollisionGeometry& ga, const dynamics::SE3& Ha,
                              const dynamics::CollisionGeometry& gb, const dynamics::SE3& Hb, Eigen::Vector3d pa,
                              Eigen::Vector3d pb);

// A lower bound of pair k's signed distance for its bodies at H_Ia, H_Ib; -inf where the shapes may
// overlap.
double pair_lower_bound(const CollisionModel& model, std::size_t k, const dynamics::SE3& H_Ia,
                        const dynamics::SE3& H_Ib);

}  // namespace tumblegrasp::collision::detail
