// libFuzzer target on the scenario loader: arbitrary bytes as scenario YAML must give a
// tumblegrasp::Error or a valid scenario, never a crash, a sanitizer report, a hang or another
// exception type. Runs the whole path of `--scenario FILE`: YAML parse, the JSON-schema check, the
// field checks (parse_scenario), the models it names (load_models: the bundled chaser and target
// URDFs under their usual names, any other name is a missing file) and the signature.
#include <tumblegrasp/core/error.hpp>
#include <tumblegrasp/planner/scenario.hpp>

#include <cstdint>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

namespace {

// The bundled models by the names the scenarios use (read once from the source tree).
const std::map<std::string, std::string>& models() {
  static const std::map<std::string, std::string> m = [] {
    std::map<std::string, std::string> out;
    for (const char* name : {"chaser.urdf", "target.urdf"}) {
      std::ifstream f(std::string(TUMBLEGRASP_SOURCE_DIR) + "/models/" + name);
      out[name] = std::string(std::istreambuf_iterator<char>(f), {});
    }
    return out;
  }();
  return m;
}

std::pair<std::string, std::string> resolve(const std::string& path) {
  const std::string base = path.substr(path.find_last_of('/') == std::string::npos ? 0 : path.find_last_of('/') + 1);
  const auto it = models().find(base);
  if (it == models().end()) throw tumblegrasp::Error(path + ": no such model file", tumblegrasp::ErrorKind::NoInput);
  return {it->second, "models/" + base};
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace tumblegrasp;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const planner::Scenario sc = planner::parse_scenario(text, "fuzz.yaml", resolve);
    (void)planner::scenario_signature(sc);
    (void)planner::load_models(sc);
  } catch (const Error&) {
  }
  return 0;
}
