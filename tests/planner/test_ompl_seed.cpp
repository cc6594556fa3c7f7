// OMPL seeds (planner/src/ompl_seed.hpp): deterministic paths, valid at every waypoint, and the
// obstacle scenario's straight blend that needs one.
#include <gtest/gtest.h>

#include <unistd.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <random>
#include <regex>
#include <sstream>

#include "../common/temp_dir.hpp"
#include "ompl_seed.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/plan.hpp"
#include "tumblegrasp/planner/solve.hpp"

namespace tumblegrasp::planner {
namespace {

constexpr const char* kSection =
    "collision: {allowed_pairs: [[iiwa_link_5, iiwa_link_7]], allowed_near_grasp: [[gripper, adapter_ring]]}\n";

double min_distance(ApproachProblem& p, const Eigen::VectorXd& x, const ScenarioModels& m, std::string& where) {
  const collision::CollisionModel& cm = *m.collision;
  collision::CollisionData cd(cm);
  dynamics::Data fk(m.chaser);
  std::vector<double> times;
  for (int i = 0; i <= 150; ++i) times.push_back(p.duration() * i / 150);
  double best = INFINITY;
  for (const ApproachSample& s : p.sample(x, times)) {
    dynamics::forward_kinematics(m.chaser, fk, dynamics::SE3::Identity(), s.q);
    collision::compute_distances(cm, cd, fk, s.H_IB, s.H_IT, false);
    for (size_t k = 0; k < cm.pairs().size(); ++k)
      if (cd.pairs[k].distance < best) {
        best = cd.pairs[k].distance;
        where = cm.pairs()[k].name + " t=" + std::to_string(s.t);
      }
  }
  return best;
}

const std::string kObstacle = std::string(TUMBLEGRASP_SOURCE_DIR) + "/models/obstacle_scenario.yaml";

struct Obstacle {
  Scenario sc = load_scenario_file(kObstacle);
  ScenarioModels models = load_models(sc);
};
const Obstacle& obstacle() {
  static const Obstacle o;
  return o;
}

// FNV-1a 64 of the bytes of the path's doubles: equal exactly when the paths are bit-identical.
std::string path_hash(const std::vector<Eigen::VectorXd>& path, const Eigen::VectorXd& x) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  auto add = [&h](const Eigen::VectorXd& v) {
    for (Eigen::Index i = 0; i < v.size(); ++i) {
      unsigned char b[sizeof(double)];
      std::memcpy(b, &v[i], sizeof b);
      for (unsigned char c : b) h = (h ^ c) * 0x100000001b3ULL;
    }
  };
  for (const auto& q : path) add(q);
  add(x);
  std::ostringstream os;
  os << std::hex << h << " (" << path.size() << " waypoints)";
  return os.str();
}

// The obstacle scenario's first IK branch, planned as the global search does.
std::string plan_first_branch(detail::OmplSeedResult* out = nullptr) {
  const Obstacle& o = obstacle();
  const Eigen::Vector3d key = Eigen::Vector3d::Zero();
  const ApproachProblem a(o.sc, o.models, key);
  const auto ends = a.pregrasp_configurations(o.sc.planner.global_search.starts);
  detail::OmplSeedOptions opt;
  opt.seed = 12345;
  const dynamics::TargetState tf1 =
      dynamics::propagate_target(o.models.target, target_initial_state(o.sc, key), o.sc.t_approach);
  size_t b = 0;  // the first branch whose end is valid for the planner
  while (b + 1 < ends.size() && detail::clearance(o.models, ends[b], o.sc.H_IB0, tf1.H_IT, 0.5) < 0.0) ++b;
  const detail::OmplSeedResult r = detail::plan_seed_path(o.sc, o.models, key, ends[b], opt);
  if (out) *out = r;
  return r.solved ? path_hash(r.raw_path, a.follow_path(r.path)) : "unsolved: " + r.failure;
}

// Writes the first branch's path hash to the file named by TUMBLEGRASP_OMPL_HASH_OUT (the child
// process of TwoProcessesGiveBitIdenticalPaths); skipped otherwise.
TEST(OmplSeed, WriteHashForParentProcess) {
  const char* out = std::getenv("TUMBLEGRASP_OMPL_HASH_OUT");
  if (!out) GTEST_SKIP() << "only run as the child of TwoProcessesGiveBitIdenticalPaths";
  std::ofstream(out) << plan_first_branch();
}

TEST(OmplSeed, PathIsValidShortenedAndBitIdenticalInOneProcess) {
  const Obstacle& o = obstacle();
  detail::OmplSeedResult r;
  const std::string first = plan_first_branch(&r);
  ASSERT_TRUE(r.solved) << r.failure;
  std::printf(
      "RRTConnect: %d iterations, %ld validity checks, %.2f s; %zu waypoints (%.3f rad) shortened to %zu (%.3f rad)\n",
      r.iterations, r.validity_checks, r.wall_time_s, r.raw_path.size(), r.raw_length, r.path.size(), r.length);
  EXPECT_LE(r.length, r.raw_length + 1e-12);
  EXPECT_EQ(r.path.front(), o.sc.q_init);
  EXPECT_EQ(r.path.back(), r.raw_path.back());
  // Every waypoint keeps half of every pair's margin against the frozen Target and the initial bus.
  const dynamics::TargetState tf1 =
      dynamics::propagate_target(o.models.target, target_initial_state(o.sc, Eigen::Vector3d::Zero()), o.sc.t_approach);
  for (const auto& q : r.path) {
    std::string which;
    EXPECT_GE(detail::clearance(o.models, q, o.sc.H_IB0, tf1.H_IT, 0.5, &which), 0.0) << which;
  }
  // The straight blend to the same branch is not collision-free: the seed is needed.
  {
    ApproachProblem a(o.sc, o.models, Eigen::Vector3d::Zero());
    std::string where;
    const double d = min_distance(a, a.blend_to(r.path.back()), o.models, where);
    std::printf("straight blend to the same branch: closest distance %.4f m (%s)\n", d, where.c_str());
    EXPECT_LT(d, 0.0);
  }
  // A second run after other OMPL objects (and their RNGs) were made: the same bits.
  detail::OmplSeedOptions other;
  other.algorithm = detail::OmplAlgorithm::LazyPRM;
  other.max_iterations = 50;
  detail::plan_seed_path(o.sc, o.models, Eigen::Vector3d::Zero(), r.path.back(), other);
  EXPECT_EQ(plan_first_branch(), first);
}

TEST(OmplSeed, TwoProcessesGiveBitIdenticalPaths) {
  const test::TempDir dir("tumblegrasp-ompl-seed");  // the test's own directory, not a fixed /tmp name
  const std::string file = dir.file("ompl_seed_hash.txt");
  const std::string cmd = "TUMBLEGRASP_OMPL_HASH_OUT='" + file + "' /proc/" + std::to_string(::getpid()) +
                          "/exe --gtest_filter=OmplSeed.WriteHashForParentProcess > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(file);
  std::string child((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string here = plan_first_branch();
  std::printf("path hash: this process %s, child process %s\n", here.c_str(), child.c_str());
  // Both "unsolved" would be equal too: the path must exist for the comparison to prove anything.
  ASSERT_EQ(here.rfind("unsolved", 0), std::string::npos) << here;
  EXPECT_EQ(child, here);
}

// plan_entry's quick starts are the global search's IK-branch starts, OMPL replacements included:
// on the obstacle scenario, whose blends run through the Target, the same kinds and bit-identical
// guesses as the first branches of a search of twice as many starts, no perturbation, and at least
// one planned path among them.
TEST(OmplSeed, QuickStartsAreTheSearchsBranchStarts) {
  const Obstacle& o = obstacle();
  const Eigen::Vector3d key = Eigen::Vector3d::Zero();
  const std::vector<SearchStart> quick = quick_starts(o.sc, o.models, key);
  Scenario wide = o.sc;  // a search of more starts than planner.starts: its first branches are the same
  wide.planner.global_search.starts = 2 * o.sc.planner.starts;
  const std::vector<SearchStart> search = search_starts(wide, o.models, key);
  ASSERT_GE(quick.size(), 1u);
  ASSERT_LE(static_cast<int>(quick.size()), o.sc.planner.starts);
  ASSERT_LE(quick.size(), search.size());
  int planned = 0;
  for (std::size_t k = 0; k < quick.size(); ++k) {
    EXPECT_EQ(quick[k].kind, search[k].kind) << "start " << k + 1;
    EXPECT_NE(quick[k].kind, synthesizer::StartKind::Perturbation) << "start " << k + 1;
    EXPECT_EQ(quick[k].source, search[k].source) << "start " << k + 1;
    EXPECT_TRUE(quick[k].warm.approach_x == search[k].warm.approach_x) << "start " << k + 1;
    planned += quick[k].kind == synthesizer::StartKind::PlannedPath ? 1 : 0;
  }
  EXPECT_GE(planned, 1) << "no blend of the obstacle scenario's quick starts was replaced";
  Scenario none = o.sc;
  none.planner.starts = 0;
  EXPECT_THROW(quick_starts(none, o.models, key), Error);
}

// The planner comparison of docs/collision.md (run by hand:
// test_ompl_seed --gtest_also_run_disabled_tests --gtest_filter='*ComparePlanners*'): each planner
// on the obstacle scenario's rest key, the first IK branch (the nearest q_in), 5 seeds each.
TEST(OmplSeed, DISABLED_ComparePlanners) {
  const Obstacle& o = obstacle();
  const Eigen::Vector3d key = Eigen::Vector3d::Zero();
  ApproachProblem a(o.sc, o.models, key);
  const auto ends = a.pregrasp_configurations(o.sc.planner.global_search.starts);
  const dynamics::TargetState tf1 =
      dynamics::propagate_target(o.models.target, target_initial_state(o.sc, key), o.sc.t_approach);
  std::printf(
      "| planner | branch | solved | mean time (s) | max time (s) | mean validity checks | mean length raw -> "
      "shortened (rad) | seed spline closest distance, mean (m) |\n|---|---|---|---|---|---|---|---|\n");
  for (auto alg : {detail::OmplAlgorithm::RRTConnect, detail::OmplAlgorithm::BiTRRT, detail::OmplAlgorithm::LazyPRM})
    for (size_t b = 0; b < 1; ++b) {
      if (detail::clearance(o.models, ends[b], o.sc.H_IB0, tf1.H_IT, 0.5) < 0.0) continue;
      int solved = 0;
      double t = 0, tmax = 0, checks = 0, raw = 0, len = 0, dmin = 0;
      constexpr int kSeeds = 5;
      for (std::uint64_t seed = 1; seed <= kSeeds; ++seed) {
        detail::OmplSeedOptions opt;
        opt.algorithm = alg;
        opt.seed = seed;
        const detail::OmplSeedResult r = detail::plan_seed_path(o.sc, o.models, key, ends[b], opt);
        t += r.wall_time_s;
        tmax = std::max(tmax, r.wall_time_s);
        checks += static_cast<double>(r.validity_checks);
        if (!r.solved) continue;
        ++solved;
        raw += r.raw_length;
        len += r.length;
        std::string where;
        dmin += min_distance(a, a.follow_path(r.path), o.models, where);
      }
      const double k = std::max(solved, 1);
      std::printf("| %s | %zu | %d/%d | %.2f | %.2f | %.0f | %.2f -> %.2f | %.3f |\n", detail::to_string(alg), b,
                  solved, kSeeds, t / kSeeds, tmax, checks / kSeeds, raw / k, len / k, dmin / k);
      std::fflush(stdout);
    }
}

// Screening of Target placements for the obstacle scenario (run by hand:
// --gtest_also_run_disabled_tests --gtest_filter='*Explore*').
TEST(OmplSeed, DISABLED_ExploreObstaclePlacements) {
  const Scenario base = default_scenario();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const Eigen::Quaterniond q0(0.8870108331782217, 0.0, 0.4617486132350339, 0.0);
  const bool fixed = std::getenv("TUMBLEGRASP_EXPLORE_HALF_TURN") != nullptr;
  for (int trial = 0; trial < (fixed ? 125 : 3000); ++trial) {
    // Turned about the ring axis z_T (keeps the camera's pitch relative to T at the start), tilted a little,
    // and moved; or (fixed) turned half a turn about z_T and moved on a 0.1 m lattice.
    double yaw = U(rng) * M_PI, tilt_x = U(rng) * 0.2, tilt_y = U(rng) * 0.2;
    Eigen::Vector3d dp(0.3 * U(rng), 0.3 * U(rng), 0.3 * U(rng));
    if (fixed) {
      yaw = M_PI;
      tilt_x = tilt_y = 0.0;
      dp = Eigen::Vector3d(0.1 * (trial % 5 - 2), 0.1 * (trial / 5 % 5 - 2), 0.1 * (trial / 25 - 2));
    }
    const Eigen::Quaterniond q = (q0 * Eigen::Quaterniond(Eigen::AngleAxisd(tilt_x, Eigen::Vector3d::UnitX())) *
                                  Eigen::Quaterniond(Eigen::AngleAxisd(tilt_y, Eigen::Vector3d::UnitY())) *
                                  Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())))
                                     .normalized();
    const Eigen::Vector3d p = Eigen::Vector3d(2.0, 0.0, 0.8) + dp;
    char line[400];
    std::snprintf(line, sizeof line,
                  "  target_pose: {position: [%.3f, %.3f, %.3f], quaternion_wxyz: [%.16g, %.16g, %.16g, %.16g]}", p.x(),
                  p.y(), p.z(), q.w(), q.x(), q.y(), q.z());
    const std::string text =
        std::regex_replace(base.text, std::regex("  target_pose: \\{[^\\n]*"), std::string(line)) + kSection;
    try {
      const Scenario sc = scenario_from_bundle(text, "explore.yaml", base.files);
      const ScenarioModels m = load_models(sc);
      ApproachProblem a(sc, m, Eigen::Vector3d::Zero());
      const auto ends = a.pregrasp_configurations(4);
      if (ends.empty()) continue;
      if (detail::clearance(m, sc.q_init, sc.H_IB0, sc.H_IT0, 1.0) < 0.0) continue;
      std::vector<double> times;
      for (int i = 1; i <= 45; ++i) times.push_back(a.duration() * i / 45);
      for (size_t b = 0; b < ends.size(); ++b) {
        if (detail::clearance(m, ends[b], sc.H_IB0, sc.H_IT0, 0.6) < 0.0) continue;
        const Eigen::VectorXd x = a.blend_to(ends[b]);
        bool camera_ok = true;
        for (const ApproachSample& s : a.sample(x, times))
          camera_ok = camera_ok && s.depth > 0.1 && std::abs(s.pitch - sc.planner.pitch_mid) < sc.planner.pitch_delta &&
                      std::abs(s.pixel_vx) < 0.4 && std::abs(s.pixel_vy) < 0.4;
        if (!camera_ok) continue;
        std::string where;
        const double d = min_distance(a, x, m, where);
        if (d > -0.02) continue;
        std::printf(
            "%s\n  yaw %.1f deg, tilt %.1f %.1f deg: branch %zu of %zu, blend camera in bounds, min distance %.3f "
            "(%s)\n",
            line, yaw * 180 / M_PI, tilt_x * 180 / M_PI, tilt_y * 180 / M_PI, b, ends.size(), d, where.c_str());
        std::fflush(stdout);
      }
    } catch (const std::exception& e) {
      continue;
    }
  }
}

// Second screening (run by hand, TUMBLEGRASP_EXPLORE_NLP=1): the Target turned about the camera's x
// axis at the ready pose (which keeps the camera's pitch relative to T) and about z_T, and moved;
// placements where the straight Cartesian segment from the camera to the pre-grasp point passes
// through the Target are solved without collision rows, and those whose solution penetrates printed.
double point_box(const Eigen::Vector3d& p, const Eigen::Vector3d& c, const Eigen::Vector3d& h) {
  const Eigen::Vector3d d = (p - c).cwiseAbs() - h;
  return d.cwiseMax(0.0).norm() + std::min(d.maxCoeff(), 0.0);
}
TEST(OmplSeed, DISABLED_ExploreObstacleNlp) {
  if (!std::getenv("TUMBLEGRASP_EXPLORE_NLP")) GTEST_SKIP();
  const Scenario base = default_scenario();
  const ScenarioModels bm = load_models(base);
  ApproachProblem a0(base, bm, Eigen::Vector3d::Zero());
  const ApproachSample s0 = a0.sample(a0.initial_guess(), {0.0}).front();
  const Eigen::Vector3d xE = s0.H_IE.R.col(0), cam = s0.H_IE.p;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const Eigen::Quaterniond q0(0.8870108331782217, 0.0, 0.4617486132350339, 0.0);
  int solved = 0;
  const bool lattice = std::getenv("TUMBLEGRASP_EXPLORE_HALF_TURN") != nullptr;
  for (int trial = 0; trial < (lattice ? 125 : 4000) && solved < 80; ++trial) {
    double alpha = U(rng) * M_PI / 4, yaw = M_PI + U(rng) * 0.6;
    Eigen::Vector3d dp(0.3 * U(rng), 0.3 * U(rng), 0.3 * U(rng));
    if (lattice) {
      alpha = 0.0;
      yaw = M_PI;
      dp = Eigen::Vector3d(0.1 * (trial % 5 - 2), 0.1 * (trial / 5 % 5 - 2), 0.1 * (trial / 25 - 2));
    }
    const Eigen::Quaterniond q = (Eigen::Quaterniond(Eigen::AngleAxisd(alpha, xE)) * q0 *
                                  Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())))
                                     .normalized();
    // Rotated about the camera, then moved.
    const Eigen::Vector3d p = cam + Eigen::AngleAxisd(alpha, xE) * (Eigen::Vector3d(2.0, 0.0, 0.8) - cam) + dp;
    char line[400];
    std::snprintf(line, sizeof line,
                  "  target_pose: {position: [%.3f, %.3f, %.3f], quaternion_wxyz: [%.16g, %.16g, %.16g, %.16g]}", p.x(),
                  p.y(), p.z(), q.w(), q.x(), q.y(), q.z());
    const std::string text =
        std::regex_replace(base.text, std::regex("  target_pose: \\{[^\\n]*"), std::string(line)) + kSection;
    try {
      const Scenario sc = scenario_from_bundle(text, "explore.yaml", base.files);
      const ScenarioModels m = load_models(sc);
      ApproachProblem a(sc, m, Eigen::Vector3d::Zero());
      const dynamics::SE3 P = a.pregrasp_pose(a.duration());
      // Cartesian proxy: the segment camera -> P through the body, ring or panel (gripper radius 5 cm).
      const Eigen::Matrix3d R = q.toRotationMatrix();
      double proxy = INFINITY;
      for (int i = 0; i <= 50; ++i) {
        const Eigen::Vector3d x = R.transpose() * (cam + (P.p - cam) * i / 50.0 - p);
        proxy = std::min({proxy, point_box(x, {0, 0, -0.021349}, {0.55, 0.7, 0.4}),
                          point_box(x, {0, 0, 0.493651}, {0.9, 0.5, 0.015}),
                          std::max(std::hypot(x.x(), x.y()) - 0.3, std::abs(x.z() + 0.451349) - 0.03)});
      }
      if (!lattice && proxy > 1.0) continue;
      if (detail::clearance(m, sc.q_init, sc.H_IB0, sc.H_IT0, 1.0) < 0.0) continue;
      const ApproachSample st = a.sample(a.initial_guess(), {0.0}).front();
      if (std::abs(st.pitch - sc.planner.pitch_mid) > 0.8 * sc.planner.pitch_delta || st.depth < 0.1) continue;
      const auto ends = a.pregrasp_configurations(4);
      if (ends.empty()) continue;
      {
        // Converged IK: the first end reaches P.
        dynamics::Data d(m.chaser);
        dynamics::forward_kinematics(m.chaser, d, sc.H_IB0, ends[0]);
        if ((d.frame_pose[static_cast<size_t>(m.end_effector_frame)].p - P.p).norm() > 1e-6) continue;
      }
      Scenario plain = sc;
      plain.collision.enabled = false;
      const ScenarioModels pm = load_models(plain);
      ApproachProblem ap(plain, pm, Eigen::Vector3d::Zero());
      ++solved;
      const SolveResult r = solve(ap, ap.initial_guess(), plain.planner);
      std::string where;
      const double dmin = r.x.size() ? min_distance(a, r.x, m, where) : NAN;
      if (!(dmin < 0.0) || r.stats.solver_status > 1) continue;
      std::printf("%s\n  alpha %.1f yaw %.1f deg: proxy %.3f, plain approach %s (%d it), closest %.3f (%s)\n", line,
                  alpha * 180 / M_PI, yaw * 180 / M_PI, proxy, r.stats.ipopt_status_name.c_str(), r.stats.iterations,
                  dmin, where.c_str());
      std::fflush(stdout);
    } catch (const std::exception& e) {
      continue;
    }
  }
}

}  // namespace
}  // namespace tumblegrasp::planner
