#pragma once
/// \file
/// Checks and locks around a database that a command is about to write.
///
/// - check_writable(path): refuses, before any work starts, a target that cannot take writes: a
///   file or directory whose mode has no write bit, a file system mounted read-only (statvfs
///   ST_RDONLY), or one access(W_OK) refuses. The mode bits are checked explicitly because they do
///   not stop root, whose writes would otherwise go on until a later, less clear failure.
/// - WriterLock: one writing command per database. An exclusive flock(2) on the side file
///   `<db>.lock`, which holds the holder's host, pid and start time (UTC) as text. The lock belongs
///   to the open file description: the kernel releases it when the holder exits or is killed
///   (SIGKILL included), so a leftover `.lock` file is not a stale lock; forked workers share the
///   description and die with their parent. Readers take no part (they open the database only).
///   On NFS, flock is emulated with fcntl byte-range locks and works only where the NFS lock
///   service (lockd / NFSv4 locking) does: docs/cluster.md.

#include <string>

#include "tumblegrasp/core/error.hpp"

namespace tumblegrasp::database {

/// Another process holds the database's writer lock. An Error(IO) for callers that map kinds; the
/// CLI gives it its own exit code, 75 (EX_TEMPFAIL: try again when the holder is done).
class LockedError : public Error {
 public:
  explicit LockedError(const std::string& message) : Error(message, ErrorKind::IO) {}
};

/// Throws Error(IO) naming `path` and why it cannot be written (read-only mode bits of the file or
/// of its directory, a read-only file system, access(W_OK) refused). A missing file is fine if its
/// directory can take a new file; a missing directory is left to the writer's own error.
void check_writable(const std::string& path);

class WriterLock {
 public:
  /// Takes the lock of database `db` for `command` (e.g. "generate"), without waiting. Throws
  /// LockedError naming the holder (host, pid, since) if another process holds it, Error(IO) if the
  /// lock file cannot be created (naming it and the cause).
  WriterLock(const std::string& db, const std::string& command);
  ~WriterLock();
  WriterLock(const WriterLock&) = delete;
  WriterLock& operator=(const WriterLock&) = delete;

  const std::string& path() const noexcept { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
};

/// The lock file of database `db`: `<db>.lock`.
std::string lock_path(const std::string& db);

}  // namespace tumblegrasp::database
