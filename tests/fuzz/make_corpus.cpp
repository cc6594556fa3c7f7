// Writes the seed corpus of the loader fuzzer: small valid databases (rollback journal with
// 512-byte pages, as `db export` leaves them, and WAL mode as the writer leaves them) holding
// usable, failed and placeholder entries. Usage: database_fuzz_corpus <dir>
#include <sqlite3.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include "../database/entry_factory.hpp"

using namespace tumblegrasp::database;
using namespace tumblegrasp::database::testing;

namespace {

void fill(const std::string& path, std::uint64_t seed) {
  const Metadata meta = test_metadata("fnv1a64:0123456789abcdef", 2);
  std::mt19937_64 rng(seed);
  Writer w(path, meta);
  w.write(make_entry(meta.grid, 0, rng, 3, 2, 2));
  w.write(make_entry(meta.grid, 5, rng, 2, 2, 1));
  w.write(make_failed_entry(meta.grid, 3, tumblegrasp::synthesizer::EntryStatus::Infeasible, rng()));
}

bool compact(const std::string& path) {
  sqlite3* db = nullptr;
  if (sqlite3_open(path.c_str(), &db) != SQLITE_OK) return false;
  const int rc =
      sqlite3_exec(db, "PRAGMA journal_mode=DELETE; PRAGMA page_size=512; VACUUM;", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  return rc == SQLITE_OK;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s <corpus dir>\n", argv[0]);
    return 64;
  }
  const std::filesystem::path dir = argv[1];
  std::filesystem::create_directories(dir);
  try {
    for (std::uint64_t seed : {1u, 2u}) {
      const std::string path = (dir / ("seed-rollback-" + std::to_string(seed) + ".tgdb")).string();
      std::filesystem::remove(path);
      fill(path, seed);
      if (!compact(path)) return 74;
    }
    const std::string wal = (dir / "seed-wal.tgdb").string();
    std::filesystem::remove(wal);
    fill(wal, 3);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 70;
  }
  return 0;
}
