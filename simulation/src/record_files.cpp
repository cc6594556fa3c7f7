// The files of one run (write_record): record.csv and summary.json.
#include <cmath>
#include <filesystem>
#include <fstream>

#include "json_text.hpp"
#include "run_log.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/simulation/closed_loop.hpp"

namespace tumblegrasp::simulation {

namespace detail {

Json breach_json(const JointLimitBreach& b) {
  if (b.joint == 0) return nullptr;
  return {{"joint", b.joint},
          {"phase", b.phase},
          {"t", b.t},
          {"q_rad", b.q},
          {"limit_rad", b.limit},
          {"excess_rad", b.excess},
          {"q_ref_rad", b.q_ref},
          {"ref_margin_rad", b.ref_margin}};
}

Json margins_json(const RunOutcome& o) {
  static const char* const name[] = {"approach", "tracking", "rigidization"};
  Json s = Json::object();
  for (int p = 0; p < 3; ++p) {
    const JointLimitMargin& m = o.limit_margin[p];
    s[name[p]] = m.joint == 0 ? Json(nullptr) : Json{{"joint", m.joint}, {"margin_rad", m.margin}, {"t", m.t}};
  }
  return s;
}

}  // namespace detail

namespace {

using detail::fmt;
using detail::Json;
using detail::kDeg;

// dir/record.csv: a header, then one line per row (numbers as "%.9g"). Throws Error(IO).
void write_csv(const RunRecord& rec, const std::string& dir) {
  const std::string csv = dir + "/record.csv";
  std::ofstream f(csv);
  if (!f) throw Error(csv + ": cannot open for writing", ErrorKind::IO);
  const int n = rec.rows.empty() ? 0 : static_cast<int>(rec.rows[0].q.size());
  f << "t,phase";
  for (const char* name : {"q", "q_ref", "qd", "tau"})
    for (int i = 0; i < n; ++i) f << "," << name << i + 1;
  f << ",ee_x,ee_y,ee_z,g_x,g_y,g_z,g_est_x,g_est_y,g_est_z,omega_x,omega_y,omega_z,omega_est_x,omega_est_y,omega_est_"
       "z,"
       "vision_position_error,ekf_position_error,chi2,ee_error_position,ee_error_angle,"
       "ee_qw,ee_qx,ee_qy,ee_qz,g_qw,g_qx,g_qy,g_qz,g_est_qw,g_est_qx,g_est_qy,g_est_qz\n";
  for (const RecordRow& r : rec.rows) {
    f << fmt(r.t) << "," << r.phase;
    for (const Eigen::VectorXd* v : {&r.q, &r.q_ref, &r.qd, &r.tau})
      for (int i = 0; i < n; ++i) f << "," << fmt((*v)[i]);
    for (const Eigen::Vector3d* v : {&r.H_IE.p, &r.H_IG_true.p, &r.H_IG_est.p, &r.omega_true, &r.omega_est})
      for (int i = 0; i < 3; ++i) f << "," << fmt((*v)[i]);
    f << "," << fmt(r.vision_position_error) << "," << fmt(r.ekf_position_error) << "," << fmt(r.chi2) << ","
      << fmt(r.ee_error_position) << "," << fmt(r.ee_error_angle);
    for (const Eigen::Matrix3d* R : {&r.H_IE.R, &r.H_IG_true.R, &r.H_IG_est.R}) {
      const Eigen::Vector4d qw = dynamics::quaternion_wxyz(*R);
      for (int i = 0; i < 4; ++i) f << "," << fmt(qw[i]);
    }
    f << "\n";
  }
  if (!f) throw Error(csv + ": write failed", ErrorKind::IO);
}

// The configuration figures summary.json states.
Json config_json(const ClosedLoopConfig& cfg) {
  return {{"control_rate_hz", cfg.control_rate_hz},
          {"camera_rate_hz", cfg.camera.rate_hz},
          {"camera_latency_s", cfg.camera.latency_s},
          {"camera_noise", cfg.camera.noise},
          {"outlier_probability", cfg.camera.outlier_probability},
          {"capture_position_m", cfg.grasp.position_m},
          {"capture_angle_deg", cfg.grasp.angle_deg},
          {"observation_s", cfg.observation_s},
          {"limit_tolerance", cfg.limit_tolerance},
          {"rigidization_clamp", cfg.rigidization_clamp},
          {"rigidization_clamp_margin_deg", cfg.rigidization_clamp_margin * 180.0 / M_PI}};
}

// summary.json: the outcome (angles in deg), the configuration figures and the events.
Json summary_json(const RunRecord& rec, const ClosedLoopConfig& cfg) {
  const RunOutcome& o = rec.outcome;
  Json j = {{"success", o.success},
            {"failure", o.failure},
            {"failure_detail", o.failure_detail},
            {"joint_limit_breach", detail::breach_json(o.limit_breach)},
            {"joint_limit_margins", detail::margins_json(o)},
            {"key_true_rad_s", detail::list_json(o.key_true)},
            {"key_estimate_rad_s", detail::list_json(o.key_estimate)},
            {"key_selected_rad_s", detail::list_json(o.key_selected)},
            {"key_distance", o.key_distance},
            {"grasp_position_error_m", o.grasp_position_error},
            {"grasp_angle_error_deg", o.grasp_angle_error / kDeg},
            {"grasp_relative_speed_m_s", o.grasp_relative_speed},
            {"grasp_relative_rate_deg_s", o.grasp_relative_rate / kDeg},
            {"max_tracking_position_error_m", o.max_tracking_position_error},
            {"max_tracking_angle_error_deg", o.max_tracking_angle_error / kDeg},
            {"final_joint_rate_rad_s", o.final_joint_rate},
            {"max_torque_ratio", o.max_torque_ratio},
            {"max_joint_rate_ratio", o.max_joint_rate_ratio},
            {"torque_saturated_steps", o.torque_saturated_steps},
            {"camera_frames", o.frames},
            {"ekf_applied", o.applied},
            {"ekf_rejected_outliers", o.rejected_outliers},
            {"ekf_reinitializations", o.ekf_reinitializations},
            {"camera_dropped", o.dropped},
            {"config", config_json(cfg)},
            {"events", Json::array()}};
  if (!o.refine.empty()) j["refine"] = o.refine;  // runs with ClosedLoopConfig::refine
  for (const Event& e : rec.events) j["events"].push_back({{"t", e.t}, {"kind", e.kind}, {"detail", e.detail}});
  return j;
}

}  // namespace

std::string limit_breach_json(const JointLimitBreach& b) {
  return detail::inline_text(detail::breach_json(b));
}

std::string limit_margins_json(const RunOutcome& o) {
  return detail::inline_text(detail::margins_json(o));
}

void write_record(const RunRecord& rec, const ClosedLoopConfig& cfg, const std::string& dir) {
  std::filesystem::create_directories(dir);
  write_csv(rec, dir);
  const std::string js = dir + "/summary.json";
  std::ofstream j(js);
  if (!j) throw Error(js + ": cannot open for writing", ErrorKind::IO);
  detail::write_document(j, summary_json(rec, cfg));
  if (!j) throw Error(js + ": write failed", ErrorKind::IO);
}

}  // namespace tumblegrasp::simulation
