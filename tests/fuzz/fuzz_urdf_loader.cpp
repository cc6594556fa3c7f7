// libFuzzer target on the URDF loader: arbitrary bytes as URDF text must give a tumblegrasp::Error
// or a valid model, never a crash, a sanitizer report, a hang or another exception type. Runs what
// a scenario does with its models: load_urdf_string, then the Target's rigid-body reduction
// (target_from_model) and the model's frames.
#include <tumblegrasp/core/error.hpp>
#include <tumblegrasp/dynamics/target.hpp>
#include <tumblegrasp/dynamics/urdf.hpp>

#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace tumblegrasp;
  const std::string xml(reinterpret_cast<const char*>(data), size);
  try {
    const dynamics::Model m = dynamics::load_urdf_string(xml, "fuzz.urdf");
    (void)m.n_joints;
    try {
      (void)dynamics::target_from_model(m, "fuzz.urdf");
    } catch (const Error&) {
    }
  } catch (const Error&) {
  }
  return 0;
}
