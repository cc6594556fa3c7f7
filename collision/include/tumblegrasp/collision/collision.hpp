#pragma once
/// \file
/// Collision geometry of the chaser and the Target (the URDFs' `<collision>` elements), the pairs
/// that are checked, and their signed distances with first derivatives.
///
/// Shapes: boxes, cylinders (axis z of the element's origin) and spheres. Meshes are rejected with
/// an `Error` naming the file, the link and the element (FCL's signed distance needs convex
/// primitives; a mesh would need its convex hull, which nothing here builds).
///
/// Pairs (CollisionModel::pairs), each in one group with its margin (CollisionSettings):
///  - Target: every chaser shape (arm, gripper and the bus itself) vs every Target shape
///    (`margin_target`);
///  - Bus: every shape on a moving body vs the shapes of the base body B (the bus and the arm's
///    mounting link `iiwa_link_0`, fixed to it) (`margin_bus`);
///  - Self: arm shapes on two different moving bodies (`margin_self`).
/// Never checked: shapes on the same body (rigidly joined: the distance is constant) and shapes of
/// links adjacent in the URDF tree (parent and child link: they touch at their joint by design).
/// `allowed` pairs are never checked either; `allowed_near_grasp` pairs are checked in the approach
/// only, not during the homing-in, the grasp and the rigidization (CollisionPair::near_grasp_allowed):
/// there the gripper closes on the Target's ring.
///
/// Names: a chaser shape is named by its URDF link ("iiwa_link_3"), with "#k" appended for the
/// link's k-th element when it has more than one; a Target shape by its `<collision name>`
/// ("solar_panel") or, if it has none, in the same way by its link. An allowed pair may name a
/// shape or a link (then every shape of that link).
///
/// Signed distance: FCL 0.7's `fcl::distance` with `enable_signed_distance` and nearest points
/// (solver in docs/collision.md: measured against closed forms). Positive when apart, minus the
/// penetration depth when overlapping.

#include <Eigen/Core>
#include <cstddef>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "tumblegrasp/dynamics/data.hpp"
#include "tumblegrasp/dynamics/model.hpp"
#include "tumblegrasp/dynamics/target.hpp"

namespace tumblegrasp::collision {

/// FCL's GJK implementation used for the distances (docs/collision.md: which one is measured correct).
enum class DistanceSolver { Libccd, Independent };

/// The scenario's `collision` section (schemas/scenario.schema.json).
struct CollisionSettings {
  bool enabled = true;          ///< false: no pair is checked
  double margin_target = 0.05;  ///< m, chaser vs Target
  double margin_bus = 0.05;     ///< m, arm vs the chaser's bus
  double margin_self = 0.02;    ///< m, arm link vs arm link
  /// Pairs (shape or link names, chaser first or Target first) never checked.
  std::vector<std::pair<std::string, std::string>> allowed;
  /// Pairs checked in the approach but not from the homing-in on (tracking, grasp, rigidization).
  std::vector<std::pair<std::string, std::string>> allowed_near_grasp;
  DistanceSolver solver = DistanceSolver::Independent;  ///< not a scenario field: tests compare both
  double distance_tolerance = 1e-12;                    ///< m, FCL's GJK termination tolerance (not a scenario field)
};

enum class PairGroup { Target, Bus, Self };

/// Name of a group as written in reports: "target", "bus", "self".
const char* group_name(PairGroup group);

/// One collision shape (a copy of its URDF element with its name).
struct Shape {
  std::string name;        ///< see the file comment
  bool on_target = false;  ///< a Target shape (body 0 of the Target = frame T)
  dynamics::CollisionGeometry geometry;
};

/// One checked pair: shape `a` is always a chaser shape; `b` is a chaser or a Target shape.
struct CollisionPair {
  int a = 0, b = 0;  ///< indices in CollisionModel::shapes()
  PairGroup group = PairGroup::Self;
  double margin = 0.0;              ///< m, the NLP's bound on the distance
  bool near_grasp_allowed = false;  ///< not checked from the homing-in on
  std::string name;                 ///< "a/b", e.g. "gripper/solar_panel"
};

/// The constant description: shapes, pairs and the FCL geometry built once.
class CollisionModel {
 public:
  /// Builds the shapes from `chaser.collisions` and `target.collisions` and the pairs from
  /// `settings`. Errors name `source` (the settings' file) and the field under `section`, e.g.
  /// "scenario.yaml: field 'collision.allowed_pairs[0]'". Throws `Error` for a mesh (naming its
  /// URDF file, link and element), a negative or non-finite margin, an allowed pair naming a shape
  /// or link that does not exist, or a non-positive size.
  CollisionModel(const dynamics::Model& chaser, const dynamics::TargetModel& target, const CollisionSettings& settings,
                 const std::string& source, const std::string& section = "collision");
  ~CollisionModel();
  CollisionModel(CollisionModel&&) noexcept;
  CollisionModel& operator=(CollisionModel&&) noexcept;

