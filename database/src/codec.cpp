#include "codec.hpp"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <limits>

#include "tumblegrasp/core/number_text.hpp"

namespace tumblegrasp::database::detail {

namespace sy = synthesizer;

void Hasher::bytes(const void* data, std::size_t n) noexcept {
  // FNV-1a over 64-bit little-endian words (then the tail bytes): 8x faster than per byte, and
  // still every step is a bijection of the state, so any change within one word is detected.
  const auto* p = static_cast<const unsigned char*>(data);
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    std::uint64_t w;
    std::memcpy(&w, p + i, 8);
    if constexpr (std::endian::native == std::endian::big) w = __builtin_bswap64(w);
    h_ ^= w;
    h_ *= 1099511628211ull;
  }
  for (; i < n; ++i) {
    h_ ^= p[i];
    h_ *= 1099511628211ull;
  }
}

void Hasher::i64(std::int64_t v) noexcept {
  unsigned char b[8];
  const auto u = static_cast<std::uint64_t>(v);
  for (int i = 0; i < 8; ++i) b[i] = static_cast<unsigned char>(u >> (8 * i));
  bytes(b, 8);
}

void Hasher::f64(double v) noexcept {
  i64(std::bit_cast<std::int64_t>(v));
}

void Hasher::field(const void* data, std::size_t n) noexcept {
  i64(static_cast<std::int64_t>(n));
  bytes(data, n);
}

namespace {

// --- little-endian float64 arrays

void put_f64(Bytes& out, double v) {
  const auto u = std::bit_cast<std::uint64_t>(v);
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<unsigned char>(u >> (8 * i)));
}

double get_f64(const unsigned char* p) noexcept {
  std::uint64_t u = 0;
  for (int i = 0; i < 8; ++i) u |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return std::bit_cast<double>(u);
}

template <typename M>
Bytes pack(const M& m) {
  Bytes out;
  out.reserve(static_cast<std::size_t>(m.size()) * 8);
  for (Eigen::Index c = 0; c < m.cols(); ++c)
    for (Eigen::Index r = 0; r < m.rows(); ++r) put_f64(out, m(r, c));
  return out;
}

// Unpacks a column-major rows x cols matrix; a size mismatch is reported, not thrown.
template <typename M>
void unpack(const Bytes& b, Eigen::Index rows, Eigen::Index cols, M& out, const char* name,
            std::vector<std::string>& problems) {
  const auto expected = static_cast<std::size_t>(rows * cols) * 8;
  if (rows < 0 || cols < 0 || b.size() != expected) {
    problems.push_back(std::string(name) + ": BLOB has " + std::to_string(b.size()) + " bytes, expected " +
                       std::to_string(rows) + " x " + std::to_string(cols) + " float64 = " + std::to_string(expected));
    return;
  }
  out.resize(rows, cols);
  if constexpr (std::endian::native == std::endian::little) {
    if (expected) std::memcpy(out.data(), b.data(), expected);  // Eigen's storage is column-major too
  } else {
    const unsigned char* p = b.data();
    for (Eigen::Index c = 0; c < cols; ++c)
      for (Eigen::Index r = 0; r < rows; ++r, p += 8) out(r, c) = get_f64(p);
  }
}

const char* const kArrayNames[kNumArrays] = {
    "approach_t",  "approach_position", "approach_quaternion", "approach_twist",      "approach_q",
    "approach_qd", "tracking_t",        "tracking_position",   "tracking_quaternion", "tracking_twist",
    "tracking_q",  "tracking_qd",       "rigid_q_start",       "rigid_qd_start",      "rigid_parameters"};

const char* const kStatsNames[kNumStatsInts] = {
    "solver_iterations",   "approach_solver_status", "approach_iterations", "tracking_solver_status",
    "tracking_iterations", "rigid_solver_status",    "rigid_iterations",    "ms_starts",
    "ms_feasible_starts",  "ms_best_start",          "ms_distinct_minima",  "ms_best_kind"};

}  // namespace

std::string num(double v) {
  return number_text(v, kDigitsExact);
}

std::int64_t joints_of(const sy::Entry& e) {
  Eigen::Index nj = e.rigidization.parameters.rows();
  nj = std::max(
      {nj, e.rigidization.q_start.size(), e.rigidization.qd_start.size(), e.approach.q.rows(), e.tracking.q.rows()});
  return nj;
}

