// Collision geometry, pairs, signed distances against closed forms, and gradients against central
// differences.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "tumblegrasp/collision/collision.hpp"
#include "tumblegrasp/core/so3.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/dynamics/urdf.hpp"

namespace {

using namespace tumblegrasp;
using collision::CollisionData;
using collision::CollisionModel;
using collision::CollisionSettings;
using collision::DistanceSolver;
using dynamics::CollisionGeometry;
using dynamics::GeometryType;
using dynamics::SE3;
using Eigen::Vector3d;

std::string source_path(const std::string& rel) {
  return std::string(TUMBLEGRASP_SOURCE_DIR) + "/" + rel;
}

const dynamics::Model& chaser() {
  static const dynamics::Model m = dynamics::load_urdf_file(source_path("models/chaser.urdf"));
  return m;
}
const dynamics::TargetModel& target() {
  static const dynamics::TargetModel t = dynamics::load_target_urdf(source_path("models/target.urdf"));
  return t;
}

SE3 random_pose(std::mt19937& rng, double spread) {
  std::normal_distribution<double> nd(0.0, 1.0);
  Eigen::Quaterniond q(nd(rng), nd(rng), nd(rng), nd(rng));
  q.normalize();
  return SE3(q.toRotationMatrix(), spread * Vector3d(nd(rng), nd(rng), nd(rng)));
}

// ---------------------------------------------------------------- independent closed forms

// Signed distance from point p (in the box frame) to a box of half sides h.
double point_box(const Vector3d& p, const Vector3d& h) {
  const Vector3d q = p.cwiseAbs() - h;
  const double outside = q.cwiseMax(0.0).norm();
  const double inside = std::min(q.maxCoeff(), 0.0);
  return outside + inside;
}

// Signed distance from p (cylinder frame, axis z) to a cylinder of radius r and length l.
double point_cylinder(const Vector3d& p, double r, double l) {
  const double dr = std::hypot(p.x(), p.y()) - r;
  const double dz = std::abs(p.z()) - 0.5 * l;
  if (dr > 0.0 && dz > 0.0) return std::hypot(dr, dz);
  return std::max(dr, dz);
}

// Distance between segments [p1, q1] and [p2, q2] (Ericson, Real-Time Collision Detection 5.1.9).
double segment_segment(const Vector3d& p1, const Vector3d& q1, const Vector3d& p2, const Vector3d& q2) {
  const Vector3d d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  const double c = d1.dot(r), b = d1.dot(d2), denom = a * e - b * b;
  double s = denom > 1e-14 * a * e ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
  double t = (b * s + f) / e;
  if (t < 0.0) {
    t = 0.0;
    s = std::clamp(-c / a, 0.0, 1.0);
  } else if (t > 1.0) {
    t = 1.0;
    s = std::clamp((b - c) / a, 0.0, 1.0);
  }
  return ((p1 + s * d1) - (p2 + t * d2)).norm();
}

std::array<Vector3d, 8> box_vertices(const SE3& H, const Vector3d& h) {
  std::array<Vector3d, 8> v;
  for (int k = 0; k < 8; ++k)
    v[k] = H.act(Vector3d((k & 1) ? h.x() : -h.x(), (k & 2) ? h.y() : -h.y(), (k & 4) ? h.z() : -h.z()));
  return v;
}

// Whether two boxes overlap, by the separating-axis test (15 axes: the faces of each, the edge
// cross products).
bool boxes_overlap(const SE3& Ha, const Vector3d& ha, const SE3& Hb, const Vector3d& hb) {
  std::vector<Vector3d> axes;
  for (int i = 0; i < 3; ++i) {
    axes.push_back(Ha.R.col(i));
    axes.push_back(Hb.R.col(i));
    for (int j = 0; j < 3; ++j) axes.push_back(Ha.R.col(i).cross(Hb.R.col(j)));
  }
  const Vector3d c = Hb.p - Ha.p;
  for (const Vector3d& u : axes) {
    if (u.norm() < 1e-9) continue;
    const double ra = (Ha.R.transpose() * u).cwiseAbs().dot(ha), rb = (Hb.R.transpose() * u).cwiseAbs().dot(hb);
    if (std::abs(c.dot(u)) > ra + rb) return false;
  }
  return true;
}

// Distance between two disjoint boxes: the closest features are vertex-face, vertex-edge,
// vertex-vertex or edge-edge, so the minimum over vertices against the other box and over
// edge pairs is exact.
double box_box_separated(const SE3& Ha, const Vector3d& ha, const SE3& Hb, const Vector3d& hb) {
  const auto va = box_vertices(Ha, ha), vb = box_vertices(Hb, hb);
  double d = 1e300;
  for (const auto& v : va) d = std::min(d, point_box(Hb.inverse().act(v), hb));
  for (const auto& v : vb) d = std::min(d, point_box(Ha.inverse().act(v), ha));
  auto edges = [](const std::array<Vector3d, 8>& v) {
    std::vector<std::pair<Vector3d, Vector3d>> e;
    for (int i = 0; i < 8; ++i)
      for (int bit : {1, 2, 4})
        if (!(i & bit)) e.emplace_back(v[i], v[i | bit]);
    return e;
  };
  for (const auto& [p1, q1] : edges(va))
    for (const auto& [p2, q2] : edges(vb)) d = std::min(d, segment_segment(p1, q1, p2, q2));
  return d;
}

// ---------------------------------------------------------------- a model of loose shapes

CollisionGeometry shape(GeometryType type, const Vector3d& size, const std::string& link) {
  CollisionGeometry g;
  g.source = "test";
  g.link = link;
  g.type = type;
  g.size = size;
  g.placement = SE3::Identity();
  return g;
}

// Chaser shapes 0: box (0.4, 0.6, 1.0), 1: sphere 0.15, 2: cylinder r 0.1 l 0.5; Target shapes
// 3: box (1.1, 0.7, 0.3), 4: cylinder r 0.3 l 0.06. All on their body origins.
struct Loose {
  dynamics::Model chaser;
  dynamics::TargetModel target;
  Loose() {
    chaser.name = "loose";
    chaser.parent = {-1};
    chaser.body_names = {"base"};
    chaser.bodies.resize(1);
    chaser.frames.push_back({"base", 0, SE3::Identity()});
    chaser.collisions = {shape(GeometryType::Box, {0.4, 0.6, 1.0}, "a_box"),
                         shape(GeometryType::Sphere, {0.15, 0, 0}, "a_sphere"),
                         shape(GeometryType::Cylinder, {0.1, 0.5, 0}, "a_cylinder")};
    target.name = "loose_target";
    target.frames.push_back({"t", 0, SE3::Identity()});
    target.collisions = {shape(GeometryType::Box, {1.1, 0.7, 0.3}, "t_box"),
                         shape(GeometryType::Cylinder, {0.3, 0.06, 0}, "t_cylinder")};
  }
};

CollisionModel loose_model(DistanceSolver solver) {
  static const Loose loose;
  CollisionSettings s;
  s.solver = solver;
  return CollisionModel(loose.chaser, loose.target, s, "test");
}

struct ErrorStats {
  double max_error = 0.0;
  double max_witness_error = 0.0;
  int cases = 0;
};

// Compares FCL with a closed form over random placements of shape b relative to shape a.
template <typename Oracle>
ErrorStats compare(const CollisionModel& m, int a, int b, std::mt19937& rng, int count, double spread, Oracle oracle) {
  ErrorStats st;
  for (int i = 0; i < count; ++i) {
    const SE3 Ha = random_pose(rng, 0.3), Hb = random_pose(rng, spread);
    const double expected = oracle(Ha, Hb);
    if (expected < 1e-3) continue;  // separated cases (penetration: AgreesInPenetration)
    const collision::PairDistance r = collision::shape_distance(m, a, Ha, b, Hb);
    st.max_error = std::max(st.max_error, std::abs(r.distance - expected));
    st.max_witness_error =
        std::max(st.max_witness_error, std::abs((r.point_b - r.point_a).norm() - std::abs(expected)));
    ++st.cases;
  }
  return st;
}

const char* solver_name(DistanceSolver s) {
  return s == DistanceSolver::Libccd ? "GST_LIBCCD" : "GST_INDEP";
}

// ---------------------------------------------------------------- tests

TEST(CollisionModelTest, LoadsTheUrdfShapesAndBuildsThePairs) {
  EXPECT_EQ(chaser().collisions.size(), 10u);
  ASSERT_EQ(target().collisions.size(), 3u);
  const CollisionModel m(chaser(), target(), CollisionSettings{}, "test");
  ASSERT_EQ(m.shapes().size(), 13u);
  EXPECT_EQ(m.shapes()[10].name, "body");
  EXPECT_EQ(m.shapes()[11].name, "solar_panel");
  EXPECT_EQ(m.shapes()[12].name, "adapter_ring");
  EXPECT_EQ(m.shapes()[12].geometry.type, GeometryType::Cylinder);
  EXPECT_NEAR(m.shapes()[11].geometry.placement.p.z(), 0.493651, 1e-12);
  // Every chaser shape against every Target shape.
  int target_pairs = 0;
  for (const auto& p : m.pairs()) target_pairs += p.group == collision::PairGroup::Target;
  EXPECT_EQ(target_pairs, 30);
  EXPECT_GE(m.pair_id("gripper", "solar_panel"), 0);
  EXPECT_GE(m.pair_id("bus", "iiwa_link_1"), 0);           // link_1's URDF parent is link_0
  EXPECT_EQ(m.pair_id("bus", "iiwa_link_0"), -1);          // the same body
  EXPECT_EQ(m.pair_id("iiwa_link_0", "iiwa_link_1"), -1);  // adjacent
  EXPECT_EQ(m.pair_id("iiwa_link_3", "iiwa_link_4"), -1);  // adjacent
  EXPECT_EQ(m.pair_id("gripper", "iiwa_link_7"), -1);      // the same body
  ASSERT_GE(m.pair_id("iiwa_link_3", "iiwa_link_5"), 0);
  EXPECT_EQ(m.pairs()[m.pair_id("iiwa_link_3", "iiwa_link_5")].group, collision::PairGroup::Self);
  EXPECT_EQ(m.pairs()[m.pair_id("iiwa_link_3", "iiwa_link_5")].margin, 0.02);
  EXPECT_EQ(m.pairs()[m.pair_id("bus", "iiwa_link_4")].group, collision::PairGroup::Bus);
  EXPECT_EQ(m.pairs()[m.pair_id("gripper", "body")].margin, 0.05);
  std::printf("pairs: %zu\n", m.pairs().size());
}

TEST(CollisionModelTest, AllowedPairsAreSkippedOrMarked) {
  CollisionSettings s;
  s.allowed = {{"iiwa_link_3", "iiwa_link_5"}};
  s.allowed_near_grasp = {{"gripper", "adapter_ring"}, {"iiwa_link_7", "target"}};
  const CollisionModel m(chaser(), target(), s, "test");
  EXPECT_EQ(m.pair_id("iiwa_link_3", "iiwa_link_5"), -1);
  ASSERT_GE(m.pair_id("gripper", "adapter_ring"), 0);
  EXPECT_TRUE(m.pairs()[m.pair_id("gripper", "adapter_ring")].near_grasp_allowed);
  EXPECT_FALSE(m.pairs()[m.pair_id("gripper", "solar_panel")].near_grasp_allowed);
  // A link name covers every shape of the link: "target" is the Target's only link.
  EXPECT_TRUE(m.pairs()[m.pair_id("iiwa_link_7", "solar_panel")].near_grasp_allowed);
  CollisionSettings off;
  off.enabled = false;
  EXPECT_TRUE(CollisionModel(chaser(), target(), off, "test").pairs().empty());
}

TEST(CollisionModelTest, BadInputIsAnErrorNamingTheFieldOrFile) {
  CollisionSettings s;
  s.margin_self = -0.01;
  try {
    CollisionModel(chaser(), target(), s, "scn.yaml");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("scn.yaml: field 'collision.margin_self_m'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("-0.01"), std::string::npos) << e.what();
  }
  s = CollisionSettings{};
  s.allowed_near_grasp = {{"gripper", "no_such_link"}};
  try {
    CollisionModel(chaser(), target(), s, "scn.yaml");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("scn.yaml: field 'collision.allowed_near_grasp[0]'"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("'no_such_link'"), std::string::npos) << e.what();
  }
  const std::string urdf = R"(<robot name="r"><link name="base">
    <inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    <collision name="hull"><geometry><mesh filename="hull.stl"/></geometry></collision></link></robot>)";
  const dynamics::Model mesh_model = dynamics::load_urdf_string(urdf, "meshy.urdf");
  ASSERT_EQ(mesh_model.collisions.size(), 1u);
  try {
    CollisionModel(mesh_model, target(), CollisionSettings{}, "test");
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("meshy.urdf"), std::string::npos) << w;
    EXPECT_NE(w.find("link 'base'"), std::string::npos) << w;
    EXPECT_NE(w.find("'hull'"), std::string::npos) << w;
    EXPECT_NE(w.find("hull.stl"), std::string::npos) << w;
  }
}

