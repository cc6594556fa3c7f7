#pragma once
// Thin RAII layer over the SQLite C API. Every failure throws tumblegrasp::Error naming the file,
// what was being done and SQLite's message, with an ErrorKind chosen from the result code.

#include "tumblegrasp/core/error.hpp"

#include <sqlite3.h>

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace tumblegrasp::database::detail {

/// ErrorKind for an SQLite result code: corruption and "not a database" are bad data; I/O,
/// full disk, permissions and lock timeouts are I/O errors; a file that cannot be opened is
/// missing input when reading.
ErrorKind error_kind(int rc, bool reading) noexcept;

/// " (<strerror>)" naming the operating system's cause of an I/O-class result code, else "".
std::string os_cause(int rc, int system_errno);

class Connection {
 public:
  enum class Mode { ReadOnly, ReadWriteCreate };
  Connection(const std::string& path, Mode mode, int busy_timeout_ms);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  sqlite3* get() const noexcept { return db_; }
  const std::string& path() const noexcept { return path_; }
  bool reading() const noexcept { return mode_ == Mode::ReadOnly; }

  /// Runs one or more statements without results.
  void exec(const std::string& sql, std::string_view what);
  /// Runs a query with a single integer result.
  std::int64_t query_int(const std::string& sql, std::string_view what);
  /// Throws for result code `rc` while doing `what`.
  [[noreturn]] void fail(int rc, std::string_view what) const;

 private:
  std::string path_;
  Mode mode_;
  sqlite3* db_ = nullptr;
};

class Statement {
 public:
  Statement(Connection& db, const std::string& sql, std::string_view what);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  void bind(int index, std::int64_t value);
  void bind(int index, double value);  // NaN is stored as NULL
  void bind(int index, std::string_view text);
  void bind_blob(int index, std::span<const unsigned char> bytes);
  void bind_null(int index);

  /// Steps once; true if a row is available, false when done.
  bool step();
  void reset();

  int column_type(int index) const noexcept { return sqlite3_column_type(stmt_, index); }
  std::int64_t column_int(int index) const noexcept { return sqlite3_column_int64(stmt_, index); }
  /// NULL reads as NaN.
  double column_double(int index) const noexcept;
  std::string column_text(int index) const;
  std::span<const unsigned char> column_blob(int index) const noexcept;

 private:
  Connection& db_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string what_;
};

/// BEGIN IMMEDIATE (writes) or BEGIN (a consistent read snapshot) ... COMMIT; rolls back if
/// destroyed before commit().
class Transaction {
 public:
  enum class Kind { Write, Read };
  Transaction(Connection& db, std::string_view what, Kind kind = Kind::Write);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Connection& db_;
  std::string what_;
  bool open_ = false;
};

}  // namespace tumblegrasp::database::detail
