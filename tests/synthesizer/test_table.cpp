// Table and lookup: grid and kd-tree results against brute force on random sets, coverage, status
// codes for NaN / outside / far queries, infeasible entries never returned, blending rule.
#include "test_support.hpp"

#include <tumblegrasp/core/error.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <utility>

using namespace tumblegrasp::synthesizer;
using namespace tumblegrasp::synthesizer::testing;

namespace {

std::vector<Entry> entries_at(const std::vector<Eigen::VectorXd>& keys, int nj = 2, int nb = 3) {
  std::vector<Entry> v;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    v.push_back(make_entry(keys[i], nj, nb, 0.0, 2));
    v.back().grid_index = static_cast<std::int64_t>(i);
  }
  return v;
}

KeySpec spec_of(std::size_t dim) {
  KeySpec s;
  s.names.clear();
  s.units.clear();
  for (std::size_t d = 0; d < dim; ++d) {
    // A char, not the 1-char literal "k": GCC 12 at -O3 warns a bogus -Wrestrict on
    // "k" + std::string (GCC bug 105329).
    s.names.push_back('k' + std::to_string(d));
    s.units.push_back("rad/s");
  }
  return s;
}

void expect_matches_brute_force(const Table& table, std::mt19937_64& rng, double lo, double hi, int queries) {
  std::uniform_real_distribution<double> U(lo, hi);
  Selection sel = table.make_selection();
  std::vector<double> key(table.key_size());
  for (int q = 0; q < queries; ++q) {
    for (auto& k : key) k = U(rng);
    const Result r = table.select(key.data(), sel);
    ASSERT_TRUE(r == Result::Ok || r == Result::OutsideCoverage) << to_string(r);
    double bf_dist = 0.0;
    const std::size_t bf = brute_force_nearest(table, key.data(), bf_dist);
    ASSERT_NEAR(sel.distance, bf_dist, 1e-12 * (1.0 + bf_dist)) << "query " << q;
    if (!table.is_regular_grid()) {
      ASSERT_EQ(sel.index, bf) << "query " << q;  // the kd-tree breaks ties exactly like brute force
    } else if (sel.index != bf) {
      // Only an exact tie may differ on a grid (rounding picks a node, brute force the lower index).
      ASSERT_NEAR(sel.distance, bf_dist, 1e-12) << "query " << q;
    }
    ASSERT_TRUE(is_usable(sel.entry->status));
  }
}

}  // namespace

// The hot calls are noexcept: checked when this file compiles (a runtime test would add nothing).
static_assert(noexcept(std::declval<const Table&>().select(static_cast<const double*>(nullptr),
                                                           std::declval<Selection&>())));
static_assert(noexcept(std::declval<const Table&>().select(std::declval<const Eigen::VectorXd&>(),
                                                           std::declval<Selection&>())));
static_assert(noexcept(std::declval<const Entry&>().reference(0.0, std::declval<ReferenceSample&>())));

TEST(Table, DetectsFullRegularGridAndMatchesBruteForce) {
  std::mt19937_64 rng(41);
  const double w = 0.035;  // 2 deg/s
  const Table t(KeySpec{}, entries_at(grid_keys(7, 5, 6, -w, w)));
  ASSERT_TRUE(t.is_regular_grid());
  EXPECT_EQ(t.grid().counts, (std::vector<std::size_t>{7, 5, 6}));
  EXPECT_NEAR(t.grid().spacing[0], 2 * w / 6, 1e-15);
  expect_matches_brute_force(t, rng, -1.3 * w, 1.3 * w, 20000);
}

