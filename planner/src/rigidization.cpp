#include "tumblegrasp/planner/rigidization.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>

#include "collision_rows.hpp"
#include "free_floating_eval.hpp"
#include "phase_spline.hpp"
#include "row_layout.hpp"
#include "tumblegrasp/core/so3_integrate.hpp"
#include "tumblegrasp/dynamics/payload.hpp"
#include "tumblegrasp/synthesizer/bspline.hpp"

namespace tumblegrasp::planner {

using dynamics::SE3;
using dynamics::TargetState;

namespace {

std::string num(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

void require_finite(const Eigen::Ref<const Eigen::MatrixXd>& v, const std::string& field) {
  for (Eigen::Index i = 0; i < v.size(); ++i)
    if (!std::isfinite(v.data()[i]))
      throw Error("rigidization problem: " + field + " has a non-finite value (" + num(v.data()[i]) +
                      " at entry " + std::to_string(i) + ")",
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

// The scratch of one evaluating thread (RigidizationProblem::Workspace): the problem (Impl) is not
// changed by an evaluation.
struct RigidizationProblem::Workspace::Data {
  const RigidizationProblem::Impl* owner;  // the problem it is sized for
  detail::MomentumEvaluators ev;
  Eigen::MatrixXd jac_dense;  // ncon x nvar
  std::unique_ptr<dynamics::Data> collision_fk;
  std::unique_ptr<collision::CollisionData> collision_data;

  explicit Data(const RigidizationProblem::Impl& m);
};

struct RigidizationProblem::Impl : detail::PhaseSpline, detail::RowLayout {
  using Work = RigidizationProblem::Workspace::Data;
  Scenario scenario;
  ScenarioModels models;
  RigidizationStart start;
  dynamics::Model compound;
  int ee = -1;
  SE3 H_ET;
  detail::Momentum momentum;
  double mass = 0.0;
  Eigen::Vector3d c0, L_O;  // compound CoM at the grasp; angular momentum about I's origin
  int nvar = 0, steps = 0, vias = 0, ncon = 0, rows_per_via = 0, row_start = 0, row_ctrl = 0;
  int early_vias = 0, row_early = 0;  // the via points where c_1 (fixed by the grasp state) is active
  double h = 0.0;
  double accel_weight = 0.0;  // planner.rigidization.acceleration_weight
  std::vector<double> gauss_t, gauss_w;
  JointLimits limits;  // planner.limits
  JacobianStructure structure;
  // Collision rows (after the 3 n rows of every via point): one per via point and pair group, the
  // soft minimum of distance - margin over the group's pairs (collision_rows.hpp), >= 0. After the
  // grasp the Target moves with E's body, so every distance depends on q alone. Not counted: the
  // pairs allowed near the grasp (the gripper closes on the ring) and the pairs between a Target
  // shape and a shape on E's body (gripper, last link: their distance is fixed by the grasp).
  std::vector<collision::PairGroup> collision_groups;
  std::vector<std::vector<char>> collision_counted;  // per group
  int row_collision = 0;
  int target_body = -1;  // chaser body carrying E (and the Target after the grasp)
  SE3 H_body_T;          // Target frame T in that body

  // The integrated base attitude: R and S at the nodes t_k = k h, and each step's rate w_k (in B)
  // with its derivative, which also interpolate the attitude inside the step.
  struct Trajectory {
    std::vector<Eigen::Matrix3d> R;
    std::vector<Eigen::MatrixXd> S;
    std::vector<Eigen::Vector3d> w;
    std::vector<Eigen::MatrixXd> dw;
  };

  Impl(const Scenario& sc, const ScenarioModels& m, const RigidizationStart& st)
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

  void validate_start() const {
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
                        " rad is outside the position limits [" + num(chaser.q_min[j]) + ", " +
                        num(chaser.q_max[j]) + "] of joint " + joint,
                    ErrorKind::Usage);
      if (std::abs(start.qd[j]) > chaser.qd_max[j])
        throw Error("rigidization problem: start.qd[" + std::to_string(j) + "] = " + num(start.qd[j]) +
                        " rad/s exceeds the velocity limit " + num(chaser.qd_max[j]) + " of joint " + joint,
                    ErrorKind::Usage);
    }
  }

  void build_layout() {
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
    using FK = synthesizer::FailureKind;
    auto row = [&](std::string name, FK kind, int index, double t) {
      add_row(std::move(name), kind, index, start.t + t);
    };
    for (int v = 0; v < vias; ++v)
      add_joint_rows(v * rows_per_via, "via[" + std::to_string(v + 1) + "].", start.t + via_time(v), limits);
    add_torque_rows(row_start, "start.", start.t, limits);
    std::vector<double> t_ctrl;
    for (int l = 0; l < nb; ++l) t_ctrl.push_back(start.t + T * basis.greville_fraction(l + 2));
    add_control_point_rows(row_ctrl, nb, t_ctrl, limits);
    for (int v = 0; v < early_vias; ++v)
      for (int j = 0; j < n; ++j) {
        const int r = row_early + v * n + j;
        add_row("via[" + std::to_string(v + 1) + "].q[" + std::to_string(j) + "]", FK::JointPosition, j,
                start.t + via_time(v));
        g_lo[r] = limits.q_lo[j];
        g_hi[r] = limits.q_hi[j];
        linear[static_cast<size_t>(r)] = true;
      }
    for (int v = 0; v < vias; ++v)
      for (int k = 0; k < G; ++k) {
        row("via[" + std::to_string(v + 1) + "].collision." + collision::group_name(collision_groups[static_cast<size_t>(k)]),
            FK::Collision, -1, via_time(v));
        g_lo[row_collision + v * G + k] = 0.0;
        g_hi[row_collision + v * G + k] = std::numeric_limits<double>::infinity();
      }
    structure = {};
    // Row r touches the parameters active at via point v of the joints [j0, j1) (with
    // EndCondition::Rest the last parameter is two control points: each column is listed once).
    auto add_active = [&](int r, int v, int deriv, int j0, int j1) {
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
    };
    for (int r = 0; r < ncon; ++r) {
      if (r >= row_collision) {
        add_active(r, (r - row_collision) / G, 0, 0, n);  // q of every joint at its via point
      } else if (!linear[static_cast<size_t>(r)]) {
        for (int c = 0; c < nvar; ++c) {
          structure.rows.push_back(r);
          structure.cols.push_back(c);
        }
      } else if (r >= row_early) {  // q of joint j at an early via point
        add_active(r, (r - row_early) / n, 0, (r - row_early) % n, (r - row_early) % n + 1);
      } else if (r >= row_ctrl) {  // the parameter itself
        structure.rows.push_back(r);
        structure.cols.push_back(r - row_ctrl);
      } else {  // qd of joint j at its via point
        const int j = r % rows_per_via;
        add_active(r, r / rows_per_via, 1, j, j + 1);
      }
    }
  }

  double via_time(int v) const { return (v + 1) * T / vias; }

  Eigen::MatrixXd control_points(const Eigen::VectorXd& x) const { return spline_points(x, start.q, start.qd); }

  // d w / dx for the prepared joint state at attitude sensitivity S.
  Eigen::MatrixXd rate_derivative(const detail::RateJacobian& J, const Basis& b, const Eigen::MatrixXd& S) const {
    Eigen::MatrixXd dw = J.theta * S;
    for (int a = 0; a < 3; ++a) {
      chain(b, 0, J.q.row(a), dw.row(a));
      chain(b, 1, J.qd.row(a), dw.row(a));
    }
    return dw;
  }

  // The base attitude over the phase with the evaluators `e` (the problem's own or a caller's scratch).
  void integrate(const Eigen::MatrixXd& C, bool derivatives, Trajectory& tr, detail::MomentumEvaluators& e) const {
    Eigen::Matrix3d R = start.H_IB.R;
    Eigen::MatrixXd S = Eigen::MatrixXd::Zero(3, nvar);
    tr.R.assign(1, R);
    tr.S.clear();
    tr.w.clear();
    tr.dw.clear();
    if (derivatives) tr.S.push_back(S);
    Eigen::VectorXd q, qd, qdd;
    for (int s = 0; s < steps; ++s) {
      const Basis b = joint_state(C, (s + 0.5) * h, q, qd, qdd);
      e.prepare_rate(q, qd, derivatives);
      // The rate depends on the attitude (the momentum is fixed in I), so the midpoint rule takes two.
      auto rate = [&](const Eigen::Matrix3d& Rs, const Eigen::MatrixXd* Ss, Eigen::MatrixXd* dw_dx) {
        if (dw_dx == nullptr) return e.rate(Rs, momentum, nullptr);
        detail::RateJacobian J;
        const Eigen::Vector3d w = e.rate(Rs, momentum, &J);
        *dw_dx = rate_derivative(J, b, *Ss);
        return w;
      };
      Eigen::MatrixXd dw;
      const Eigen::Vector3d w = so3::midpoint_step(R, derivatives ? &S : nullptr, h, true, rate, &dw);
      if (derivatives) {
        tr.dw.push_back(std::move(dw));
        tr.S.push_back(S);
      }
      tr.w.push_back(w);
      tr.R.push_back(R);
    }
  }

  // Attitude (and sensitivity) at phase time t: node k plus a partial step at the step's rate.
  void attitude_at(const Trajectory& tr, double t, bool derivatives, Eigen::Matrix3d& R, Eigen::MatrixXd* S) const {
    int k = static_cast<int>(std::floor(t / h));
    k = std::clamp(k, 0, steps - 1);
    const double tau = t - k * h;
    const auto kk = static_cast<size_t>(k);
    R = tr.R[kk];
    if (derivatives) *S = tr.S[kk];
    so3::advance(R, derivatives ? S : nullptr, tau, tr.w[kk], derivatives ? &tr.dw[kk] : nullptr);
  }

  // The collision rows of via point v at joint state q (basis b) and base attitude R: the
  // distances depend on q alone (the base pose moves every shape rigidly), so R only places them.
  void collision_rows(Work& ws, int v, const Basis& b, const Eigen::VectorXd& q, const Eigen::Matrix3d& R,
                      bool derivatives, Eigen::VectorXd& g) const {
    Eigen::VectorXd s;
    Eigen::MatrixXd s_q;
    group_minima(ws, q, R, s, derivatives ? &s_q : nullptr);
    const int G = static_cast<int>(collision_groups.size());
    for (int k = 0; k < G; ++k) {
      const int row = row_collision + v * G + k;
      g[row] = s[k];
      if (derivatives) chain(b, 0, s_q.row(k), ws.jac_dense.row(row));
    }
  }

  // The soft minimum of every pair group at joints q and base attitude R and, with s_q given, its
  // q-gradient (row k for group k): one forward kinematics serves all groups.
  void group_minima(Work& ws, const Eigen::VectorXd& q, const Eigen::Matrix3d& R, Eigen::VectorXd& s,
                    Eigen::MatrixXd* s_q) const {
    const collision::CollisionModel& cm = *models.collision;
    dynamics::forward_kinematics(models.chaser, *ws.collision_fk, SE3::Identity(), q);
    const SE3 H_IB(R, Eigen::Vector3d::Zero());
    const collision::TargetPlacement target{SE3::Identity(), target_body, H_body_T};
    const int G = static_cast<int>(collision_groups.size());
    s.resize(G);
    if (s_q != nullptr) s_q->resize(G, n);
    Eigen::VectorXd w;
    for (int k = 0; k < G; ++k) {
      s[k] = collision::group_soft_minimum(cm, *ws.collision_data, *ws.collision_fk, H_IB, target,
                                           collision_counted[static_cast<size_t>(k)], detail::kCollisionSharpness,
                                           s_q != nullptr, s_q != nullptr ? &w : nullptr);
      if (s_q != nullptr) s_q->row(k) = w.transpose() * ws.collision_data->d_q;
    }
  }


  // ---- The structured Hessian (HessianMode::Structured) ----
  // At one instant the cost integrand and the torque rows are functions of the local state
  // z = (dtheta, q, qd, qdd) (3 + 3n: right-trivialized base attitude, joint state), and z depends
  // on x through the spline basis (linear) and the attitude sensitivity S. The Hessian chains the
  // exact local second derivatives, d2f/dz2, through G = dz/dx; what it leaves out is the
  // attitude's own second-order sensitivity, (df/dtheta) d2theta/dx2.

  // Jacobian of z with respect to x at an instant with basis b and attitude sensitivity S.
  void state_jacobian(const Basis& b, const Eigen::MatrixXd& S, Eigen::MatrixXd& G) const {
    G.setZero(3 + 3 * n, nvar);
    G.topRows<3>() = S;
    Eigen::RowVectorXd e = Eigen::RowVectorXd::Zero(n);
    for (int d = 0; d < 3; ++d)
      for (int j = 0; j < n; ++j) {
        e.setZero();
        e[j] = 1.0;
        chain(b, d, e, G.row(3 + d * n + j));
      }
  }

  // Gradient over z of f = tau^T qd (the power; lam null) or of f = lam^T tau, at attitude R.
  double local_gradient(Work& ws, const Eigen::Matrix3d& R, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                        const Eigen::VectorXd& qdd, const Eigen::VectorXd* lam, Eigen::VectorXd& gz) const {
    Eigen::VectorXd tau;
    Eigen::MatrixXd Tth, Tq, Tqd, Tqdd;
    ws.ev.torque_with_jacobian(R, q, qd, qdd, momentum, tau, Tth, Tq, Tqd, Tqdd);
    const Eigen::VectorXd& c = lam ? *lam : qd;
    gz.resize(3 + 3 * n);
    gz.head<3>() = Tth.transpose() * c;
    gz.segment(3, n) = Tq.transpose() * c;
    gz.segment(3 + n, n) = Tqd.transpose() * c;
    if (!lam) gz.segment(3 + n, n) += tau;
    gz.segment(3 + 2 * n, n) = Tqdd.transpose() * c;
    return c.dot(tau);
  }

  // d2f/dz2 by forward differences of local_gradient in dtheta, q and qd; the torques are linear in
  // qdd, so the qdd block is zero and the qdd columns follow by symmetry.
  Eigen::MatrixXd local_hessian(Work& ws, const Eigen::Matrix3d& R, const Eigen::VectorXd& q,
                                const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd, const Eigen::VectorXd* lam,
                                const Eigen::VectorXd& g0) const {
    const int m = 3 + 3 * n, moved = 3 + 2 * n;
    Eigen::MatrixXd Hz = Eigen::MatrixXd::Zero(m, m);
    Eigen::VectorXd qp = q, qdp = qd, gi;
    for (int i = 0; i < moved; ++i) {
      double step = 1e-6;
      if (i < 3) {
        local_gradient(ws, R * so3::exp(step * Eigen::Vector3d::Unit(i)), q, qd, qdd, lam, gi);
      } else if (i < 3 + n) {
        const int j = i - 3;
        step *= std::max(1.0, std::abs(q[j]));
        qp[j] = q[j] + step;
        local_gradient(ws, R, qp, qd, qdd, lam, gi);
        qp[j] = q[j];
      } else {
        const int j = i - 3 - n;
        step *= std::max(1.0, std::abs(qd[j]));
        qdp[j] = qd[j] + step;
        local_gradient(ws, R, q, qdp, qdd, lam, gi);
        qdp[j] = qd[j];
      }
      Hz.col(i) = (gi - g0) / step;
    }
    Hz.bottomRightCorner(n, n).setZero();
    Hz.topRightCorner(moved, n) = Hz.bottomLeftCorner(n, moved).transpose();
    const Eigen::MatrixXd Ht = Hz.transpose();
    return 0.5 * (Hz + Ht);
  }

  void structured_hessian(Work& ws, const Eigen::VectorXd& x, double obj_factor, const Eigen::VectorXd& lambda,
                          Eigen::MatrixXd& H) const {
    const Eigen::MatrixXd C = control_points(x);
    Trajectory tr;
    integrate(C, true, tr, ws.ev);
    H.setZero(nvar, nvar);
    Eigen::VectorXd q, qd, qdd, gz;
    Eigen::MatrixXd S, G;
    Eigen::Matrix3d R;
    for (size_t k = 0; k < gauss_t.size(); ++k) {
      const Basis b = joint_state(C, gauss_t[k], q, qd, qdd);
      attitude_at(tr, gauss_t[k], true, R, &S);
      state_jacobian(b, S, G);
      const double P = local_gradient(ws, R, q, qd, qdd, nullptr, gz);
      const Eigen::MatrixXd Hz = local_hessian(ws, R, q, qd, qdd, nullptr, gz);
      // cost w_k (P^2 + a |qdd|^2): 2 w_k (dP^T dP + P d2P + a dqdd^T dqdd).
      const Eigen::RowVectorXd dP = gz.transpose() * G;
      const double c = 2.0 * obj_factor * gauss_w[k];
      H.noalias() += c * (dP.transpose() * dP);
      H.noalias() += (c * P) * (G.transpose() * Hz * G);
      const auto Ga = G.bottomRows(n);
      H.noalias() += (c * accel_weight) * (Ga.transpose() * Ga);
    }
    const int per_via = steps / vias;
    const int G_groups = static_cast<int>(collision_groups.size());
    // Torque points: the phase start (p = 0, node 0) and via point v = p - 1.
    for (int p = 0; p <= vias; ++p) {
      const int v = p - 1;
      const Eigen::VectorXd lam = lambda.segment(p == 0 ? row_start : v * rows_per_via + n, n);
      bool collision_active = false;
      for (int k = 0; p > 0 && k < G_groups; ++k) collision_active |= lambda[row_collision + v * G_groups + k] != 0.0;
      const bool torque_active = !lam.isZero(0.0);
      if (!torque_active && !collision_active) continue;
      const Basis b = joint_state(C, p == 0 ? 0.0 : via_time(v), q, qd, qdd);
      const size_t node = static_cast<size_t>(p * per_via);
      state_jacobian(b, tr.S[node], G);
      if (torque_active) {
        local_gradient(ws, tr.R[node], q, qd, qdd, &lam, gz);
        const Eigen::MatrixXd Hz = local_hessian(ws, tr.R[node], q, qd, qdd, &lam, gz);
        H.noalias() += G.transpose() * Hz * G;
      }
      if (!collision_active) continue;
      // The collision rows' curvature: their distances depend on q alone, so d2s/dq2 by forward
      // differences of the groups' q-gradients (one forward kinematics per perturbed q for all).
      Eigen::VectorXd s0, sp;
      Eigen::MatrixXd g0, gp;
      group_minima(ws, q, tr.R[node], s0, &g0);
      std::vector<Eigen::MatrixXd> Hq(static_cast<size_t>(G_groups), Eigen::MatrixXd(n, n));
      Eigen::VectorXd qp = q;
      for (int j = 0; j < n; ++j) {
        const double step = 1e-6 * std::max(1.0, std::abs(q[j]));
        qp[j] = q[j] + step;
        group_minima(ws, qp, tr.R[node], sp, &gp);
        for (int k = 0; k < G_groups; ++k)
          Hq[static_cast<size_t>(k)].col(j) = (gp.row(k) - g0.row(k)).transpose() / step;
        qp[j] = q[j];
      }
      const auto Gq = G.middleRows(3, n);
      for (int k = 0; k < G_groups; ++k) {
        const double l = lambda[row_collision + v * G_groups + k];
        if (l == 0.0) continue;
        const Eigen::MatrixXd& Hk = Hq[static_cast<size_t>(k)];
        const Eigen::MatrixXd Hs = 0.5 * l * (Hk + Hk.transpose());
        H.noalias() += Gq.transpose() * Hs * Gq;
      }
    }
    const Eigen::MatrixXd Ht = H.transpose();
    H = 0.5 * (H + Ht);
  }

  // The n torque rows from r0 at the joint state (q, qd, qdd) with basis b, attitude R and its
  // sensitivity S: values into g, derivatives into jac.
  void torque_rows(detail::MomentumEvaluators& ev, const Basis& b, const Eigen::Matrix3d& R, const Eigen::MatrixXd& S,
                   const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd, int r0,
                   Eigen::VectorXd& g, Eigen::MatrixXd* jac) const {
    Eigen::VectorXd tau;
    Eigen::MatrixXd Tth, Tq, Tqd, Tqdd;
    ev.torque_with_jacobian(R, q, qd, qdd, momentum, tau, Tth, Tq, Tqd, Tqdd);
    g.segment(r0, n) = tau;
    for (int a = 0; a < n; ++a) {
      auto r = jac->row(r0 + a);
      r += Tth.row(a) * S;
      chain(b, 0, Tq.row(a), r);
      chain(b, 1, Tqd.row(a), r);
      chain(b, 2, Tqdd.row(a), r);
    }
  }

  void evaluate(Work& ws, const Eigen::VectorXd& x, bool derivatives, double& cost, Eigen::VectorXd& g,
                Eigen::VectorXd* grad, Eigen::VectorXd* jac_values, Eigen::MatrixXd* residual_jacobian) const {
    detail::MomentumEvaluators& ev = ws.ev;
    Eigen::MatrixXd& jac_dense = ws.jac_dense;
    const Eigen::MatrixXd C = control_points(x);
    Trajectory tr;
    integrate(C, derivatives, tr, ev);
    g.setZero(ncon);
    const auto nq = static_cast<Eigen::Index>(gauss_t.size());
    if (derivatives) {
      grad->setZero(nvar);
      jac_dense.setZero();
      if (residual_jacobian) residual_jacobian->setZero(nq * (1 + n), nvar);
    }
    Eigen::VectorXd q, qd, qdd, tau;
    Eigen::MatrixXd Tth, Tq, Tqd, Tqdd, S;
    Eigen::Matrix3d R;

    cost = 0.0;
    for (size_t k = 0; k < gauss_t.size(); ++k) {
      const Basis b = joint_state(C, gauss_t[k], q, qd, qdd);
      attitude_at(tr, gauss_t[k], derivatives, R, &S);
      if (derivatives) {
        ev.torque_with_jacobian(R, q, qd, qdd, momentum, tau, Tth, Tq, Tqd, Tqdd);
        const double P = tau.dot(qd);
        cost += gauss_w[k] * P * P;
        Eigen::RowVectorXd dP = (qd.transpose() * Tth) * S;
        chain(b, 0, qd.transpose() * Tq, dP);
        chain(b, 1, qd.transpose() * Tqd + tau.transpose(), dP);
        chain(b, 2, qd.transpose() * Tqdd, dP);
        Eigen::Map<Eigen::RowVectorXd> grow(grad->data(), nvar);
        grow += (2.0 * gauss_w[k] * P) * dP;
        chain(b, 2, (2.0 * gauss_w[k] * accel_weight) * qdd.transpose(), grow);
        if (residual_jacobian) {
          // Residuals: sqrt(w_k) P_k, then sqrt(w_k a) qdd_j (the tie-breaker, linear in x).
          const auto k_i = static_cast<Eigen::Index>(k);
          residual_jacobian->row(k_i) = std::sqrt(gauss_w[k]) * dP;
          const double sa = std::sqrt(gauss_w[k] * accel_weight);
          for (int j = 0; j < n; ++j) {
            Eigen::RowVectorXd e = Eigen::RowVectorXd::Zero(n);
            e[j] = sa;
            chain(b, 2, e, residual_jacobian->row(nq + k_i * n + j));
          }
        }
      } else {
        tau = ev.torque(R, q, qd, qdd, momentum);
        const double P = tau.dot(qd);
        cost += gauss_w[k] * P * P;
      }
      // Tie-breaker (exact: qdd is linear on each span, so any Gauss rule of 2+ points integrates its square).
      cost += gauss_w[k] * accel_weight * qdd.squaredNorm();
    }

    const int per_via = steps / vias;
    for (int v = 0; v < vias; ++v) {
      const Basis b = joint_state(C, via_time(v), q, qd, qdd);
      const size_t node = static_cast<size_t>((v + 1) * per_via);
      const int r0 = v * rows_per_via;
      g.segment(r0, n) = qd;
      if (v < early_vias) {
        g.segment(row_early + v * n, n) = q;
        for (int j = 0; derivatives && j < n; ++j) {
          Eigen::RowVectorXd e = Eigen::RowVectorXd::Zero(n);
          e[j] = 1.0;
          chain(b, 0, e, jac_dense.row(row_early + v * n + j));
        }
      }
      if (!derivatives) {
        g.segment(r0 + n, n) = ev.torque(tr.R[node], q, qd, qdd, momentum);
        if (!collision_groups.empty()) collision_rows(ws, v, b, q, tr.R[node], false, g);
        continue;
      }
      for (int j = 0; j < n; ++j) {
        Eigen::RowVectorXd e = Eigen::RowVectorXd::Zero(n);
        e[j] = 1.0;
        chain(b, 1, e, jac_dense.row(r0 + j));
      }
      if (!collision_groups.empty()) collision_rows(ws, v, b, q, tr.R[node], derivatives, g);
      torque_rows(ev, b, tr.R[node], tr.S[node], q, qd, qdd, r0 + n, g, &jac_dense);
    }
    // The torques at t = 0 (q, qd are the grasp state; qdd(0) is free) and the free control points
    // themselves (the convex hull keeps q(t) inside their bounds).
    {
      const Basis b = joint_state(C, 0.0, q, qd, qdd);
      if (!derivatives)
        g.segment(row_start, n) = ev.torque(tr.R[0], q, qd, qdd, momentum);
      else
        torque_rows(ev, b, tr.R[0], tr.S[0], q, qd, qdd, row_start, g, &jac_dense);
      g.segment(row_ctrl, nvar) = x;
      if (derivatives)
        for (int i = 0; i < nvar; ++i) jac_dense(row_ctrl + i, i) = 1.0;
    }
    if (derivatives) {
      for (size_t k = 0; k < structure.rows.size(); ++k)
        (*jac_values)[static_cast<Eigen::Index>(k)] = jac_dense(structure.rows[k], structure.cols[k]);
    }
  }
};

RigidizationProblem::Workspace::Data::Data(const RigidizationProblem::Impl& m)
    : owner(&m), ev(m.compound), jac_dense(Eigen::MatrixXd::Zero(m.ncon, m.nvar)) {
  if (m.models.collision) {
    collision_fk = std::make_unique<dynamics::Data>(m.models.chaser);
    collision_data = std::make_unique<collision::CollisionData>(*m.models.collision);
  }
}

RigidizationProblem::RigidizationProblem(const Scenario& scenario, const ScenarioModels& models,
                                         const RigidizationStart& start)
    : impl_(std::make_unique<Impl>(scenario, models, start)), workspace_(std::make_unique<Workspace>(*this)) {}
RigidizationProblem::~RigidizationProblem() = default;

RigidizationProblem::Workspace::Workspace(const RigidizationProblem& problem)
    : d_(std::make_unique<Data>(*problem.impl_)) {}
RigidizationProblem::Workspace::~Workspace() = default;

int RigidizationProblem::num_variables() const { return impl_->nvar; }
int RigidizationProblem::num_constraints() const { return impl_->ncon; }
void RigidizationProblem::constraint_bounds(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const {
  lower = impl_->g_lo;
  upper = impl_->g_hi;
}
const std::vector<std::string>& RigidizationProblem::constraint_names() const { return impl_->names; }
const std::vector<ConstraintRow>& RigidizationProblem::constraint_rows() const { return impl_->row_info; }
const JacobianStructure& RigidizationProblem::jacobian_structure() const { return impl_->structure; }
const std::vector<bool>& RigidizationProblem::linear_rows() const { return impl_->linear; }
double RigidizationProblem::duration() const { return impl_->T; }
const RigidizationStart& RigidizationProblem::start() const { return impl_->start; }
const dynamics::Model& RigidizationProblem::compound_model() const { return impl_->compound; }
int RigidizationProblem::end_effector_frame() const { return impl_->ee; }
const dynamics::SE3& RigidizationProblem::target_in_end_effector() const { return impl_->H_ET; }

Eigen::Matrix<double, 6, 1> RigidizationProblem::total_momentum() const {
  Eigen::Matrix<double, 6, 1> m;
  m << impl_->momentum.P, impl_->L_O;
  return m;
}

int RigidizationProblem::num_cost_residuals() const {
  return static_cast<int>(impl_->gauss_t.size()) * (1 + impl_->n);
}

void RigidizationProblem::evaluate(const Eigen::VectorXd& x, bool derivatives, double& cost, Eigen::VectorXd& g,
                                   Eigen::VectorXd* grad, Eigen::VectorXd* jac_values,
                                   Eigen::MatrixXd* residual_jacobian) {
  evaluate(*workspace_, x, derivatives, cost, g, grad, jac_values, residual_jacobian);
}

void RigidizationProblem::evaluate(Workspace& workspace, const Eigen::VectorXd& x, bool derivatives, double& cost,
                                   Eigen::VectorXd& g, Eigen::VectorXd* grad, Eigen::VectorXd* jac_values,
                                   Eigen::MatrixXd* residual_jacobian) const {
  if (x.size() != impl_->nvar)
    throw Error("rigidization problem: x has " + std::to_string(x.size()) + " entries, expected " +
                    std::to_string(impl_->nvar),
                ErrorKind::Usage);
  if (workspace.data().owner != impl_.get())
    throw Error("rigidization problem: the workspace was made from another problem", ErrorKind::Usage);
  if (derivatives && (!grad || !jac_values))
    throw Error("rigidization problem: derivative outputs missing", ErrorKind::Usage);
  if (derivatives) {
    grad->resize(impl_->nvar);
    jac_values->resize(static_cast<Eigen::Index>(impl_->structure.rows.size()));
  }
  impl_->evaluate(workspace.data(), x, derivatives, cost, g, grad, jac_values,
                  derivatives ? residual_jacobian : nullptr);
}

bool RigidizationProblem::structured_hessian(const Eigen::VectorXd& x, double obj_factor, const Eigen::VectorXd& lambda,
                                             Eigen::MatrixXd& H) {
  if (x.size() != impl_->nvar || lambda.size() != impl_->ncon)
    throw Error("rigidization problem: structured_hessian needs x of " + std::to_string(impl_->nvar) +
                    " and lambda of " + std::to_string(impl_->ncon) + " entries, got " + std::to_string(x.size()) +
                    " and " + std::to_string(lambda.size()),
                ErrorKind::Usage);
  impl_->structured_hessian(workspace_->data(), x, obj_factor, lambda, H);
  return H.allFinite();
}

Eigen::MatrixXd RigidizationProblem::control_points(const Eigen::VectorXd& x) const {
  if (x.size() != impl_->nvar)
    throw Error("rigidization problem: x has " + std::to_string(x.size()) + " entries, expected " +
                    std::to_string(impl_->nvar),
                ErrorKind::Usage);
  return impl_->control_points(x);
}

synthesizer::RigidizationPlan RigidizationProblem::plan(const Eigen::VectorXd& x) const {
  const Impl& m = *impl_;
  if (x.size() != m.nvar)
    throw Error("rigidization problem: x has " + std::to_string(x.size()) + " entries, expected " +
                    std::to_string(m.nvar),
                ErrorKind::Usage);
  synthesizer::RigidizationPlan p;
  p.duration = m.T;
  p.q_start = m.start.q;
  p.qd_start = m.start.qd;
  p.parameters.resize(m.n, m.nb);
  for (int j = 0; j < m.n; ++j) p.parameters.row(j) = x.segment(j * m.nb, m.nb).transpose();
  return p;
}

Eigen::VectorXd RigidizationProblem::initial_guess() const {
  const Impl& m = *impl_;
  Eigen::VectorXd x(m.nvar);
  for (int l = 0; l < m.nb; ++l) {
    const double u = m.basis.greville_fraction(l + 2);
    const double s = 1.0 - (1.0 - u) * (1.0 - u);
    const Eigen::VectorXd c =
        (m.start.q + (0.5 * m.T * s) * m.start.qd).cwiseMax(m.limits.q_lo).cwiseMin(m.limits.q_hi);
    for (int j = 0; j < m.n; ++j) x[j * m.nb + l] = c[j];
  }
  return x;
}

std::vector<RigidizationSample> RigidizationProblem::sample(const Eigen::VectorXd& x,
                                                            const std::vector<double>& times) const {
  const Impl& m = *impl_;
  const Eigen::MatrixXd C = control_points(x);
  detail::MomentumEvaluators ev(m.compound);  // this call's scratch
  Impl::Trajectory tr;
  m.integrate(C, false, tr, ev);
  dynamics::Data d(m.compound);
  std::vector<RigidizationSample> out;
  out.reserve(times.size());
  for (double t : times) {
    if (!(t >= -1e-12 && t <= m.T + 1e-12))
      throw Error("rigidization problem: sample time " + num(t) + " s is outside the phase [0, " + num(m.T) + "] s",
                  ErrorKind::Usage);
    t = std::clamp(t, 0.0, m.T);
    RigidizationSample smp;
    smp.t = t;
    m.joint_state(C, t, smp.q, smp.qd, smp.qdd);
    Eigen::Matrix3d R;
    m.attitude_at(tr, t, false, R, nullptr);
    Eigen::Matrix<double, 6, 1> tw_B;
    smp.tau = ev.torque(R, smp.q, smp.qd, smp.qdd, m.momentum, &tw_B);
    dynamics::forward_kinematics(m.compound, d, SE3::Identity(), smp.q);
    dynamics::center_of_mass(m.compound, d);
    const Eigen::Vector3d c = m.c0 + (t / m.mass) * m.momentum.P;
    smp.H_IB = SE3(R, c - R * d.com);
    dynamics::forward_kinematics(m.compound, d, smp.H_IB, smp.q);
    smp.H_IE = d.frame_pose[static_cast<size_t>(m.ee)];
    smp.H_IT = smp.H_IE * m.H_ET;
    smp.base_twist << R * tw_B.head<3>(), R * tw_B.tail<3>();
    out.push_back(std::move(smp));
  }
  return out;
}

}  // namespace tumblegrasp::planner
