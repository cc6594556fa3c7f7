// URDF loading: the default chaser's structure, and a clean, specific error for each malformed or
// non-physical file in tests/dynamics/data/.
#include <gtest/gtest.h>

#include "test_support.hpp"

namespace tumblegrasp::test {
namespace {

using namespace dynamics;

TEST(Urdf, DefaultChaserStructure) {
  const Model& m = default_chaser();
  EXPECT_EQ(m.n_joints, 7);
  EXPECT_EQ(m.nv(), 13);
  EXPECT_EQ(m.body_names[0], "bus");
  for (int j = 0; j < 7; ++j) {
    EXPECT_EQ(m.joint_type[j], JointType::Revolute);
    EXPECT_TRUE(std::isfinite(m.q_min[j]) && std::isfinite(m.q_max[j])) << m.joint_names[j];
    EXPECT_TRUE(std::isfinite(m.qd_max[j]) && std::isfinite(m.tau_max[j])) << m.joint_names[j];
  }
  EXPECT_NO_THROW(m.frame_id("camera"));
  EXPECT_GT(m.bodies[0].mass, 100.0);
  EXPECT_NO_THROW(validate(m));
}

TEST(Urdf, ValidTwoLinkModel) {
  const Model m = load_urdf_file(data_path("valid_two_link.urdf"));
  EXPECT_EQ(m.n_joints, 1);
  EXPECT_DOUBLE_EQ(m.total_mass(), 102.0);
  EXPECT_EQ(m.frames.size(), 2u);
}

struct BadCase {
  const char* file;
  const char* expected;  // a piece of the message that says what is wrong
};

class BadUrdf : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadUrdf, GivesSpecificError) {
  const BadCase c = GetParam();
  const std::string path = data_path(c.file);
  try {
    (void)load_urdf_file(path);
    FAIL() << c.file << " loaded without error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(c.file), std::string::npos) << "message does not name the file: " << msg;
    EXPECT_NE(msg.find(c.expected), std::string::npos) << "expected '" << c.expected << "' in: " << msg;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadUrdf,
    ::testing::Values(BadCase{"malformed_xml.urdf", "not a valid URDF"},
                      BadCase{"floating_joint.urdf", "joint 'free': type 'floating' is not supported"},
                      BadCase{"planar_joint.urdf", "joint 'slide': type 'planar' is not supported"},
                      BadCase{"not_positive_definite.urdf", "link 'arm' <inertial>: inertia is not positive definite"},
                      BadCase{"triangle_violated.urdf",
                              "link 'arm' <inertial>: inertia violates the triangle inequality"},
                      BadCase{"zero_mass.urdf", "link 'arm' <inertial>: mass must be finite and > 0"},
                      BadCase{"massless_moving_link.urdf", "joint 'j1': moves link 'arm'"},
                      BadCase{"root_without_inertia.urdf", "root link 'world' is the free-floating base"},
                      BadCase{"mimic_joint.urdf", "joint 'j2': <mimic> joints are not supported"},
                      BadCase{"zero_axis.urdf", "joint 'j1': <axis xyz> must be a non-zero vector"},
                      BadCase{"does_not_exist.urdf", "cannot open URDF file"}));

TEST(Urdf, MissingFileIsNoInput) {
  try {
    (void)load_urdf_file(data_path("does_not_exist.urdf"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::NoInput);
  }
}

TEST(Urdf, MissingFrameNamesTheFramesThatExist) {
  const Model m = load_urdf_file(data_path("valid_two_link.urdf"));
  try {
    (void)m.frame_id("camera");
    FAIL();
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("no frame named 'camera'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("bus, arm"), std::string::npos) << msg;
  }
}

TEST(Urdf, TargetMustBeAtItsCentreOfMassWithPrincipalAxes) {
  EXPECT_THROW(load_target_urdf(data_path("target_com_offset.urdf")), Error);
  EXPECT_THROW(load_target_urdf(data_path("target_not_principal.urdf")), Error);
  EXPECT_THROW(load_target_urdf(data_path("valid_two_link.urdf")), Error);  // has a movable joint
  try {
    (void)load_target_urdf(data_path("target_com_offset.urdf"));
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("centre of mass"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace tumblegrasp::test
