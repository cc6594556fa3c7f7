#include "tumblegrasp/database/write_target.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include "codec.hpp"
#include "tumblegrasp/core/error.hpp"

namespace tumblegrasp::database {

namespace {

std::string octal_mode(mode_t m) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "%04o", static_cast<unsigned>(m & 07777));
  return buf;
}

// Why `path` (an existing file or directory) cannot be written, or "".
std::string why_not_writable(const std::string& path, const char* what) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return {};
  if ((st.st_mode & (S_IWUSR | S_IWGRP | S_IWOTH)) == 0)
    return path + ": the " + std::string(what) + " is read-only (mode " + octal_mode(st.st_mode) + ", no write bit)";
  struct statvfs fs {};
  if (::statvfs(path.c_str(), &fs) == 0 && (fs.f_flag & ST_RDONLY) != 0)
    return path + ": the " + std::string(what) + " is on a read-only file system";
  if (::access(path.c_str(), W_OK) != 0)
    return path + ": the " + std::string(what) + " is not writable: " + std::strerror(errno);
  return {};
}

std::string directory_of(const std::string& path) {
  const std::filesystem::path p(path);
  return p.has_parent_path() ? p.parent_path().string() : std::string(".");
}

}  // namespace

void check_writable(const std::string& path) {
  std::string why = why_not_writable(path, "database file");
  if (why.empty())
    why = why_not_writable(directory_of(path), "database's directory (SQLite creates its -wal and -shm files there)");
  if (why.empty())
    for (const char* side : {"-wal", "-shm"})
      if (why.empty()) why = why_not_writable(path + side, "database's side file");
  if (!why.empty()) throw Error(why, ErrorKind::IO);
}

std::string lock_path(const std::string& db) {
  return db + ".lock";
}

WriterLock::WriterLock(const std::string& db, const std::string& command) : path_(lock_path(db)) {
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw Error(path_ + ": cannot create the writer lock of " + db + ": " + std::strerror(errno), ErrorKind::IO);
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    std::string holder;
    if (err == EWOULDBLOCK) {
      char buf[512] = {};
      const ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
      holder = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string();
      while (!holder.empty() && (holder.back() == '\n' || holder.back() == '\0')) holder.pop_back();
    }
    ::close(fd_);
    fd_ = -1;
    if (err != EWOULDBLOCK)
      throw Error(path_ + ": cannot lock " + db + " for writing: " + std::strerror(err), ErrorKind::IO);
    throw LockedError(db + ": another process is writing it (" +
                      (holder.empty() ? "holder starting, not yet recorded" : holder) + ", lock " + path_ +
                      "); one writer per database: wait for it to end or stop it, then rerun");
  }
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0) std::strcpy(host, "?");
  const std::string text = std::string(command) + " on host " + host + ", pid " + std::to_string(::getpid()) +
                           ", since " + detail::utc_now_iso8601() + "\n";
  // The record is informational: the lock is the flock, so a failed write only loses the holder's name.
  if (::ftruncate(fd_, 0) == 0) {
    const ssize_t n = ::pwrite(fd_, text.data(), text.size(), 0);
    (void)n;
  }
}

WriterLock::~WriterLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the flock
}

}  // namespace tumblegrasp::database
