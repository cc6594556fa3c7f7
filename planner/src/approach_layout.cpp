// The approach NLP's constraint layout: rows, bounds, names, kinds and the Jacobian structure.
#include "approach_impl.hpp"
#include "tracking_steps.hpp"

namespace tumblegrasp::planner {

namespace {
constexpr double kIpoptInfinity = 2e19;  // Ipopt's infinity: the bound of a one-sided row
}  // namespace

void ApproachProblem::Impl::build_layout() {
  rows_per_via = 2 * n;
  row_start = row_via + vias * rows_per_via;
  row_ctrl = row_start + n;
  row_camera = row_ctrl + n * nb;
  row_lookahead = row_camera + 4 * cams;
  row_collision = row_lookahead + n;
  row_tracking = row_collision + vias * static_cast<int>(collision_groups.size());
  // Checked for `repair` too, so that a scenario built in code fails here and not in a search's repair.
  if (const std::string why = detail::tracking_rows_problem(scenario.planner, scenario.t_tracking); !why.empty())
    throw Error("approach problem: " + why, ErrorKind::Usage);
  tracking_count = scenario.planner.approach.tracking_rows == TrackingRows::Always ? n : 0;
  ncon = row_tracking + tracking_count;
  reset_rows(ncon);
  const char* axes[3] = {"x", "y", "z"};
  for (const char* what : {"position", "orientation", "velocity", "angular_velocity"})
    for (int i = 0; i < 3; ++i)
      add_row(std::string("terminal.") + what + "." + axes[i], synthesizer::FailureKind::Terminal, -1, T);
  for (int v = 0; v < vias; ++v) {
    const int r0 = row_via + v * rows_per_via;
    const std::string p = "via[" + std::to_string(v + 1) + "].";
    const double t_v = (v + 1) * T / vias;
    add_joint_rows(r0, p, t_v, limits);
  }
  add_torque_rows(row_start, "start.", 0.0, limits);
  std::vector<double> t_ctrl;
  for (int l = 0; l < nb; ++l) t_ctrl.push_back(T * basis.greville_fraction(l + 2));
  add_control_point_rows(row_ctrl, nb, t_ctrl, limits);
  for (int c = 0; c < cams; ++c) add_camera_layout_rows(c);
  add_lookahead_rows();
  std::vector<double> t_via;
  for (int v = 0; v < vias; ++v) t_via.push_back((v + 1) * T / vias);
  add_collision_rows(row_collision, t_via, collision_groups, kIpoptInfinity);
  add_tracking_rows();
  build_structure();
}

void ApproachProblem::Impl::add_tracking_rows() {
  if (tracking_count == 0) return;
  const double f = scenario.planner.approach.tracking_rate_fraction;
  nominal_rate = joint_limits(models.chaser, 0.0, 1.0, 1.0).qd_max;
  for (int j = 0; j < n; ++j) {
    if (!(nominal_rate[j] > 0.0))
      throw Error("approach problem: tracking rows need a positive velocity limit for joint " +
                      models.chaser.joint_names[static_cast<size_t>(j)] + " of '" + models.chaser.name + "'",
                  ErrorKind::Usage);
    add_row("tracking.qd[" + std::to_string(j) + "]", synthesizer::FailureKind::JointVelocity, j, T);
    g_lo[row_tracking + j] = -kIpoptInfinity;
    g_hi[row_tracking + j] = f;
  }
}

void ApproachProblem::Impl::add_camera_layout_rows(int c) {
  using FK = synthesizer::FailureKind;
  const PlannerSettings& ps = scenario.planner;
  const double inf = kIpoptInfinity;
  const int r0 = row_camera + 4 * c;
  const std::string p = "camera[" + std::to_string(c + 1) + "].";
  const double t_c = (c + 1) * T / cams;
  add_row(p + "fov_pitch", FK::FovPitch, -1, t_c);
  g_lo[r0] = -inf;
  const double keep = 1.0 - ps.camera_margin;
  g_hi[r0] = keep * keep * ps.pitch_delta * ps.pitch_delta;
  add_row(p + "depth", FK::Depth, -1, t_c);
  g_lo[r0 + 1] = kMinDepth;
  g_hi[r0 + 1] = inf;
  // Eqs. 9-10 as |v| <= k z, squared: v^2 - (k z)^2 <= 0 (m^2/s^2). With the depth row
  // (z >= kMinDepth > 0) this is the same set as |v / z| <= k, without the division: the
  // initial guesses pass the Target's CoM behind the camera (z through 0), where v / z and its
  // gradient blow up and Ipopt spent most of its iterations (README: Performance).
  pixel_bound = {keep * ps.pixel_velocity_max_x, keep * ps.pixel_velocity_max_y};
  add_row(p + "pixel_velocity_x", FK::PixelVelocityX, -1, t_c);
  g_lo[r0 + 2] = -inf;
  g_hi[r0 + 2] = 0.0;
  add_row(p + "pixel_velocity_y", FK::PixelVelocityY, -1, t_c);
  g_lo[r0 + 3] = -inf;
  g_hi[r0 + 3] = 0.0;
}

void ApproachProblem::Impl::add_lookahead_rows() {
  // Hand-over to tracking: q(t_f1) + qd(t_f1) / k within the margin-tightened limits, k the tracking
  // law's limit gain. It is the condition under which the law's rate bound near a position limit
  // (k times the distance to it) does not bind at t_f1, so the joint rates stay continuous there.
  lookahead = 1.0 / TrackingOptions{}.limit_gain;
  for (int j = 0; j < n; ++j) {
    add_row("terminal.lookahead[" + std::to_string(j) + "]", synthesizer::FailureKind::Lookahead, j, T);
    g_lo[row_lookahead + j] = limits.q_lo[j];
    g_hi[row_lookahead + j] = limits.q_hi[j];
    linear[static_cast<size_t>(row_lookahead + j)] = true;
  }
}

void ApproachProblem::Impl::build_structure() {
  // Linear rows touch the active basis functions of their own joint only.
  structure = {};
  for (int r = 0; r < ncon; ++r) {
    if (!linear[static_cast<size_t>(r)]) {
      add_dense_structure_row(r, nvar);
      continue;
    }
    if (r >= row_lookahead) {
      const int j = r - row_lookahead;
      for (int c = 0; c < nb; ++c) {
        structure.rows.push_back(r);
        structure.cols.push_back(j * nb + c);
      }
      continue;
    }
    if (r >= row_ctrl) {  // the parameter itself
      structure.rows.push_back(r);
      structure.cols.push_back(r - row_ctrl);
      continue;
    }
    // qd at a via point: the active basis functions of its joint.
    const int v = (r - row_via) / rows_per_via;
    const int j = (r - row_via) % rows_per_via;
    double w[4];
    const int first = basis.weights((v + 1) * T / vias, T, 1, w);
    for (int i = 0; i < 4; ++i) {
      const int c = first + i;
      if (c < 2) continue;  // c_0, c_1 are fixed by q(0), qd(0)
      structure.rows.push_back(r);
      structure.cols.push_back(j * nb + c - 2);
    }
  }
}

}  // namespace tumblegrasp::planner
