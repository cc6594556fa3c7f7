#pragma once
// Shared pieces of the controller tests: the default models, a chaser configuration with the
// Target's grasp frame on E, and synthetic rigidization plans.
#include <string>

#include "tumblegrasp/dynamics/dynamics.hpp"
#include "tumblegrasp/synthesizer/entry.hpp"

namespace tumblegrasp::control::testing {

inline std::string source_path(const std::string& rel) {
  return std::string(TUMBLEGRASP_SOURCE_DIR) + "/" + rel;
}

inline const dynamics::Model& chaser() {
  static const dynamics::Model m = dynamics::load_urdf_file(source_path("models/chaser.urdf"));
  return m;
}
inline const dynamics::TargetModel& target() {
  static const dynamics::TargetModel t = dynamics::load_target_urdf(source_path("models/target.urdf"));
  return t;
}
inline int ee_frame() {
  return chaser().frame_id("camera");
}

/// A configuration inside the limits, away from singularities.
inline Eigen::VectorXd grasp_configuration() {
  Eigen::VectorXd q(7);
  q << 0.3, 0.6, -0.2, -1.2, 0.4, 0.8, 0.1;
  return q;
}

/// A rigidization plan that starts at (q0, qd0) and ends at q0 + offset at rest: N_B parameters on
/// the straight line between them (the planner's would be curved; Eq. 16 does not care).
inline synthesizer::RigidizationPlan line_plan(const Eigen::VectorXd& q0, const Eigen::VectorXd& qd0,
                                               const Eigen::VectorXd& offset, double duration, int nb = 6) {
  synthesizer::RigidizationPlan p;
  p.duration = duration;
  p.q_start = q0;
  p.qd_start = qd0;
  p.parameters.resize(q0.size(), nb);
  for (int i = 1; i <= nb; ++i) p.parameters.col(i - 1) = q0 + offset * (double(i) / nb);
  return p;
}

}  // namespace tumblegrasp::control::testing
