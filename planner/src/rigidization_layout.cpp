// The rigidization NLP's setup: the start state's checks, the compound ("mod") model and its
// momentum, the constraint rows and the Jacobian structure.
#include <cmath>
#include <limits>
#include <set>

#include "rigidization_impl.hpp"
#include "tumblegrasp/dynamics/payload.hpp"

namespace tumblegrasp::planner {

using detail::num;

namespace {

void require_finite(const Eigen::Ref<const Eigen::MatrixXd>& v, const std::string& field) {
  for (Eigen::Index i = 0; i < v.size(); ++i)
    if (!std::isfinite(v.data()[i]))
      throw Error("rigidization problem: " + field + " has a non-finite value (" + num(v.data()[i]) + " at entry " +
                      std::to_string(i) + ")",
                  ErrorKind::Usage);
}

void require_rotation(const Eigen::Matrix3d& R, const std::string& field) {
  require_finite(R, field);
  const double err = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (err > 1e-6 || R.determinant() < 0.0)
    throw Error("rigidization problem: " + field + " must be a rotation matrix (orthonormal, det +1); R^T R - 1 is " +
                    num(err) + " off, det " + num(R.determinant()),
                ErrorKind::Usage);
}

}  // namespace

RigidizationProblem::Impl::Impl(const Scenario& sc, const ScenarioModels& m, const RigidizationStart& st)
    : scenario(sc), models(m), start(st) {
  const PlannerSettings& ps = sc.planner;
  const dynamics::Model& chaser = m.chaser;
  n = chaser.n_joints;
  if (n != detail::kJoints) {
    throw Error("rigidization problem: model '" + chaser.name + "' has " + std::to_string(n) +
                " joints; the planner's derivative evaluators are sized for " + std::to_string(detail::kJoints));
  }
  nb = ps.rigidization.free_parameters;
  steps = ps.rigidization.integration_steps;
  vias = ps.rigidization.via_points;
  accel_weight = ps.rigidization.acceleration_weight;
  T = sc.t_rigidization;
  if (nb < 1)
    throw Error("rigidization problem: planner.rigidization.free_parameters must be >= 1, got " + std::to_string(nb));
  if (steps <= 0 || vias <= 0 || steps % vias != 0) {
    throw Error("rigidization problem: planner.rigidization.integration_steps (" + std::to_string(steps) +
                ") must be a positive multiple of via_points (" + std::to_string(vias) + ")");
  }
  if (!(T > 0.0) || !std::isfinite(T))
    throw Error("rigidization problem: phases.rigidization_s must be > 0, got " + num(T));
  nvar = n * nb;
  h = T / steps;
  init_spline(synthesizer::EndCondition::Rest);

  validate_start();

  // The mod model: the Target fixed to E where it is at the grasp.
  ee = m.end_effector_frame;
  dynamics::Data d(chaser);
  dynamics::forward_kinematics(chaser, d, start.H_IB, start.q);
  // Momentum: the chaser's is zero before the grasp, so the compound carries the Target's.
  dynamics::TargetGrasp grasp =
      dynamics::grasp_target(chaser, ee, d.frame_pose[static_cast<size_t>(ee)], m.target, start.target);
  compound = std::move(grasp.compound);
  H_ET = grasp.H_ET;
  momentum.P = grasp.P;
  L_O = grasp.L_O;
  dynamics::Data dc(compound);
  dynamics::forward_kinematics(compound, dc, start.H_IB, start.q);
  dynamics::center_of_mass(compound, dc);
  c0 = dc.com;
  mass = dc.mass;
  momentum.L_c = L_O - c0.cross(momentum.P);

  gauss_legendre(ps.rigidization.cost_points_per_span, gauss_t, gauss_w);  // cost quadrature

  limits = planner_joint_limits(chaser, ps);
  if (m.collision) {
    const collision::CollisionModel& cm = *m.collision;
    target_body = chaser.frames[static_cast<size_t>(ee)].body;
    H_body_T = chaser.frames[static_cast<size_t>(ee)].placement * H_ET;
    const int tb = target_body;
    auto keep = [&cm, tb](const collision::CollisionPair& p) {
      const collision::Shape& b = cm.shapes()[static_cast<size_t>(p.b)];
      return !p.near_grasp_allowed && !(b.on_target && cm.shapes()[static_cast<size_t>(p.a)].geometry.body == tb);
    };
    collision_groups = detail::present_groups(cm, keep);
    for (collision::PairGroup grp : collision_groups) collision_counted.push_back(detail::group_mask(cm, grp, keep));
  }
  build_layout();
}

void RigidizationProblem::Impl::validate_start() const {
  const dynamics::Model& chaser = models.chaser;
  if (!std::isfinite(start.t))
    throw Error("rigidization problem: start.t must be finite, got " + num(start.t), ErrorKind::Usage);
  require_rotation(start.H_IB.R, "start.H_IB.R");
  require_finite(start.H_IB.p, "start.H_IB.p");
  for (const auto* v : {&start.q, &start.qd}) {
    const char* field = (v == &start.q) ? "start.q" : "start.qd";
    if (v->size() != n)
      throw Error("rigidization problem: " + std::string(field) + " has " + std::to_string(v->size()) +
                      " entries, expected " + std::to_string(n) + " (one per joint of '" + chaser.name + "')",
                  ErrorKind::Usage);
    require_finite(*v, field);
  }
  require_rotation(start.target.H_IT.R, "start.target.H_IT.R");
  require_finite(start.target.H_IT.p, "start.target.H_IT.p");
  require_finite(start.target.omega_T, "start.target.omega_T");
  require_finite(start.target.v_com, "start.target.v_com");
  for (int j = 0; j < n; ++j) {
    const std::string joint = "'" + chaser.joint_names[static_cast<size_t>(j)] + "'";
    if (start.q[j] < chaser.q_min[j] || start.q[j] > chaser.q_max[j])
      throw Error("rigidization problem: start.q[" + std::to_string(j) + "] = " + num(start.q[j]) +
                      " rad is outside the position limits [" + num(chaser.q_min[j]) + ", " + num(chaser.q_max[j]) +
                      "] of joint " + joint,
                  ErrorKind::Usage);
    if (std::abs(start.qd[j]) > chaser.qd_max[j])
      throw Error("rigidization problem: start.qd[" + std::to_string(j) + "] = " + num(start.qd[j]) +
                      " rad/s exceeds the velocity limit " + num(chaser.qd_max[j]) + " of joint " + joint,
                  ErrorKind::Usage);
  }
}

void RigidizationProblem::Impl::build_layout() {
  rows_per_via = 2 * n;
  row_start = vias * rows_per_via;
  row_ctrl = row_start + n;
  row_early = row_ctrl + n * nb;
  // c_1 = q0 + qd0 h / 3 is fixed by the grasp state and may lie outside the bounds (a joint near
  // its limit moving towards it), where the convex hull guarantees nothing: q is held at the via
  // points of the spans c_1 is active on, the first two.
  early_vias = 0;
  while (early_vias < vias && via_time(early_vias) < 2.0 * T / basis.num_spans() - 1e-12) ++early_vias;
  row_collision = row_early + early_vias * n;
  const int G = static_cast<int>(collision_groups.size());
  ncon = row_collision + vias * G;
  reset_rows(ncon);
  for (int v = 0; v < vias; ++v)
    add_joint_rows(v * rows_per_via, "via[" + std::to_string(v + 1) + "].", start.t + via_time(v), limits);
  add_torque_rows(row_start, "start.", start.t, limits);
  std::vector<double> t_ctrl;
  for (int l = 0; l < nb; ++l) t_ctrl.push_back(start.t + T * basis.greville_fraction(l + 2));
  add_control_point_rows(row_ctrl, nb, t_ctrl, limits);
  for (int v = 0; v < early_vias; ++v)
    for (int j = 0; j < n; ++j) {
      const int r = row_early + v * n + j;
      add_row("via[" + std::to_string(v + 1) + "].q[" + std::to_string(j) + "]",
              synthesizer::FailureKind::JointPosition, j, start.t + via_time(v));
      g_lo[r] = limits.q_lo[j];
      g_hi[r] = limits.q_hi[j];
      linear[static_cast<size_t>(r)] = true;
    }
  std::vector<double> t_via;
  for (int v = 0; v < vias; ++v) t_via.push_back(start.t + via_time(v));
  add_collision_rows(row_collision, t_via, collision_groups, std::numeric_limits<double>::infinity());
  build_structure();
}

void RigidizationProblem::Impl::add_active_structure(int r, int v, int deriv, int j0, int j1) {
  double w[4];
  const int first = basis.weights(via_time(v), T, deriv, w);
  std::set<int> cols;
  for (int j = j0; j < j1; ++j)
    for (int i = 0; i < 4; ++i) {
      const int p = param_of(first + i);
      if (p >= 0) cols.insert(j * nb + p);
    }
  for (int c : cols) {
    structure.rows.push_back(r);
    structure.cols.push_back(c);
  }
}

void RigidizationProblem::Impl::build_structure() {
  const int G = static_cast<int>(collision_groups.size());
  structure = {};
  for (int r = 0; r < ncon; ++r) {
    if (r >= row_collision) {
      add_active_structure(r, (r - row_collision) / G, 0, 0,
                           n);  // q of every joint at its via point
    } else if (!linear[static_cast<size_t>(r)]) {
      add_dense_structure_row(r, nvar);
    } else if (r >= row_early) {  // q of joint j at an early via point
      add_active_structure(r, (r - row_early) / n, 0, (r - row_early) % n, (r - row_early) % n + 1);
    } else if (r >= row_ctrl) {  // the parameter itself
      structure.rows.push_back(r);
      structure.cols.push_back(r - row_ctrl);
    } else {  // qd of joint j at its via point
      const int j = r % rows_per_via;
      add_active_structure(r, r / rows_per_via, 1, j, j + 1);
    }
  }
}

}  // namespace tumblegrasp::planner
