#include "tumblegrasp/database/metadata.hpp"

#include "codec.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/core/number_text.hpp"
#include "tumblegrasp_database_version.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

namespace tumblegrasp::database {

namespace detail {
extern const char* const kSchemaSql;  // generated from schemas/database.sql
}

const std::string& schema_sql() {
  static const std::string text = detail::kSchemaSql;
  return text;
}

const std::string& code_version() {
  static const std::string v = [] {
    std::string s = TUMBLEGRASP_DATABASE_PROJECT_VERSION;
    const std::string git = TUMBLEGRASP_DATABASE_GIT_DESCRIBE;
    if (!git.empty()) s += " (git " + git + ")";
    return s;
  }();
  return v;
}

std::int64_t GridSpec::size() const noexcept {
  if (counts.empty()) return 0;
  std::int64_t n = 1;
  for (auto c : counts) {
    if (c < 1 || n > (std::int64_t{1} << 62) / c) return 0;
    n *= c;
  }
  return n;
}

Eigen::VectorXd GridSpec::key(std::int64_t index) const {
  const std::int64_t n = size();
  if (index < 0 || index >= n)
    throw Error("grid index " + std::to_string(index) + " is outside the grid [0, " + std::to_string(n) + ")",
                ErrorKind::Usage);
  Eigen::VectorXd k(static_cast<Eigen::Index>(counts.size()));
  for (std::size_t d = counts.size(); d-- > 0;) {
    const std::int64_t i = index % counts[d];
    index /= counts[d];
    const double step = counts[d] > 1 ? (upper[d] - lower[d]) / static_cast<double>(counts[d] - 1) : 0.0;
    // The last node is `upper` exactly, not lower + (count - 1) step with rounding.
    k(static_cast<Eigen::Index>(d)) = (i == counts[d] - 1) ? upper[d] : lower[d] + static_cast<double>(i) * step;
  }
  return k;
}

std::vector<std::string> GridSpec::problems() const {
  std::vector<std::string> out;
  const std::size_t n = counts.size();
  if (n == 0) out.push_back("grid: has no dimensions");
  if (lower.size() != n || upper.size() != n || key_spec.names.size() != n || key_spec.units.size() != n) {
    out.push_back("grid: " + std::to_string(n) + " counts but " + std::to_string(lower.size()) + " lower, " +
                  std::to_string(upper.size()) + " upper, " + std::to_string(key_spec.names.size()) + " names, " +
                  std::to_string(key_spec.units.size()) + " units");
    return out;
  }
  for (std::size_t d = 0; d < n; ++d) {
    const std::string f = "grid dimension " + std::to_string(d) + " (" + key_spec.names[d] + ")";
    if (key_spec.names[d].empty()) out.push_back(f + ": empty name");
    if (!std::isfinite(lower[d]) || !std::isfinite(upper[d]))
      out.push_back(f + ": lower/upper not finite");
    else if (upper[d] < lower[d])
      out.push_back(f + ": upper < lower");
    if (counts[d] < 1)
      out.push_back(f + ": count " + std::to_string(counts[d]) + ", expected >= 1");
    else if (counts[d] == 1 && upper[d] != lower[d])
      out.push_back(f + ": a single node needs upper = lower");
  }
  if (out.empty() && size() == 0) out.push_back("grid: more than 2^62 nodes");
  if (!(max_key_norm > 0.0))
    out.push_back("grid: max_key_norm " + std::to_string(max_key_norm) + ", expected > 0 or infinity");
  return out;
}

bool GridSpec::operator==(const GridSpec& o) const {
  return key_spec.names == o.key_spec.names && key_spec.units == o.key_spec.units && lower == o.lower &&
         upper == o.upper && counts == o.counts && max_key_norm == o.max_key_norm;
}

bool GridSpec::in_range(std::int64_t index) const {
  return !(key(index).norm() > max_key_norm * (1.0 + 1e-9));
}

std::vector<std::int64_t> GridSpec::coordinates(std::int64_t index) const {
  const std::int64_t n = size();
  if (index < 0 || index >= n)
    throw Error("grid index " + std::to_string(index) + " is outside the grid [0, " + std::to_string(n) + ")",
                ErrorKind::Usage);
  std::vector<std::int64_t> c(counts.size());
  for (std::size_t d = counts.size(); d-- > 0;) {
    c[d] = index % counts[d];
    index /= counts[d];
  }
  return c;
}

std::int64_t GridSpec::index(const std::vector<std::int64_t>& c) const {
  if (c.size() != counts.size()) throw Error("grid coordinates: wrong number of dimensions", ErrorKind::Usage);
  std::int64_t i = 0;
  for (std::size_t d = 0; d < counts.size(); ++d) {
    if (c[d] < 0 || c[d] >= counts[d])
      throw Error("grid coordinate " + std::to_string(c[d]) + " of dimension " + std::to_string(d) +
                      " is outside [0, " + std::to_string(counts[d]) + ")",
                  ErrorKind::Usage);
    i = i * counts[d] + c[d];
  }
  return i;
}

std::vector<std::int64_t> GridSpec::neighbours(std::int64_t i) const {
  std::vector<std::int64_t> out;
  std::vector<std::int64_t> c = coordinates(i);
  for (std::size_t d = 0; d < c.size(); ++d)
    for (const std::int64_t step : {-1, 1}) {
      c[d] += step;
      if (c[d] >= 0 && c[d] < counts[d]) out.push_back(index(c));
      c[d] -= step;
    }
  std::sort(out.begin(), out.end());
  return out;
}

std::string format_ranges(const std::vector<std::int64_t>& v) {
  std::string out;
  for (std::size_t i = 0; i < v.size();) {
    std::size_t j = i;
    while (j + 1 < v.size() && v[j + 1] == v[j] + 1) ++j;
    if (!out.empty()) out += ',';
    out += std::to_string(v[i]);
    if (j > i) out += '-' + std::to_string(v[j]);
    i = j + 1;
  }
  return out;
}

namespace detail {

namespace {

std::uint64_t metadata_checksum(const Metadata& m) {
  Hasher h;
  h.text(m.scenario.text);
  h.text(m.scenario.source);
  h.text(m.scenario.signature);
  h.text(m.code_version);
  h.text(m.created_utc);
  h.i64(static_cast<std::int64_t>(m.global_seed));
  for (const auto& [path, text] : m.scenario.files) {
    h.text(path);
    h.text(text);
  }
  for (std::size_t d = 0; d < m.grid.dimensions(); ++d) {
    h.text(m.grid.key_spec.names[d]);
    h.text(m.grid.key_spec.units[d]);
    h.f64(m.grid.lower[d]);
    h.f64(m.grid.upper[d]);
    h.i64(m.grid.counts[d]);
  }
  h.f64(m.grid.max_key_norm);
  for (const auto& [name, version] : m.dependencies) {
    h.text(name);
    h.text(version);
  }
  return h.value();
}

std::string hex(std::uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016" PRIx64, v);
  return buf;
}

}  // namespace

void check_identity(Connection& db, bool& fresh) {
  const std::string& path = db.path();
  // One statement, so one snapshot: another process may be creating the file right now.
  Statement s(db,
              "SELECT (SELECT application_id FROM pragma_application_id()), (SELECT user_version FROM "
              "pragma_user_version()), (SELECT count(*) FROM sqlite_schema)",
              "reading the application id and schema version");
  if (!s.step()) throw Error(path + ": cannot read the database header", ErrorKind::Data);
  const auto app = static_cast<std::int32_t>(s.column_int(0));
  const auto version = s.column_int(1);
  const auto tables = s.column_int(2);
  fresh = false;
  if (app == 0 && version == 0) {
    if (tables == 0) {
      fresh = true;
      return;
    }
    throw Error(path +
                    ": not a tumblegrasp database (an SQLite database with application_id 0 and tables of "
                    "its own)",
                ErrorKind::Data);
  }
  if (app != kApplicationId) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "not a tumblegrasp database (application_id 0x%08x, expected 0x%08x 'TGDB')",
                  static_cast<unsigned>(app), static_cast<unsigned>(kApplicationId));
    throw Error(path + ": " + buf, ErrorKind::Data);
  }
  if (version > kSchemaVersion)
    throw Error(path + ": schema version " + std::to_string(version) + " is newer than this build supports (" +
                    std::to_string(kSchemaVersion) + "); use a newer tumblegrasp",
                ErrorKind::Data);
  if (version == 1 || version == 2)
    throw Error(path + ": schema version " + std::to_string(version) + " is older than this build reads (" +
                    std::to_string(kOldestSchemaVersion) + "-" + std::to_string(kSchemaVersion) +
                    (version == 1 ? "): version 2 keeps the wall times apart from the content checksum"
                                  : "): version 3 adds the winning start's kind, the failure reason and the grid's "
                                    "tumble-rate limit") +
                    "; re-plan the database with this build",
                ErrorKind::Data);
  if (version < 1)
    throw Error(path + ": schema version " + std::to_string(version) + " is not valid (expected " +
                    std::to_string(kSchemaVersion) + ")",
                ErrorKind::Data);
}