TEST(Table, KdTreeMatchesBruteForceOnRandomSets) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (std::size_t dim : {1u, 2u, 3u, 5u}) {
    for (int n : {1, 2, 9, 100, 3000}) {
      std::vector<Eigen::VectorXd> keys;
      for (int i = 0; i < n; ++i) {
        Eigen::VectorXd k(static_cast<Eigen::Index>(dim));
        for (auto& x : k) x = std::round(U(rng) * 20) / 20;  // a coarse lattice makes ties and duplicates
        keys.push_back(k);
      }
      auto entries = entries_at(keys);
      for (int i = 0; i < n; i += 4) entries[static_cast<std::size_t>(i)].status = EntryStatus::Infeasible;
      if (n == 1) entries[0].status = EntryStatus::Optimal;
      TableOptions opt;
      opt.key_scale.assign(dim, 1.0);
      opt.key_scale[0] = 0.5;  // the metric scales dimension 0
      const Table t(spec_of(dim), std::move(entries), opt);
      EXPECT_FALSE(t.is_regular_grid() && n > 9) << "dim " << dim << " n " << n;
      SCOPED_TRACE("dim " + std::to_string(dim) + " n " + std::to_string(n));
      expect_matches_brute_force(t, rng, -1.2, 1.2, 2000);
    }
  }
}

TEST(Table, InfeasibleEntriesAreNeverReturned) {
  std::mt19937_64 rng(43);
  auto entries = entries_at(grid_keys(5, 5, 5, 0.0, 0.04));
  for (std::size_t i = 0; i < entries.size(); i += 3) {
    entries[i].status = (i % 2) ? EntryStatus::Infeasible : EntryStatus::SolverFailed;
    entries[i].approach = SampledReference{};  // unusable entries need no trajectories
    entries[i].rigidization = RigidizationPlan{};
  }
  const Table t(KeySpec{}, std::move(entries));
  EXPECT_TRUE(t.is_regular_grid()) << "statuses do not change the key grid";
  EXPECT_EQ(t.num_usable(), 125u - 42u);
  expect_matches_brute_force(t, rng, -0.01, 0.05, 20000);
  // A query exactly on an infeasible node returns a feasible neighbour, and says the hole is not
  // covered: the neighbour is one spacing (0.01) away, more than the half cell diagonal.
  Selection s = t.make_selection();
  const Eigen::VectorXd on_bad = t.entries()[0].key;
  EXPECT_EQ(t.select(on_bad, s), Result::OutsideCoverage);
  EXPECT_NE(s.index, 0u);
  EXPECT_TRUE(is_usable(s.entry->status));
  EXPECT_NEAR(s.distance, 0.01, 1e-15);
}

TEST(Table, StatusCodesForNanOutsideAndFarQueries) {
  TableOptions opt;
  opt.max_distance = 0.5;
  const Table t(KeySpec{}, entries_at(grid_keys(3, 3, 3, 0.0, 0.2)), opt);
  Selection s = t.make_selection();
  EXPECT_EQ(t.select(Eigen::Vector3d(0.1, std::nan(""), 0.0), s), Result::ErrorInvalidInput);
  EXPECT_EQ(s.entry, nullptr);
  EXPECT_EQ(t.select(Eigen::Vector3d(0.1, INFINITY, 0.0), s), Result::ErrorInvalidInput);
  EXPECT_EQ(t.select(static_cast<const double*>(nullptr), s), Result::ErrorInvalidInput);
  EXPECT_EQ(t.select(Eigen::VectorXd::Zero(2), s), Result::ErrorInvalidInput) << "wrong key size";
  EXPECT_EQ(t.select(Eigen::Vector3d(0.05, 0.15, 0.2), s), Result::Ok);
  EXPECT_EQ(s.coverage, Coverage::Inside);
  EXPECT_EQ(t.select(Eigen::Vector3d(0.05, 0.15, 0.2001), s), Result::OutsideCoverage) << "just outside the box";
  EXPECT_EQ(s.coverage, Coverage::Outside);
  ASSERT_NE(s.entry, nullptr);
  EXPECT_NEAR(s.entry->key(2), 0.2, 1e-15);
  EXPECT_EQ(t.select(Eigen::Vector3d(0.1, 0.1, 0.8), s), Result::ErrorOutOfRange);
  EXPECT_EQ(s.entry, nullptr);

  auto none = entries_at(grid_keys(2, 1, 1, 0.0, 0.1));
  for (auto& e : none) e.status = EntryStatus::Infeasible;
  const Table empty(KeySpec{}, std::move(none));
  Selection se = empty.make_selection();
  EXPECT_EQ(empty.select(Eigen::Vector3d(0.0, 0.0, 0.0), se), Result::ErrorNoUsableEntry);
}

