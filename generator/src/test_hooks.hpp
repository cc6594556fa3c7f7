#pragma once
// Test-only faults in the generator's workers, to prove that a worker that aborts or hangs costs
// only its node (tests/cli/test_cli_generate.cpp). Internal: not installed, reached by the CLI
// only (docs/design.md, "Test hooks"). Never set in a product run: none by default.

#include <cstdint>
#include <string>

namespace tumblegrasp::generator::test_hooks {

struct WorkerFaults {
  std::int64_t abort_node = -1;  ///< the worker of this grid index calls std::abort; -1: none
  /// With abort_node: if not empty, abort only while this file does not exist (created just
  /// before aborting, so the retry in a fresh process succeeds).
  std::string abort_once_file;
  std::int64_t hang_node = -1;  ///< the worker of this grid index waits forever (pause); -1: none
};

/// Set before generate(): the workers are forked from the caller and see the value it had.
extern WorkerFaults worker_faults;

/// In the worker of node `index`: aborts or hangs as worker_faults asks; returns otherwise.
void apply_worker_faults(std::int64_t index);

}  // namespace tumblegrasp::generator::test_hooks
