// Scenario configuration: the bundled default loads, and every kind of bad input gives an error
// that names the file, the field and what was expected.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "../common/rows_free_scenario.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::planner {
namespace {

std::string source_path(const std::string& rel) {
  return std::string(TUMBLEGRASP_SOURCE_DIR) + "/" + rel;
}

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
  // The default without its collision section (the file's last), for the tests that write their own.
  std::string rows_free = tumblegrasp::test::without_collision(text);
};

// The default scenario is the flight configuration: collision rows on (the section is the file's last,
// so that `sed '/^collision:/,$d'` gives the scenario without it), 8 deg kept from the joint limits
// and the tracking repair.
TEST_F(ScenarioTest, DefaultIsTheFlightConfiguration) {
  const Scenario s = default_scenario();
  EXPECT_TRUE(s.collision.enabled);
  EXPECT_NE(load_models(s).collision, nullptr);
  EXPECT_NEAR(s.planner.position_margin, 8.0 * M_PI / 180.0, 1e-15);
  // Starts whose tracking meets a joint's rate limit are repaired with the tracking rows.
  EXPECT_EQ(s.planner.approach.tracking_rows, TrackingRows::Repair);
  EXPECT_EQ(s.planner.approach.tracking_prediction_step, 0.05);
  const std::size_t section = text.find("\ncollision:");
  ASSERT_NE(section, std::string::npos);
  for (std::size_t at = text.find('\n', section + 1); at != std::string::npos && at + 1 < text.size();
       at = text.find('\n', at + 1))
    EXPECT_EQ(text[at + 1], ' ') << "a top-level line after the collision section: " << text.substr(at + 1, 20);
  EXPECT_FALSE(parse_in_models(rows_free).collision.enabled);
}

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

TEST_F(ScenarioTest, TextThatIsNotUtf8NamesLineAndColumn) {
  // A malformed sequence in a string the schema bounds by length (valijson reads past a table on it).
  expect_error(replace(text, "grasp_frame: grasp",
                       "grasp_frame: gr\xF8\x80\x80\x80\x80"
                       "asp"),
               {"test_scenario.yaml:", "not UTF-8 text (byte 0xF8"});
  expect_error("name: \xC2\xB0\nchaser: \xC0\xAF\n", {"test_scenario.yaml:2:9:", "byte 0xC0"});
}