// Both FCL solvers against the closed forms; the product's solver must agree to 1e-9 m.
TEST(CollisionDistanceTest, AgreesWithClosedForms) {
  const Vector3d box_a(0.2, 0.3, 0.5), box_t(0.55, 0.35, 0.15);
  for (DistanceSolver solver : {DistanceSolver::Libccd, DistanceSolver::Independent}) {
    const CollisionModel m = loose_model(solver);
    std::mt19937 r1(11), r2(12), r3(13);
    const ErrorStats sb = compare(m, 1, 3, r1, 400, 1.0, [&](const SE3& Ha, const SE3& Hb) {
      return point_box(Hb.inverse().act(Ha.p), box_t) - 0.15;
    });
    const ErrorStats bb = compare(m, 0, 3, r2, 400, 1.5, [&](const SE3& Ha, const SE3& Hb) {
      return boxes_overlap(Ha, box_a, Hb, box_t) ? -1.0 : box_box_separated(Ha, box_a, Hb, box_t);
    });
    const ErrorStats sc = compare(m, 1, 4, r3, 400, 1.0, [&](const SE3& Ha, const SE3& Hb) {
      return point_cylinder(Hb.inverse().act(Ha.p), 0.3, 0.06) - 0.15;
    });
    std::printf(
        "%s: sphere-box %d cases max |err| %.2e m (witness %.2e); box-box %d cases %.2e (%.2e); "
        "sphere-cylinder %d cases %.2e (%.2e)\n",
        solver_name(solver), sb.cases, sb.max_error, sb.max_witness_error, bb.cases, bb.max_error, bb.max_witness_error,
        sc.cases, sc.max_error, sc.max_witness_error);
    if (solver == CollisionSettings{}.solver) {
      EXPECT_LT(sb.max_error, 1e-9);
      EXPECT_LT(bb.max_error, 1e-9);
      EXPECT_LT(sc.max_error, 1e-9);
      EXPECT_LT(sb.max_witness_error, 1e-9);
      EXPECT_LT(bb.max_witness_error, 1e-9);
      EXPECT_LT(sc.max_witness_error, 1e-9);
    }
  }
}

