#include "codec.hpp"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <limits>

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

void Hasher::f64(double v) noexcept { i64(std::bit_cast<std::int64_t>(v)); }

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
                       std::to_string(rows) + " x " + std::to_string(cols) + " float64 = " +
                       std::to_string(expected));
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
    "approach_t",         "approach_position", "approach_quaternion", "approach_twist", "approach_q",
    "approach_qd",        "tracking_t",        "tracking_position",   "tracking_quaternion",
    "tracking_twist",     "tracking_q",        "tracking_qd",         "rigid_q_start",
    "rigid_qd_start",     "rigid_parameters"};

const char* const kStatsNames[kNumStatsInts] = {
    "solver_iterations",      "approach_solver_status", "approach_iterations", "tracking_solver_status",
    "tracking_iterations",    "rigid_solver_status",    "rigid_iterations",    "ms_starts",
    "ms_feasible_starts",     "ms_best_start",          "ms_distinct_minima",  "ms_best_kind"};

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// Shared rule for the joint dimension: the rigidization plan's rows, else the references' rows.
std::int64_t joints_of(const sy::Entry& e) {
  Eigen::Index nj = e.rigidization.parameters.rows();
  nj = std::max({nj, e.rigidization.q_start.size(), e.rigidization.qd_start.size(), e.approach.q.rows(),
                 e.tracking.q.rows()});
  return nj;
}

}  // namespace

// --- failure_record: one flat JSON object (schemas/database.sql)

namespace {

void put_json_string(std::string& out, const std::string& v) {
  out += '"';
  for (const char c : v) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (u < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", u);
      out += buf;
    } else {
      out += c;  // UTF-8 passes through
    }
  }
  out += '"';
}

void put_json_number(std::string& out, double v) {
  if (std::isnan(v)) out += "null";
  else if (std::isinf(v)) out += v > 0 ? "1e999" : "-1e999";  // JSON has no infinity; strtod reads these back
  else out += num(v);
}

// A strict reader for exactly the object encode_failure_record writes (keys in any order).
class RecordParser {
 public:
  explicit RecordParser(const std::string& text) : s_(text) {}

  bool parse(sy::FailureRecord& r, std::string& error) {
    static constexpr const char* kFields[] = {"phase", "kind", "index", "t", "value", "bound", "solver_status",
                                              "constraint"};
    bool seen[8] = {};
    if (!expect('{')) return fail(error, "expected '{'");
    skip_ws();
    if (peek() == '}') return fail(error, "empty object, expected the fields phase, kind, index, t, value, bound, "
                                          "solver_status, constraint");
    while (true) {
      std::string key;
      skip_ws();
      if (!string(key)) return fail(error, "expected a field name");
      if (!expect(':')) return fail(error, "expected ':' after \"" + key + "\"");
      int f = -1;
      for (int k = 0; k < 8; ++k)
        if (key == kFields[k]) f = k;
      if (f < 0) return fail(error, "unknown field \"" + key + "\"");
      if (seen[f]) return fail(error, "field \"" + key + "\" given twice");
      seen[f] = true;
      skip_ws();
      if (f == 0 || f == 1 || f >= 6) {
        std::string v;
        if (!string(v)) return fail(error, "field \"" + key + "\": expected a string");
        if (f == 0 && !sy::from_string(v, r.phase))
          return fail(error, "field \"phase\": '" + v + "' is not a failure phase");
        if (f == 1 && !sy::from_string(v, r.kind))
          return fail(error, "field \"kind\": '" + v + "' is not a failure kind");
        if (f == 6) r.solver_status = v;
        if (f == 7) r.constraint = v;
      } else {
        double v = 0.0;
        if (!number(v)) return fail(error, "field \"" + key + "\": expected a number or null");
        if (f == 2) {
          if (!(v == std::floor(v) && v >= std::numeric_limits<std::int32_t>::min() &&
                v <= std::numeric_limits<std::int32_t>::max()))
            return fail(error, "field \"index\": " + num(v) + " is not a 32-bit integer");
          r.index = static_cast<std::int32_t>(v);
        } else {
          (f == 3 ? r.t : f == 4 ? r.value : r.bound) = v;
        }
      }
      skip_ws();
      if (peek() == ',') {
        ++i_;
        continue;
      }
      if (!expect('}')) return fail(error, "expected ',' or '}'");
      break;
    }
    skip_ws();
    if (i_ != s_.size()) return fail(error, "text after the object");
    for (int k = 0; k < 8; ++k)
      if (!seen[k]) return fail(error, std::string("field \"") + kFields[k] + "\" is missing");
    return true;
  }

