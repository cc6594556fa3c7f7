// The approach NLP's constraint layout: rows, bounds, names, kinds and the Jacobian structure.
#include "approach_impl.hpp"

namespace tumblegrasp::planner {

void ApproachProblem::Impl::build_layout() {
  const PlannerSettings& ps = scenario.planner;
  rows_per_via = 2 * n;
  row_start = row_via + vias * rows_per_via;
  row_ctrl = row_start + n;
  row_camera = row_ctrl + n * nb;
  row_lookahead = row_camera + 4 * cams;
  row_collision = row_lookahead + n;
  ncon = row_collision + vias * static_cast<int>(collision_groups.size());
  reset_rows(ncon);
  using FK = synthesizer::FailureKind;
  auto row = [&](std::string name, FK kind, int index, double t) { add_row(std::move(name), kind, index, t); };
  const char* axes[3] = {"x", "y", "z"};
  for (const char* what : {"position", "orientation", "velocity", "angular_velocity"})
    for (int i = 0; i < 3; ++i) row(std::string("terminal.") + what + "." + axes[i], FK::Terminal, -1, T);
  const double inf = 2e19;  // Ipopt's infinity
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
  for (int c = 0; c < cams; ++c) {
    const int r0 = row_camera + 4 * c;
    const std::string p = "camera[" + std::to_string(c + 1) + "].";
    const double t_c = (c + 1) * T / cams;
    row(p + "fov_pitch", FK::FovPitch, -1, t_c);
    g_lo[r0] = -inf;
    const double keep = 1.0 - ps.camera_margin;
    g_hi[r0] = keep * keep * ps.pitch_delta * ps.pitch_delta;
    row(p + "depth", FK::Depth, -1, t_c);
    g_lo[r0 + 1] = kMinDepth;
    g_hi[r0 + 1] = inf;
    // Eqs. 9-10 as |v| <= k z, squared: v^2 - (k z)^2 <= 0 (m^2/s^2). With the depth row
    // (z >= kMinDepth > 0) this is the same set as |v / z| <= k, without the division: the
    // initial guesses pass the Target's CoM behind the camera (z through 0), where v / z and its
    // gradient blow up and Ipopt spent most of its iterations (README: Performance).
    pixel_bound = {keep * ps.pixel_velocity_max_x, keep * ps.pixel_velocity_max_y};
    row(p + "pixel_velocity_x", FK::PixelVelocityX, -1, t_c);
    g_lo[r0 + 2] = -inf;
    g_hi[r0 + 2] = 0.0;
    row(p + "pixel_velocity_y", FK::PixelVelocityY, -1, t_c);
    g_lo[r0 + 3] = -inf;
    g_hi[r0 + 3] = 0.0;
  }
  // Hand-over to tracking: q(t_f1) + qd(t_f1) / k within the margin-tightened limits, k the tracking
  // law's limit gain. It is the condition under which the law's rate bound near a position limit
  // (k times the distance to it) does not bind at t_f1, so the joint rates stay continuous there.
  lookahead = 1.0 / TrackingOptions{}.limit_gain;
  for (int j = 0; j < n; ++j) {
    row("terminal.lookahead[" + std::to_string(j) + "]", FK::Lookahead, j, T);
    g_lo[row_lookahead + j] = limits.q_lo[j];
    g_hi[row_lookahead + j] = limits.q_hi[j];
    linear[static_cast<size_t>(row_lookahead + j)] = true;
  }
  for (int v = 0; v < vias; ++v)
    for (size_t k = 0; k < collision_groups.size(); ++k) {
      row("via[" + std::to_string(v + 1) + "].collision." + collision::group_name(collision_groups[k]), FK::Collision, -1,
          (v + 1) * T / vias);
      g_lo[row_collision + v * static_cast<int>(collision_groups.size()) + static_cast<int>(k)] = 0.0;
      g_hi[row_collision + v * static_cast<int>(collision_groups.size()) + static_cast<int>(k)] = inf;
    }
  // Structure: linear rows touch the active basis functions of their own joint only.
  structure = {};
  for (int r = 0; r < ncon; ++r) {
    if (!linear[static_cast<size_t>(r)]) {
      for (int c = 0; c < nvar; ++c) {
        structure.rows.push_back(r);
        structure.cols.push_back(c);
      }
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
