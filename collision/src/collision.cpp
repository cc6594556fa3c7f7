#include "tumblegrasp/collision/collision.hpp"

#include "pair_distance.hpp"

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

namespace tumblegrasp::collision {

const char* group_name(PairGroup group) {
  switch (group) {
    case PairGroup::Target: return "target";
    case PairGroup::Bus: return "bus";
    case PairGroup::Self: return "self";
  }
  return "?";
}

struct CollisionModel::Impl {
  std::vector<std::shared_ptr<fcl::CollisionGeometryd>> geometry;  // per shape
  // moves[body * n + j]: joint j moves chaser body `body` (its body j + 1 is body or an ancestor).
  std::vector<char> moves;
  std::vector<double> radius;  // per shape: bounding sphere about its placement's origin (m)
  int n = 0;
  fcl::DistanceRequestd request;
};

namespace {

constexpr int kRefineSteps = 50;  // alternating projections after GJK (shape_distance)

std::string describe(const dynamics::CollisionGeometry& g) {
  std::string s = g.source + ": link '" + g.link + "' <collision> " + std::to_string(g.index);
  if (!g.name.empty()) s += " ('" + g.name + "')";
  return s;
}

std::shared_ptr<fcl::CollisionGeometryd> make_geometry(const dynamics::CollisionGeometry& g) {
  auto positive = [&](double v, const char* what) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      std::ostringstream m;
      m << describe(g) << ": " << what << " must be a positive finite length, got " << v;
      throw Error(m.str());
    }
  };
  switch (g.type) {
    case dynamics::GeometryType::Box:
      positive(g.size.x(), "box size x");
      positive(g.size.y(), "box size y");
      positive(g.size.z(), "box size z");
      return std::make_shared<fcl::Boxd>(g.size.x(), g.size.y(), g.size.z());
    case dynamics::GeometryType::Cylinder:
      positive(g.size.x(), "cylinder radius");
      positive(g.size.y(), "cylinder length");
      return std::make_shared<fcl::Cylinderd>(g.size.x(), g.size.y());
    case dynamics::GeometryType::Sphere:
      positive(g.size.x(), "sphere radius");
      return std::make_shared<fcl::Sphered>(g.size.x());
    case dynamics::GeometryType::Mesh: break;
  }
  throw Error(describe(g) + ": mesh '" + g.mesh_filename +
              "' is not supported as collision geometry (FCL's signed distance needs convex "
              "primitives: use box, cylinder or sphere)");
}

// Closest point of a shape (pose H in I) to a point p outside it, both in I: exact closed forms.
Eigen::Vector3d closest_point(const dynamics::CollisionGeometry& g, const dynamics::SE3& H, const Eigen::Vector3d& p) {
  const Eigen::Vector3d x = H.R.transpose() * (p - H.p);
  Eigen::Vector3d c;
  switch (g.type) {
    case dynamics::GeometryType::Box: c = x.cwiseMax(-0.5 * g.size).cwiseMin(0.5 * g.size); break;
    case dynamics::GeometryType::Cylinder: {
      const double rho = std::hypot(x.x(), x.y()), r = g.size.x(), half = 0.5 * g.size.y();
      const double scale = rho > r ? r / rho : 1.0;
      c = Eigen::Vector3d(x.x() * scale, x.y() * scale, std::clamp(x.z(), -half, half));
      break;
    }
    case dynamics::GeometryType::Sphere:
      c = x.norm() > g.size.x() ? Eigen::Vector3d(x * (g.size.x() / x.norm())) : x;
      break;
    default: c = x;
  }
  return H.act(c);
}

fcl::Transform3d to_fcl(const dynamics::SE3& H) {
  fcl::Transform3d T = fcl::Transform3d::Identity();
  T.linear() = H.R;
  T.translation() = H.p;
  return T;
}

void check_margin(double v, const std::string& where, const char* field) {
  if (!(v >= 0.0) || !std::isfinite(v)) {
    std::ostringstream m;
    m << where << field << "': expected a finite margin >= 0 m, got " << v;
    throw Error(m.str());
  }
}

// Radius (m) of a bounding sphere of a primitive about its placement's origin.
double bounding_radius(const dynamics::CollisionGeometry& g) {
  return g.type == dynamics::GeometryType::Box        ? 0.5 * g.size.norm()
         : g.type == dynamics::GeometryType::Cylinder ? std::hypot(g.size.x(), 0.5 * g.size.y())
                                                      : g.size.x();
}

