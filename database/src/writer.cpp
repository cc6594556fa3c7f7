#include "codec.hpp"
#include "sqlite.hpp"
#include "tumblegrasp/database/database.hpp"
#include "tumblegrasp/database/test_hooks.hpp"

#include <Eigen/Core>

#include <chrono>
#include <filesystem>
#include <thread>

namespace tumblegrasp::database {

namespace sy = synthesizer;

namespace test_hooks {
void (*in_transaction)(Point, std::int64_t) = nullptr;
}

namespace detail {
Progress read_progress(Connection& db, const GridSpec& grid);
}

namespace {

Metadata prepared(Metadata m, const std::string& path) {
  const auto problems = m.grid.problems();
  if (!problems.empty()) throw Error(path + ": cannot create the database: " + problems.front(), ErrorKind::Usage);
  if (m.scenario.signature.empty())
    throw Error(path + ": cannot create the database: the scenario signature is empty", ErrorKind::Usage);
  for (auto& v : m.grid.lower) v += 0.0;  // -0.0 -> +0.0: SQLite REAL does not keep the sign of zero
  for (auto& v : m.grid.upper) v += 0.0;
  if (m.code_version.empty()) m.code_version = code_version();
  m.dependencies.emplace("sqlite", sqlite3_libversion());
  m.dependencies.emplace("eigen", std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) +
                                      "." + std::to_string(EIGEN_MINOR_VERSION));
#if defined(__clang__)
  m.dependencies.emplace("compiler", "clang " __clang_version__);
#elif defined(__GNUC__)
  m.dependencies.emplace("compiler", "gcc " __VERSION__);
#endif
  m.schema_version = kSchemaVersion;
  return m;
}

}  // namespace

namespace detail {

namespace {

// After a failed creation of `path` (a full disk, a file-size limit): removes what SQLite left of the
// new file (a header page, an uncommitted -wal), unless it has become a database meanwhile, so that
// no half-created file poses as a database.
void remove_failed_creation(const std::string& path) {
  bool fresh = false;
  try {
    Connection c(path, Connection::Mode::ReadOnly, 1000);
    check_identity(c, fresh);
  } catch (const Error&) {
    std::error_code ec;
    fresh = std::filesystem::exists(path, ec) && std::filesystem::file_size(path, ec) <= 4096;
  }
  if (!fresh) return;
  std::error_code ec;
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) std::filesystem::remove(path + suffix, ec);
}

std::unique_ptr<Connection> open_existing_or_create(const std::string& path, Metadata& metadata,
                                                    const WriterOptions& options) {
  auto db = std::make_unique<Connection>(path, Connection::Mode::ReadWriteCreate, options.busy_timeout_ms);
  // Identity first, so that nothing is changed in a file that is not ours.
  bool fresh = false;
  check_identity(*db, fresh);
  // Changing the journal mode needs an exclusive lock, and SQLite reports SQLITE_BUSY for it
  // without calling the busy handler (a racing writer may hold a shared lock): retry here until
  // the busy timeout.
  {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(options.busy_timeout_ms);
    while (true) {
      const int rc = sqlite3_exec(db->get(), "PRAGMA journal_mode=WAL", nullptr, nullptr, nullptr);
      if (rc == SQLITE_OK) break;
      if ((rc & 0xff) != SQLITE_BUSY && (rc & 0xff) != SQLITE_LOCKED) db->fail(rc, "switching to WAL");
      if (std::chrono::steady_clock::now() > deadline) db->fail(rc, "switching to WAL");
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    Statement s(*db, "PRAGMA journal_mode", "reading the journal mode");
    if (!s.step() || s.column_text(0) != "wal")
      throw Error(path + ": cannot switch the database to WAL mode (got '" + s.column_text(0) + "')", ErrorKind::IO);
  }
  db->exec("PRAGMA synchronous=FULL", "setting synchronous");
  Transaction tx(*db, "creating the database");
  // Re-check inside the write lock: another process may have created the file meanwhile.
  check_identity(*db, fresh);
  if (fresh) {
    metadata.created_utc = utc_now_iso8601();
    db->exec(schema_sql(), "creating the schema");
    write_metadata(*db, metadata);
  } else {
    Metadata stored = read_metadata(*db);
    check_same_origin(stored, metadata, path, "cannot add entries");
    // An older readable file of the same origin is brought to this version before anything is added.
    if (stored.schema_version < kSchemaVersion) {
      migrate(*db, stored.schema_version);
      stored.schema_version = kSchemaVersion;
    }
    metadata = stored;  // the file's own record (creation time, versions of its creator)
  }
  tx.commit();
  return db;
}

}  // namespace

std::unique_ptr<Connection> open_for_writing(const std::string& path, Metadata& metadata,
                                             const WriterOptions& options) {
  metadata = prepared(metadata, path);
  std::error_code ec;
  const bool existed = std::filesystem::exists(path, ec);
  try {
    return open_existing_or_create(path, metadata, options);
  } catch (const Error&) {
    if (!existed) remove_failed_creation(path);
    throw;
  }
}

}  // namespace detail

Writer::Writer(const std::string& path, const Metadata& metadata, WriterOptions options)
    : path_(path), metadata_(metadata) {
  db_ = detail::open_for_writing(path, metadata_, options);
}

Writer::~Writer() = default;
Writer::Writer(Writer&&) noexcept = default;
Writer& Writer::operator=(Writer&&) noexcept = default;

void Writer::write(const sy::Entry& entry) {
  const auto problems = detail::entry_problems(entry, metadata_.grid);
  if (!problems.empty()) {
    std::string msg = path_ + ": entry grid_index " + std::to_string(entry.grid_index) + " not written:";
    for (const auto& p : problems) msg += "\n  " + p;
    throw Error(msg, ErrorKind::Usage);
  }
  const detail::EncodedEntry row = detail::encode(entry);
  const std::string what = "writing entry grid_index " + std::to_string(entry.grid_index);
  detail::Transaction tx(*db_, what);
  detail::Statement s(*db_, detail::insert_entry_sql(), what);
  detail::bind(s, row);
  s.step();
  if (test_hooks::in_transaction) test_hooks::in_transaction(test_hooks::Point::WriterCommit, entry.grid_index);
  tx.commit();
}

Progress Writer::progress() const {
  return detail::read_progress(*db_, metadata_.grid);
}

void Writer::set_run_state(const std::string& key, const std::string& value) {
  const std::string what = "writing run state '" + key + "'";
  detail::Transaction tx(*db_, what);
  detail::Statement s(*db_, "INSERT OR REPLACE INTO run_state (key, value) VALUES (?, ?)", what);
  s.bind(1, std::string_view(key));
  s.bind(2, std::string_view(value));
  s.step();
  tx.commit();
}

}  // namespace tumblegrasp::database
