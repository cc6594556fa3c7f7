#pragma once
// A realistic grasp state for the rigidization tests: the arm where the approach's initial guess
// puts it at t_f1, the Target placed so that its grasp frame G coincides with E, tumbling with a
// given body rate, and joint rates for which the EE moves with G (zero chaser momentum), i.e. the
// state at the end of a perfect tracking phase.
#include <Eigen/Dense>

#include "fixture.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/rigidization.hpp"

namespace tumblegrasp::planner::test {

inline RigidizationStart grasp_start(const Fixture& s, const Eigen::Vector3d& omega_T,
                                     const Eigen::Vector3d& v_com = Eigen::Vector3d::Zero()) {
  ApproachProblem approach(s.sc, s.models, Eigen::Vector3d(0, 0, 0.0175));
  const Eigen::VectorXd xa = approach.initial_guess();
  const ApproachSample end = approach.sample(xa, {s.sc.t_approach})[0];
  RigidizationStart st;
  st.t = s.sc.t_approach + s.sc.t_tracking;
  st.H_IB = end.H_IB;
  st.q = end.q;
  const dynamics::SE3& H_TG = s.models.target.frames[static_cast<size_t>(s.models.grasp_frame)].placement;
  st.target.H_IT = end.H_IE * H_TG.inverse();
  st.target.omega_T = omega_T;
  st.target.v_com = v_com;
  dynamics::SE3 H_IG;
  Eigen::Matrix<double, 6, 1> tw_G;
  dynamics::target_frame_motion(s.models.target, st.target, s.models.grasp_frame, H_IG, tw_G);
  dynamics::Data d(s.models.chaser);
  dynamics::forward_kinematics(s.models.chaser, d, st.H_IB, st.q);
  dynamics::crba(s.models.chaser, d);
  dynamics::generalized_jacobian(s.models.chaser, d, s.models.end_effector_frame);
  const Eigen::MatrixXd J = d.J_g;
  st.qd = J.transpose() * (J * J.transpose()).ldlt().solve(tw_G);
  return st;
}

}  // namespace tumblegrasp::planner::test