// Appends the shapes of `list` (of the target if `on_target`) to `shapes` with their FCL geometry
// and bounding radius to `impl`. A shape is named after its link, "link#k" when the link has several
// elements; a named target element keeps its own name. Throws Error for an unsupported geometry.
void add_shapes(const std::vector<dynamics::CollisionGeometry>& list, bool on_target, std::vector<Shape>& shapes,
                CollisionModel::Impl& impl) {
  std::map<std::string, int> per_link;
  for (const auto& g : list) ++per_link[g.link];
  for (const auto& g : list) {
    Shape s;
    s.on_target = on_target;
    s.geometry = g;
    if (on_target && !g.name.empty())
      s.name = g.name;
    else
      s.name = per_link[g.link] > 1 ? g.link + "#" + std::to_string(g.index) : g.link;
    impl.geometry.push_back(make_geometry(g));
    impl.radius.push_back(bounding_radius(g));
    shapes.push_back(std::move(s));
  }
}

// Each name of the allowed list `field` must be a shape or one of `links`; throws Error naming the
// entry (`where` is "source: field 'section.") and listing the shapes otherwise.
void check_allowed_names(const std::vector<std::pair<std::string, std::string>>& list, const std::string& where,
                         const char* field, const std::set<std::string>& links, const std::vector<Shape>& shapes) {
  for (size_t k = 0; k < list.size(); ++k) {
    for (const std::string& name : {list[k].first, list[k].second}) {
      bool known = links.count(name) > 0;
      for (const auto& s : shapes) known = known || s.name == name;
      if (!known) {
        std::string names;
        for (const auto& s : shapes) names += (names.empty() ? "" : ", ") + s.name;
        throw Error(where + field + "[" + std::to_string(k) + "]': no link or collision shape named '" + name +
                    "' (shapes: " + names + ")");
      }
    }
  }
}

// Whether the pair (a, b), in either order, is on `list` by shape or link names.
bool listed(const std::vector<std::pair<std::string, std::string>>& list, const Shape& a, const Shape& b) {
  auto matches = [](const Shape& s, const std::string& name) { return s.name == name || s.geometry.link == name; };
  for (const auto& [x, y] : list)
    if ((matches(a, x) && matches(b, y)) || (matches(a, y) && matches(b, x))) return true;
  return false;
}

// The pairs checked: every chaser shape with every later shape, except shapes on one body or on a
// parent and child link, and the pairs on settings.allowed; grouped (target, bus, self) with
// their group's margin.
std::vector<CollisionPair> checked_pairs(const std::vector<Shape>& shapes, const CollisionSettings& settings) {
  std::vector<CollisionPair> pairs;
  for (size_t i = 0; i < shapes.size(); ++i) {
    const Shape& a = shapes[i];
    if (a.on_target) continue;
    for (size_t k = i + 1; k < shapes.size(); ++k) {
      const Shape& b = shapes[k];
      CollisionPair p;
      p.a = static_cast<int>(i);
      p.b = static_cast<int>(k);
      if (b.on_target) {
        p.group = PairGroup::Target;
        p.margin = settings.margin_target;
      } else {
        if (a.geometry.body == b.geometry.body) continue;  // rigidly joined
        if (a.geometry.parent_link == b.geometry.link || b.geometry.parent_link == a.geometry.link) continue;
        const bool base = a.geometry.body == 0 || b.geometry.body == 0;
        p.group = base ? PairGroup::Bus : PairGroup::Self;
        p.margin = base ? settings.margin_bus : settings.margin_self;
      }
      if (listed(settings.allowed, a, b)) continue;
      p.near_grasp_allowed = listed(settings.allowed_near_grasp, a, b);
      p.name = a.name + "/" + b.name;
      pairs.push_back(std::move(p));
    }
  }
  return pairs;
}

}  // namespace

