// `tumblegrasp model`, run as a user would: the stable JSON fields, their consistency (momentum of
// the reported base twist is zero, J_g qd is the reported EE twist), agreement with the library,
// and sysexits codes for bad input.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>

#include "../common/temp_dir.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp {
namespace {

using nlohmann::json;

struct CliResult {
  int code = -1;
  std::string out, err;
};

CliResult run(const std::string& args) {
  static const tumblegrasp::test::TempDir dir("tumblegrasp-cli-model");  // this test's own, removed at exit
  const std::string base = dir.file("run");
  const std::string cmd = std::string(TUMBLEGRASP_CLI_PATH) + " " + args + " >" + base + ".out 2>" + base + ".err";
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  std::ifstream o(base + ".out"), e(base + ".err");
  r.out.assign(std::istreambuf_iterator<char>(o), {});
  r.err.assign(std::istreambuf_iterator<char>(e), {});
  std::remove((base + ".out").c_str());
  std::remove((base + ".err").c_str());
  return r;
}

Eigen::MatrixXd matrix(const json& j) {
  Eigen::MatrixXd m(static_cast<Eigen::Index>(j.size()), static_cast<Eigen::Index>(j.at(0).size()));
  for (size_t r = 0; r < j.size(); ++r)
    for (size_t c = 0; c < j[r].size(); ++c)
      m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = j[r][c].get<double>();
  return m;
}
Eigen::VectorXd vector(const json& j) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
  for (size_t i = 0; i < j.size(); ++i) v[static_cast<Eigen::Index>(i)] = j[i].get<double>();
  return v;
}

TEST(CliModel, JsonFieldsAreConsistentAndMatchTheLibrary) {
  const std::string scenario = std::string(TUMBLEGRASP_SOURCE_DIR) + "/models/default_scenario.yaml";
  const CliResult r = run("model --scenario " + scenario +
                          " --q 0.1,0.5,-0.2,-1.0,0.3,0.8,-0.4 --qd 0.1,-0.2,0.05,0.3,-0.1,0.2,0.15 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  const Eigen::MatrixXd M = matrix(j.at("mass_matrix"));
  ASSERT_EQ(M.rows(), 13);
  ASSERT_EQ(M.cols(), 13);
  EXPECT_LT((M - M.transpose()).cwiseAbs().maxCoeff(), 1e-12);
  const Eigen::MatrixXd Mhat = matrix(j.at("generalized_inertia"));
  ASSERT_EQ(Mhat.rows(), 7);
  const Eigen::MatrixXd Jg = matrix(j.at("generalized_jacobian"));
  ASSERT_EQ(Jg.rows(), 6);
  ASSERT_EQ(Jg.cols(), 7);
  ASSERT_EQ(j.at("ee_pose").at("position").size(), 3u);
  ASSERT_EQ(j.at("ee_pose").at("quaternion_wxyz").size(), 4u);
  const Eigen::VectorXd qd = vector(j.at("qd"));
  const Eigen::VectorXd base = vector(j.at("base_twist"));
  Eigen::VectorXd nu(13);
  nu << base, qd;
  // The reported base twist is the zero-momentum one (Eq. 32): the first six rows of M nu vanish.
  EXPECT_LT((M.topRows(6) * nu).norm(), 1e-10 * (M.topRows(6).norm() * nu.norm()));
  EXPECT_LT((Jg * qd - vector(j.at("ee_twist"))).norm(), 1e-12);
  // M_hat is the Schur complement of M_b in M.
  const Eigen::MatrixXd schur = M.bottomRightCorner(7, 7) - M.topRightCorner(6, 7).transpose() *
                                                                M.topLeftCorner(6, 6).inverse() *
                                                                M.topRightCorner(6, 7);
  EXPECT_LT((schur - Mhat).norm(), 1e-9 * Mhat.norm());
  EXPECT_NEAR(0.5 * nu.dot(M * nu), j.at("kinetic_energy").get<double>(), 1e-12);

  // Same numbers as the library for the same inputs.
  const planner::Scenario sc = planner::load_scenario_file(scenario);
  const planner::ScenarioModels m = planner::load_models(sc);
  dynamics::Data d(m.chaser);
  dynamics::forward_kinematics(m.chaser, d, sc.H_IB0, vector(j.at("q")));
  dynamics::crba(m.chaser, d);
  dynamics::center_of_mass(m.chaser, d);
  EXPECT_LT((d.M - M).norm(), 1e-12 * M.norm());
  EXPECT_NEAR(d.mass, j.at("total_mass").get<double>(), 1e-12);
  EXPECT_LT((d.com - vector(j.at("com"))).norm(), 1e-12);
  EXPECT_LT((d.frame_pose[m.end_effector_frame].p - vector(j.at("ee_pose").at("position"))).norm(), 1e-12);
}

TEST(CliModel, EmbeddedDefaultNeedsNoFiles) {
  const CliResult r = run("model --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out).at("scenario").get<std::string>(), "<embedded default>");
}

TEST(CliModel, BadInputGivesSysexitsCodesAndNamesTheProblem) {
  CliResult r = run("model --q 1,2,3 --json");
  EXPECT_EQ(r.code, 64);
  EXPECT_NE(r.err.find("--q: expected 7"), std::string::npos) << r.err;
  r = run("model --q 1,x,3,4,5,6,7");
  EXPECT_EQ(r.code, 64);
  EXPECT_NE(r.err.find("'x' is not a finite number"), std::string::npos) << r.err;
  r = run("model --scenario /nonexistent/scenario.yaml");
  EXPECT_EQ(r.code, 66);
  EXPECT_NE(r.err.find("cannot open scenario file"), std::string::npos) << r.err;
  r = run("model --scenario " + std::string(TUMBLEGRASP_SOURCE_DIR) + "/tests/dynamics/data/valid_two_link.urdf");
  EXPECT_EQ(r.code, 78) << r.err;
  r = run("model --no-such-option");
  EXPECT_EQ(r.code, 64);
}

}  // namespace
}  // namespace tumblegrasp