void migrate(Connection& db, int from_version) {
  if (from_version >= kSchemaVersion) return;
  if (from_version != 3)
    throw Error(db.path() + ": cannot migrate schema version " + std::to_string(from_version) + " to " +
                    std::to_string(kSchemaVersion),
                ErrorKind::Data);
  // Version 4: the structured failure record, NULL (none) in every existing row, whose checksum
  // does not cover a missing record (codec.cpp), so every row stays valid.
  db.exec("ALTER TABLE entry ADD COLUMN failure_record TEXT; PRAGMA user_version = 4;",
          "migrating schema version 3 to 4");
}

void write_metadata(Connection& db, const Metadata& m) {
  {
    Statement s(db, "INSERT INTO meta (key, value) VALUES (?, ?)", "writing the metadata");
    const std::pair<const char*, std::string> rows[] = {{"scenario.text", m.scenario.text},
                                                        {"scenario.source", m.scenario.source},
                                                        {"scenario.signature", m.scenario.signature},
                                                        {"code_version", m.code_version},
                                                        {"created_utc", m.created_utc},
                                                        {"global_seed", std::to_string(m.global_seed)},
                                                        {"grid.max_key_norm", num(m.grid.max_key_norm)},
                                                        {"checksum", hex(metadata_checksum(m))}};
    for (const auto& [k, v] : rows) {
      s.bind(1, std::string_view(k));
      s.bind(2, std::string_view(v));
      s.step();
      s.reset();
    }
  }
  {
    Statement s(db, "INSERT INTO scenario_file (path, content) VALUES (?, ?)", "writing the scenario files");
    for (const auto& [path, text] : m.scenario.files) {
      s.bind(1, std::string_view(path));
      s.bind(2, std::string_view(text));
      s.step();
      s.reset();
    }
  }
  {
    Statement s(db, "INSERT INTO grid_dimension (dim, name, unit, lower, upper, count) VALUES (?, ?, ?, ?, ?, ?)",
                "writing the grid");
    for (std::size_t d = 0; d < m.grid.dimensions(); ++d) {
      s.bind(1, static_cast<std::int64_t>(d));
      s.bind(2, std::string_view(m.grid.key_spec.names[d]));
      s.bind(3, std::string_view(m.grid.key_spec.units[d]));
      s.bind(4, m.grid.lower[d]);
      s.bind(5, m.grid.upper[d]);
      s.bind(6, m.grid.counts[d]);
      s.step();
      s.reset();
    }
  }
  {
    Statement s(db, "INSERT INTO dependency (name, version) VALUES (?, ?)", "writing the dependency versions");
    for (const auto& [name, version] : m.dependencies) {
      s.bind(1, std::string_view(name));
      s.bind(2, std::string_view(version));
      s.step();
      s.reset();
    }
  }
}