CollisionModel::CollisionModel(const dynamics::Model& chaser, const dynamics::TargetModel& target,
                               const CollisionSettings& settings, const std::string& source, const std::string& section)
    : settings_(settings), n_joints_(chaser.n_joints), impl_(std::make_unique<Impl>()) {
  const std::string where = source + ": field '" + section + ".";
  check_margin(settings.margin_target, where, "margin_target_m");
  check_margin(settings.margin_bus, where, "margin_bus_m");
  check_margin(settings.margin_self, where, "margin_self_m");
  add_shapes(chaser.collisions, false, shapes_, *impl_);
  add_shapes(target.collisions, true, shapes_, *impl_);

  const int n = chaser.n_joints;
  impl_->n = n;
  impl_->moves.assign(static_cast<size_t>(chaser.n_bodies) * n, 0);
  for (int body = 1; body < chaser.n_bodies; ++body)
    for (int a = body; a > 0; a = chaser.parent[a]) impl_->moves[static_cast<size_t>(body) * n + (a - 1)] = 1;

  // Allowed lists: each name must be a shape or a link of either model.
  std::set<std::string> links;
  for (const auto& f : chaser.frames) links.insert(f.name);
  for (const auto& f : target.frames) links.insert(f.name);
  check_allowed_names(settings.allowed, where, "allowed_pairs", links, shapes_);
  check_allowed_names(settings.allowed_near_grasp, where, "allowed_near_grasp", links, shapes_);

  if (!settings.enabled) return;
  pairs_ = checked_pairs(shapes_, settings);
  impl_->request.enable_nearest_points = true;
  // The penetration depth comes from fcl::collide (shape_distance), not from FCL's signed-distance
  // path, which breaks on the pairs it finds no contact for.
  impl_->request.enable_signed_distance = false;
  impl_->request.gjk_solver_type = settings.solver == DistanceSolver::Independent ? fcl::GST_INDEP : fcl::GST_LIBCCD;
  impl_->request.distance_tolerance = settings.distance_tolerance;
}

CollisionModel::~CollisionModel() = default;
CollisionModel::CollisionModel(CollisionModel&&) noexcept = default;
CollisionModel& CollisionModel::operator=(CollisionModel&&) noexcept = default;

int CollisionModel::pair_id(const std::string& a, const std::string& b) const {
  for (size_t k = 0; k < pairs_.size(); ++k) {
    const std::string& x = shapes_[pairs_[k].a].name;
    const std::string& y = shapes_[pairs_[k].b].name;
    if ((x == a && y == b) || (x == b && y == a)) return static_cast<int>(k);
  }
  return -1;
}

namespace detail {

// The closest pair of two separated shapes (placed at Ha, Hb in I) by alternating exact projections
// from the points pa on a and pb on b: each step can only shorten |p_b - p_a|, and from a pair near
// the closest one they converge to it, whose direction is the gradient's normal.
PairDistance refine_witnesses(const dynamics::CollisionGeometry& ga, const dynamics::SE3& Ha,
                              const dynamics::CollisionGeometry& gb, const dynamics::SE3& Hb, Eigen::Vector3d pa,
                              Eigen::Vector3d pb) {
  double d = (pb - pa).norm();
  for (int it = 0; it < kRefineSteps; ++it) {
    const Eigen::Vector3d na = closest_point(ga, Ha, pb);
    const Eigen::Vector3d nb = closest_point(gb, Hb, na);
    const double dn = (nb - na).norm();
    if (!(dn <= d) || !(dn > 0.0)) break;
    const bool converged = d - dn < 1e-15 * (1.0 + d) && (na - pa).norm() < 1e-13;
    pa = na;
    pb = nb;
    d = dn;
    if (converged) break;
  }
  PairDistance out;
  out.point_a = pa;
  out.point_b = pb;
  out.distance = d;
  out.normal = (pb - pa) / d;
  return out;
}

}  // namespace detail

