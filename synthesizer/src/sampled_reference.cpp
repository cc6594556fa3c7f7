#include "tumblegrasp/synthesizer/sampled_reference.hpp"

#include "tumblegrasp/core/so3.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

namespace tumblegrasp::synthesizer {

ReferenceSample make_reference_sample(int num_joints) {
  ReferenceSample s;
  s.q = Eigen::VectorXd::Zero(num_joints);
  s.qd = Eigen::VectorXd::Zero(num_joints);
  return s;
}

Result SampledReference::evaluate(double time, ReferenceSample& out) const noexcept {
  const Eigen::Index n = t.size();
  if (!std::isfinite(time)) return Result::ErrorInvalidInput;
  if (n < 2 || out.q.size() != q.rows() || out.qd.size() != q.rows()) return Result::ErrorInvalidInput;
  if (time < t(0) || time > t(n - 1)) return Result::ErrorOutOfRange;

  // Segment k with t_k <= t <= t_k+1 (the last segment includes its right end).
  const double* begin = t.data();
  Eigen::Index k = static_cast<Eigen::Index>(std::upper_bound(begin, begin + n, time) - begin) - 1;
  k = std::clamp<Eigen::Index>(k, 0, n - 2);
  const double dt = t(k + 1) - t(k);
  const double s = (time - t(k)) / dt;

  // Cubic Hermite basis and its derivative with respect to s.
  const double s2 = s * s, s3 = s2 * s;
  const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
  const double d00 = 6 * s2 - 6 * s, d10 = 3 * s2 - 4 * s + 1, d01 = -6 * s2 + 6 * s, d11 = 3 * s2 - 2 * s;

  for (int i = 0; i < 3; ++i) {
    const double p0 = position_ge(i, k), p1 = position_ge(i, k + 1);
    const double v0 = twist_ge(i, k) * dt, v1 = twist_ge(i, k + 1) * dt;
    out.position_ge(i) = h00 * p0 + h10 * v0 + h01 * p1 + h11 * v1;
    out.twist_ge(i) = (d00 * p0 + d10 * v0 + d01 * p1 + d11 * v1) / dt;
  }
  for (Eigen::Index j = 0; j < q.rows(); ++j) {
    const double p0 = q(j, k), p1 = q(j, k + 1);
    const double v0 = qd(j, k) * dt, v1 = qd(j, k + 1) * dt;
    out.q(j) = h00 * p0 + h10 * v0 + h01 * p1 + h11 * v1;
    out.qd(j) = (d00 * p0 + d10 * v0 + d01 * p1 + d11 * v1) / dt;
  }

  const Eigen::Quaterniond q0(quaternion_ge_wxyz(0, k), quaternion_ge_wxyz(1, k), quaternion_ge_wxyz(2, k),
                              quaternion_ge_wxyz(3, k));
  const Eigen::Quaterniond q1(quaternion_ge_wxyz(0, k + 1), quaternion_ge_wxyz(1, k + 1), quaternion_ge_wxyz(2, k + 1),
                              quaternion_ge_wxyz(3, k + 1));
  const Eigen::Vector3d w0 = twist_ge.block<3, 1>(3, k);
  const Eigen::Vector3d w1 = twist_ge.block<3, 1>(3, k + 1);
  const Eigen::Vector3d phi1 = so3::log(q1 * q0.conjugate());  // R_k+1 R_k^T, spatial (in G)
  const Eigen::Vector3d phid1 = so3::left_jacobian_inverse(phi1) * w1;
  const Eigen::Vector3d phi = h10 * dt * w0 + h01 * phi1 + h11 * dt * phid1;
  const Eigen::Vector3d phid = (d10 * dt * w0 + d01 * phi1 + d11 * dt * phid1) / dt;
  Eigen::Quaterniond r = so3::exp_quaternion(phi) * q0;
  r.normalize();  // stored samples are sign-continuous (validated), so r runs continuously from q_k to q_k+1
  out.quaternion_ge_wxyz << r.w(), r.x(), r.y(), r.z();
  out.twist_ge.tail<3>() = so3::left_jacobian(phi) * phid;
  return Result::Ok;
}

void append_problems(const SampledReference& ref, int num_joints, const char* name,
                     std::vector<std::string>& problems) {
  const std::string p = name;
  const Eigen::Index n = ref.t.size();
  if (n < 2) {
    problems.push_back(p + ".t: needs at least 2 samples, has " + std::to_string(n));
    return;
  }
  auto cols = [&](Eigen::Index c, Eigen::Index r, Eigen::Index er, const char* field) {
    if (c != n || r != er)
      problems.push_back(p + "." + field + ": is " + std::to_string(r) + " x " + std::to_string(c) + ", expected " +
                         std::to_string(er) + " x " + std::to_string(n));
  };
  cols(ref.position_ge.cols(), 3, 3, "position_ge");
  cols(ref.quaternion_ge_wxyz.cols(), 4, 4, "quaternion_ge_wxyz");
  cols(ref.twist_ge.cols(), 6, 6, "twist_ge");
  cols(ref.q.cols(), ref.q.rows(), num_joints, "q");
  cols(ref.qd.cols(), ref.qd.rows(), num_joints, "qd");
  if (!problems.empty() && problems.back().rfind(p, 0) == 0) return;  // sizes wrong: nothing else is meaningful
  if (!ref.t.allFinite() || !ref.position_ge.allFinite() || !ref.quaternion_ge_wxyz.allFinite() ||
      !ref.twist_ge.allFinite() || !ref.q.allFinite() || !ref.qd.allFinite())
    problems.push_back(p + ": contains NaN or inf");
  for (Eigen::Index k = 0; k + 1 < n; ++k) {
    if (!(ref.t(k + 1) > ref.t(k))) {
      problems.push_back(p + ".t: not strictly increasing at sample " + std::to_string(k + 1) + " (" +
                         std::to_string(ref.t(k)) + " s then " + std::to_string(ref.t(k + 1)) + " s)");
      break;
    }
  }
  for (Eigen::Index k = 0; k < n; ++k) {
    const double norm = ref.quaternion_ge_wxyz.col(k).norm();
    if (!(std::abs(norm - 1.0) <= 1e-9)) {
      problems.push_back(p + ".quaternion_ge_wxyz: sample " + std::to_string(k) + " has norm " + std::to_string(norm) +
                         ", expected 1 (within 1e-9)");
      break;
    }
  }
  for (Eigen::Index k = 0; k + 1 < n; ++k) {
    const auto& a = ref.quaternion_ge_wxyz;
    const Eigen::Quaterniond q0(a(0, k), a(1, k), a(2, k), a(3, k)),
        q1(a(0, k + 1), a(1, k + 1), a(2, k + 1), a(3, k + 1));
    const double angle = q0.angularDistance(q1);
    if (!(angle < 0.5 * std::numbers::pi)) {
      problems.push_back(p + ".quaternion_ge_wxyz: rotation of " + std::to_string(angle) + " rad between samples " +
                         std::to_string(k) + " and " + std::to_string(k + 1) + ", expected < pi/2 (sample denser)");
      break;
    }
    if (!(q0.dot(q1) > 0.0)) {
      problems.push_back(p + ".quaternion_ge_wxyz: samples " + std::to_string(k) + " and " + std::to_string(k + 1) +
                         " lie in opposite hemispheres (dot < 0); store a sign-continuous sequence");
      break;
    }
  }
}

}  // namespace tumblegrasp::synthesizer
