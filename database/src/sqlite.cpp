#include "sqlite.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>

namespace tumblegrasp::database::detail {

ErrorKind error_kind(int rc, bool reading) noexcept {
  switch (rc & 0xff) {
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
    case SQLITE_FORMAT:
    case SQLITE_SCHEMA:
    case SQLITE_MISMATCH:
    case SQLITE_CONSTRAINT:
    case SQLITE_TOOBIG:
    case SQLITE_RANGE: return ErrorKind::Data;
    case SQLITE_CANTOPEN: return reading ? ErrorKind::NoInput : ErrorKind::IO;
    case SQLITE_ERROR:
      // Also what SQLite reports for a damaged schema ("malformed database schema").
      return ErrorKind::Data;
    default:  // IOERR, FULL, READONLY, PERM, BUSY, LOCKED, NOMEM, ...
      return ErrorKind::IO;
  }
}

std::string os_cause(int rc, int system_errno) {
  switch (rc & 0xff) {
    case SQLITE_FULL:  // SQLite reports ENOSPC as SQLITE_FULL and records no errno for it
      return " (" + std::string(std::strerror(ENOSPC)) + ")";
    case SQLITE_IOERR:
    case SQLITE_CANTOPEN:
      // The operating system's reason (EFBIG, EROFS, EACCES, EIO, ...): SQLite's own message says
      // "disk I/O error" for all of them. SQLite records the errno for these two codes only.
      if (system_errno != 0) return " (" + std::string(std::strerror(system_errno)) + ")";
      return {};
    default: return {};
  }
}

Connection::Connection(const std::string& path, Mode mode, int busy_timeout_ms) : path_(path), mode_(mode) {
  const int flags = (mode == Mode::ReadOnly ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE) |
                    SQLITE_OPEN_NOMUTEX;
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = (db_ ? std::string(sqlite3_errmsg(db_)) : std::string(sqlite3_errstr(rc))) +
                            (db_ ? os_cause(rc, sqlite3_system_errno(db_)) : std::string());
    sqlite3_close(db_);
    db_ = nullptr;
    throw Error(path + ": cannot open database: " + msg, error_kind(rc, reading()));
  }
  sqlite3_extended_result_codes(db_, 1);
  sqlite3_busy_timeout(db_, busy_timeout_ms);
}

Connection::~Connection() {
  sqlite3_close(db_);
}

void Connection::fail(int rc, std::string_view what) const {
  // SQLite records the errno of some failing calls only (sqlite3_system_errno); otherwise the
  // thread's errno still holds the last failed system call's (successful calls leave it alone).
  const int last_errno = errno;
  const int recorded = sqlite3_system_errno(db_);
  std::string msg = path_ + ": " + std::string(what) + ": " + sqlite3_errmsg(db_);
  if ((rc & 0xff) == SQLITE_BUSY) msg += " (another process held the lock longer than the busy timeout)";
  msg += os_cause(rc, recorded != 0 ? recorded : last_errno);
  throw Error(msg, error_kind(rc, reading()));
}

void Connection::exec(const std::string& sql, std::string_view what) {
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) fail(rc, what);
}

std::int64_t Connection::query_int(const std::string& sql, std::string_view what) {
  Statement s(*this, sql, what);
  if (!s.step()) throw Error(path_ + ": " + std::string(what) + ": no result", ErrorKind::Data);
  return s.column_int(0);
}

Statement::Statement(Connection& db, const std::string& sql, std::string_view what) : db_(db), what_(what) {
  const int rc = sqlite3_prepare_v2(db.get(), sql.c_str(), static_cast<int>(sql.size()), &stmt_, nullptr);
  if (rc != SQLITE_OK) db_.fail(rc, what_);
}

Statement::~Statement() {
  sqlite3_finalize(stmt_);
}

void Statement::bind(int index, std::int64_t value) {
  const int rc = sqlite3_bind_int64(stmt_, index, value);
  if (rc != SQLITE_OK) db_.fail(rc, what_);
}

void Statement::bind(int index, double value) {
  const int rc = std::isnan(value) ? sqlite3_bind_null(stmt_, index) : sqlite3_bind_double(stmt_, index, value);
  if (rc != SQLITE_OK) db_.fail(rc, what_);
}

void Statement::bind(int index, std::string_view text) {
  const int rc = sqlite3_bind_text64(stmt_, index, text.data(), text.size(), SQLITE_TRANSIENT, SQLITE_UTF8);
  if (rc != SQLITE_OK) db_.fail(rc, what_);
}

void Statement::bind_blob(int index, std::span<const unsigned char> bytes) {
  // A zero-length blob must still be a BLOB (not NULL): pass a non-null pointer.
  static const unsigned char empty = 0;
  const int rc =
      sqlite3_bind_blob64(stmt_, index, bytes.empty() ? &empty : bytes.data(), bytes.size(), SQLITE_TRANSIENT);
  if (rc != SQLITE_OK) db_.fail(rc, what_);
}

void Statement::bind_null(int index) {
  const int rc = sqlite3_bind_null(stmt_, index);
  if (rc != SQLITE_OK) db_.fail(rc, what_);
}

bool Statement::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  db_.fail(rc, what_);
}

void Statement::reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

double Statement::column_double(int index) const noexcept {
  if (sqlite3_column_type(stmt_, index) == SQLITE_NULL) return std::numeric_limits<double>::quiet_NaN();
  return sqlite3_column_double(stmt_, index);
}

std::string Statement::column_text(int index) const {
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, index));
  const int n = sqlite3_column_bytes(stmt_, index);
  return p ? std::string(p, static_cast<std::size_t>(n)) : std::string();
}

std::span<const unsigned char> Statement::column_blob(int index) const noexcept {
  const auto* p = static_cast<const unsigned char*>(sqlite3_column_blob(stmt_, index));
  const int n = sqlite3_column_bytes(stmt_, index);
  if (!p || n <= 0) return {};
  return {p, static_cast<std::size_t>(n)};
}

Transaction::Transaction(Connection& db, std::string_view what, Kind kind) : db_(db), what_(what) {
  db_.exec(kind == Kind::Write ? "BEGIN IMMEDIATE" : "BEGIN", what_);
  open_ = true;
}

Transaction::~Transaction() {
  if (open_) sqlite3_exec(db_.get(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::commit() {
  db_.exec("COMMIT", what_);
  open_ = false;
}

}  // namespace tumblegrasp::database::detail