// Overlapping shapes: the signed distance is minus the penetration depth (sphere centre inside or
// outside the box: point_box(centre) - radius either way). The product's solver only: GST_LIBCCD's
// EPA aborts on an assertion in this test (FCL issue #578).
TEST(CollisionDistanceTest, OverlapGivesMinusThePenetrationDepth) {
  const Vector3d box_t(0.55, 0.35, 0.15);
  for (DistanceSolver solver : {CollisionSettings{}.solver}) {
    const CollisionModel m = loose_model(solver);
    std::mt19937 rng(21);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    double worst = 0.0;
    int cases = 0;
    for (int i = 0; i < 300; ++i) {
      const SE3 Hb = random_pose(rng, 0.5);
      const Vector3d c_t(0.6 * u(rng), 0.4 * u(rng), 0.2 * u(rng));
      const double expected = point_box(c_t, box_t) - 0.15;
      if (expected > -1e-3) continue;
      const SE3 Ha(Eigen::Matrix3d::Identity(), Hb.act(c_t));
      const double d = collision::shape_distance(m, 1, Ha, 3, Hb).distance;
      worst = std::max(worst, std::abs(d - expected));
      ++cases;
    }
    std::printf("%s: sphere-box overlap, %d cases, max |signed distance - (-depth)| %.2e m\n", solver_name(solver),
                cases, worst);
    if (solver == CollisionSettings{}.solver) {
      EXPECT_LT(worst, 1e-6);
    }
  }
}

