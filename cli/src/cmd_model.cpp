// `tumblegrasp model`: inspects the chaser model at one configuration. A debugging tool for users
// and the surface other tools check against: keep the JSON names stable.
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "json_util.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/scenario.hpp"

namespace tumblegrasp::cli {

namespace {

using js::list;
using js::pose;
using js::rows;

struct Options {
  std::string scenario;
  std::string q, qd;
  bool json = false;
};

int run(const Options& opt) {
  const planner::Scenario sc =
      opt.scenario.empty() ? planner::default_scenario() : planner::load_scenario_file(opt.scenario);
  const planner::ScenarioModels models = planner::load_models(sc);
  const dynamics::Model& model = models.chaser;
  const int n = model.n_joints;

  Eigen::VectorXd q = sc.q_init;
  if (!opt.q.empty()) q = Eigen::Map<const Eigen::VectorXd>(parse_number_list(opt.q, "--q", n).data(), n);
  Eigen::VectorXd qd = Eigen::VectorXd::Zero(n);
  if (!opt.qd.empty()) qd = Eigen::Map<const Eigen::VectorXd>(parse_number_list(opt.qd, "--qd", n).data(), n);

  dynamics::Data data(model);
  dynamics::forward_kinematics(model, data, sc.H_IB0, q);
  dynamics::crba(model, data);
  dynamics::center_of_mass(model, data);
  const int ee = models.end_effector_frame;
  dynamics::generalized_jacobian(model, data, ee);

  // Base twist for zero total momentum (the state before the grasp, Eq. 32 with L = 0).
  Eigen::Matrix<double, 6, 1> base_twist;
  dynamics::base_twist_from_momentum(model, data, Eigen::Matrix<double, 6, 1>::Zero(), qd, base_twist);
  Eigen::VectorXd nu(model.nv());
  nu << base_twist, qd;
  const Eigen::Matrix<double, 6, 1> ee_twist = data.J_g * qd;
  const double energy = dynamics::kinetic_energy(model, data, nu);

  nlohmann::json out;
  out["scenario"] = sc.source;
  out["model"] = model.name;
  out["conventions"] = {
      {"units", "SI; angles in rad"},
      {"generalized_velocity", "[v_b (velocity of the base origin, in I); w_b (base angular velocity, in I); qd]"},
      {"mass_matrix", std::to_string(model.nv()) + "x" + std::to_string(model.nv()) +
                          " rows, base coordinates first in the order of generalized_velocity"},
      {"twist", "[v; w], linear first, both in I; v is the velocity of the frame origin"},
      {"quaternion", "Hamilton [w, x, y, z]"}};
  out["joint_names"] = model.joint_names;
  out["q"] = list(q);
  out["qd"] = list(qd);
  out["base_pose"] = pose(sc.H_IB0);
  out["mass_matrix"] = rows(data.M);
  out["generalized_inertia"] = rows(data.M_hat);
  out["generalized_jacobian"] = rows(data.J_g);
  out["end_effector_frame"] = sc.end_effector_frame;
  out["ee_pose"] = pose(data.frame_pose[ee]);
  out["total_mass"] = data.mass;
  out["com"] = list(data.com);
  out["base_twist"] = list(base_twist);
  out["ee_twist"] = list(ee_twist);
  out["kinetic_energy"] = energy;

  if (opt.json) {
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  const auto& H = data.frame_pose[ee];
  std::cout << "model '" << model.name << "' from " << sc.source << ": " << model.n_bodies << " bodies, " << n
            << " joints, total mass " << data.mass << " kg\n";
  std::cout << "system CoM in I [m]: " << data.com.transpose() << "\n";
  std::cout << "EE frame '" << sc.end_effector_frame << "' position in I [m]: " << H.p.transpose() << "\n";
  std::cout << "EE quaternion_wxyz: " << dynamics::quaternion_wxyz(H.R).transpose() << "\n";
  std::cout << "generalized Jacobian J_g (6x" << n << ", [v; w] in I per rad/s):\n" << data.J_g << "\n";
  std::cout << "(use --json for the mass matrix, generalized inertia and everything else)\n";
  return 0;
}

}  // namespace

Command add_model_command(CLI::App& parent) {
  auto opt = std::make_shared<Options>();
  CLI::App* app = parent.add_subcommand(
      "model", "Print the chaser's mass matrix, generalized inertia and Jacobian, EE pose and CoM");
  app->add_option("--scenario", opt->scenario, "scenario file (default: the bundled default scenario)");
  app->add_option("--q", opt->q, "joint positions q1,...,qn in rad (default: the scenario's q_1in)");
  app->add_option("--qd", opt->qd, "joint rates in rad/s (base moves so total momentum stays zero)");
  app->add_flag("--json", opt->json, "print one JSON object");
  return {app, [opt] { return run(*opt); }};
}

}  // namespace tumblegrasp::cli
