// The approach's tracking-row prediction (TrackingPredictor, tracking_law.hpp): the
// tracking law stepped over the tracking phase's plan with a coarser step.
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "tracking_law.hpp"
#include "tracking_steps.hpp"
#include "tumblegrasp/core/error.hpp"

namespace tumblegrasp::planner::detail {

struct TrackingPredictor::State {
  State(const Scenario& sc_in, const ScenarioModels& m_in, const TargetState& tgt, const Eigen::Vector3d& c0,
        double step)
      : sc(sc_in),
        m(m_in),
        bounds(planner_joint_limits(m_in.chaser, sc_in.planner)),
        tgt0(tgt),
        tr(sc_in, m_in, options, Eigen::VectorXd::Zero(m_in.chaser.n_joints),
           Eigen::VectorXd::Zero(m_in.chaser.n_joints), c0, bounds) {
    if (!(std::isfinite(step) && step > 0.0))
      throw Error("tracking prediction: step " + std::to_string(step) + " s, expected > 0", ErrorKind::Usage);
    PlannerSettings coarse = sc.planner;
    coarse.tracking_step = step;
    pieces = step_plan(coarse, sc.t_approach, sc.t_approach + sc.t_tracking);
    nodes = tracking_nodes(sc.planner, sc.t_approach, sc.t_approach + sc.t_tracking, step);
  }
  const Scenario& sc;
  const ScenarioModels& m;
  JointBounds bounds;  // the saturation's: the planner's
  TargetState tgt0;
  TrackingOptions options;  // the defaults, as plan_entry's tracking phase
  Tracker tr;
  std::vector<Piece> pieces;
  int nodes = 0;
  StepState st;
};

TrackingPredictor::TrackingPredictor(const Scenario& sc, const ScenarioModels& m, const TargetState& tgt,
                                     const Eigen::Vector3d& c0, double step)
    : s_(std::make_unique<State>(sc, m, tgt, c0, step)) {}

TrackingPredictor::~TrackingPredictor() = default;

int TrackingPredictor::nodes() const {
  return s_->nodes;
}

bool TrackingPredictor::run(const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                            Eigen::MatrixXd& qd_out) {
  State& s = *s_;
  s.tr.restart(preferred_posture(s.m.chaser, s.sc.planner, q), qd);
  StepState& st = s.st;
  st.t = s.sc.t_approach;
  st.tgt = s.tgt0;
  st.R = R;
  st.q = q;
  qd_out.resize(q.size(), s.nodes);
  int col = 0;
  for (const Piece& pc : s.pieces) {
    const double h_main = regular_step(pc);
    const int total = piece_nodes(pc);
    if (!s.tr.eval(st.t, st.tgt, pc.homing, st.R, st.q, st.p1)) return false;
    if (pc.homing) {
      s.tr.hold_initial_offset(st.p1);
      if (!s.tr.eval(st.t, st.tgt, pc.homing, st.R, st.q, st.p1)) return false;
      qd_out.col(col++) = st.p1.qd;
    }
    for (int k = 0; k < total; ++k) {
      if (!step_to(st, pc, node_time(pc, k, total, h_main), s.m.target, s.tr)) return false;
      if (!s.tr.eval(st.t, st.tgt, pc.homing, st.R, st.q, st.p1)) return false;
      qd_out.col(col++) = st.p1.qd;
    }
  }
  return true;
}

}  // namespace tumblegrasp::planner::detail
