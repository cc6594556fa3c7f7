#include "recorder.hpp"

namespace tumblegrasp::simulation::detail {

void Recorder::append(double t, const RowSources& s) {
  RecordRow row;
  row.t = t;
  row.phase = s.phases.phase();
  row.q = s.q;
  row.q_ref = s.phases.q_ref(s.q);
  row.qd = s.qd;
  row.tau = s.phases.tau();
  row.H_IE = s.truth.H_IE;
  row.H_IG_true = s.truth.H_IG;
  Vector6d twist;
  if (s.ekf_ready) control::grasp_frame_from_estimate(s.est, s.H_TG, row.H_IG_est, twist);
  row.omega_true = s.omega_true;
  row.omega_est = s.est.omega_T;
  row.vision_position_error = s.vision_error;
  row.ekf_position_error = (row.H_IG_est.p - s.truth.H_IG.p).norm();
  row.chi2 = s.chi2;
  row.ee_error_position = s.phases.ee_error_position();
  row.ee_error_angle = s.phases.ee_error_angle();
  rows_.push_back(std::move(row));
}

}  // namespace tumblegrasp::simulation::detail
