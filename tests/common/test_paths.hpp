#pragma once
// Where the tests and benchmarks find the source and build trees. The absolute paths are compiled
// into one small library (tumblegrasp_test_paths, from test_paths.cpp.in) instead of into every
// test object, so ccache reuses the test objects of a clone in another folder. The macros
// TUMBLEGRASP_SOURCE_DIR, TUMBLEGRASP_TEST_DATA_DIR and TUMBLEGRASP_CLI_PATH that the test targets
// define expand to calls of these (each a std::string or const char*).
#include <string>

namespace tumblegrasp::test_paths {

const char* source_dir();  ///< the project's source root (absolute, no trailing slash)
const char* binary_dir();  ///< the build tree's root (absolute, no trailing slash)
/// source_dir() + "/" + relative
inline std::string source(const char* relative) {
  return std::string(source_dir()) + "/" + relative;
}
/// binary_dir() + "/" + relative
inline std::string binary(const char* relative) {
  return std::string(binary_dir()) + "/" + relative;
}

}  // namespace tumblegrasp::test_paths
