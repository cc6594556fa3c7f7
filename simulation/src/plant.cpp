#include "tumblegrasp/simulation/plant.hpp"

#include <string>

#include "tumblegrasp/core/error.hpp"

namespace tumblegrasp::simulation {

namespace {
dynamics::SE3 pose(const Eigen::Vector3d& p, const Eigen::Vector4d& wxyz) {
  const Eigen::Quaterniond q(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
  return dynamics::SE3(q.normalized().toRotationMatrix(), p);
}
Eigen::Vector4d wxyz(const Eigen::Quaterniond& q) {
  return {q.w(), q.x(), q.y(), q.z()};
}
// d/dt of a unit quaternion [w x y z] for an angular velocity w_a expressed in the frame the
// quaternion maps into (left: 1/2 [0; w] (x) q) or in its own body frame (right: 1/2 q (x) [0; w]).
Eigen::Vector4d quat_rate_left(const Eigen::Vector4d& q, const Eigen::Vector3d& w) {
  const Eigen::Quaterniond r =
      Eigen::Quaterniond(0.0, w.x(), w.y(), w.z()) * Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
  return 0.5 * wxyz(r);
}
Eigen::Vector4d quat_rate_right(const Eigen::Vector4d& q, const Eigen::Vector3d& w) {
  const Eigen::Quaterniond r =
      Eigen::Quaterniond(q[0], q[1], q[2], q[3]) * Eigen::Quaterniond(0.0, w.x(), w.y(), w.z());
  return 0.5 * wxyz(r);
}
}  // namespace

Plant::Plant(const dynamics::Model& chaser, int ee_frame, const dynamics::TargetModel& target)
    : chaser_(chaser),
      compound_(chaser),
      ee_frame_(ee_frame),
      target_(target),
      data_chaser_(chaser_),
      data_compound_(chaser_) {
  if (ee_frame < 0 || ee_frame >= static_cast<int>(chaser_.frames.size()))
    throw Error("Plant: ee_frame " + std::to_string(ee_frame) + " is not a frame of model '" + chaser_.name +
                "' (it has " + std::to_string(chaser_.frames.size()) + ")");
  const int n = chaser_.n_joints;
  for (State* s : {&x_, &k1_, &k2_, &k3_, &k4_, &tmp_}) {
    s->q = Eigen::VectorXd::Zero(n);
    s->nu = Eigen::VectorXd::Zero(6 + n);
  }
  q_ = Eigen::VectorXd::Zero(n);
  nu_ = Eigen::VectorXd::Zero(6 + n);
  gen_force_ = Eigen::VectorXd::Zero(6 + n);
}

void Plant::reset(const dynamics::SE3& H_IB, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                  const dynamics::TargetState& target) {
  const int n = chaser_.n_joints;
  if (q.size() != n || qd.size() != n)
    throw Error("Plant::reset: q and qd need " + std::to_string(n) + " values (got " + std::to_string(q.size()) +
                " and " + std::to_string(qd.size()) + ")");
  grasped_ = false;
  compound_target_frame_ = -1;
  t_ = 0.0;
  work_ = 0.0;
  x_.p_b = H_IB.p;
  x_.quat_b = dynamics::quaternion_wxyz(H_IB.R);
  x_.q = q;
  dynamics::forward_kinematics(chaser_, data_chaser_, H_IB, q);
  dynamics::crba(chaser_, data_chaser_);
  Vector6d vb;
  dynamics::base_twist_from_momentum(chaser_, data_chaser_, Vector6d::Zero(), qd, vb);
  x_.nu.head<6>() = vb;
  x_.nu.tail(n) = qd;
  x_.work = 0.0;
  x_.quat_t = dynamics::quaternion_wxyz(target.H_IT.R);
  x_.omega_t = target.omega_T;
  x_.c_t = target.H_IT.p;
  x_.v_t = target.v_com;
  kinematics(x_);
}

void Plant::kinematics(const State& x) {
  p_b_ = x.p_b;
  quat_b_ = x.quat_b;
  q_ = x.q;
  nu_ = x.nu;
  work_ = x.work;
  dynamics::forward_kinematics(model(), data(), pose(p_b_, quat_b_), q_);
  if (!grasped_) {
    target_state_.H_IT = pose(x.c_t, x.quat_t);
    target_state_.omega_T = x.omega_t;
    target_state_.v_com = x.v_t;
  }
}

void Plant::derivative(const State& x, const Eigen::VectorXd& tau, State& dx) {
  const dynamics::Model& m = model();
  dynamics::Data& d = data();
  const int n = m.n_joints;
  dynamics::forward_kinematics(m, d, pose(x.p_b, x.quat_b), x.q);
  // The generalized force has no base part: free floating, zero gravity.
  gen_force_.head<6>().setZero();
  gen_force_.tail(n) = tau;
  dynamics::forward_dynamics(m, d, x.nu, gen_force_);
  dx.p_b = x.nu.head<3>();
  dx.quat_b = quat_rate_left(x.quat_b, x.nu.segment<3>(3));
  dx.q = x.nu.tail(n);
  dx.nu = d.ddq;
  dx.work = tau.dot(x.nu.tail(n));
  if (!grasped_) {
    dx.quat_t = quat_rate_right(x.quat_t, x.omega_t);
    dx.omega_t = dynamics::euler_rhs(target_.principal_inertia, x.omega_t);
    dx.c_t = x.v_t;
    dx.v_t.setZero();
  } else {
    dx.quat_t.setZero();
    dx.omega_t.setZero();
    dx.c_t.setZero();
    dx.v_t.setZero();
  }
}

void Plant::axpy(const State& x, double a, const State& dx, State& out) const {
  out.p_b = x.p_b + a * dx.p_b;
  out.quat_b = x.quat_b + a * dx.quat_b;
  out.q = x.q + a * dx.q;
  out.nu = x.nu + a * dx.nu;
  out.work = x.work + a * dx.work;
  out.quat_t = x.quat_t + a * dx.quat_t;
  out.omega_t = x.omega_t + a * dx.omega_t;
  out.c_t = x.c_t + a * dx.c_t;
  out.v_t = x.v_t + a * dx.v_t;
}

void Plant::step(double h, const Eigen::VectorXd& tau) {
  derivative(x_, tau, k1_);
  axpy(x_, 0.5 * h, k1_, tmp_);
  derivative(tmp_, tau, k2_);
  axpy(x_, 0.5 * h, k2_, tmp_);
  derivative(tmp_, tau, k3_);
  axpy(x_, h, k3_, tmp_);
  derivative(tmp_, tau, k4_);
  // x += h/6 (k1 + 2 k2 + 2 k3 + k4), written as four axpys to stay allocation-free.
  axpy(x_, h / 6.0, k1_, tmp_);
  axpy(tmp_, h / 3.0, k2_, x_);
  axpy(x_, h / 3.0, k3_, tmp_);
  axpy(tmp_, h / 6.0, k4_, x_);
  // The quaternion's norm drifts at O(h^5) per step; renormalizing keeps it a rotation.
  x_.quat_b.normalize();
  x_.quat_t.normalize();
  t_ += h;
  kinematics(x_);
}

void Plant::grasp() {
  if (grasped_) throw Error("Plant::grasp: the Target is already attached");
  const Vector6d L = total_momentum();  // about I's origin, before
  // Relative pose of T in E as it is now.
  dynamics::forward_kinematics(chaser_, data_chaser_, pose(p_b_, quat_b_), q_);
  compound_ =
      dynamics::grasp_target(chaser_, ee_frame_, data_chaser_.frame_pose[ee_frame_], target_, target_state_).compound;
  compound_target_frame_ = compound_.frame_id("target/T");
  data_compound_ = dynamics::Data(compound_);
  grasped_ = true;
  // Eq. 33: joint rates kept, base twist from the kept momentum (about B's origin for the
  // dynamics' convention: L_b = L_O - p_b x p).
  Vector6d L_b = L;
  L_b.tail<3>() = L.tail<3>() - p_b_.cross(Eigen::Vector3d(L.head<3>()));
  const int n = compound_.n_joints;
  dynamics::forward_kinematics(compound_, data_compound_, pose(p_b_, quat_b_), q_);
  dynamics::crba(compound_, data_compound_);
  Vector6d vb;
  const Eigen::VectorXd qd = nu_.tail(n);
  dynamics::base_twist_from_momentum(compound_, data_compound_, L_b, qd, vb);
  x_.nu.head<6>() = vb;
  kinematics(x_);
}

dynamics::SE3 Plant::base_pose() const {
  return pose(p_b_, quat_b_);
}

void Plant::ee_motion(dynamics::SE3& H_IE, Vector6d& twist_I) {
  dynamics::Data& d = data();
  dynamics::forward_kinematics(model(), d, base_pose(), q_);
  dynamics::frame_jacobian(model(), d, ee_frame_);
  H_IE = d.frame_pose[ee_frame_];
  twist_I = d.J * nu_;
}

dynamics::TargetState Plant::target_state() {
  if (!grasped_) return target_state_;
  dynamics::SE3 H;
  Vector6d tw;
  dynamics::Data& d = data_compound_;
  dynamics::forward_kinematics(compound_, d, base_pose(), q_);
  dynamics::frame_jacobian(compound_, d, compound_target_frame_);
  H = d.frame_pose[compound_target_frame_];
  tw = d.J * nu_;
  dynamics::TargetState s;
  s.H_IT = H;
  s.omega_T = H.R.transpose() * tw.tail<3>();
  s.v_com = tw.head<3>();
  return s;
}

void Plant::target_frame_motion(int frame_id, dynamics::SE3& H_I_frame, Vector6d& twist_I) {
  const dynamics::TargetState s = target_state();
  dynamics::target_frame_motion(target_, s, frame_id, H_I_frame, twist_I);
}

Vector6d Plant::chaser_momentum() {
  dynamics::Data& d = data();
  dynamics::forward_kinematics(model(), d, base_pose(), q_);
  dynamics::momentum(model(), d, nu_);
  return d.momentum;
}

Vector6d Plant::total_momentum() {
  Vector6d L = chaser_momentum();
  L.tail<3>() += p_b_.cross(Eigen::Vector3d(L.head<3>()));  // about I's origin
  if (!grasped_) {
    const dynamics::TargetState& s = target_state_;
    const Eigen::Vector3d p = target_.mass * s.v_com;
    L.head<3>() += p;
    L.tail<3>() += dynamics::target_angular_momentum(target_, s) + s.H_IT.p.cross(p);
  }
  return L;
}

double Plant::kinetic_energy() {
  dynamics::Data& d = data();
  dynamics::forward_kinematics(model(), d, base_pose(), q_);
  double T = dynamics::kinetic_energy(model(), d, nu_);
  if (!grasped_)
    T += dynamics::target_rotational_energy(target_, target_state_) +
         0.5 * target_.mass * target_state_.v_com.squaredNorm();
  return T;
}

}  // namespace tumblegrasp::simulation
