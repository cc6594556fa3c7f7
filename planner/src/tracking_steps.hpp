// The tracking phase's step plan and its RKMK4 step (header tracking.hpp), shared by track()
// (tracking.cpp) and the approach's tracking-row prediction (tracking_predictor.cpp).
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "tracking_law.hpp"
#include "tumblegrasp/core/so3_integrate.hpp"

namespace tumblegrasp::planner::detail {

// Separates the two samples of the doubled node at the end of homing (s). Small against any step,
// large against the rounding of maneuver times (~4e-15 s at 20 s).
constexpr double kDoubledNodeGap = 1e-6;

// One piece of the step plan: the homing piece or the dwell piece after it, [t_begin, t_end] (s)
// in `steps` equal steps, after the kDoubledNodeGap step when `lead_step`.
struct Piece {
  bool homing;
  double t_begin, t_end;
  int steps;
  bool lead_step;  // first step is the kDoubledNodeGap step
};

// Piece pc's regular step (s) and its node count after its start (the kDoubledNodeGap node
// included when lead_step).
inline double regular_step(const Piece& pc) {
  return (pc.t_end - pc.t_begin - (pc.lead_step ? kDoubledNodeGap : 0.0)) / pc.steps;
}
inline int piece_nodes(const Piece& pc) {
  return pc.steps + (pc.lead_step ? 1 : 0);
}

// The step plan from t1 to t2 (s): the homing piece [t1, t1 + homing_duration] in N1 equal steps;
// the dwell piece (if any time is left) starts with the tiny step to the doubled node, then N2
// equal steps to t2. Steps are at most planner.tracking_step long.
inline std::vector<Piece> step_plan(const PlannerSettings& ps, double t1, double t2) {
  const double Th = ps.homing_duration;
  const double ts = t1 + Th;
  std::vector<Piece> pieces;
  pieces.push_back({true, t1, ts, std::max(1, static_cast<int>(std::ceil(Th / ps.tracking_step - 1e-9))), false});
  const double dwell = t2 - ts - kDoubledNodeGap;
  if (dwell > 0.0)
    pieces.push_back({false, ts, t2, std::max(1, static_cast<int>(std::ceil(dwell / ps.tracking_step - 1e-9))), true});
  return pieces;
}

// The integration's state at a node: time (s), Target, base attitude R_IB, joints, the node's
// sample p1 (the first stage of the next step), and the index of the last homing sample.
struct StepState {
  double t;
  TargetState tgt;
  Eigen::Matrix3d R;
  Eigen::VectorXd q;
  Point p1, p_stage;
  so3::Rkmk4Workspace<Eigen::VectorXd> ws;
  int homing_last = -1;
};

// Time of node k + 1 of piece pc (`total` steps, the regular ones h_main s long), counted from the
// piece's start so the times do not accumulate rounding; the last is exact.
inline double node_time(const Piece& pc, int k, int total, double h_main) {
  if (k == total - 1) return pc.t_end;
  if (pc.lead_step) return pc.t_begin + kDoubledNodeGap + k * h_main;
  return pc.t_begin + (k + 1) * h_main;
}

// One RKMK4 step on SO(3) x R^n (the joints) from s.t to t_next, the law of piece pc evaluated at
// each stage (the Target propagated by `target`) and again at the new node into s.p1; false if the
// law or the step fails.
inline bool step_to(StepState& s, const Piece& pc, double t_next, const dynamics::TargetModel& target, Tracker& tr) {
  const double h = t_next - s.t;
  const TargetState tgt_mid = dynamics::propagate_target(target, s.tgt, 0.5 * h);
  const TargetState tgt_next = dynamics::propagate_target(target, tgt_mid, 0.5 * h);
  auto law = [&](int stage, const Eigen::Matrix3d& Rs, const Eigen::VectorXd& qs, Eigen::Vector3d& w,
                 Eigen::VectorXd& qd) {
    if (!tr.eval(s.t + so3::kRkmk4Nodes[stage] * h, stage == 3 ? tgt_next : tgt_mid, pc.homing, Rs, qs, s.p_stage))
      return false;
    w = s.p_stage.w_B;
    qd = s.p_stage.qd;
    return true;
  };
  if (!so3::rkmk4_step(s.R, s.q, h, s.p1.w_B, s.p1.qd, law, s.ws)) return false;
  s.t = t_next;
  s.tgt = tgt_next;
  return true;
}

// The sharpness of the tracking rows' soft maximum (ApproachProblem, tracking.qd[j]): it lies above
// the largest |qd_j| / qd_max_j by at most log(2 nodes) / kTrackingRowSharpness.
inline constexpr double kTrackingRowSharpness = 200.0;

// The nodes of the tracking phase [t1, t2] (s) stepped with steps of at most `step` s: the homing
// piece's steps + 1, the dwell piece's + 1.
inline int tracking_nodes(const PlannerSettings& ps, double t1, double t2, double step) {
  PlannerSettings coarse = ps;
  coarse.tracking_step = step;
  int nodes = 0;
  for (const Piece& pc : step_plan(coarse, t1, t2)) nodes += piece_nodes(pc) + (pc.homing ? 1 : 0);
  return nodes;
}

// Empty if the tracking rows' settings (PhaseSettings::tracking_rows and the fields after it) can
// hold; else why not, naming the scenario fields. The rows' bound must exceed the planner's velocity
// fraction plus the soft maximum's slack: a joint that the tracking law's saturation holds on its
// planner bound would otherwise break its row.
inline std::string tracking_rows_problem(const PlannerSettings& ps, double t_tracking) {
  const PhaseSettings& a = ps.approach;
  if (a.tracking_rows == TrackingRows::None) return "";
  const double f = a.tracking_rate_fraction, step = a.tracking_prediction_step;
  if (!(f > 0.0 && f <= 1.0))
    return "field 'planner.approach.tracking_rate_fraction': " + std::to_string(f) + ", expected in (0, 1]";
  if (!(std::isfinite(step) && step > 0.0 && step <= t_tracking))
    return "field 'planner.approach.tracking_prediction_step_s': " + std::to_string(step) +
           " s, expected in (0, phases.tracking_s = " + std::to_string(t_tracking) + "]";
  const double slack = std::log(2.0 * tracking_nodes(ps, 0.0, t_tracking, step)) / kTrackingRowSharpness;
  if (!(f > ps.velocity_fraction + slack))
    return "field 'planner.approach.tracking_rate_fraction': " + std::to_string(f) +
           " must exceed planner.limits.velocity_fraction (" + std::to_string(ps.velocity_fraction) +
           ") plus the rows' soft-maximum slack (" + std::to_string(slack) +
           "), or the joints the tracking law holds on their bound break their rows";
  return "";
}

}  // namespace tumblegrasp::planner::detail