const std::string& entry_columns(int schema_version) {
  static const std::string v3 = [] {
    std::string s = "grid_index, status, seed, key_dim, key, cost, max_violation, wall_time_s, t_f1, t_f2, t_f3";
    for (const char* n : kStatsNames) s += std::string(", ") + n;
    s += ", n_joints, n_approach, n_tracking, n_parameters, scalar_type, byte_order, scalars";
    for (const char* n : kArrayNames) s += std::string(", ") + n;
    s += ", failure, checksum, run_stats, host, run_checksum";
    return s;
  }();
  static const std::string v3_select = v3 + ", NULL AS failure_record";  // version 3 has no such column
  static const std::string current = v3 + ", failure_record";
  return schema_version <= 3 ? v3_select : current;
}

namespace {
constexpr int kNumColumns = 11 + kNumStatsInts + 7 + kNumArrays + 6;
}

const std::string& insert_entry_sql() {
  static const std::string sql = [] {
    std::string s = "INSERT OR REPLACE INTO entry (" + entry_columns() + ") VALUES (";
    for (int i = 0; i < kNumColumns; ++i) s += (i ? ", ?" : "?");
    return s + ")";
  }();
  return sql;
}

std::int64_t EncodedEntry::compute_checksum() const noexcept {
  Hasher h;
  h.i64(grid_index);
  h.i64(status);
  h.i64(seed);
  h.i64(key_dim);
  h.field(key.data(), key.size());
  for (auto v : stats) h.i64(v);
  h.i64(n_joints);
  h.i64(n_approach);
  h.i64(n_tracking);
  h.i64(n_parameters);
  h.text(scalar_type);
  h.text(byte_order);
  h.field(scalars.data(), scalars.size());
  for (const auto& a : arrays) h.field(a.data(), a.size());
  h.text(failure);
  // Only a record that exists is hashed: a row of version 3 (no record) keeps its checksum after
  // the migration, and an empty record is the same content as a missing one.
  if (!failure_record.empty()) h.text(failure_record);
  return static_cast<std::int64_t>(h.value());
}

std::int64_t EncodedEntry::compute_run_checksum() const noexcept {
  Hasher h;
  h.i64(grid_index);  // ties the run statistics to their row
  h.field(run_stats.data(), run_stats.size());
  h.text(host);
  return static_cast<std::int64_t>(h.value());
}

EncodedEntry encode(const sy::Entry& e) {
  EncodedEntry r;
  r.grid_index = e.grid_index;
  r.status = static_cast<std::int64_t>(e.status);
  r.seed = static_cast<std::int64_t>(e.seed);
  r.key_dim = e.key.size();
  r.key = pack(e.key);
  r.cost = e.cost;
  r.max_violation = e.max_constraint_violation;
  r.wall_time_s = e.wall_time_s;
  r.t_f1 = e.phases.t_f1;
  r.t_f2 = e.phases.t_f2;
  r.t_f3 = e.phases.t_f3;
  r.stats = {e.solver_iterations,
             e.approach_stats.solver_status,
             e.approach_stats.iterations,
             e.tracking_stats.solver_status,
             e.tracking_stats.iterations,
             e.rigidization_stats.solver_status,
             e.rigidization_stats.iterations,
             e.multistart.starts,
             e.multistart.feasible_starts,
             e.multistart.best_start,
             e.multistart.distinct_minima,
             static_cast<std::int64_t>(e.multistart.best_kind)};
  r.n_joints = joints_of(e);
  r.n_approach = e.approach.num_samples();
  r.n_tracking = e.tracking.num_samples();
  r.n_parameters = e.rigidization.parameters.cols();
  r.scalar_type = "float64";
  r.byte_order = "little";
  for (double v : {e.cost, e.max_constraint_violation, e.approach_stats.cost, e.approach_stats.max_constraint_violation,
                   e.tracking_stats.cost, e.tracking_stats.max_constraint_violation, e.rigidization_stats.cost,
                   e.rigidization_stats.max_constraint_violation, e.target.mass, e.target.principal_inertia.x(),
                   e.target.principal_inertia.y(), e.target.principal_inertia.z(), e.phases.t_f1, e.phases.t_f2,
                   e.phases.t_f3, e.rigidization.duration})
    put_f64(r.scalars, v);
  const sy::SampledReference* refs[2] = {&e.approach, &e.tracking};
  for (int p = 0; p < 2; ++p) {
    const auto& ref = *refs[p];
    r.arrays[6 * p + 0] = pack(ref.t);
    r.arrays[6 * p + 1] = pack(ref.position_ge);
    r.arrays[6 * p + 2] = pack(ref.quaternion_ge_wxyz);
    r.arrays[6 * p + 3] = pack(ref.twist_ge);
    r.arrays[6 * p + 4] = pack(ref.q);
    r.arrays[6 * p + 5] = pack(ref.qd);
  }
  r.arrays[12] = pack(e.rigidization.q_start);
  r.arrays[13] = pack(e.rigidization.qd_start);
  r.arrays[14] = pack(e.rigidization.parameters);
  r.failure = e.failure;
  r.failure_record = encode_failure_record(e.failure_record);
  r.checksum = r.compute_checksum();
  for (double v :
       {e.wall_time_s, e.approach_stats.wall_time_s, e.tracking_stats.wall_time_s, e.rigidization_stats.wall_time_s})
    put_f64(r.run_stats, v);
  r.host = e.host;
  r.run_checksum = r.compute_run_checksum();
  return r;
}