// Cylinders against boxes and cylinders where the closest features are known: side by side,
// end to end, and a tilted rim above a face (the curved edge of the cylinder).
TEST(CollisionDistanceTest, CylinderCasesAgreeWithClosedForms) {
  for (DistanceSolver solver : {DistanceSolver::Libccd, DistanceSolver::Independent}) {
    const CollisionModel m = loose_model(solver);
    double worst = 0.0;
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < 200; ++i) {
      const SE3 Hw = random_pose(rng, 1.0);  // the common placement of both
      const double gap = 0.01 + 0.5 * u(rng);
      // Side by side: cylinder (r 0.1, axis z) beside the Target box's +x face (half 0.55).
      const SE3 Hc(Eigen::Matrix3d::Identity(), Vector3d(0.55 + 0.1 + gap, 0.3 * (u(rng) - 0.5), 0.1 * (u(rng) - 0.5)));
      const double side = collision::shape_distance(m, 2, Hw * Hc, 3, Hw).distance;
      // Tilted by alpha about y above the box's top face (half height 0.15): the lowest rim point is
      // (l/2) cos(alpha) + r sin(alpha) below the centre.
      const double alpha = 0.1 + 1.3 * u(rng);
      const double drop = 0.25 * std::cos(alpha) + 0.1 * std::sin(alpha);
      const SE3 Ht(so3::exp(Vector3d(0, alpha, 0)),
                   Vector3d(0.1 * (u(rng) - 0.5), 0.1 * (u(rng) - 0.5), 0.15 + drop + gap));
      const double rim = collision::shape_distance(m, 2, Hw * Ht, 3, Hw).distance;
      // Parallel cylinders side by side (0.1 and the Target's 0.3) and coaxial end to end.
      const SE3 Hp(Eigen::Matrix3d::Identity(), Vector3d(0.4 + gap, 0.0, 0.0));
      const double parallel = collision::shape_distance(m, 2, Hw * Hp, 4, Hw).distance;
      const SE3 He(Eigen::Matrix3d::Identity(), Vector3d(0.0, 0.0, 0.25 + 0.03 + gap));
      const double ends = collision::shape_distance(m, 2, Hw * He, 4, Hw).distance;
      worst =
          std::max({worst, std::abs(side - gap), std::abs(rim - gap), std::abs(parallel - gap), std::abs(ends - gap)});
    }
    std::printf("%s: cylinder cases (side, tilted rim, parallel, end to end; 800) max |err| %.2e m\n",
                solver_name(solver), worst);
    if (solver == CollisionSettings{}.solver) {
      EXPECT_LT(worst, 1e-9);
    }
  }
}

