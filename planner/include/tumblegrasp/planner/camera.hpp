#pragma once
/// \file
/// What the camera on E sees of the Target (paper Eqs. 8-10), shared by the planner's constraints
/// (in AD types) and by reports and re-checks (in double).
///
/// - pitch phi_e: the y-angle of the ZYX (yaw-pitch-roll) decomposition of R_TE (rad); Eq. 8 bounds
///   (phi_e - phi_e_mid)^2 <= phi_e_delta^2.
/// - depth: z of T's CoM in E (m), positive in front of the camera.
/// - pixel velocities (Eqs. 9-10): v_x / z and v_y / z of the apparent velocity of T's CoM seen from
///   E, expressed in E (1/s); rel_vx, rel_vy are that apparent velocity's x and y (m/s), from
///   which the approach NLP forms its pixel-velocity rows without the division (see approach.cpp).

#include <Eigen/Core>
#include <cmath>

namespace tumblegrasp::planner {

/// Minimum depth of T's CoM in front of the camera (m), imposed at the approach's via points.
inline constexpr double kMinDepth = 0.05;

template <typename S>
struct CameraView {
  S pitch, depth, pixel_vx, pixel_vy, rel_vx, rel_vy;
};

/// \param R_IE, p_IE pose of E in I; \param v_E, w_E its twist in I (velocity of E's origin,
/// angular velocity); \param R_IT orientation of T; \param c_T, v_c T's CoM position and velocity in I.
template <typename S>
CameraView<S> camera_view(const Eigen::Matrix<S, 3, 3>& R_IE, const Eigen::Matrix<S, 3, 1>& p_IE,
                          const Eigen::Matrix<S, 3, 1>& v_E, const Eigen::Matrix<S, 3, 1>& w_E,
                          const Eigen::Matrix3d& R_IT, const Eigen::Vector3d& c_T, const Eigen::Vector3d& v_c) {
  using std::atan2;
  using std::sqrt;
  using V3 = Eigen::Matrix<S, 3, 1>;
  const Eigen::Matrix<S, 3, 3> R_TE = R_IT.transpose().template cast<S>() * R_IE;
  CameraView<S> c;
  c.pitch = atan2(-R_TE(2, 0), sqrt(R_TE(0, 0) * R_TE(0, 0) + R_TE(1, 0) * R_TE(1, 0)));
  const V3 r = R_IE.transpose() * (c_T.template cast<S>() - p_IE);
  const V3 v_rel = R_IE.transpose() * (v_c.template cast<S>() - v_E) - (R_IE.transpose() * w_E).cross(r);
  c.depth = r.z();
  c.rel_vx = v_rel.x();
  c.rel_vy = v_rel.y();
  c.pixel_vx = v_rel.x() / r.z();
  c.pixel_vy = v_rel.y() / r.z();
  return c;
}

}  // namespace tumblegrasp::planner