  const std::vector<Shape>& shapes() const { return shapes_; }
  const std::vector<CollisionPair>& pairs() const { return pairs_; }
  const CollisionSettings& settings() const { return settings_; }
  int n_joints() const { return n_joints_; }
  /// Index of the pair named "a/b" (either order), -1 if none.
  int pair_id(const std::string& a, const std::string& b) const;

  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  std::vector<Shape> shapes_;
  std::vector<CollisionPair> pairs_;
  CollisionSettings settings_;
  int n_joints_ = 0;
  std::unique_ptr<Impl> impl_;
};

/// Result of one pair, all in I.
struct PairDistance {
  double distance = 0.0;                              ///< signed distance (m)
  Eigen::Vector3d point_a = Eigen::Vector3d::Zero();  ///< witness point on shape a (m, in I)
  Eigen::Vector3d point_b = Eigen::Vector3d::Zero();  ///< witness point on shape b (m, in I)
  /// Unit normal in I: the distance grows when b moves along it relative to a
  /// (point_b - point_a = distance * normal).
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();
};

/// Workspace: per pair the distance and (with gradients) its derivatives.
struct CollisionData {
  explicit CollisionData(const CollisionModel& model);
  std::vector<PairDistance> pairs;
  /// Which pairs the last group_soft_minimum, frozen_group_soft_minimum or distances_below computed
  /// (the others keep older values), and group_soft_minimum's scratch.
  std::vector<char> computed;
  std::vector<std::pair<double, std::size_t>> order;
  /// d distance / dq (pairs x n, m/rad).
  Eigen::MatrixXd d_q;
  /// d distance / d base pose (pairs x 6): [dp_IB (in I); dtheta (in B, R_IB' = R_IB Exp(dtheta))],
  /// the Target held fixed; zero for chaser-chaser pairs (the whole chaser moves rigidly).
  Eigen::Matrix<double, Eigen::Dynamic, 6> d_base;
};

/// Signed distances of every pair for the chaser at base pose `H_IB` with `fk` from
/// `dynamics::forward_kinematics(chaser, fk, SE3::Identity(), q)` (poses in B; e.g.
/// `FreeFloatingData::data` after stage 1), and the Target at `H_IT`. With `gradients`, also
/// `d_q` and `d_base` from the normal and the point Jacobians of the witness points, which are
/// treated as fixed in their bodies (exact away from ties between features).
void compute_distances(const CollisionModel& model, CollisionData& data, const dynamics::Data& fk,
                       const dynamics::SE3& H_IB, const dynamics::SE3& H_IT, bool gradients);

/// Where the Target is: free at `H_IT` (its pose depends on time only), or, with `attached_body`
/// >= 0, rigidly fixed to that chaser body at `H_body_T` (after the grasp).
struct TargetPlacement {
  dynamics::SE3 H_IT;
  int attached_body = -1;
  dynamics::SE3 H_body_T;
};

/// compute_distances for either placement of the Target.
void compute_distances(const CollisionModel& model, CollisionData& data, const dynamics::Data& fk,
                       const dynamics::SE3& H_IB, const TargetPlacement& target, bool gradients);

/// The same after the grasp, when the Target is rigidly attached to chaser body `target_body` at
/// `H_body_T` (the pose of the Target frame T in that body): H_IT = H_IB fk.body_pose[target_body]
/// H_body_T. Every shape then moves with the chaser, so each distance depends on q alone: `d_q` gets
/// the Target points' Jacobians of `target_body` and `d_base` is zero for every pair. Pairs between
/// a Target shape and a shape on `target_body` itself keep a constant distance.
void compute_distances_attached(const CollisionModel& model, CollisionData& data, const dynamics::Data& fk,
                                const dynamics::SE3& H_IB, int target_body, const dynamics::SE3& H_body_T,
                                bool gradients);

/// The pairs that can come within `fraction` of their margin plus `threshold`: every pair with
/// `counted[k]` != 0 (every pair if `counted` is empty, unlike soft_minimum's mask) whose lower
/// bound of distance - fraction * margin (the bound of group_soft_minimum) is below `threshold`
/// gets its exact distance, as compute_distances makes it without gradients; `data.computed` marks
/// them, the others keep older values and have distance - fraction * margin >= threshold. Returns
/// the least distance - fraction * margin over the computed pairs (+inf when none is, NaN when a
/// computed distance is NaN). A validity check (threshold 0) or a running minimum (threshold: the
/// minimum so far) thus gets the exact answer without the distant pairs' GJK calls.
double distances_below(const CollisionModel& model, CollisionData& data, const dynamics::Data& fk,
                       const dynamics::SE3& H_IB, const TargetPlacement& target, double fraction, double threshold,
                       const std::vector<char>& counted = {});

/// distances_below for the Target free at `H_IT`.
double distances_below(const CollisionModel& model, CollisionData& data, const dynamics::Data& fk,
                       const dynamics::SE3& H_IB, const dynamics::SE3& H_IT, double fraction, double threshold,
                       const std::vector<char>& counted = {});

/// Soft minimum over the pairs with `counted[i]` != 0 of e_i = distance_i - margin_i:
/// s = e_min - log(sum_i exp(-k (e_i - e_min))) / k with k = `sharpness` (1/m). s <= min_i e_i, so
/// s >= 0 implies every counted pair keeps its margin; s is smooth where the distances are, and at
/// most log(number of tied pairs) / k below the true minimum. With `weights` (resized to the pair
/// count), ds/de_i = weights[i] (zero for the pairs not counted; they sum to 1), so the derivative
/// is sum_i weights[i] d(distance_i). Returns +inf when no pair is counted.
double soft_minimum(const CollisionModel& model, const CollisionData& data, const std::vector<char>& counted,
                    double sharpness, Eigen::VectorXd* weights);

/// How many pairs group_soft_minimum counted and how many it computed exactly.
struct GroupStats {
  int counted = 0, computed = 0;
};

/// soft_minimum over the counted pairs, computing only the distances that can matter: pairs in
/// ascending order of a lower bound (the distance from the centre of the smaller shape's bounding
/// sphere to the other shape, less its radius) are computed exactly until the next bound exceeds
/// the least excess found by 40 / sharpness (0.2 m at 200 1/m); the rest have weights below
/// exp(-40) relative to the closest pair's and are left out. Value, weights and (with gradients)
/// the computed pairs' d_q and d_base rows agree with compute_distances + soft_minimum to double
/// precision; `data.computed` marks the pairs computed (the others keep older values).
double group_soft_minimum(const CollisionModel& model, CollisionData& data, const dynamics::Data& fk,
                          const dynamics::SE3& H_IB, const TargetPlacement& target, const std::vector<char>& counted,
                          double sharpness, bool gradients, Eigen::VectorXd* weights, GroupStats* stats = nullptr);

/// The pairs one group_soft_minimum call computed, frozen for evaluations at nearby states (the
/// steps of a differenced Hessian): each pair's witness points, fixed in their bodies. At another
/// state a separated pair's closest points are found by the exact alternating projections that
/// refine GJK's (docs/collision.md), started from the frozen ones, without GJK; an overlapping pair
/// keeps its normal in I and its distance is normal . (p_b - p_a) + offset, exact where frozen.
struct FrozenGroup {
  struct Pair {
    std::size_t pair = 0;                               ///< index in CollisionModel::pairs()
    Eigen::Vector3d local_a = Eigen::Vector3d::Zero();  ///< witness on a, in its body's frame (m)
    Eigen::Vector3d local_b = Eigen::Vector3d::Zero();  ///< witness on b, in its body's (or T's) frame (m)
    Eigen::Vector3d normal = Eigen::Vector3d::UnitX();  ///< in I
    double offset = 0.0;                                ///< m
    bool separated = true;                              ///< distance > 0 where frozen
  };
  std::vector<Pair> pairs;
};

/// Freezes the pairs that the last group_soft_minimum on `data` computed (`data.computed`), at the
/// state it was called with (the same fk, H_IB and target).
void freeze_group(const CollisionModel& model, const CollisionData& data, const dynamics::Data& fk,
                  const dynamics::SE3& H_IB, const TargetPlacement& target, FrozenGroup& out);

/// group_soft_minimum over the frozen pairs only, at another state (FrozenGroup: the separated
/// pairs' closest points refined from the frozen ones, no GJK), with `gradients` their d_q and
/// d_base rows as compute_distances makes them. At the state it was frozen at and near it, value,
/// weights and gradients are group_soft_minimum's over the same pairs to the refinement's
/// tolerance; an overlapping pair's agree to first order in the displacement.
/// `data.computed` marks the frozen pairs.
double frozen_group_soft_minimum(const CollisionModel& model, CollisionData& data, const FrozenGroup& frozen,
                                 const dynamics::Data& fk, const dynamics::SE3& H_IB, const TargetPlacement& target,
                                 double sharpness, bool gradients, Eigen::VectorXd* weights);

/// Signed distance between two shapes of `model` at given poses in I of their bodies; the
/// building block of compute_distances (no gradients).
PairDistance shape_distance(const CollisionModel& model, int shape_a, const dynamics::SE3& H_I_body_a, int shape_b,
                            const dynamics::SE3& H_I_body_b);

}  // namespace tumblegrasp::collision