// Central differences of compute_distances on the default chaser and Target.
// Central differences of every pair's distance in q (n columns), the base position and the base
// attitude (R_IB Exp(dtheta)), with the Target placed as `place` says.
Eigen::MatrixXd central_differences(const CollisionModel& m, const Eigen::VectorXd& q, const SE3& H_IB,
                                    const collision::TargetPlacement& place, double h) {
  const int n = chaser().n_joints;
  CollisionData cp(m), cm(m);
  dynamics::Data fk(chaser());
  Eigen::MatrixXd fd(static_cast<Eigen::Index>(m.pairs().size()), n + 6);
  for (int j = 0; j < n + 6; ++j) {
    Eigen::VectorXd qp = q, qm = q;
    SE3 Bp = H_IB, Bm = H_IB;
    if (j < n) {
      qp[j] += h;
      qm[j] -= h;
    } else if (j < n + 3) {
      Bp.p[j - n] += h;
      Bm.p[j - n] -= h;
    } else {
      Bp.R = H_IB.R * so3::exp(h * Vector3d::Unit(j - n - 3));
      Bm.R = H_IB.R * so3::exp(-h * Vector3d::Unit(j - n - 3));
    }
    dynamics::forward_kinematics(chaser(), fk, SE3::Identity(), qp);
    collision::compute_distances(m, cp, fk, Bp, place, false);
    dynamics::forward_kinematics(chaser(), fk, SE3::Identity(), qm);
    collision::compute_distances(m, cm, fk, Bm, place, false);
    for (size_t k = 0; k < m.pairs().size(); ++k)
      fd(static_cast<Eigen::Index>(k), j) = (cp.pairs[k].distance - cm.pairs[k].distance) / (2 * h);
  }
  return fd;
}

TEST(CollisionGradientTest, MatchesCentralDifferences) {
  const CollisionModel m(chaser(), target(), CollisionSettings{}, "test");
  CollisionData cd(m);
  dynamics::Data fk(chaser());
  std::mt19937 rng(3);
  const int n = chaser().n_joints;
  const double h = 1e-6;
  double worst = 0.0;
  int checked = 0, skipped = 0;
  std::string worst_where;
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::VectorXd q(n);
    for (int j = 0; j < n; ++j)
      q[j] = std::uniform_real_distribution<double>(0.9 * chaser().q_min[j], 0.9 * chaser().q_max[j])(rng);
    const SE3 H_IB = random_pose(rng, 0.1);
    // The Target about 2 m ahead of the bus, turned at random.
    SE3 H_IT = random_pose(rng, 0.3);
    H_IT.p += H_IB.act(Vector3d(1.9, 0.0, 0.6));
    dynamics::forward_kinematics(chaser(), fk, SE3::Identity(), q);
    collision::compute_distances(m, cd, fk, H_IB, H_IT, true);
    const Eigen::MatrixXd fd =
        central_differences(m, q, H_IB, collision::TargetPlacement{H_IT, -1, SE3::Identity()}, h);
    for (size_t k = 0; k < m.pairs().size(); ++k) {
      const auto K = static_cast<Eigen::Index>(k);
      if (cd.pairs[k].distance < 1e-3) {
        ++skipped;  // touching or overlapping: witness points and normal are not unique there
        continue;
      }
      Eigen::RowVectorXd g(n + 6);
      g << cd.d_q.row(K), cd.d_base.row(K);
      const double scale = std::max(g.cwiseAbs().maxCoeff(), 1e-2);
      const double err = (g - fd.row(K)).cwiseAbs().maxCoeff() / scale;
      ++checked;
      if (err > worst) {
        worst = err;
        worst_where = "trial " + std::to_string(trial) + " pair " + m.pairs()[k].name +
                      " d = " + std::to_string(cd.pairs[k].distance);
      }
      EXPECT_LT(err, 1e-6) << "trial " << trial << " pair " << m.pairs()[k].name << " d = " << cd.pairs[k].distance
                           << "\n analytic " << g << "\n central  " << fd.row(K) << "\n points "
                           << cd.pairs[k].point_a.transpose() << " / " << cd.pairs[k].point_b.transpose() << " normal "
                           << cd.pairs[k].normal.transpose();
    }
  }
  std::printf("gradients: %d pair instants checked (%d skipped, d < 1 mm), worst relative error %.2e (%s)\n", checked,
              skipped, worst, worst_where.c_str());
}

