// Scenario configuration: the bundled default loads, and every kind of bad input gives an error
// that names the file, the field and what was expected.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::planner {
namespace {

std::string source_path(const std::string& rel) { return std::string(TUMBLEGRASP_SOURCE_DIR) + "/" + rel; }

std::string read(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Parses `text` as if it were models/<name> (model files resolve from models/).
Scenario parse_in_models(const std::string& text, const std::string& name = "test_scenario.yaml") {
  const std::filesystem::path dir = source_path("models");
  return parse_scenario(text, name, [dir](const std::string& rel) {
    const std::string full = (dir / rel).string();
    std::ifstream in(full);
    if (!in) throw Error(full + ": cannot open model file", ErrorKind::NoInput);
    std::ostringstream ss;
    ss << in.rdbuf();
    return std::make_pair(ss.str(), full);
  });
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const size_t p = s.find(from);
  EXPECT_NE(p, std::string::npos) << "test setup: '" << from << "' not in the default scenario";
  if (p != std::string::npos) s.replace(p, from.size(), to);
  return s;
}

void expect_error(const std::string& text, const std::vector<std::string>& pieces, bool load = false) {
  try {
    const Scenario s = parse_in_models(text);
    if (load) (void)load_models(s);
    FAIL() << "expected an error containing '" << pieces.front() << "'";
  } catch (const Error& e) {
    for (const auto& p : pieces)
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << "missing '" << p << "' in:\n" << e.what();
  }
}

class ScenarioTest : public ::testing::Test {
 protected:
  std::string text = read(source_path("models/default_scenario.yaml"));
};

TEST_F(ScenarioTest, DefaultFileAndEmbeddedDefaultAgree) {
  const Scenario file = load_scenario_file(source_path("models/default_scenario.yaml"));
  const Scenario embedded = default_scenario();
  EXPECT_EQ(file.text, embedded.text);
  EXPECT_EQ(file.files, embedded.files);
  EXPECT_EQ(scenario_signature(file), scenario_signature(embedded));
  const ScenarioModels m = load_models(embedded);
  EXPECT_EQ(m.chaser.n_joints, 7);
  EXPECT_EQ(file.q_init.size(), 7);
  EXPECT_DOUBLE_EQ(file.t_approach, 15.0);
  EXPECT_DOUBLE_EQ(file.t_tracking, 3.5);
  EXPECT_DOUBLE_EQ(file.t_rigidization, 5.0);
  EXPECT_NEAR(file.max_tumble_rate, 2.0 * M_PI / 180.0, 1e-15);
  EXPECT_EQ(file.planner.starts, 4);
}

TEST_F(ScenarioTest, BundleRoundTripAndSignature) {
  const Scenario a = default_scenario();
  const Scenario b = scenario_from_bundle(a.text, "db", a.files);
  EXPECT_EQ(scenario_signature(a), scenario_signature(b));
  EXPECT_EQ(scenario_signature(a).rfind("fnv1a64:", 0), 0u);
  Scenario c = a;
  c.files.begin()->second += " ";
  EXPECT_NE(scenario_signature(a), scenario_signature(c));
  EXPECT_THROW(scenario_from_bundle(a.text, "db", {}), Error);
}

TEST_F(ScenarioTest, MalformedYamlNamesLineAndColumn) {
  expect_error("name: [unclosed\n", {"test_scenario.yaml:", "not valid YAML"});
}

TEST_F(ScenarioTest, SchemaViolationsNameTheField) {
  expect_error(replace(text, "approach_s: 15.0", "approach_s: -1.0"), {"test_scenario.yaml", "phases.approach_s"});
  expect_error(replace(text, "approach_s: 15.0", "approach_s: fifteen"), {"phases.approach_s"});
  expect_error(text + "\nunexpected_field: 1\n", {"test_scenario.yaml", "unexpected_field"});
  expect_error(replace(text, "schema_version: 1", "schema_version: 2"), {"schema_version"});
  expect_error(replace(text, "grasp_frame: grasp", "grasp_frame_typo: grasp"), {"target"});
  expect_error(replace(text, "starts: 4", "starts: 0"), {"test_scenario.yaml", "planner.starts"});
  expect_error(replace(text, "starts: 4", "starts: 26"), {"planner.starts"});
}

TEST_F(ScenarioTest, SemanticErrorsNameTheField) {
  expect_error(replace(text, "quaternion_wxyz: [1.0, 0.0, 0.0, 0.0]", "quaternion_wxyz: [2.0, 0.0, 0.0, 0.0]"),
               {"initial_state.base_pose.quaternion_wxyz", "unit quaternion"});
  expect_error(replace(text, "end_effector_frame: camera", "end_effector_frame: nowhere"),
               {"chaser.end_effector_frame", "no frame named 'nowhere'"}, true);
  expect_error(replace(text, "urdf: chaser.urdf", "urdf: missing.urdf"), {"chaser.urdf", "cannot open model file"});
  // Camera points must contain the via points and be integration nodes.
  expect_error(replace(text, "camera_points: 45", "camera_points: 20"),
               {"test_scenario.yaml", "planner.approach.camera_points", "multiple of via_points (15)"});
  expect_error(replace(text, "camera_points: 45", "camera_points: 30"),
               {"planner.approach.camera_points", "divide integration_steps (45)"});
  expect_error(replace(text, "camera_points: 45", "camera_points: 0"), {"planner.approach.camera_points"});
}

TEST_F(ScenarioTest, JointCountAndLimitsAreChecked) {
  const Scenario s = parse_in_models(text);
  std::string q_line;
  {
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);)
      if (line.find("q_deg:") != std::string::npos) q_line = line;
  }
  ASSERT_FALSE(q_line.empty());
  const std::string indent = q_line.substr(0, q_line.find("q_deg"));
  expect_error(replace(text, q_line, indent + "q_deg: [0, 0, 0]"), {"initial_state.q_deg", "expected 7 values"}, true);
  expect_error(replace(text, q_line, indent + "q_deg: [0, 170, 0, 0, 0, 0, 0]"),
               {"initial_state.q_deg[1]", "outside joint"}, true);
}

}  // namespace
}  // namespace tumblegrasp::planner