TEST(Table, ScatteredCoverageRadius) {
  // Points on a line 0.1 apart: radius = sqrt(3)/2 * 0.1.
  std::vector<Eigen::VectorXd> keys;
  for (int i = 0; i < 5; ++i) keys.push_back(Eigen::Vector3d(0.1 * i, 0.0, 0.0));
  keys.push_back(Eigen::Vector3d(0.0, 0.3, 0.0));  // breaks the grid
  TableOptions opt;
  opt.detect_grid = true;
  const Table t(KeySpec{}, entries_at(keys), opt);
  ASSERT_FALSE(t.is_regular_grid());
  EXPECT_NEAR(t.coverage_radius(), std::sqrt(3.0) / 2 * 0.3, 1e-15) << "largest nearest-neighbour gap is 0.3";
}

TEST(Table, BlendsOnlyCompatibleFeasibleNeighbours) {
  TableOptions opt;
  opt.blend = BlendMode::Multilinear;
  opt.blend_max_parameter_difference = 0.1;
  const auto keys = grid_keys(3, 3, 3, 0.0, 0.02);
  const int nj = 2, nb = 3;
  const Table t(KeySpec{}, entries_at(keys, nj, nb), opt);
  ASSERT_TRUE(t.is_regular_grid());
  Selection s = t.make_selection();

  // Inside a cell: the multilinear blend of the 8 corners (plans are affine in the key, so the
  // blend equals the plan made directly at the query key).
  const Eigen::Vector3d q(0.0031, 0.0137, 0.0102);
  ASSERT_EQ(t.select(q, s), Result::Ok);
  EXPECT_TRUE(s.blended);
  EXPECT_EQ(s.blend_sources, 8);
  const Entry direct = make_entry(q, nj, nb, 0.0, 2);
  EXPECT_LE((s.plan().parameters - direct.rigidization.parameters).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LE((s.plan().q_start - direct.rigidization.q_start).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_EQ(s.entry->key, keys[static_cast<std::size_t>(s.index)]);  // references from the nearest entry

  // On a node: the node's own plan.
  ASSERT_EQ(t.select(keys[13], s), Result::Ok);
  EXPECT_FALSE(s.blended);
  EXPECT_EQ(&s.plan(), &t.entries()[13].rigidization);

  // An incompatible corner (another local minimum) or an infeasible one: nearest, unblended.
  auto entries = entries_at(keys, nj, nb);
  entries[1] = make_entry(keys[1], nj, nb, 0.5, 2);  // branch offset 0.5 rad > 0.1
  entries[4].status = EntryStatus::Infeasible;
  const Table t2(KeySpec{}, std::move(entries), opt);
  Selection s2 = t2.make_selection();
  ASSERT_EQ(t2.select(Eigen::Vector3d(0.004, 0.001, 0.0), s2), Result::Ok);  // cell with corner 1
  EXPECT_FALSE(s2.blended);
  EXPECT_EQ(s2.index, 0u);
  ASSERT_EQ(t2.select(Eigen::Vector3d(0.016, 0.016, 0.013), s2), Result::Ok);  // cell {1,2}^3: nodes 1, 4 not in it
  EXPECT_TRUE(s2.blended);
  ASSERT_EQ(t2.select(Eigen::Vector3d(0.012, 0.008, 0.003), s2), Result::Ok);  // cell containing infeasible node 4
  EXPECT_FALSE(s2.blended);
  EXPECT_TRUE(is_usable(s2.entry->status));
  // Outside the box: never blended.
  ASSERT_EQ(t.select(Eigen::Vector3d(0.021, 0.01, 0.01), s), Result::OutsideCoverage);
  EXPECT_FALSE(s.blended);
}

TEST(Table, ConstructionErrorsNameEntryAndField) {
  auto entries = entries_at(grid_keys(2, 2, 1, 0.0, 0.1));
  entries[2].grid_index = 77;
  entries[2].rigidization.parameters(0, 0) = std::nan("");
  try {
    Table t(KeySpec{}, std::move(entries));
    ADD_FAILURE() << "accepted NaN";
  } catch (const tumblegrasp::Error& e) {
    EXPECT_NE(std::string(e.what()).find("entry 2 (grid index 77): rigidization: contains NaN"), std::string::npos)
        << e.what();
  }
  auto e2 = entries_at(grid_keys(2, 1, 1, 0.0, 0.1));
  e2[1].rigidization.duration = 4.0;
  try {
    Table t(KeySpec{}, std::move(e2));
    ADD_FAILURE() << "accepted a plan duration different from t_f3";
  } catch (const tumblegrasp::Error& e) {
    EXPECT_NE(std::string(e.what()).find("rigidization.duration: 4 s, expected t_f3 = 5 s"), std::string::npos)
        << e.what();
  }
  auto e3 = entries_at(grid_keys(2, 1, 1, 0.0, 0.1));
  e3[0].key = Eigen::Vector2d(0, 0);
  EXPECT_THROW(Table(KeySpec{}, std::move(e3)), tumblegrasp::Error);
  TableOptions bad;
  bad.key_scale = {1.0, 0.0, 1.0};
  EXPECT_THROW(Table(KeySpec{}, entries_at(grid_keys(2, 1, 1, 0.0, 0.1)), bad), tumblegrasp::Error);
  auto e4 = entries_at(grid_keys(2, 1, 1, 0.0, 0.1));
  e4[1] = make_entry(e4[1].key, 3, 3, 0.0, 2);
  EXPECT_THROW(Table(KeySpec{}, std::move(e4)), tumblegrasp::Error) << "mixed joint counts";
}

TEST(Table, EntryReferenceSwitchesPhaseAtTf1) {
  auto entries = entries_at(grid_keys(1, 1, 1, 0.0, 0.0));
  // Make the phases tell apart: the tracking samples 1 rad and 1 m away from the approach's.
  entries[0].tracking.q.array() += 1.0;
  entries[0].tracking.position_ge.row(2).array() += 1.0;
  const Table table(KeySpec{}, std::move(entries));
  const Entry& e = table.entries()[0];
  ReferenceSample s = make_reference_sample(2), a = make_reference_sample(2), b = make_reference_sample(2);
  auto same = [](const ReferenceSample& x, const ReferenceSample& y) {
    return x.q == y.q && x.qd == y.qd && x.position_ge == y.position_ge &&
           x.quaternion_ge_wxyz == y.quaternion_ge_wxyz && x.twist_ge == y.twist_ge;
  };
  // Before t_f1 the approach's values, from t_f1 on (inclusive) the tracking's.
  for (double t : {0.0, 7.0, 14.99, 15.0 - 1e-12}) {
    ASSERT_EQ(e.reference(t, s), Result::Ok) << t;
    ASSERT_EQ(e.approach.evaluate(t, a), Result::Ok);
    EXPECT_TRUE(same(s, a)) << "t = " << t << " s: expected the approach sample";
  }
  for (double t : {15.0, 16.0, 18.5}) {
    ASSERT_EQ(e.reference(t, s), Result::Ok) << t;
    ASSERT_EQ(e.tracking.evaluate(t, b), Result::Ok);
    EXPECT_TRUE(same(s, b)) << "t = " << t << " s: expected the tracking sample";
  }
  // At t_f1 both phases have a sample; the tracking one is returned, 1 rad / 1 m from the other.
  ASSERT_EQ(e.reference(15.0, s), Result::Ok);
  ASSERT_EQ(e.approach.evaluate(15.0, a), Result::Ok);
  EXPECT_NEAR((s.q - a.q).minCoeff(), 1.0, 1e-12);
  EXPECT_NEAR(s.position_ge.z() - a.position_ge.z(), 1.0, 1e-12);
  EXPECT_EQ(e.reference(18.51, s), Result::ErrorOutOfRange);
  EXPECT_EQ(e.reference(-0.01, s), Result::ErrorOutOfRange);
  EXPECT_EQ(e.reference(std::nan(""), s), Result::ErrorInvalidInput);
}