// After the grasp the Target rides on the last arm body: compute_distances_attached gives the same
// distances as compute_distances with the Target placed there, no base sensitivity, and q gradients
// (the Target points moving with that body) that match central differences.
TEST(CollisionGradientTest, AttachedTargetMatchesCentralDifferences) {
  const CollisionModel m(chaser(), target(), CollisionSettings{}, "test");
  CollisionData cd(m), ref(m);
  dynamics::Data fk(chaser());
  std::mt19937 rng(7);
  const int n = chaser().n_joints;
  const int body = chaser().n_bodies - 1;  // the last arm body (the gripper's)
  const double h = 1e-6;
  double worst = 0.0, worst_value = 0.0, worst_base = 0.0;
  int checked = 0;
  for (int trial = 0; trial < 10; ++trial) {
    Eigen::VectorXd q(n);
    for (int j = 0; j < n; ++j)
      q[j] = std::uniform_real_distribution<double>(0.9 * chaser().q_min[j], 0.9 * chaser().q_max[j])(rng);
    const SE3 H_IB = random_pose(rng, 0.1);
    SE3 H_bT = random_pose(rng, 0.3);  // the Target about 0.8 m beyond the body's origin
    H_bT.p += Vector3d(0.0, 0.0, 0.8);
    dynamics::forward_kinematics(chaser(), fk, SE3::Identity(), q);
    collision::compute_distances_attached(m, cd, fk, H_IB, body, H_bT, true);
    collision::compute_distances(m, ref, fk, H_IB, H_IB * fk.body_pose[static_cast<size_t>(body)] * H_bT, false);
    for (size_t k = 0; k < m.pairs().size(); ++k)
      worst_value = std::max(worst_value, std::abs(cd.pairs[k].distance - ref.pairs[k].distance));
    worst_base = std::max(worst_base, cd.d_base.cwiseAbs().maxCoeff());
    const Eigen::MatrixXd fd =
        central_differences(m, q, H_IB, collision::TargetPlacement{SE3::Identity(), body, H_bT}, h);
    for (size_t k = 0; k < m.pairs().size(); ++k) {
      const auto K = static_cast<Eigen::Index>(k);
      if (cd.pairs[k].distance < 1e-3) continue;  // touching or overlapping: not unique
      Eigen::RowVectorXd g(n + 6);
      g << cd.d_q.row(K), cd.d_base.row(K);
      const double err = (g - fd.row(K)).cwiseAbs().maxCoeff() / std::max(g.cwiseAbs().maxCoeff(), 1e-2);
      ++checked;
      worst = std::max(worst, err);
      EXPECT_LT(err, 1e-6) << "trial " << trial << " pair " << m.pairs()[k].name << "\n analytic " << g
                           << "\n central  " << fd.row(K);
    }
  }
  std::printf(
      "attached Target: %d pair instants, worst gradient error %.2e, distances %.1e m from the free "
      "computation, largest base sensitivity %.1e\n",
      checked, worst, worst_value, worst_base);
  EXPECT_GT(checked, 100);
  EXPECT_LE(worst_value, 1e-12);
  EXPECT_EQ(worst_base, 0.0);
  EXPECT_THROW(
      collision::compute_distances_attached(m, cd, fk, SE3::Identity(), chaser().n_bodies, SE3::Identity(), false),
      Error);
}