Metadata read_metadata(Connection& db) {
  const std::string& path = db.path();
  Metadata m;
  m.schema_version = static_cast<int>(db.query_int("PRAGMA user_version", "reading the schema version"));
  std::map<std::string, std::string> kv;
  {
    Statement s(db, "SELECT key, value FROM meta", "reading the metadata");
    while (s.step()) kv[s.column_text(0)] = s.column_text(1);
  }
  auto get = [&](const char* key) -> std::string {
    const auto it = kv.find(key);
    if (it == kv.end())
      throw Error(path + ": metadata: key '" + std::string(key) + "' is missing (corrupt database)", ErrorKind::Data);
    return it->second;
  };
  m.scenario.text = get("scenario.text");
  m.scenario.source = get("scenario.source");
  m.scenario.signature = get("scenario.signature");
  m.code_version = get("code_version");
  m.created_utc = get("created_utc");
  {
    const std::string seed = get("global_seed");
    char* end = nullptr;
    errno = 0;
    m.global_seed = std::strtoull(seed.c_str(), &end, 10);
    if (seed.empty() || errno != 0 || *end != '\0' || seed[0] == '-')
      throw Error(path + ": metadata: global_seed '" + seed + "' is not an unsigned integer", ErrorKind::Data);
  }
  {
    const std::string v = get("grid.max_key_norm");
    char* end = nullptr;
    m.grid.max_key_norm = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || std::isnan(m.grid.max_key_norm) || !(m.grid.max_key_norm > 0.0))
      throw Error(path + ": metadata: grid.max_key_norm '" + v + "' is not a positive number or inf", ErrorKind::Data);
  }
  const std::string stored_checksum = get("checksum");
  {
    Statement s(db, "SELECT path, content FROM scenario_file", "reading the scenario files");
    while (s.step()) m.scenario.files[s.column_text(0)] = s.column_text(1);
  }
  {
    Statement s(db, "SELECT dim, name, unit, lower, upper, count FROM grid_dimension ORDER BY dim", "reading the grid");
    std::int64_t expected_dim = 0;
    m.grid.key_spec.names.clear();
    m.grid.key_spec.units.clear();
    while (s.step()) {
      if (s.column_int(0) != expected_dim++)
        throw Error(path + ": grid_dimension: dimensions are not numbered 0, 1, ... (corrupt database)",
                    ErrorKind::Data);
      m.grid.key_spec.names.push_back(s.column_text(1));
      m.grid.key_spec.units.push_back(s.column_text(2));
      m.grid.lower.push_back(s.column_double(3));
      m.grid.upper.push_back(s.column_double(4));
      m.grid.counts.push_back(s.column_int(5));
    }
  }
  {
    Statement s(db, "SELECT name, version FROM dependency", "reading the dependency versions");
    while (s.step()) m.dependencies[s.column_text(0)] = s.column_text(1);
  }
  const std::string actual = hex(metadata_checksum(m));
  if (actual != stored_checksum)
    throw Error(path + ": metadata: checksum mismatch (stored " + stored_checksum + ", content hashes to " + actual +
                    "): the scenario, grid or version records were altered or corrupted",
                ErrorKind::Data);
  const auto problems = m.grid.problems();
  if (!problems.empty()) throw Error(path + ": " + problems.front() + " (corrupt database)", ErrorKind::Data);
  return m;
}

void check_same_origin(const Metadata& stored, const Metadata& expected, const std::string& path,
                       const std::string& what) {
  if (stored.scenario.signature != expected.scenario.signature)
    throw Error(path + ": " + what + ": made for another scenario (signature " + stored.scenario.signature +
                    ", expected " + expected.scenario.signature + ")",
                ErrorKind::Data);
  if (!(stored.grid == expected.grid))
    throw Error(path + ": " + what + ": made for another grid than the expected one", ErrorKind::Data);
  // Readable versions (kOldestSchemaVersion..kSchemaVersion) go together: rows are decoded and
  // written in the current encoding, and a writer migrates its file first.
  auto readable = [](int v) { return v >= kOldestSchemaVersion && v <= kSchemaVersion; };
  if (stored.schema_version != expected.schema_version &&
      !(readable(stored.schema_version) && readable(expected.schema_version)))
    throw Error(path + ": " + what + ": schema version " + std::to_string(stored.schema_version) + ", expected " +
                    std::to_string(expected.schema_version),
                ErrorKind::Data);
}

}  // namespace detail
}  // namespace tumblegrasp::database