TEST_F(ScenarioTest, AKeyTwiceInAMappingIsNamed) {
  // The schema would see one copy and the field reader the other (a fuzzer found a 3-vector read
  // from an empty one this way).
  const std::string pose = "  target_velocity:";
  expect_error(replace(text, pose, "  target_pose: {position: [1.0], quaternion_wxyz: [1.0]}\n" + pose),
               {"test_scenario.yaml:", "key 'target_pose' appears twice"});
  expect_error("name: a\nname: b\n", {"test_scenario.yaml:2:1:", "key 'name' appears twice"});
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

// planner.solver.ipopt_options: checked against Ipopt's registered options when the scenario
// loads (name, type, range, valid strings), kept as given otherwise.
TEST_F(ScenarioTest, IpoptOptionsAreCheckedWhenTheScenarioLoads) {
  const std::string at = "    print_level: 0\n    hessian: structured";
  auto with = [&](const std::string& lines) { return replace(text, at, at + "\n    ipopt_options:\n" + lines); };
  const Scenario ok = parse_in_models(with("      mu_oracle: probing\n      max_soc: 2\n      bound_push: 1.0e-3\n"));
  EXPECT_EQ(ok.planner.ipopt_options.at("mu_oracle"), "probing");
  EXPECT_EQ(ok.planner.ipopt_options.at("max_soc"), "2");
  EXPECT_DOUBLE_EQ(std::stod(ok.planner.ipopt_options.at("bound_push")), 1e-3);
  expect_error(with("      no_such_option: 1\n"),
               {"test_scenario.yaml", "planner.solver.ipopt_options.no_such_option", "Ipopt has no option"});
  expect_error(with("      mu_oracle: sometimes\n"),
               {"planner.solver.ipopt_options.mu_oracle", "one of {", "probing", "got 'sometimes'"});
  expect_error(with("      max_soc: two\n"), {"planner.solver.ipopt_options.max_soc", "an integer"});
  expect_error(with("      bound_push: -1\n"), {"planner.solver.ipopt_options.bound_push", "range"});
  expect_error(with("      tol: [1, 2]\n"), {"test_scenario.yaml", "ipopt_options"});
  expect_error(replace(text, at, at + "\n    hessian_refresh: 0"), {"planner.solver.hessian_refresh"});
  EXPECT_EQ(parse_in_models(replace(text, at, at + "\n    hessian_refresh: 3")).planner.hessian_refresh, 3);
  expect_error(replace(text, at, at + "\n    warm_start_hessian_refresh: 0"),
               {"planner.solver.warm_start_hessian_refresh"});
  EXPECT_EQ(
      parse_in_models(replace(text, at, at + "\n    warm_start_hessian_refresh: 1")).planner.warm_start_hessian_refresh,
      1);
}

// planner.rigidization.hessian and .ipopt_options: the rigidization's own solver settings, over
// planner.solver's; without them the rigidization uses the solver's.
TEST_F(ScenarioTest, RigidizationHessianAndOptionsApplyToTheRigidizationOnly) {
  const Scenario s = parse_in_models(text);
  ASSERT_TRUE(s.planner.rigidization_hessian.has_value());
  EXPECT_EQ(*s.planner.rigidization_hessian, HessianMode::Structured);
  EXPECT_EQ(s.planner.hessian, HessianMode::Structured);
  EXPECT_EQ(s.planner.ipopt_options.count("mu_oracle"), 0u);
  const std::string solver_h = "    print_level: 0\n    hessian: structured";
  const Scenario differenced = parse_in_models(replace(text, solver_h, "    print_level: 0\n    hessian: difference"));
  EXPECT_EQ(differenced.planner.hessian, HessianMode::Difference);
  EXPECT_EQ(differenced.planner.for_rigidization().hessian, HessianMode::Structured);
  const PlannerSettings r = s.planner.for_rigidization();
  EXPECT_EQ(r.hessian, HessianMode::Structured);
  EXPECT_EQ(r.ipopt_options.at("mu_oracle"), "probing");
  EXPECT_EQ(r.tol, s.planner.tol);

  const std::string h = "    hessian: structured", o = "    ipopt_options: {mu_oracle: probing}";
  const Scenario without = parse_in_models(replace(replace(text, h, "   "), o, "   "));
  EXPECT_FALSE(without.planner.rigidization_hessian.has_value());
  EXPECT_EQ(without.planner.for_rigidization().hessian, HessianMode::Structured);  // the solver's
  const Scenario without_differenced = parse_in_models(
      replace(replace(replace(text, h, "   "), o, "   "), solver_h, "    print_level: 0\n    hessian: difference"));
  EXPECT_EQ(without_differenced.planner.for_rigidization().hessian, HessianMode::Difference);
  EXPECT_EQ(without.planner.for_rigidization().ipopt_options.count("mu_oracle"), 0u);
  EXPECT_EQ(parse_in_models(replace(text, h, "    hessian: limited-memory")).planner.for_rigidization().hessian,
            HessianMode::LimitedMemory);

  expect_error(replace(text, h, "    hessian: exact"), {"test_scenario.yaml", "planner.rigidization.hessian"});
  expect_error(replace(text, o, "    ipopt_options: {mu_oracle: sometimes}"),
               {"test_scenario.yaml", "planner.rigidization.ipopt_options.mu_oracle", "got 'sometimes'"});
  expect_error(replace(text, solver_h, "    print_level: 0\n    hessian: exact"),
               {"test_scenario.yaml", "planner.solver.hessian"});
}

// planner.global_search.stall_iterations: read when given, 50 when absent, refused below 0.
TEST_F(ScenarioTest, StallIterationsAreReadWithTheirDefault) {
  EXPECT_EQ(parse_in_models(text).planner.global_search.stall_iterations, 50);
  const std::string s = "    starts: 16 ";
  ASSERT_NE(text.find(s), std::string::npos);
  EXPECT_EQ(parse_in_models(replace(text, s, "    stall_iterations: 20\n" + s)).planner.global_search.stall_iterations,
            20);
  EXPECT_EQ(parse_in_models(replace(text, s, "    stall_iterations: 0\n" + s)).planner.global_search.stall_iterations,
            0);
  expect_error(replace(text, s, "    stall_iterations: -1\n" + s),
               {"test_scenario.yaml", "planner.global_search.stall_iterations"});
}

// planner.approach.tracking_rows (none, repair, always), its bound and its prediction step: read
// where given, the defaults otherwise, and a bad value named with its field.
TEST_F(ScenarioTest, TrackingRowsAreReadAndChecked) {
  // The default's own tracking lines out, then the lines under test in.
  std::string bare = rows_free;
  const std::size_t from = bare.find("    tracking_rows:"), step = bare.find("    tracking_prediction_step_s:");
  ASSERT_NE(from, std::string::npos);
  ASSERT_NE(step, std::string::npos);
  bare.erase(from, bare.find('\n', step) + 1 - from);
  const std::string at = "  approach:\n";
  ASSERT_NE(bare.find(at), std::string::npos);
  auto with = [&](const std::string& lines) { return replace(bare, at, at + lines); };
  const PhaseSettings plain = parse_in_models(with("")).planner.approach;
  const PhaseSettings defaults;
  EXPECT_EQ(defaults.tracking_rows, TrackingRows::None);
  EXPECT_EQ(plain.tracking_rate_fraction, defaults.tracking_rate_fraction);
  EXPECT_EQ(plain.tracking_prediction_step, defaults.tracking_prediction_step);
  const std::string no_rows = with("    tracking_rows: none\n");
  EXPECT_EQ(parse_in_models(no_rows).planner.approach.tracking_rows, TrackingRows::None);
  EXPECT_EQ(parse_in_models(with("    tracking_rows: repair\n")).planner.approach.tracking_rows, TrackingRows::Repair);
  const PhaseSettings a = parse_in_models(with("    tracking_rows: always\n    tracking_rate_fraction: 0.96\n"
                                               "    tracking_prediction_step_s: 0.05\n"))
                              .planner.approach;
  EXPECT_EQ(a.tracking_rows, TrackingRows::Always);
  EXPECT_EQ(a.tracking_rate_fraction, 0.96);
  EXPECT_EQ(a.tracking_prediction_step, 0.05);
  expect_error(with("    tracking_rows: sometimes\n"), {"test_scenario.yaml", "planner.approach.tracking_rows"});
  expect_error(with("    tracking_rate_fraction: 0\n"),
               {"test_scenario.yaml", "planner.approach.tracking_rate_fraction"});
  expect_error(with("    tracking_rate_fraction: 1.5\n"), {"planner.approach.tracking_rate_fraction"});
  expect_error(with("    tracking_prediction_step_s: 0\n"), {"planner.approach.tracking_prediction_step_s"});
  // The bound must exceed the planner's velocity fraction (0.9) plus the soft maximum's slack, for
  // repair and always alike.
  expect_error(with("    tracking_rows: repair\n    tracking_rate_fraction: 0.91\n"),
               {"test_scenario.yaml", "planner.approach.tracking_rate_fraction", "planner.limits.velocity_fraction"});
  EXPECT_NO_THROW(parse_in_models(with("    tracking_rate_fraction: 0.91\n")));  // no rows: not checked
  // The rigidization has no tracking rows.
  expect_error(replace(rows_free, "  rigidization:\n", "  rigidization:\n    tracking_rows: always\n"),
               {"planner.rigidization"});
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

TEST_F(ScenarioTest, CollisionSectionIsOptional) {
  const Scenario plain = parse_in_models(rows_free);
  EXPECT_FALSE(plain.collision.enabled);
  EXPECT_EQ(load_models(plain).collision, nullptr);
  const Scenario s = parse_in_models(rows_free +
                                     "collision:\n  margin_self_m: 0.03\n"
                                     "  allowed_pairs: [[iiwa_link_3, iiwa_link_5]]\n"
                                     "  allowed_near_grasp: [[gripper, adapter_ring], [iiwa_link_7, adapter_ring]]\n");
  EXPECT_TRUE(s.collision.enabled);
  EXPECT_EQ(s.collision.margin_target, 0.05);
  EXPECT_EQ(s.collision.margin_bus, 0.05);
  EXPECT_EQ(s.collision.margin_self, 0.03);
  ASSERT_EQ(s.collision.allowed_near_grasp.size(), 2u);
  EXPECT_EQ(s.collision.allowed_near_grasp[1].first, "iiwa_link_7");
  const ScenarioModels m = load_models(s);
  ASSERT_NE(m.collision, nullptr);
  EXPECT_EQ(m.collision->pair_id("iiwa_link_3", "iiwa_link_5"), -1);
  ASSERT_GE(m.collision->pair_id("gripper", "adapter_ring"), 0);
  EXPECT_TRUE(m.collision->pairs()[m.collision->pair_id("gripper", "adapter_ring")].near_grasp_allowed);
  EXPECT_FALSE(parse_in_models(rows_free + "collision: {enabled: false}\n").collision.enabled);
}

// The default placement with the default margins: the ready pose at t = 0, and the pre-grasp
// pose of the Target at rest (E 0.10 m behind G, the base where the IK puts it), are clear of
// every checked pair.
TEST_F(ScenarioTest, DefaultPlacementKeepsTheMargins) {
  // The wrist's coarse cylinders of links 5 and 7 overlap by 2.3 mm at the ready pose (joint 6 at
  // -96 deg): the pair is allowed, as MoveIt's setup assistant would find it.
  const Scenario s = parse_in_models(rows_free + "collision: {allowed_pairs: [[iiwa_link_5, iiwa_link_7]]}\n");
  const ScenarioModels m = load_models(s);
  const collision::CollisionModel& cm = *m.collision;
  collision::CollisionData cd(cm);
  dynamics::Data fk(m.chaser);
  dynamics::forward_kinematics(m.chaser, fk, dynamics::SE3::Identity(), s.q_init);
  collision::compute_distances(cm, cd, fk, s.H_IB0, s.H_IT0, false);
  for (size_t k = 0; k < cm.pairs().size(); ++k) {
    const auto& p = cm.pairs()[k];
    if (cd.pairs[k].distance < p.margin + 0.05)
      std::printf("q_init: %-28s %-6s %.4f m (margin %.2f)\n", p.name.c_str(), collision::group_name(p.group),
                  cd.pairs[k].distance, p.margin);
    EXPECT_GE(cd.pairs[k].distance, p.margin) << p.name;
  }
  // The gripper at the pre-grasp pose relative to the Target (its body placed from E's frame).
  const int e = m.end_effector_frame;
  const dynamics::SE3 H_TG = m.target.frames[static_cast<size_t>(m.grasp_frame)].placement;
  for (const double standoff : {s.planner.pregrasp_standoff, 0.0}) {
    const dynamics::SE3 H_TE = H_TG * dynamics::SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -standoff));
    const dynamics::SE3 H_T_body = H_TE * m.chaser.frames[static_cast<size_t>(e)].placement.inverse();
    for (size_t i = 0; i < cm.shapes().size(); ++i) {
      if (cm.shapes()[i].on_target || cm.shapes()[i].geometry.body != m.chaser.frames[static_cast<size_t>(e)].body)
        continue;
      for (size_t j = 0; j < cm.shapes().size(); ++j) {
        if (!cm.shapes()[j].on_target) continue;
        const double d =
            collision::shape_distance(cm, static_cast<int>(i), H_T_body, static_cast<int>(j), dynamics::SE3::Identity())
                .distance;
        std::printf("%s: %s/%s %.4f m\n", standoff > 0.0 ? "pre-grasp" : "grasp", cm.shapes()[i].name.c_str(),
                    cm.shapes()[j].name.c_str(), d);
        // The approach ends at the pre-grasp pose: only the ring may be nearer than the margin there.
        if (standoff > 0.0 && cm.shapes()[j].name != "adapter_ring") {
          EXPECT_GE(d, cm.settings().margin_target);
        }
      }
    }
  }
}

TEST_F(ScenarioTest, CollisionErrorsNameTheField) {
  expect_error(rows_free + "collision: {margin_bus_m: -0.05}\n",
               {"test_scenario.yaml", "collision.margin_bus_m", "-0.05"});
  expect_error(rows_free + "collision: {margin_typo_m: 0.05}\n", {"test_scenario.yaml", "collision"});
  expect_error(rows_free + "collision: {allowed_pairs: [[gripper]]}\n",
               {"test_scenario.yaml", "collision.allowed_pairs"});
  expect_error(rows_free + "collision: {allowed_pairs: [[gripper, iiwa_link_9]]}\n",
               {"test_scenario.yaml", "collision.allowed_pairs[0]", "'iiwa_link_9'"}, true);
}

}  // namespace
}  // namespace tumblegrasp::planner