// The soft minimum: below the true minimum by at most log(count) / k, and its weights are its
// derivatives in each counted distance.
TEST(SoftMinimumTest, BoundsTheMinimumAndItsWeightsAreItsDerivatives) {
  const CollisionModel m(chaser(), target(), CollisionSettings{}, "test");
  CollisionData cd(m);
  std::mt19937 rng(2);
  std::vector<char> counted(m.pairs().size(), 0);
  int count = 0;
  for (size_t i = 0; i < counted.size(); ++i) {
    cd.pairs[i].distance = std::uniform_real_distribution<double>(0.0, 0.1)(rng);
    counted[i] = (i % 3) != 0;
    count += counted[i];
  }
  const double k = 200.0;
  Eigen::VectorXd w;
  const double s = collision::soft_minimum(m, cd, counted, k, &w);
  double e_min = INFINITY;
  for (size_t i = 0; i < counted.size(); ++i)
    if (counted[i]) e_min = std::min(e_min, cd.pairs[i].distance - m.pairs()[i].margin);
  EXPECT_LE(s, e_min);
  EXPECT_GE(s, e_min - std::log(count) / k);
  EXPECT_NEAR(w.sum(), 1.0, 1e-14);
  double worst = 0.0;
  for (size_t i = 0; i < counted.size(); ++i) {
    const double d0 = cd.pairs[i].distance, h = 1e-7;
    cd.pairs[i].distance = d0 + h;
    const double sp = collision::soft_minimum(m, cd, counted, k, nullptr);
    cd.pairs[i].distance = d0 - h;
    const double sm = collision::soft_minimum(m, cd, counted, k, nullptr);
    cd.pairs[i].distance = d0;
    worst = std::max(worst, std::abs((sp - sm) / (2 * h) - w[static_cast<Eigen::Index>(i)]));
    if (!counted[i]) {
      EXPECT_EQ(w[static_cast<Eigen::Index>(i)], 0.0);
    }
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_TRUE(std::isinf(collision::soft_minimum(m, cd, std::vector<char>(m.pairs().size(), 0), k, &w)));
}

// A random state for the soft-minimum tests: joints within 90% of their limits, the base near I,
// the Target placed by the trial number from overlapping the arm to clear of it, and on odd trials
// attached to the chaser's last body instead.
struct RandomState {
  Eigen::VectorXd q;
  SE3 H_IB;
  collision::TargetPlacement place;
};
// With `step`, also a joint step of +-1e-4 rad per joint, drawn after each joint's position.
RandomState random_state(std::mt19937& rng, int trial, Eigen::VectorXd* step = nullptr) {
  RandomState r;
  r.q.resize(chaser().n_joints);
  if (step) step->resize(chaser().n_joints);
  for (int j = 0; j < chaser().n_joints; ++j) {
    r.q[j] = std::uniform_real_distribution<double>(0.9 * chaser().q_min[j], 0.9 * chaser().q_max[j])(rng);
    if (step) (*step)[j] = std::bernoulli_distribution(0.5)(rng) ? 1e-4 : -1e-4;
  }
  r.H_IB = random_pose(rng, 0.1);
  SE3 H_IT = random_pose(rng, 0.3);
  H_IT.p += r.H_IB.act(Vector3d(1.7 + 0.05 * trial, 0.0, 0.5));
  r.place = {H_IT, -1, SE3::Identity()};
  if (trial % 2 == 1)
    r.place = {SE3::Identity(), chaser().n_bodies - 1, SE3(Eigen::Matrix3d::Identity(), Vector3d(0, 0, 0.7))};
  return r;
}

// group_soft_minimum computes only the pairs that can matter: its value, weights and the weighted
// pairs' gradients agree with every pair computed + soft_minimum, free and attached Target, apart
// and overlapping.
TEST(SoftMinimumTest, PrunedGroupAgreesWithEveryPairComputed) {
  const CollisionModel m(chaser(), target(), CollisionSettings{}, "test");
  CollisionData all(m), pruned(m);
  dynamics::Data fk(chaser());
  std::mt19937 rng(9);
  const int n = chaser().n_joints;
  const double k = 200.0;
  double worst_value = 0.0, worst_weight = 0.0, worst_grad = 0.0;
  int counted = 0, computed = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const auto [q, H_IB, place] = random_state(rng, trial);
    dynamics::forward_kinematics(chaser(), fk, SE3::Identity(), q);
    collision::compute_distances(m, all, fk, H_IB, place, true);
    for (collision::PairGroup g :
         {collision::PairGroup::Target, collision::PairGroup::Bus, collision::PairGroup::Self}) {
      std::vector<char> mask(m.pairs().size(), 0);
      for (size_t i = 0; i < mask.size(); ++i) mask[i] = m.pairs()[i].group == g;
      Eigen::VectorXd w_all, w_pruned;
      const double s_all = collision::soft_minimum(m, all, mask, k, &w_all);
      collision::GroupStats st;
      const double s_pruned = collision::group_soft_minimum(m, pruned, fk, H_IB, place, mask, k, true, &w_pruned, &st);
      counted += st.counted;
      computed += st.computed;
      worst_value = std::max(worst_value, std::abs(s_all - s_pruned));
      worst_weight = std::max(worst_weight, (w_all - w_pruned).cwiseAbs().maxCoeff());
      const Eigen::RowVectorXd g_all = w_all.transpose() * all.d_q;
      Eigen::RowVectorXd g_pruned = Eigen::RowVectorXd::Zero(n);
      for (size_t i = 0; i < mask.size(); ++i)
        if (pruned.computed[i])
          g_pruned += w_pruned[static_cast<Eigen::Index>(i)] * pruned.d_q.row(static_cast<Eigen::Index>(i));
      worst_grad = std::max(worst_grad, (g_all - g_pruned).cwiseAbs().maxCoeff());
    }
  }
  std::printf(
      "pruned soft minimum: %d of %d counted pairs computed (%.0f%%); value %.1e m, weights %.1e, "
      "gradient %.1e m/rad from every pair computed\n",
      computed, counted, 100.0 * computed / counted, worst_value, worst_weight, worst_grad);
  EXPECT_LE(worst_value, 1e-15);
  EXPECT_LE(worst_weight, 1e-15);
  EXPECT_LE(worst_grad, 1e-14);
  EXPECT_LT(computed, counted);  // the pruning does something
}

// distances_below computes every pair that can come within its threshold exactly, as
// compute_distances does, leaves out only pairs that truly stay beyond it, and returns their least
// excess; on random states, free and attached Target, apart and overlapping, at the thresholds the
// validity checks (0) and the running minima (a distance) use, with and without a mask.
TEST(DistancesBelowTest, ExactForEveryPairThatCanComeWithinTheThreshold) {
  const CollisionModel m(chaser(), target(), CollisionSettings{}, "test");
  CollisionData all(m), some(m);
  dynamics::Data fk(chaser());
  std::mt19937 rng(11);
  int pairs = 0, computed = 0, below = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const auto [q, H_IB, place] = random_state(rng, trial);
    dynamics::forward_kinematics(chaser(), fk, SE3::Identity(), q);
    collision::compute_distances(m, all, fk, H_IB, place, false);
    std::vector<char> mask(m.pairs().size(), 1);
    if (trial % 2) mask[static_cast<size_t>(trial) % mask.size()] = 0;
    for (double fraction : {0.0, 0.5}) {
      for (double threshold : {0.0, 0.05, double(INFINITY)}) {
        const double least = collision::distances_below(m, some, fk, H_IB, place, fraction, threshold,
                                                        trial % 4 == 1 ? std::vector<char>{} : mask);
        double expected = INFINITY;
        for (size_t k = 0; k < m.pairs().size(); ++k) {
          const bool counted = trial % 4 == 1 || mask[k];
          const double e = all.pairs[k].distance - fraction * m.pairs()[k].margin;
          ++pairs;
          if (!counted) {
            EXPECT_FALSE(some.computed[k]) << m.pairs()[k].name;
            continue;
          }
          if (e < threshold) {
            ++below;
            EXPECT_TRUE(some.computed[k]) << m.pairs()[k].name << " excess " << e << " below " << threshold;
          }
          if (!some.computed[k]) continue;
          ++computed;
          EXPECT_EQ(some.pairs[k].distance, all.pairs[k].distance) << m.pairs()[k].name;
          expected = std::min(expected, e);
        }
        EXPECT_EQ(least, expected) << "trial " << trial << " threshold " << threshold;
      }
    }
  }
  std::printf("distances_below: %d of %d pairs computed, %d of them within the threshold\n", computed, pairs, below);
  EXPECT_LT(computed, pairs);  // the bound leaves pairs out
  EXPECT_GT(below, 0);
}

