#include "write_failure.hpp"

#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/database/database.hpp"

namespace tumblegrasp::generator::detail {

namespace {
const std::string kMarker = "write-failed ";
}

std::string write_entry_or_report(const std::string& db, const database::Metadata& meta,
                                  const synthesizer::Entry& entry, const std::string& summary) {
  try {
    database::Writer(db, meta).write(entry);
  } catch (const Error& e) {
    return kMarker + e.what();
  }
  return summary;
}

bool is_write_failure(const std::string& output) {
  return output.rfind(kMarker, 0) == 0;
}

std::string write_failure_message(const std::string& output) {
  return is_write_failure(output) ? output.substr(kMarker.size()) : output;
}

void WriteFailures::record(std::int64_t node, const std::string& message) {
  if (halt_ != 0) return;  // the first failure is the cause; later ones follow from it
  node_ = node;
  message_ = message;
  halt_ = 1;
}

void WriteFailures::attempt(std::int64_t node, const std::function<void()>& write) {
  try {
    write();
  } catch (const Error& e) {
    record(node, e.what());
  }
}

void WriteFailures::raise(const std::string& db) const {
  throw Error(message_ + " (node " + std::to_string(node_) + "); the run stopped at this failed write of " + db +
                  " (not retried: a fresh process cannot help): the nodes still running were stopped, "
                  "every committed entry is kept; free space or make the file writable, then rerun "
                  "the same command to resume",
              ErrorKind::IO);
}

}  // namespace tumblegrasp::generator::detail