void bind(Statement& s, const EncodedEntry& r) {
  int i = 1;
  s.bind(i++, r.grid_index);
  s.bind(i++, r.status);
  s.bind(i++, r.seed);
  s.bind(i++, r.key_dim);
  s.bind_blob(i++, r.key);
  for (double v : {r.cost, r.max_violation, r.wall_time_s, r.t_f1, r.t_f2, r.t_f3}) s.bind(i++, v);
  for (auto v : r.stats) s.bind(i++, v);
  for (auto v : {r.n_joints, r.n_approach, r.n_tracking, r.n_parameters}) s.bind(i++, v);
  s.bind(i++, std::string_view(r.scalar_type));
  s.bind(i++, std::string_view(r.byte_order));
  s.bind_blob(i++, r.scalars);
  for (const auto& a : r.arrays) s.bind_blob(i++, a);
  s.bind(i++, std::string_view(r.failure));
  s.bind(i++, r.checksum);
  s.bind_blob(i++, r.run_stats);
  s.bind(i++, std::string_view(r.host));
  s.bind(i++, r.run_checksum);
  if (r.failure_record.empty())
    s.bind_null(i++);
  else
    s.bind(i++, std::string_view(r.failure_record));
}

EncodedEntry read_row(const Statement& s, const std::string& path) {
  EncodedEntry r;
  int i = 0;
  std::string bad;
  auto integer = [&](const char* name) {
    if (s.column_type(i) != SQLITE_INTEGER && bad.empty()) bad = name;
    return s.column_int(i++);
  };
  auto blob = [&](const char* name) {
    if (s.column_type(i) != SQLITE_BLOB && bad.empty()) bad = name;
    const auto b = s.column_blob(i++);
    return Bytes(b.begin(), b.end());
  };
  auto text = [&](const char* name) {
    if (s.column_type(i) != SQLITE_TEXT && bad.empty()) bad = name;
    return s.column_text(i++);
  };
  auto real = [&](const char* name) {
    const int t = s.column_type(i);
    if (t != SQLITE_FLOAT && t != SQLITE_INTEGER && t != SQLITE_NULL && bad.empty()) bad = name;
    return s.column_double(i++);
  };
  r.grid_index = integer("grid_index");
  r.status = integer("status");
  r.seed = integer("seed");
  r.key_dim = integer("key_dim");
  r.key = blob("key");
  r.cost = real("cost");
  r.max_violation = real("max_violation");
  r.wall_time_s = real("wall_time_s");
  r.t_f1 = real("t_f1");
  r.t_f2 = real("t_f2");
  r.t_f3 = real("t_f3");
  for (int k = 0; k < kNumStatsInts; ++k) r.stats[static_cast<std::size_t>(k)] = integer(kStatsNames[k]);
  r.n_joints = integer("n_joints");
  r.n_approach = integer("n_approach");
  r.n_tracking = integer("n_tracking");
  r.n_parameters = integer("n_parameters");
  r.scalar_type = text("scalar_type");
  r.byte_order = text("byte_order");
  r.scalars = blob("scalars");
  for (int k = 0; k < kNumArrays; ++k) r.arrays[static_cast<std::size_t>(k)] = blob(kArrayNames[k]);
  r.failure = text("failure");
  r.checksum = integer("checksum");
  r.run_stats = blob("run_stats");
  r.host = text("host");
  r.run_checksum = integer("run_checksum");
  if (s.column_type(i) == SQLITE_NULL)
    ++i;  // no record
  else
    r.failure_record = text("failure_record");
  if (!bad.empty())
    throw Error(path + ": entry grid_index " + std::to_string(r.grid_index) + ": column '" + bad +
                    "' has the wrong SQL type (corrupt database)",
                ErrorKind::Data);
  return r;
}