PairDistance shape_distance(const CollisionModel& model, int shape_a, const dynamics::SE3& H_I_body_a, int shape_b,
                            const dynamics::SE3& H_I_body_b) {
  const auto& impl = model.impl();
  const dynamics::SE3 Ha = H_I_body_a * model.shapes()[shape_a].geometry.placement;
  const dynamics::SE3 Hb = H_I_body_b * model.shapes()[shape_b].geometry.placement;
  const fcl::Transform3d Ta = to_fcl(Ha), Tb = to_fcl(Hb);
  fcl::DistanceResultd result;
  fcl::distance(impl.geometry[shape_a].get(), Ta, impl.geometry[shape_b].get(), Tb, impl.request, result);
  PairDistance out;
  out.distance = result.min_distance;
  out.point_a = result.nearest_points[0];
  out.point_b = result.nearest_points[1];
  if (out.distance > 0.0) {
    // GJK's witness points on curved shapes are good to about 1e-5 m only (the distance to 1e-12).
    return detail::refine_witnesses(model.shapes()[shape_a].geometry, Ha, model.shapes()[shape_b].geometry, Hb,
                                    out.point_a, out.point_b);
  }
  // Overlapping: the deepest contact of fcl::collide gives the depth, the normal (from a to b) and
  // one point, used as the witness of both shapes. FCL 0.7's own signed-distance path does the same
  // but drops the normal and asserts (indexes -1 without assertions) when collide finds no contact.
  fcl::CollisionRequestd creq(16, true, 1, false, true, impl.request.gjk_solver_type, impl.request.distance_tolerance);
  fcl::CollisionResultd cres;
  fcl::collide(impl.geometry[shape_a].get(), Ta, impl.geometry[shape_b].get(), Tb, creq, cres);
  const fcl::Contactd* deepest = nullptr;
  for (size_t i = 0; i < cres.numContacts(); ++i)
    if (!deepest || cres.getContact(i).penetration_depth > deepest->penetration_depth) deepest = &cres.getContact(i);
  if (deepest) {
    // FCL 0.7's GST_INDEP box-cylinder contacts come with a negative depth, and their normal's sign
    // is not reliable: the depth is taken by magnitude and the normal turned to point from a's
    // centre towards b's (the overlap gradient is a push apart, not an exact derivative).
    out.distance = -std::abs(deepest->penetration_depth);
    out.point_a = out.point_b = deepest->pos;
    out.normal = deepest->normal.normalized();
    if (out.normal.dot(Hb.p - Ha.p) < 0.0) out.normal = -out.normal;
  } else {
    // Touching: no depth and no direction from FCL; the centres give one.
    out.distance = 0.0;
    const Eigen::Vector3d c = Hb.p - Ha.p;
    out.normal = c.norm() > 0.0 ? Eigen::Vector3d(c.normalized()) : Eigen::Vector3d::UnitX();
  }
  return out;
}

CollisionData::CollisionData(const CollisionModel& model)
    : pairs(model.pairs().size()),
      d_q(Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(model.pairs().size()), model.n_joints())),
      d_base(Eigen::Matrix<double, Eigen::Dynamic, 6>::Zero(static_cast<Eigen::Index>(model.pairs().size()), 6)) {}

