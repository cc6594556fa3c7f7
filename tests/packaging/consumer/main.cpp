// Uses the installed headers and libraries: loads the embedded default scenario, computes the
// chaser's mass matrix and generalized Jacobian, and prints their sizes.
#include <iostream>

#include "tumblegrasp/dynamics/dynamics.hpp"
#include "tumblegrasp/planner/scenario.hpp"
#include "tumblegrasp/synthesizer/synthesizer.hpp"

int main() {
  using namespace tumblegrasp;
  const planner::Scenario sc = planner::default_scenario();
  const planner::ScenarioModels m = planner::load_models(sc);
  dynamics::Data data(m.chaser);
  dynamics::forward_kinematics(m.chaser, data, sc.H_IB0, sc.q_init);
  dynamics::crba(m.chaser, data);
  dynamics::generalized_jacobian(m.chaser, data, m.end_effector_frame);
  std::cout << "M " << data.M.rows() << "x" << data.M.cols() << ", J_g " << data.J_g.rows() << "x" << data.J_g.cols()
            << "\n";
  return (data.M.rows() == 13 && data.J_g.cols() == 7) ? 0 : 1;
}
