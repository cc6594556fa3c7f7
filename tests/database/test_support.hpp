#pragma once
// Helpers of the database tests: temporary directories, bitwise entry comparison, file surgery.

#include "../common/temp_dir.hpp"
#include "entry_factory.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace tumblegrasp::database::testing {

/// A fresh directory under the system temp dir, removed at destruction.
class TempDir : public tumblegrasp::test::TempDir {
 public:
  TempDir() : tumblegrasp::test::TempDir("tumblegrasp-db") {}
};

template <typename M>
::testing::AssertionResult same_bits(const M& a, const M& b, const char* what) {
  if (a.rows() != b.rows() || a.cols() != b.cols())
    return ::testing::AssertionFailure() << what << ": shape " << a.rows() << "x" << a.cols() << " vs " << b.rows()
                                         << "x" << b.cols();
  if (a.size() && std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) != 0)
    return ::testing::AssertionFailure() << what << ": values differ bitwise";
  return ::testing::AssertionSuccess();
}

inline bool same_double(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

/// Every field of two entries, doubles compared by their bits.
inline ::testing::AssertionResult bit_identical(const sy::Entry& a, const sy::Entry& b) {
  using ::testing::AssertionFailure;
  if (a.grid_index != b.grid_index) return AssertionFailure() << "grid_index";
  if (a.status != b.status) return AssertionFailure() << "status";
  if (a.seed != b.seed) return AssertionFailure() << "seed";
  if (a.solver_iterations != b.solver_iterations) return AssertionFailure() << "solver_iterations";
  if (a.host != b.host) return AssertionFailure() << "host";
  const double da[] = {
      a.cost,        a.max_constraint_violation, a.wall_time_s, a.target.mass, a.phases.t_f1, a.phases.t_f2,
      a.phases.t_f3, a.rigidization.duration};
  const double db[] = {
      b.cost,        b.max_constraint_violation, b.wall_time_s, b.target.mass, b.phases.t_f1, b.phases.t_f2,
      b.phases.t_f3, b.rigidization.duration};
  for (int i = 0; i < 8; ++i)
    if (!same_double(da[i], db[i])) return AssertionFailure() << "scalar field " << i;
  const sy::SolveStats* sa[] = {&a.approach_stats, &a.tracking_stats, &a.rigidization_stats};
  const sy::SolveStats* sb[] = {&b.approach_stats, &b.tracking_stats, &b.rigidization_stats};
  for (int p = 0; p < 3; ++p)
    if (sa[p]->solver_status != sb[p]->solver_status || sa[p]->iterations != sb[p]->iterations ||
        !same_double(sa[p]->cost, sb[p]->cost) ||
        !same_double(sa[p]->max_constraint_violation, sb[p]->max_constraint_violation) ||
        !same_double(sa[p]->wall_time_s, sb[p]->wall_time_s))
      return AssertionFailure() << "solve stats of phase " << p;
  if (std::memcmp(&a.multistart, &b.multistart, sizeof a.multistart) != 0) return AssertionFailure() << "multistart";
  if (a.failure != b.failure) return AssertionFailure() << "failure: '" << a.failure << "' vs '" << b.failure << "'";
  {
    const sy::FailureRecord &fa = a.failure_record, &fb = b.failure_record;
    if (fa.phase != fb.phase || fa.kind != fb.kind || fa.index != fb.index || !same_double(fa.t, fb.t) ||
        !same_double(fa.value, fb.value) || !same_double(fa.bound, fb.bound) || fa.solver_status != fb.solver_status ||
        fa.constraint != fb.constraint)
      return AssertionFailure() << "failure_record: " << sy::describe(fa) << " vs " << sy::describe(fb);
  }
  for (auto r :
       {same_bits(a.key, b.key, "key"), same_bits(a.target.principal_inertia, b.target.principal_inertia, "inertia"),
        same_bits(a.approach.t, b.approach.t, "approach.t"),
        same_bits(a.approach.position_ge, b.approach.position_ge, "approach.position_ge"),
        same_bits(a.approach.quaternion_ge_wxyz, b.approach.quaternion_ge_wxyz, "approach.quaternion"),
        same_bits(a.approach.twist_ge, b.approach.twist_ge, "approach.twist"),
        same_bits(a.approach.q, b.approach.q, "approach.q"), same_bits(a.approach.qd, b.approach.qd, "approach.qd"),
        same_bits(a.tracking.t, b.tracking.t, "tracking.t"),
        same_bits(a.tracking.position_ge, b.tracking.position_ge, "tracking.position_ge"),
        same_bits(a.tracking.quaternion_ge_wxyz, b.tracking.quaternion_ge_wxyz, "tracking.quaternion"),
        same_bits(a.tracking.twist_ge, b.tracking.twist_ge, "tracking.twist"),
        same_bits(a.tracking.q, b.tracking.q, "tracking.q"), same_bits(a.tracking.qd, b.tracking.qd, "tracking.qd"),
        same_bits(a.rigidization.q_start, b.rigidization.q_start, "rigidization.q_start"),
        same_bits(a.rigidization.qd_start, b.rigidization.qd_start, "rigidization.qd_start"),
        same_bits(a.rigidization.parameters, b.rigidization.parameters, "rigidization.parameters")})
    if (!r) return r;
  return ::testing::AssertionSuccess();
}

inline std::vector<char> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(in), {});
}

inline void write_bytes(const std::string& path, const std::vector<char>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

/// Expects `f` to throw tumblegrasp::Error of `kind` whose message contains `needle`.
template <typename F>
void expect_error(F&& f, ErrorKind kind, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no error thrown; expected one containing '" << needle << "'";
  } catch (const Error& e) {
    EXPECT_EQ(static_cast<int>(e.kind()), static_cast<int>(kind)) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

/// A database with every grid node of test_grid(n): usable entries, except every 7th node
/// Infeasible and every 11th missing. Returns the entries written.
inline std::vector<sy::Entry> fill_database(const std::string& path, const Metadata& meta, std::uint64_t seed = 1,
                                            int samples = 16) {
  std::mt19937_64 rng(seed);
  Writer w(path, meta);
  std::vector<sy::Entry> written;
  for (std::int64_t i = 0; i < meta.grid.size(); ++i) {
    if (i % 11 == 5) continue;
    sy::Entry e = (i % 7 == 3) ? make_failed_entry(meta.grid, i, sy::EntryStatus::Infeasible, rng())
                               : make_entry(meta.grid, i, rng, samples);
    w.write(e);
    written.push_back(std::move(e));
  }
  return written;
}

/// Runs one SQL statement on the file at `path` (file surgery behind the library's back); a
/// failing statement fails the test with SQLite's message.
inline void sql(const std::string& path, const std::string& statement) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  const int rc = sqlite3_exec(db, statement.c_str(), nullptr, nullptr, &err);
  EXPECT_EQ(rc, SQLITE_OK) << statement << ": " << (err ? err : "");
  sqlite3_free(err);
  sqlite3_close(db);
}

}  // namespace tumblegrasp::database::testing