namespace detail {

Placement place(const dynamics::Data& fk, const dynamics::SE3& H_IB, const TargetPlacement& target) {
  Placement p;
  p.attached_body = target.attached_body;
  p.H_body_T = target.H_body_T;
  if (target.attached_body >= 0) {
    if (static_cast<size_t>(target.attached_body) >= fk.body_pose.size())
      throw Error(
          "collision: attached Target body " + std::to_string(target.attached_body) + " is not a body of the chaser",
          ErrorKind::Usage);
    p.H_IT = H_IB * fk.body_pose[static_cast<size_t>(target.attached_body)] * target.H_body_T;
  } else {
    p.H_IT = target.H_IT;
  }
  return p;
}

// Poses in I of the bodies carrying pair k's shapes.
std::pair<dynamics::SE3, dynamics::SE3> body_poses(const CollisionModel& model, size_t k, const dynamics::Data& fk,
                                                   const dynamics::SE3& H_IB, const Placement& pl) {
  const CollisionPair& pair = model.pairs()[k];
  const Shape& a = model.shapes()[static_cast<size_t>(pair.a)];
  const Shape& b = model.shapes()[static_cast<size_t>(pair.b)];
  return {H_IB * fk.body_pose[static_cast<size_t>(a.geometry.body)],
          b.on_target ? pl.H_IT : H_IB * fk.body_pose[static_cast<size_t>(b.geometry.body)]};
}

// Pair k's rows of d_q and d_base from its witness points and normal in data.pairs[k], the
// points held fixed in their bodies.
void pair_gradients(const CollisionModel& model, CollisionData& data, size_t k, const dynamics::Data& fk,
                    const dynamics::SE3& H_IB, const Placement& pl) {
  const auto& impl = model.impl();
  const int n = impl.n;
  const CollisionPair& pair = model.pairs()[k];
  const Shape& a = model.shapes()[static_cast<size_t>(pair.a)];
  const Shape& b = model.shapes()[static_cast<size_t>(pair.b)];
  const PairDistance& r = data.pairs[k];
  // Velocity in B of a point p (in B) of chaser body `body` per unit qd_j.
  auto point_jacobian_row = [&](int body, const Eigen::Vector3d& p_B, const Eigen::Vector3d& n_B, double sign,
                                Eigen::Ref<Eigen::RowVectorXd, 0, Eigen::InnerStride<>> row) {
    for (int j = 0; j < n; ++j) {
      if (!impl.moves[static_cast<size_t>(body) * n + j]) continue;
      const auto S = fk.joint_motion.col(j);
      const Eigen::Vector3d v = S.head<3>() + S.tail<3>().cross(p_B);
      row[j] += sign * n_B.dot(v);
    }
  };
  const auto K = static_cast<Eigen::Index>(k);
  auto row_q = data.d_q.row(K);
  row_q.setZero();
  data.d_base.row(K).setZero();
  const Eigen::Vector3d n_B = H_IB.R.transpose() * r.normal;
  // Witness points in B (the chaser's), held fixed in their bodies.
  const Eigen::Vector3d pa_B = H_IB.inverse().act(r.point_a);
  point_jacobian_row(a.geometry.body, pa_B, n_B, -1.0, row_q);
  if (b.on_target && pl.attached_body >= 0) {
    point_jacobian_row(pl.attached_body, H_IB.inverse().act(r.point_b), n_B, 1.0, row_q);
  } else if (b.on_target) {
    data.d_base.row(K).head<3>() = -r.normal.transpose();
    data.d_base.row(K).tail<3>() = -pa_B.cross(n_B).transpose();
  } else {
    point_jacobian_row(b.geometry.body, H_IB.inverse().act(r.point_b), n_B, 1.0, row_q);
  }
}

// Pair k's distance and, with gradients, its rows of d_q and d_base.
void pair_distance(const CollisionModel& model, CollisionData& data, size_t k, const dynamics::Data& fk,
                   const dynamics::SE3& H_IB, const Placement& pl, bool gradients) {
  const CollisionPair& pair = model.pairs()[k];
  const auto [H_Ia, H_Ib] = body_poses(model, k, fk, H_IB, pl);
  data.pairs[k] = shape_distance(model, pair.a, H_Ia, pair.b, H_Ib);
  if (gradients) pair_gradients(model, data, k, fk, H_IB, pl);
}

// A lower bound of pair k's signed distance: the distance from the centre of the shape with the
// smaller bounding sphere to the other shape (exact closed form), less that sphere's radius. Where
// that is not positive the shapes may overlap, and a penetration depth has no such bound: -inf.
double pair_lower_bound(const CollisionModel& model, size_t k, const dynamics::SE3& H_Ia, const dynamics::SE3& H_Ib) {
  const CollisionPair& pair = model.pairs()[k];
  const auto& ga = model.shapes()[static_cast<size_t>(pair.a)].geometry;
  const auto& gb = model.shapes()[static_cast<size_t>(pair.b)].geometry;
  const double ra = model.impl().radius[static_cast<size_t>(pair.a)];
  const double rb = model.impl().radius[static_cast<size_t>(pair.b)];
  const dynamics::SE3 Ha = H_Ia * ga.placement, Hb = H_Ib * gb.placement;
  const double bound =
      ra <= rb ? (closest_point(gb, Hb, Ha.p) - Ha.p).norm() - ra : (closest_point(ga, Ha, Hb.p) - Hb.p).norm() - rb;
  return bound > 0.0 ? bound : -INFINITY;
}

}  // namespace detail

void compute_distances(const CollisionModel& model, CollisionData& data, const dynamics::Data& fk,
                       const dynamics::SE3& H_IB, const dynamics::SE3& H_IT, bool gradients) {
  compute_distances(model, data, fk, H_IB, TargetPlacement{H_IT, -1, dynamics::SE3::Identity()}, gradients);
}

void compute_distances(const CollisionModel& model, CollisionData& data, const dynamics::Data& fk,
                       const dynamics::SE3& H_IB, const TargetPlacement& target, bool gradients) {
  const detail::Placement pl = detail::place(fk, H_IB, target);
  for (size_t k = 0; k < model.pairs().size(); ++k) detail::pair_distance(model, data, k, fk, H_IB, pl, gradients);
}

void compute_distances_attached(const CollisionModel& model, CollisionData& data, const dynamics::Data& fk,
                                const dynamics::SE3& H_IB, int target_body, const dynamics::SE3& H_body_T,
                                bool gradients) {
  if (target_body < 0)
    throw Error("collision: attached Target body " + std::to_string(target_body) + " is not a body of the chaser",
                ErrorKind::Usage);
  compute_distances(model, data, fk, H_IB, TargetPlacement{dynamics::SE3::Identity(), target_body, H_body_T},
                    gradients);
}

}  // namespace tumblegrasp::collision