// The largest difference of two soft minima's gradients in q and in the base pose (w^T d_q, w^T d_base).
double gradient_gap(const Eigen::VectorXd& wa, const CollisionData& a, const Eigen::VectorXd& wb,
                    const CollisionData& b) {
  const Eigen::RowVectorXd dq = wa.transpose() * a.d_q - wb.transpose() * b.d_q;
  const Eigen::Matrix<double, 1, 6> db = wa.transpose() * a.d_base - wb.transpose() * b.d_base;
  return std::max(dq.cwiseAbs().maxCoeff(), db.cwiseAbs().maxCoeff());
}

// freeze_group + frozen_group_soft_minimum (the differenced Hessian's steps): the same value,
// weights and gradients (in q and in the base pose) as group_soft_minimum at the state frozen and
// after a joint step of 1e-4 rad (every joint, random signs; the differenced Hessian's steps are
// 1e-6), which moves the soft minimum by far more than that, to the refinement's rounding floor
// (about 1e-9 m: the exact path stops its projections there, the frozen one goes on from its
// points). Separated states only: an overlapping pair's frozen distance is first-order (the header).
TEST(FrozenGroupTest, ExactWhereFrozenAndToFirstOrderNearby) {
  const CollisionModel m(chaser(), target(), CollisionSettings{}, "test");
  CollisionData exact(m), frozen(m);
  dynamics::Data fk(chaser());
  std::mt19937 rng(11);
  const double k = 200.0;
  double worst_at = 0.0, worst_near = 0.0, largest_move = 0.0;  // m, m/rad
  for (int trial = 0; trial < 40; ++trial) {
    Eigen::VectorXd dq;
    const auto [q, H_IB, place] = random_state(rng, trial, &dq);
    for (collision::PairGroup g :
         {collision::PairGroup::Target, collision::PairGroup::Bus, collision::PairGroup::Self}) {
      std::vector<char> mask(m.pairs().size(), 0);
      for (size_t i = 0; i < mask.size(); ++i) mask[i] = m.pairs()[i].group == g;
      dynamics::forward_kinematics(chaser(), fk, SE3::Identity(), q);
      Eigen::VectorXd w_exact, w_frozen;
      const double s0 = collision::group_soft_minimum(m, exact, fk, H_IB, place, mask, k, true, &w_exact);
      if (s0 < 0.01) continue;  // overlapping or touching: no first-order model to compare
      collision::FrozenGroup fz;
      collision::freeze_group(m, exact, fk, H_IB, place, fz);
      const double s1 = collision::frozen_group_soft_minimum(m, frozen, fz, fk, H_IB, place, k, true, &w_frozen);
      worst_at = std::max({worst_at, std::abs(s1 - s0), (w_exact - w_frozen).cwiseAbs().maxCoeff()});
      worst_at = std::max(worst_at, gradient_gap(w_exact, exact, w_frozen, frozen));
      dynamics::forward_kinematics(chaser(), fk, SE3::Identity(), q + dq);
      const double t0 = collision::group_soft_minimum(m, exact, fk, H_IB, place, mask, k, true, &w_exact);
      const double t1 = collision::frozen_group_soft_minimum(m, frozen, fz, fk, H_IB, place, k, true, &w_frozen);
      worst_near = std::max({worst_near, std::abs(t1 - t0), gradient_gap(w_exact, exact, w_frozen, frozen)});
      largest_move = std::max(largest_move, std::abs(t0 - s0));
    }
  }
  std::printf(
      "frozen pairs against GJK: at the frozen state %.1e, after a 1e-4 rad step %.1e (m, m/rad; the step "
      "moves them up to %.1e m)\n",
      worst_at, worst_near, largest_move);
  EXPECT_LE(worst_at, 2e-8);
  EXPECT_LE(worst_near, 2e-8);
  EXPECT_GT(largest_move, 1e3 * worst_near);
}

}  // namespace
