// libFuzzer target on the database loader: arbitrary bytes as a database file must give a
// tumblegrasp::Error or a valid load, never a crash, a sanitizer report, a hang or another
// exception type. Runs everything a controller and `db validate` would: Reader (identity,
// quick_check, metadata), read_entries, load_table, progress, validate.
#include <tumblegrasp/database/database.hpp>

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace {

const std::string& input_path() {
  static const std::string path = [] {
    std::string tmpl = (std::filesystem::temp_directory_path() / "tumblegrasp-fuzz-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) std::abort();
    return tmpl + "/input.tgdb";
  }();
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = input_path();
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) std::remove((path + suffix).c_str());
  if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
    if (size) std::fwrite(data, 1, size, f);
    std::fclose(f);
  } else {
    std::abort();
  }
  using namespace tumblegrasp;
  try {
    const database::Reader r(path, {.busy_timeout_ms = 0});
    (void)r.count();
    const auto table = r.load_table();
    (void)table.size();
    (void)r.progress();
  } catch (const Error&) {
  }
  try {
    (void)database::validate(path);
  } catch (const Error&) {
  }
  return 0;
}