 private:
  char peek() const { return i_ < s_.size() ? s_[i_] : '\0'; }
  void skip_ws() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n' || s_[i_] == '\r')) ++i_;
  }
  bool expect(char c) {
    skip_ws();
    if (peek() != c) return false;
    ++i_;
    return true;
  }
  bool fail(std::string& error, const std::string& what) {
    error = "not a valid record at offset " + std::to_string(i_) + ": " + what;
    return false;
  }
  bool string(std::string& out) {
    if (peek() != '"') return false;
    ++i_;
    while (i_ < s_.size()) {
      const char c = s_[i_++];
      if (c == '"') return true;
      if (static_cast<unsigned char>(c) < 0x20) return false;
      if (c != '\\') {
        out += c;
        continue;
      }
      if (i_ >= s_.size()) return false;
      const char e = s_[i_++];
      switch (e) {
        case '"': case '\\': case '/': out += e; break;
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case 'n': out += '\n'; break;
        case 'r': out += '\r'; break;
        case 't': out += '\t'; break;
        case 'u': {
          if (i_ + 4 > s_.size()) return false;
          unsigned cp = 0;
          for (int k = 0; k < 4; ++k) {
            const char h = s_[i_++];
            cp <<= 4;
            if (h >= '0' && h <= '9') cp |= static_cast<unsigned>(h - '0');
            else if (h >= 'a' && h <= 'f') cp |= static_cast<unsigned>(h - 'a' + 10);
            else if (h >= 'A' && h <= 'F') cp |= static_cast<unsigned>(h - 'A' + 10);
            else return false;
          }
          if (cp >= 0xD800 && cp <= 0xDFFF) return false;  // surrogates: never written
          if (cp < 0x80) {
            out += static_cast<char>(cp);
          } else if (cp < 0x800) {
            out += static_cast<char>(0xC0 | (cp >> 6));
            out += static_cast<char>(0x80 | (cp & 0x3F));
          } else {
            out += static_cast<char>(0xE0 | (cp >> 12));
            out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
            out += static_cast<char>(0x80 | (cp & 0x3F));
          }
          break;
        }
        default: return false;
      }
    }
    return false;
  }
  bool number(double& v) {
    if (s_.compare(i_, 4, "null") == 0) {
      i_ += 4;
      v = std::numeric_limits<double>::quiet_NaN();
      return true;
    }
    const std::size_t b = i_;
    while (i_ < s_.size() && s_[i_] != '\0' && std::strchr("+-0123456789.eE", s_[i_]) != nullptr) ++i_;
    const std::string tok = s_.substr(b, i_ - b);
    if (tok.empty()) return false;
    char* end = nullptr;
    v = std::strtod(tok.c_str(), &end);  // 1e999 -> inf (ERANGE) is intended
    return end == tok.c_str() + tok.size() && !std::isnan(v);
  }

  const std::string& s_;
  std::size_t i_ = 0;
};

}  // namespace

std::string encode_failure_record(const sy::FailureRecord& r) {
  if (r == sy::FailureRecord{}) return "";
  std::string out = "{\"phase\":";
  put_json_string(out, sy::to_string(r.phase));
  out += ",\"kind\":";
  put_json_string(out, sy::to_string(r.kind));
  out += ",\"index\":" + std::to_string(r.index) + ",\"t\":";
  put_json_number(out, r.t);
  out += ",\"value\":";
  put_json_number(out, r.value);
  out += ",\"bound\":";
  put_json_number(out, r.bound);
  out += ",\"solver_status\":";
  put_json_string(out, r.solver_status);
  out += ",\"constraint\":";
  put_json_string(out, r.constraint);
  return out + "}";
}

