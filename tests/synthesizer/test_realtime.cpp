// Real-time proof: after construction, select (grid, kd-tree, blended), reference, start and
// evaluate perform zero heap allocations, counted by a replaced global operator new and checked by
// Eigen's EIGEN_RUNTIME_NO_MALLOC assertion. This executable compiles the synthesizer sources itself
// with EIGEN_RUNTIME_NO_MALLOC and without NDEBUG (see CMakeLists.txt).
#include "test_support.hpp"

#include <tumblegrasp/synthesizer/tumblegrasp_c.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <random>

#if defined(NDEBUG) || !defined(EIGEN_RUNTIME_NO_MALLOC)
#error "test_realtime must be built with assertions and EIGEN_RUNTIME_NO_MALLOC"
#endif

#include "../common/allocation_counter.hpp"

using namespace tumblegrasp::synthesizer;
using namespace tumblegrasp::synthesizer::testing;

namespace {

using tumblegrasp::test::allocations_in;

std::vector<Entry> grid_entries(int n, bool holes) {
  std::vector<Entry> v;
  for (const auto& k : grid_keys(n, n, n, -0.03, 0.03)) v.push_back(make_entry(k, 7, 6));
  if (holes)
    for (std::size_t i = 0; i < v.size(); i += 5) v[i].status = EntryStatus::Infeasible;
  return v;
}

}  // namespace

TEST(RealTime, HarnessDetectsAllocations) {
  if (!tumblegrasp::test::kCountsAllocations) GTEST_SKIP() << "AddressSanitizer build: allocations are not counted";
  // The counter and Eigen's assertion both work, so a zero below means something.
  EXPECT_EQ(allocations_in([] {
              volatile auto* p = new int(3);
              delete p;
            }),
            1);
  EXPECT_DEATH(allocations_in([] {
                 Eigen::VectorXd v(100);
                 v.setZero();
               }),
               "is_malloc_allowed");
}

TEST(RealTime, SelectStartEvaluateDoNotAllocate) {
  TableOptions blend;
  blend.blend = BlendMode::Multilinear;
  const Table grid(KeySpec{}, grid_entries(6, false), blend);
  const Table holes(KeySpec{}, grid_entries(6, true));
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(-0.05, 0.05);
  std::vector<Entry> scattered_entries;
  for (int i = 0; i < 500; ++i) scattered_entries.push_back(make_entry(Eigen::Vector3d(U(rng), U(rng), U(rng))));
  const Table scattered(KeySpec{}, std::move(scattered_entries));
  ASSERT_TRUE(grid.is_regular_grid());
  ASSERT_FALSE(scattered.is_regular_grid());

  RigidizationConfig cfg;
  cfg.num_joints = 7;
  cfg.max_parameters = 8;
  cfg.limits = wide_limits(7);
  cfg.limits.qdd_max = Eigen::VectorXd::Constant(7, 1e-3);  // forces the violation path too
  RigidizationSynthesizer synth(cfg);
  RigidizationConfig clamp_cfg = cfg;  // the clamp into narrow limits: every start clamps
  clamp_cfg.limits.q_min.setConstant(-0.01);
  clamp_cfg.limits.q_max.setConstant(0.01);
  clamp_cfg.clamp_to_limits = true;
  clamp_cfg.clamp_margin = 0.001;
  RigidizationSynthesizer clamping(clamp_cfg);
  Selection s1 = grid.make_selection(), s2 = holes.make_selection(), s3 = scattered.make_selection();
  RigidizationInput in = synth.make_input();
  JointState out = synth.make_output();
  ReferenceSample ref = make_reference_sample(7);

  int blended = 0, violations = 0, outside = 0, clamped = 0;
  const long n = allocations_in([&] {
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d key(U(rng), U(rng), U(rng));
      for (auto* p : {&grid, &holes, &scattered}) {
        Selection& s = (p == &grid) ? s1 : (p == &holes ? s2 : s3);
        const Result r = p->select(key.data(), s);
        if (r == Result::OutsideCoverage) ++outside;
        if (!is_ok(r)) continue;
        blended += s.blended;
        s.entry->reference(10.0, ref);
        s.entry->reference(16.0, ref);
        in.q0m = s.plan().q_start;  // same-size assignment: no allocation
        in.qd0m = s.plan().qd_start;
        in.q0m.array() += 0.01 * (i % 7);
        in.t_ri = 18.5;
        if (synth.start(s.plan(), in) == Result::ErrorLimitViolation) ++violations;
        synth.evaluate(18.5 + 0.0025 * (i % 2000), out);
        synth.evaluate(30.0, out.q.data(), nullptr, out.qdd.data());
        clamping.start(s.plan(), in);
        clamped += clamping.num_clamped();
        clamping.evaluate(18.6, out);
      }
      const double nan_key[3] = {NAN, 0.0, 0.0};
      grid.select(nan_key, s1);
    }
  });
  EXPECT_EQ(n, 0);
  EXPECT_GT(blended, 100) << "the blending path was exercised";
  EXPECT_GT(violations, 0) << "the violation-report path was exercised";
  EXPECT_GT(outside, 0) << "the outside-coverage path was exercised";
  EXPECT_GT(clamped, 0) << "the clamp into the limits was exercised";
}