namespace {

// The row's two checksums and its scalar encoding; a problem here makes the rest meaningless.
void integrity_problems(const EncodedEntry& r, std::vector<std::string>& problems) {
  if (r.compute_checksum() != r.checksum) {
    char buf[80];
    std::snprintf(buf, sizeof buf, "checksum: stored %016llx, content hashes to %016llx",
                  static_cast<unsigned long long>(r.checksum), static_cast<unsigned long long>(r.compute_checksum()));
    problems.push_back(std::string(buf) + " (the row was altered or corrupted)");
  }
  if (r.compute_run_checksum() != r.run_checksum) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "run_checksum: stored %016llx, run statistics hash to %016llx",
                  static_cast<unsigned long long>(r.run_checksum),
                  static_cast<unsigned long long>(r.compute_run_checksum()));
    problems.push_back(std::string(buf) + " (the row was altered or corrupted)");
  }
  if (r.scalar_type != "float64") problems.push_back("scalar_type: '" + r.scalar_type + "', expected 'float64'");
  if (r.byte_order != "little") problems.push_back("byte_order: '" + r.byte_order + "', expected 'little'");
}

// Each stored dimension in [0, 2^24] (far above any real entry; guards against absurd sizes).
bool dimensions_ok(const EncodedEntry& r, std::vector<std::string>& problems) {
  constexpr std::int64_t kMaxDim = 1 << 24;
  bool ok = true;
  const std::pair<std::int64_t, const char*> dims[] = {{r.key_dim, "key_dim"},
                                                       {r.n_joints, "n_joints"},
                                                       {r.n_approach, "n_approach"},
                                                       {r.n_tracking, "n_tracking"},
                                                       {r.n_parameters, "n_parameters"}};
  for (const auto& [v, name] : dims) {
    if (v < 0 || v > kMaxDim) {
      problems.push_back(std::string(name) + ": " + std::to_string(v) + " is not a valid dimension");
      ok = false;
    }
  }
  return ok;
}

// Stats column `k` as a 32-bit integer; a value out of range is a problem (and is truncated).
std::int32_t stat32(const EncodedEntry& r, int k, std::vector<std::string>& problems) {
  const std::int64_t v = r.stats[static_cast<std::size_t>(k)];
  if (v < std::numeric_limits<std::int32_t>::min() || v > std::numeric_limits<std::int32_t>::max())
    problems.push_back(std::string(kStatsNames[k]) + ": " + std::to_string(v) + " does not fit in 32 bits");
  return static_cast<std::int32_t>(v);
}

// The integer columns (status, seed, the solver and multistart counts), the key and the failure.
void decode_header(const EncodedEntry& r, sy::Entry& e, std::vector<std::string>& problems) {
  e.grid_index = r.grid_index;
  if (r.status < 0 || r.status > 4)
    problems.push_back("status: " + std::to_string(r.status) + " is not an EntryStatus (0..4)");
  e.status = static_cast<sy::EntryStatus>(r.status);
  e.seed = static_cast<std::uint64_t>(r.seed);
  unpack(r.key, r.key_dim, 1, e.key, "key", problems);
  e.solver_iterations = stat32(r, 0, problems);
  e.approach_stats.solver_status = stat32(r, 1, problems);
  e.approach_stats.iterations = stat32(r, 2, problems);
  e.tracking_stats.solver_status = stat32(r, 3, problems);
  e.tracking_stats.iterations = stat32(r, 4, problems);
  e.rigidization_stats.solver_status = stat32(r, 5, problems);
  e.rigidization_stats.iterations = stat32(r, 6, problems);
  e.multistart.starts = stat32(r, 7, problems);
  e.multistart.feasible_starts = stat32(r, 8, problems);
  e.multistart.best_start = stat32(r, 9, problems);
  e.multistart.distinct_minima = stat32(r, 10, problems);
  if (r.stats[11] < -1 || r.stats[11] > 4)
    problems.push_back("ms_best_kind: " + std::to_string(r.stats[11]) + " is not a StartKind (-1..4)");
  e.multistart.best_kind = static_cast<sy::StartKind>(r.stats[11]);
  e.failure = r.failure;
  e.failure_record = parse_failure_record(r.failure_record, problems);
}

