#pragma once
/// \file
/// Test-only hook into the database's write paths, for crash and concurrency tests that must hit
/// a write in flight deterministically (tests/database/test_processes.cpp). Never set it in a
/// product: it is a plain function pointer, null by default, read once per transaction (a write
/// is disk I/O, never a real-time call), and the library does nothing else with it.

#include <cstdint>

namespace tumblegrasp::database::test_hooks {

/// Where the hook is called: with the write transaction open and its rows inserted, just before
/// the commit.
enum class Point {
  WriterCommit,  ///< Writer::write, `index` = the entry's grid index
  MergeCommit,   ///< merge, once per shard, `index` = the shard's position in the list
  ExportRename,  ///< export_database, after the copy is complete and checked, before it is moved into place
};

/// Called at each Point when not null. The callback may block (pause() until killed) or throw.
extern void (*in_transaction)(Point where, std::int64_t index);

}  // namespace tumblegrasp::database::test_hooks
