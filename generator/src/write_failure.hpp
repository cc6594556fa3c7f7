#pragma once
// Failed writes of the generator's output database (ENOSPC, EFBIG, EROFS, EACCES, another
// process's lock past the busy timeout, ...). A worker that cannot write its entry reports that
// instead of dying with it, so the parent neither retries the node in a fresh process (it would
// fail the same way) nor goes on: the running workers are stopped (their nodes stay unplanned); the run then ends with
// an Error(IO) that names the file and the cause. Every entry committed before stays (each is its own transaction), and
// the same command resumes once the cause is removed.

#include <csignal>
#include <cstdint>
#include <functional>
#include <string>

#include "tumblegrasp/database/metadata.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"

namespace tumblegrasp::generator::detail {

/// In a worker: writes `entry` to `db` and returns `summary`; if the write throws, returns the
/// marked failure instead (see is_write_failure).
std::string write_entry_or_report(const std::string& db, const database::Metadata& meta,
                                  const synthesizer::Entry& entry, const std::string& summary);

/// Whether a worker's output is a failed write, and its message.
bool is_write_failure(const std::string& output);
std::string write_failure_message(const std::string& output);

/// The parent's record of the first failed write of a run; halt() goes to PoolOptions::halt.
class WriteFailures {
 public:
  void record(std::int64_t node, const std::string& message);
  /// Runs `write` (a write in the parent); a thrown Error is recorded for `node` instead.
  void attempt(std::int64_t node, const std::function<void()>& write);
  bool failed() const noexcept { return halt_ != 0; }
  const volatile std::sig_atomic_t* halt() const noexcept { return &halt_; }
  /// Throws Error(IO): the first failure's message, what stopped and how to resume.
  [[noreturn]] void raise(const std::string& db) const;

 private:
  volatile std::sig_atomic_t halt_ = 0;
  std::int64_t node_ = -1;
  std::string message_;
};

}  // namespace tumblegrasp::generator::detail