TEST(RealTime, CAbiHotCallsDoNotAllocate) {
  auto entries = grid_entries(3, false);
  // Rebuild through the C ABI from plain arrays.
  std::vector<tg_entry_desc> d(entries.size());
  std::vector<std::vector<double>> keep;
  auto ref_desc = [&](const SampledReference& r) {
    tg_reference_desc x{};
    x.num_samples = static_cast<size_t>(r.num_samples());
    x.t = r.t.data();
    x.position_ge = r.position_ge.data();
    x.quaternion_ge_wxyz = r.quaternion_ge_wxyz.data();
    x.twist_ge = r.twist_ge.data();
    x.q = r.q.data();
    x.qd = r.qd.data();
    return x;
  };
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const Entry& e = entries[i];
    d[i].key = e.key.data();
    d[i].status = 0;
    d[i].t_f1 = e.phases.t_f1;
    d[i].t_f2 = e.phases.t_f2;
    d[i].t_f3 = e.phases.t_f3;
    d[i].approach = ref_desc(e.approach);
    d[i].tracking = ref_desc(e.tracking);
    d[i].num_parameters = 6;
    d[i].q_start = e.rigidization.q_start.data();
    d[i].qd_start = e.rigidization.qd_start.data();
    Eigen::Matrix<double, 7, 6, Eigen::RowMajor> rm = e.rigidization.parameters;
    keep.emplace_back(rm.data(), rm.data() + 42);
    d[i].parameters = keep.back().data();
  }
  tg_table* table = nullptr;
  char err[256];
  ASSERT_EQ(tg_table_create(3, 7, d.data(), d.size(), nullptr, &table, err, sizeof err), TG_OK) << err;
  tg_selection* sel = nullptr;
  ASSERT_EQ(tg_selection_create(table, &sel), TG_OK);
  const auto lim = wide_limits(7);
  tg_synthesizer* syn = nullptr;
  ASSERT_EQ(tg_synthesizer_create(7, 8, lim.q_min.data(), lim.q_max.data(), lim.qd_max.data(), nullptr, &syn, err,
                                  sizeof err),
            TG_OK)
      << err;
  double q[7], qd[7], qdd[7], p[3], quat[4], tw[6];
  const double q0[7] = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7}, qd0[7] = {};
  int ok = 0;
  const long n = allocations_in([&] {
    for (int i = 0; i < 1000; ++i) {
      const double key[3] = {0.001 * (i % 50) - 0.02, 0.01, -0.01};
      if (tg_table_select(table, key, sel) < 0) continue;
      tg_selection_reference(sel, 12.0, p, quat, tw, q, qd);
      tg_limit_violation v;
      tg_synthesizer_start(syn, sel, q0, qd0, 0.0, &v);
      ok += tg_synthesizer_evaluate(syn, 1.0, q, qd, qdd) >= 0;
    }
  });
  EXPECT_EQ(n, 0);
  EXPECT_EQ(ok, 1000);
  tg_synthesizer_destroy(syn);
  tg_selection_destroy(sel);
  tg_table_destroy(table);
}
