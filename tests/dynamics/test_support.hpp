#pragma once
// Shared pieces of the dynamics tests: model loading, random configurations, two independent
// integrators (SUNDIALS CVODE and a fixed-step RK4) and the free-floating state equations.
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <functional>
#include <random>
#include <stdexcept>
#include <string>

#include "tumblegrasp/dynamics/dynamics.hpp"

namespace tumblegrasp::test {

using dynamics::Data;
using dynamics::Model;
using dynamics::SE3;

inline std::string source_path(const std::string& rel) {
  return std::string(TUMBLEGRASP_SOURCE_DIR) + "/" + rel;
}
inline std::string data_path(const std::string& rel) {
  return std::string(TUMBLEGRASP_TEST_DATA_DIR) + "/" + rel;
}

inline const Model& default_chaser() {
  static const Model m = dynamics::load_urdf_file(source_path("models/chaser.urdf"));
  return m;
}

/// Joint positions uniformly inside the limits (margin 5% of the range).
inline Eigen::VectorXd random_q(const Model& m, std::mt19937& rng) {
  Eigen::VectorXd q(m.n_joints);
  for (int j = 0; j < m.n_joints; ++j) {
    const double lo = std::isfinite(m.q_min[j]) ? m.q_min[j] : -M_PI;
    const double hi = std::isfinite(m.q_max[j]) ? m.q_max[j] : M_PI;
    const double r = hi - lo;
    q[j] = std::uniform_real_distribution<double>(lo + 0.05 * r, hi - 0.05 * r)(rng);
  }
  return q;
}

inline Eigen::VectorXd random_vector(int n, double scale, std::mt19937& rng) {
  Eigen::VectorXd v(n);
  std::normal_distribution<double> nd(0.0, scale);
  for (int i = 0; i < n; ++i) v[i] = nd(rng);
  return v;
}

inline SE3 random_pose(std::mt19937& rng) {
  std::normal_distribution<double> nd(0.0, 1.0);
  Eigen::Quaterniond q(nd(rng), nd(rng), nd(rng), nd(rng));
  q.normalize();
  return SE3(q.toRotationMatrix(), Eigen::Vector3d(nd(rng), nd(rng), nd(rng)));
}

/// Rotation vector (axis * angle) of R.
inline Eigen::Vector3d log3(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

using Rhs = std::function<void(double, const Eigen::VectorXd&, Eigen::VectorXd&)>;

/// Integrates y' = f(t, y) from t0 to t1 with CVODE (Adams-Moulton, fixed-point iteration: the
/// problems here are not stiff) at the given tolerances.
inline Eigen::VectorXd integrate_cvode(const Rhs& f, const Eigen::VectorXd& y0, double t0, double t1, double rtol,
                                       double atol) {
  struct UserData {
    const Rhs* f;
    Eigen::VectorXd y, dy;
  } ud{&f, y0, y0};
  SUNContext ctx = nullptr;
  if (SUNContext_Create(nullptr, &ctx) != 0) throw std::runtime_error("SUNContext_Create failed");
  const auto n = static_cast<sunindextype>(y0.size());
  N_Vector y = N_VNew_Serial(n, ctx);
  for (sunindextype i = 0; i < n; ++i) NV_Ith_S(y, i) = y0[i];
  void* mem = CVodeCreate(CV_ADAMS, ctx);
  auto rhs = [](realtype t, N_Vector yv, N_Vector ydot, void* user) -> int {
    auto* u = static_cast<UserData*>(user);
    const auto m = static_cast<Eigen::Index>(u->y.size());
    for (Eigen::Index i = 0; i < m; ++i) u->y[i] = NV_Ith_S(yv, i);
    (*u->f)(t, u->y, u->dy);
    for (Eigen::Index i = 0; i < m; ++i) NV_Ith_S(ydot, i) = u->dy[i];
    return 0;
  };
  CVodeInit(mem, rhs, t0, y);
  CVodeSStolerances(mem, rtol, atol);
  CVodeSetUserData(mem, &ud);
  CVodeSetMaxNumSteps(mem, 10000000);
  SUNNonlinearSolver nls = SUNNonlinSol_FixedPoint(y, 0, ctx);
  CVodeSetNonlinearSolver(mem, nls);
  realtype t = t0;
  const int flag = CVode(mem, t1, y, &t, CV_NORMAL);
  Eigen::VectorXd out(y0.size());
  for (sunindextype i = 0; i < n; ++i) out[i] = NV_Ith_S(y, i);
  SUNNonlinSolFree(nls);
  CVodeFree(&mem);
  N_VDestroy(y);
  SUNContext_Free(&ctx);
  if (flag < 0) throw std::runtime_error("CVode failed with flag " + std::to_string(flag));
  return out;
}

/// Classical fixed-step RK4 (an integrator independent of CVODE).
inline Eigen::VectorXd integrate_rk4(const Rhs& f, Eigen::VectorXd y, double t0, double t1, int steps) {
  const double h = (t1 - t0) / steps;
  Eigen::VectorXd k1(y.size()), k2(y.size()), k3(y.size()), k4(y.size());
  for (int s = 0; s < steps; ++s) {
    const double t = t0 + s * h;
    f(t, y, k1);
    f(t + 0.5 * h, y + 0.5 * h * k1, k2);
    f(t + 0.5 * h, y + 0.5 * h * k2, k3);
    f(t + h, y + h * k3, k4);
    y += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  return y;
}

/// Base pose from the state layout [p (3); quaternion w,x,y,z (4); ...].
inline SE3 base_pose_from_state(const Eigen::VectorXd& y) {
  Eigen::Quaterniond q(y[3], y[4], y[5], y[6]);
  q.normalize();
  return SE3(q.toRotationMatrix(), y.head<3>());
}

/// d/dt of the base attitude quaternion for an angular velocity w given in I: dq = [0, w] q / 2.
inline Eigen::Vector4d quaternion_rate_world(const Eigen::VectorXd& y, const Eigen::Vector3d& w) {
  const Eigen::Quaterniond q(y[3], y[4], y[5], y[6]);
  const Eigen::Quaterniond d = Eigen::Quaterniond(0.0, w.x(), w.y(), w.z()) * q;
  return 0.5 * Eigen::Vector4d(d.w(), d.x(), d.y(), d.z());
}

/// d/dt of the base state [p_b; quat_b wxyz] (7) when the joints are at (q, qd) and the total
/// momentum is zero: the base twist of Eq. 32 with L = 0.
inline void zero_momentum_base_rate(const Model& model, Data& data, const Eigen::VectorXd& y, const Eigen::VectorXd& q,
                                    const Eigen::VectorXd& qd, Eigen::VectorXd& dy) {
  dynamics::forward_kinematics(model, data, base_pose_from_state(y), q);
  dynamics::crba(model, data);
  Eigen::Matrix<double, 6, 1> tw;
  dynamics::base_twist_from_momentum(model, data, Eigen::Matrix<double, 6, 1>::Zero(), qd, tw);
  dy.resize(7);
  dy.head<3>() = tw.head<3>();
  dy.tail<4>() = quaternion_rate_world(y, tw.tail<3>());
}

/// Spatial momentum about I's origin [p; L_O] (conserved in free floating), from data.momentum
/// [p; L_b] which is taken about the moving base origin.
inline Eigen::Matrix<double, 6, 1> momentum_about_origin(const Data& d) {
  Eigen::Matrix<double, 6, 1> h = d.momentum;
  h.tail<3>() += d.H_base.p.cross(d.momentum.head<3>());
  return h;
}

}  // namespace tumblegrasp::test
