// RealtimeSanitizer proof (clang >= 20, -fsanitize=realtime): the hot calls run inside a
// [[clang::nonblocking]] function, so any malloc/free, lock or blocking system call reached from them,
// in our code, Eigen or the standard library, aborts the process with a stack trace. A self-check
// first confirms that the sanitizer is active (an allocation in a nonblocking scope must abort).
#include "test_support.hpp"

#include <sanitizer/rtsan_interface.h>
#include <cstdio>
#include <cstring>

using namespace tumblegrasp::synthesizer;
using namespace tumblegrasp::synthesizer::testing;

namespace {

struct Loop {
  const Table* grid;
  const Table* scattered;
  Selection* s1;
  Selection* s2;
  RigidizationSynthesizer* synth;
  RigidizationInput* in;
  JointState* out;
  ReferenceSample* ref;
};

int hot(Loop& L, int i) [[clang::nonblocking]] {
  const double key[3] = {0.001 * (i % 70) - 0.035, 0.0005 * (i % 13), -0.01};
  int ok = 0;
  for (Selection* s : {L.s1, L.s2}) {
    const Table& t = (s == L.s1) ? *L.grid : *L.scattered;
    if (!is_ok(t.select(key, *s))) continue;
    ok += is_ok(s->entry->reference(0.01 * i, *L.ref));
    for (int j = 0; j < L.in->q0m.size(); ++j) {
      L.in->q0m(j) = s->plan().q_start(j) + 0.001 * (i % 11);
      L.in->qd0m(j) = s->plan().qd_start(j);
    }
    L.in->t_ri = 18.5;
    ok += L.synth->start(s->plan(), *L.in) != Result::ErrorInvalidInput;
    ok += is_ok(L.synth->evaluate(18.5 + 0.003 * i, *L.out));
  }
  return ok;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::strcmp(argv[1], "--self-check") == 0) {
    // Expected to abort: RTSan must report this allocation inside a real-time scope.
#pragma clang diagnostic push
#pragma clang diagnostic ignored "-Wfunction-effects"
    auto f = []() [[clang::nonblocking]] { return new std::vector<double>(16); };
#pragma clang diagnostic pop
    return f()->size() == 16 ? 0 : 1;
  }
  std::vector<Entry> g, sc;
  for (const auto& k : grid_keys(8, 8, 8, -0.035, 0.035)) g.push_back(make_entry(k));
  for (int i = 0; i < 300; ++i) sc.push_back(make_entry(Eigen::Vector3d(0.0002 * i - 0.03, 0.0001 * (i % 37), 0.0)));
  TableOptions blend;
  blend.blend = BlendMode::Multilinear;
  const Table grid(KeySpec{}, std::move(g), blend), scattered(KeySpec{}, std::move(sc));
  RigidizationConfig c;
  c.num_joints = 7;
  c.max_parameters = 8;
  c.limits = wide_limits(7);
  RigidizationSynthesizer synth(c);
  Selection s1 = grid.make_selection(), s2 = scattered.make_selection();
  RigidizationInput in = synth.make_input();
  JointState out = synth.make_output();
  ReferenceSample ref = make_reference_sample(7);
  Loop L{&grid, &scattered, &s1, &s2, &synth, &in, &out, &ref};
  long ok = 0;
  for (int i = 0; i < 5000; ++i) ok += hot(L, i);
  std::printf("rtsan_driver: %ld successful hot calls, no real-time violation\n", ok);
  return ok > 0 ? 0 : 1;
}