sy::FailureRecord parse_failure_record(const std::string& text, std::vector<std::string>& problems) {
  sy::FailureRecord r;
  if (text.empty()) return r;
  std::string error;
  if (!RecordParser(text).parse(r, error)) {
    const std::string shown = text.size() > 80 ? text.substr(0, 77) + "..." : text;
    problems.push_back("failure_record: " + error + " (text '" + shown + "')");
    return {};
  }
  return r;
}

const std::string& entry_columns(int schema_version) {
  static const std::string v3 = [] {
    std::string s =
        "grid_index, status, seed, key_dim, key, cost, max_violation, wall_time_s, t_f1, t_f2, t_f3";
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
  for (double v : {e.wall_time_s, e.approach_stats.wall_time_s, e.tracking_stats.wall_time_s,
                   e.rigidization_stats.wall_time_s})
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

sy::Entry decode(const EncodedEntry& r, std::vector<std::string>& problems) {
  sy::Entry e;
  const std::size_t before = problems.size();
  if (r.compute_checksum() != r.checksum) {
    char buf[80];
    std::snprintf(buf, sizeof buf, "checksum: stored %016llx, content hashes to %016llx",
                  static_cast<unsigned long long>(r.checksum),
                  static_cast<unsigned long long>(r.compute_checksum()));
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
  if (problems.size() != before) return e;

  constexpr std::int64_t kMaxDim = 1 << 24;  // far above any real entry; guards against absurd sizes
  auto dim_ok = [&](std::int64_t v, const char* name) {
    if (v < 0 || v > kMaxDim) {
      problems.push_back(std::string(name) + ": " + std::to_string(v) + " is not a valid dimension");
      return false;
    }
    return true;
  };
  if (!(dim_ok(r.key_dim, "key_dim") & dim_ok(r.n_joints, "n_joints") & dim_ok(r.n_approach, "n_approach") &
        dim_ok(r.n_tracking, "n_tracking") & dim_ok(r.n_parameters, "n_parameters")))
    return e;
  auto int32 = [&](std::int64_t v, const char* name) {
    if (v < std::numeric_limits<std::int32_t>::min() || v > std::numeric_limits<std::int32_t>::max())
      problems.push_back(std::string(name) + ": " + std::to_string(v) + " does not fit in 32 bits");
    return static_cast<std::int32_t>(v);
  };

  e.grid_index = r.grid_index;
  if (r.status < 0 || r.status > 4)
    problems.push_back("status: " + std::to_string(r.status) + " is not an EntryStatus (0..4)");
  e.status = static_cast<sy::EntryStatus>(r.status);
  e.seed = static_cast<std::uint64_t>(r.seed);
  unpack(r.key, r.key_dim, 1, e.key, "key", problems);
  e.solver_iterations = int32(r.stats[0], kStatsNames[0]);
  e.approach_stats.solver_status = int32(r.stats[1], kStatsNames[1]);
  e.approach_stats.iterations = int32(r.stats[2], kStatsNames[2]);
  e.tracking_stats.solver_status = int32(r.stats[3], kStatsNames[3]);
  e.tracking_stats.iterations = int32(r.stats[4], kStatsNames[4]);
  e.rigidization_stats.solver_status = int32(r.stats[5], kStatsNames[5]);
  e.rigidization_stats.iterations = int32(r.stats[6], kStatsNames[6]);
  e.multistart.starts = int32(r.stats[7], kStatsNames[7]);
  e.multistart.feasible_starts = int32(r.stats[8], kStatsNames[8]);
  e.multistart.best_start = int32(r.stats[9], kStatsNames[9]);
  e.multistart.distinct_minima = int32(r.stats[10], kStatsNames[10]);
  if (r.stats[11] < -1 || r.stats[11] > 4)
    problems.push_back("ms_best_kind: " + std::to_string(r.stats[11]) + " is not a StartKind (-1..4)");
  e.multistart.best_kind = static_cast<sy::StartKind>(r.stats[11]);
  e.failure = r.failure;
  e.failure_record = parse_failure_record(r.failure_record, problems);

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

  const Eigen::Index nj = r.n_joints;
  sy::SampledReference* refs[2] = {&e.approach, &e.tracking};
  const Eigen::Index ns[2] = {r.n_approach, r.n_tracking};
  for (int p = 0; p < 2; ++p) {
    auto& ref = *refs[p];
    const Eigen::Index n = ns[p];
    const Eigen::Index qrows = n > 0 ? nj : 0;  // empty joint arrays decode as 0 x 0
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
  return e;
}

std::vector<std::string> entry_problems(const sy::Entry& e, const GridSpec& grid) {
  std::vector<std::string> out = sy::find_problems(e, grid.dimensions());
  if (e.grid_index < 0 || e.grid_index >= grid.size()) {
    out.push_back("grid_index: " + std::to_string(e.grid_index) + " is outside the grid [0, " +
                  std::to_string(grid.size()) + ")");
  } else if (static_cast<std::size_t>(e.key.size()) == grid.dimensions() && e.key.allFinite()) {
    const Eigen::VectorXd node = grid.key(e.grid_index);
    for (std::size_t d = 0; d < grid.dimensions(); ++d) {
      const double spacing = grid.counts[d] > 1 ? (grid.upper[d] - grid.lower[d]) / double(grid.counts[d] - 1) : 0.0;
      const double tol = 1e-9 * std::max({spacing, std::abs(grid.lower[d]), std::abs(grid.upper[d])});
      const auto i = static_cast<Eigen::Index>(d);
      if (!(std::abs(e.key(i) - node(i)) <= tol))
        out.push_back("key[" + std::to_string(d) + "] (" + grid.key_spec.names[d] + "): " + num(e.key(i)) +
                      ", expected the grid node value " + num(node(i)) + " of grid_index " +
                      std::to_string(e.grid_index));
    }
  }
  // Shapes must agree with one joint count (rigidization rows), so the row encoding is exact.
  const std::int64_t nj = joints_of(e);
  auto rows_ok = [&](Eigen::Index rows, Eigen::Index size, const char* name) {
    if (rows != nj && size != 0)
      out.push_back(std::string(name) + ": has " + std::to_string(rows) + " rows, expected n_joints = " +
                    std::to_string(nj));
  };
  rows_ok(e.approach.q.rows(), e.approach.q.size(), "approach.q");
  rows_ok(e.approach.qd.rows(), e.approach.qd.size(), "approach.qd");
  rows_ok(e.tracking.q.rows(), e.tracking.q.size(), "tracking.q");
  rows_ok(e.tracking.qd.rows(), e.tracking.qd.size(), "tracking.qd");
  rows_ok(e.rigidization.parameters.rows(), e.rigidization.parameters.size(), "rigidization.parameters");
  if (e.rigidization.q_start.size() != nj || e.rigidization.qd_start.size() != nj)
    out.push_back("rigidization.q_start/qd_start: have " + std::to_string(e.rigidization.q_start.size()) + "/" +
                  std::to_string(e.rigidization.qd_start.size()) + " values, expected n_joints = " +
                  std::to_string(nj));
  const sy::SampledReference* refs[2] = {&e.approach, &e.tracking};
  for (const auto* ref : refs) {
    const Eigen::Index n = ref->t.size();
    if (ref->position_ge.cols() != n || ref->quaternion_ge_wxyz.cols() != n || ref->twist_ge.cols() != n ||
        ref->q.cols() != n || ref->qd.cols() != n) {
      out.push_back(std::string(ref == &e.approach ? "approach" : "tracking") +
                    ": arrays have different sample counts");
    }
  }

  // Status consistency.
  const auto& ms = e.multistart;
  if (ms.starts < 0 || ms.feasible_starts < 0 || ms.feasible_starts > ms.starts)
    out.push_back("multistart: expected 0 <= feasible_starts <= starts, got feasible_starts = " +
                  std::to_string(ms.feasible_starts) + ", starts = " + std::to_string(ms.starts));
  if (ms.best_start < -1 || (ms.best_start >= 0 && ms.best_start >= ms.starts))
    out.push_back("multistart.best_start: " + std::to_string(ms.best_start) + ", expected -1 or in [0, starts = " +
                  std::to_string(ms.starts) + ")");
  if (ms.distinct_minima < 0 || ms.distinct_minima > ms.feasible_starts)
    out.push_back("multistart.distinct_minima: " + std::to_string(ms.distinct_minima) +
                  ", expected in [0, feasible_starts = " + std::to_string(ms.feasible_starts) + "]");
  if ((ms.best_start < 0) != (ms.best_kind == sy::StartKind::None))
    out.push_back(std::string("multistart.best_kind: ") + sy::to_string(ms.best_kind) + " with best_start " +
                  std::to_string(ms.best_start) + ", expected none exactly when best_start is -1");
  {
    const sy::FailureRecord& f = e.failure_record;
    const bool phase_ok = std::string_view(sy::to_string(f.phase)) != "unknown";
    const bool kind_ok = std::string_view(sy::to_string(f.kind)) != "unknown";
    if (!phase_ok || !kind_ok)
      out.push_back(std::string("failure_record: phase ") + std::to_string(static_cast<int>(f.phase)) + ", kind " +
                    std::to_string(static_cast<int>(f.kind)) + ": not a FailurePhase / FailureKind");
    else if ((f.phase == sy::FailurePhase::None) != (f.kind == sy::FailureKind::None))
      out.push_back(std::string("failure_record: phase ") + sy::to_string(f.phase) + " with kind " +
                    sy::to_string(f.kind) + ", expected both none or neither");
    else if (f.phase == sy::FailurePhase::None && !(f == sy::FailureRecord{}))
      out.push_back("failure_record: phase none with fields set, expected an empty record");
    if (f.index < -1) out.push_back("failure_record.index: " + std::to_string(f.index) + ", expected >= -1");
  }
  if (e.solver_iterations < 0 || e.approach_stats.iterations < 0 || e.tracking_stats.iterations < 0 ||
      e.rigidization_stats.iterations < 0)
    out.push_back("iterations: negative iteration count");
  if (sy::is_usable(e.status)) {
    if (!std::isfinite(e.cost))
      out.push_back("cost: " + num(e.cost) + ", a usable entry needs a finite cost");
    if (!(std::isfinite(e.max_constraint_violation) && e.max_constraint_violation >= 0.0))
      out.push_back("max_constraint_violation: " + num(e.max_constraint_violation) +
                    ", a usable entry needs a finite value >= 0");
    if (ms.starts > 0 && (ms.feasible_starts < 1 || ms.best_start < 0))
      out.push_back("multistart: a usable entry from " + std::to_string(ms.starts) +
                    " starts needs feasible_starts >= 1 and best_start >= 0");
    if (!e.failure.empty()) out.push_back("failure: '" + e.failure + "' on a usable entry, expected empty");
    if (!(e.failure_record == sy::FailureRecord{}))
      out.push_back("failure_record: " + sy::describe(e.failure_record) + " on a usable entry, expected empty");
  } else {
    if (ms.feasible_starts != 0)
      out.push_back("multistart.feasible_starts: " + std::to_string(ms.feasible_starts) + " for status " +
                    sy::to_string(e.status) + ", expected 0 (an entry with a feasible start is usable)");
    if (e.status == sy::EntryStatus::NotSolved && ms.starts != 0)
      out.push_back("multistart.starts: " + std::to_string(ms.starts) + " for status NotSolved, expected 0");
  }
  return out;
}

void append_copy_problems(const EncodedEntry& r, const sy::Entry& e, std::vector<std::string>& problems) {
  auto same = [](double copy, double exact) {
    return (std::isnan(copy) && std::isnan(exact)) || copy == exact;  // == also equates -0 and +0
  };
  const std::pair<const char*, std::pair<double, double>> pairs[] = {
      {"cost", {r.cost, e.cost}},
      {"max_violation", {r.max_violation, e.max_constraint_violation}},
      {"wall_time_s", {r.wall_time_s, e.wall_time_s}},  // the copy of run_stats[0]
      {"t_f1", {r.t_f1, e.phases.t_f1}},
      {"t_f2", {r.t_f2, e.phases.t_f2}},
      {"t_f3", {r.t_f3, e.phases.t_f3}}};
  for (const auto& [name, v] : pairs)
    if (!same(v.first, v.second))
      problems.push_back(std::string(name) + ": REAL column " + num(v.first) + " differs from the exact value " +
                         num(v.second) + " in 'scalars'");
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
