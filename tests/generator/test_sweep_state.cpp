// The neighbour sweep's state (run_state 'sweep.state') and its frontier rule: the state survives a
// round trip bit for bit, malformed text is refused naming the field, only an improvement above the
// frontier tolerance moves the frontier, and the sweep's live status counts usable and improved
// nodes (it said "0 usable" while a sweep ran).
#include <gtest/gtest.h>

#include <cmath>

#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/generator/generate.hpp"
#include "tumblegrasp/generator/sweep_state.hpp"

namespace tumblegrasp::generator {
namespace {

namespace sy = synthesizer;

TEST(SweepState, RoundTripsEveryField) {
  SweepState s;
  s.sweep = 2;
  s.snapshot_fingerprint = "fnv1a64:0123456789abcdef";
  s.worst_gain = 0.1 + 1e-17;  // not exact in decimal: %.17g must keep every bit
  s.frontier = {1, 3, 4};
  s.done = {4};
  s.moved = {};
  const std::string text = encode_sweep_state(s);
  const std::optional<SweepState> back = decode_sweep_state(text);
  ASSERT_TRUE(back.has_value()) << text;
  EXPECT_EQ(*back, s) << text;
  SweepState inf = s;
  inf.worst_gain = INFINITY;  // an unusable entry made usable
  EXPECT_EQ(*decode_sweep_state(encode_sweep_state(inf)), inf);
  EXPECT_FALSE(decode_sweep_state("").has_value()) << "no sweep in progress";
}

TEST(SweepState, MalformedTextIsRefusedNamingTheField) {
  const std::string good = "sweep=2;snapshot=x;worst=0;frontier=1,3;done=;moved=";
  ASSERT_TRUE(decode_sweep_state(good).has_value());
  const std::pair<std::string, std::string> cases[] = {
      {"sweep=0;snapshot=x;worst=0;frontier=;done=;moved=", "field 'sweep'"},
      {"sweep=two;snapshot=x;worst=0;frontier=;done=;moved=", "field 'sweep'"},
      {"sweep=2;snapshot=x;worst=nan;frontier=;done=;moved=", "field 'worst'"},
      {"sweep=2;snapshot=x;worst=0;frontier=1,,3;done=;moved=", "field 'frontier'"},
      {"sweep=2;snapshot=x;worst=0;frontier=1;done=-4;moved=", "field 'done'"},
      {"sweep=2;snapshot=x;worst=0;frontier=1;done=4", "field 'moved'"},
      {"garbage", "key=value"},
  };
  for (const auto& [text, needle] : cases) {
    try {
      (void)decode_sweep_state(text);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::Data) << text;
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << text << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find("sweep.state"), std::string::npos) << e.what();
    }
  }
}

TEST(SweepState, OnlyAnImprovementAboveTheToleranceMovesTheFrontier) {
  const double tol = GenerateOptions{}.sweep_frontier_tolerance;
  EXPECT_EQ(tol, 1e-6) << "the documented default (docs/generator.md)";
  EXPECT_FALSE(moves_frontier(1e-11, tol)) << "a re-solve that moved the cost by 1e-11 is not progress";
  EXPECT_FALSE(moves_frontier(1e-6, tol)) << "above, not at, the tolerance";
  EXPECT_FALSE(moves_frontier(0.0, tol));
  EXPECT_TRUE(moves_frontier(2e-6, tol));
  EXPECT_TRUE(moves_frontier(INFINITY, tol)) << "an unusable entry made usable always moves";
  EXPECT_TRUE(moves_frontier(1e-11, 0.0)) << "tolerance 0: every improvement";
}

TEST(SweepState, TheSweepStatusCountsUsableAndImprovedNodes) {
  RunStatus st;
  count_sweep_node(st, sy::EntryStatus::Optimal, false, false);     // kept, usable
  count_sweep_node(st, sy::EntryStatus::Optimal, true, false);      // improved
  count_sweep_node(st, sy::EntryStatus::Infeasible, false, false);  // kept, not usable
  count_sweep_node(st, sy::EntryStatus::Optimal, false, true);      // the worker failed: entry kept
  EXPECT_EQ(st.finished, 4);
  EXPECT_EQ(st.usable, 2);
  EXPECT_EQ(st.improved, 1);
  EXPECT_EQ(st.failed, 1);
}

}  // namespace
}  // namespace tumblegrasp::generator
