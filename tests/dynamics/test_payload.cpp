// Attaching a payload in code equals loading a URDF that carries the payload as a fixed link.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "test_support.hpp"

namespace tumblegrasp::test {
namespace {

using namespace dynamics;

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(Payload, AttachEqualsUrdfWithPayloadLink) {
  const std::string chaser_text = read_file(source_path("models/chaser.urdf"));
  const double r = 0.3, p = -0.2, y = 0.5;
  const Eigen::Vector3d xyz(0.1, 0.05, 0.4);
  BodyInertia payload;
  payload.mass = 180.0;
  payload.com = Eigen::Vector3d(0.05, -0.02, 0.03);
  payload.inertia << 40.0, 1.0, -2.0, 1.0, 55.0, 0.5, -2.0, 0.5, 35.0;

  std::ostringstream extra;
  extra.precision(17);
  extra << "<link name=\"payload\"><inertial><origin xyz=\"" << payload.com.transpose()
        << "\" rpy=\"0 0 0\"/><mass value=\"" << payload.mass << "\"/><inertia ixx=\"" << payload.inertia(0, 0)
        << "\" ixy=\"" << payload.inertia(0, 1) << "\" ixz=\"" << payload.inertia(0, 2) << "\" iyy=\""
        << payload.inertia(1, 1) << "\" iyz=\"" << payload.inertia(1, 2) << "\" izz=\"" << payload.inertia(2, 2)
        << "\"/></inertial></link>\n"
        << "<joint name=\"camera_to_payload\" type=\"fixed\"><parent link=\"camera\"/><child "
           "link=\"payload\"/><origin xyz=\""
        << xyz.transpose() << "\" rpy=\"" << r << " " << p << " " << y << "\"/></joint>\n";
  std::string combined = chaser_text;
  const size_t end = combined.rfind("</robot>");
  ASSERT_NE(end, std::string::npos);
  combined.insert(end, extra.str());
  const Model with_link = load_urdf_string(combined, "chaser+payload");

  const Model& chaser = default_chaser();
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(y, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(p, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(r, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  const Model attached =
      attach_payload(chaser, chaser.frame_id("camera"), payload, SE3(R, xyz), {{"payload", 0, SE3::Identity()}});
  ASSERT_EQ(attached.n_joints, with_link.n_joints);
  EXPECT_NEAR(attached.total_mass(), chaser.total_mass() + payload.mass, 1e-9);

  Data da(attached), dl(with_link);
  std::mt19937 rng(11);
  for (int trial = 0; trial < 50; ++trial) {
    const SE3 H = random_pose(rng);
    const Eigen::VectorXd q = random_q(chaser, rng);
    forward_kinematics(attached, da, H, q);
    forward_kinematics(with_link, dl, H, q);
    crba(attached, da);
    crba(with_link, dl);
    ASSERT_LT((da.M - dl.M).norm(), 1e-9 * dl.M.norm()) << "trial " << trial;
    const SE3& Fa = da.frame_pose[attached.frame_id("payload")];
    const SE3& Fl = dl.frame_pose[with_link.frame_id("payload")];
    ASSERT_LT((Fa.p - Fl.p).norm(), 1e-12);
    ASSERT_LT((Fa.R - Fl.R).norm(), 1e-12);
  }
}

TEST(Payload, RejectsBadInput) {
  const Model& chaser = default_chaser();
  BodyInertia bad;
  bad.mass = 10.0;
  bad.inertia = Eigen::Vector3d(1.0, 1.0, 5.0).asDiagonal();  // violates the triangle inequality
  EXPECT_THROW(attach_payload(chaser, chaser.frame_id("camera"), bad, SE3::Identity()), Error);
  bad.inertia = Eigen::Matrix3d::Identity();
  EXPECT_THROW(attach_payload(chaser, 999, bad, SE3::Identity()), Error);
}

}  // namespace
}  // namespace tumblegrasp::test