// The exact float64 scalars (costs, target, phase times) and the run statistics (wall times, host).
void decode_scalars(const EncodedEntry& r, sy::Entry& e, std::vector<std::string>& problems) {
  if (r.scalars.size() != 8 * kNumScalars) {
    problems.push_back("scalars: BLOB has " + std::to_string(r.scalars.size()) + " bytes, expected " +
                       std::to_string(8 * kNumScalars));
  } else {
    double v[kNumScalars];
    for (int k = 0; k < kNumScalars; ++k) v[k] = get_f64(r.scalars.data() + 8 * k);
    e.cost = v[0];
    e.max_constraint_violation = v[1];
    sy::SolveStats* st[3] = {&e.approach_stats, &e.tracking_stats, &e.rigidization_stats};
    for (int p = 0; p < 3; ++p) {
      st[p]->cost = v[2 + 2 * p];
      st[p]->max_constraint_violation = v[3 + 2 * p];
    }
    e.target.mass = v[8];
    e.target.principal_inertia = Eigen::Vector3d(v[9], v[10], v[11]);
    e.phases = {v[12], v[13], v[14]};
    e.rigidization.duration = v[15];
  }
  if (r.run_stats.size() != 8 * kNumRunScalars) {
    problems.push_back("run_stats: BLOB has " + std::to_string(r.run_stats.size()) + " bytes, expected " +
                       std::to_string(8 * kNumRunScalars));
  } else {
    e.wall_time_s = get_f64(r.run_stats.data());
    e.approach_stats.wall_time_s = get_f64(r.run_stats.data() + 8);
    e.tracking_stats.wall_time_s = get_f64(r.run_stats.data() + 16);
    e.rigidization_stats.wall_time_s = get_f64(r.run_stats.data() + 24);
  }
  e.host = r.host;
}

// The two sampled references and the rigidization plan, shaped by the stored dimensions (empty
// joint arrays of a reference without samples decode as 0 x 0).
void decode_arrays(const EncodedEntry& r, sy::Entry& e, std::vector<std::string>& problems) {
  const Eigen::Index nj = r.n_joints;
  sy::SampledReference* refs[2] = {&e.approach, &e.tracking};
  const Eigen::Index ns[2] = {r.n_approach, r.n_tracking};
  for (int p = 0; p < 2; ++p) {
    auto& ref = *refs[p];
    const Eigen::Index n = ns[p];
    const Eigen::Index qrows = n > 0 ? nj : 0;
    const auto* a = &r.arrays[static_cast<std::size_t>(6 * p)];
    unpack(a[0], n, 1, ref.t, kArrayNames[6 * p + 0], problems);
    unpack(a[1], 3, n, ref.position_ge, kArrayNames[6 * p + 1], problems);
    unpack(a[2], 4, n, ref.quaternion_ge_wxyz, kArrayNames[6 * p + 2], problems);
    unpack(a[3], 6, n, ref.twist_ge, kArrayNames[6 * p + 3], problems);
    if (n > 0 || (a[4].empty() && a[5].empty())) {
      unpack(a[4], qrows, n, ref.q, kArrayNames[6 * p + 4], problems);
      unpack(a[5], qrows, n, ref.qd, kArrayNames[6 * p + 5], problems);
    } else {
      problems.push_back(std::string(kArrayNames[6 * p + 4]) + ": non-empty BLOB for 0 samples");
    }
  }
  unpack(r.arrays[12], nj, 1, e.rigidization.q_start, kArrayNames[12], problems);
  unpack(r.arrays[13], nj, 1, e.rigidization.qd_start, kArrayNames[13], problems);
  unpack(r.arrays[14], r.n_parameters > 0 ? nj : 0, r.n_parameters, e.rigidization.parameters, kArrayNames[14],
         problems);
}

}  // namespace

sy::Entry decode(const EncodedEntry& r, std::vector<std::string>& problems) {
  sy::Entry e;
  const std::size_t before = problems.size();
  integrity_problems(r, problems);
  if (problems.size() != before || !dimensions_ok(r, problems)) return e;
  decode_header(r, e, problems);
  decode_scalars(r, e, problems);
  decode_arrays(r, e, problems);
  return e;
}

std::string utc_now_iso8601() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace tumblegrasp::database::detail
