#include "test_hooks.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace tumblegrasp::generator::test_hooks {

WorkerFaults worker_faults;

void apply_worker_faults(std::int64_t index) {
  const WorkerFaults& f = worker_faults;
  if (f.abort_node >= 0 && f.abort_node == index) {
    if (f.abort_once_file.empty()) std::abort();
    if (!std::filesystem::exists(f.abort_once_file)) {
      std::FILE* file = std::fopen(f.abort_once_file.c_str(), "w");
      if (file) std::fclose(file);
      std::abort();
    }
  }
  if (f.hang_node >= 0 && f.hang_node == index)
    while (true) ::pause();
}

}  // namespace tumblegrasp::generator::test_hooks
