// The re-checks of plan.hpp: a phase's trajectory sampled at a multiple of its via points and held
// to the URDF's nominal limits, the camera bounds and half the collision margins.

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "plan_detail.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/camera.hpp"
#include "tumblegrasp/planner/plan.hpp"

namespace tumblegrasp::planner {

namespace sy = synthesizer;

namespace {

using FK = sy::FailureKind;
using FP = sy::FailurePhase;

const char* phase_word(FP p) {
  return p == FP::RigidizationRecheck ? "rigidization" : "approach";
}

// Records the largest excess of `value` over [lo, hi] in `r`: in words (`worst`) and as a record
// (`what` is the re-checked quantity's name; `name` overrides it in the words, e.g. for collisions).
void check(Recheck& r, double value, double lo, double hi, FP phase, double t, FK kind, int index,
           const std::string& what, const std::string& name = "") {
  const double v = !std::isfinite(value) ? INFINITY : std::max({lo - value, value - hi, 0.0});
  if (v > r.max_violation) {
    r.max_violation = v;
    std::ostringstream os;
    os << phase_word(phase) << " t=" << t << " s: " << (name.empty() ? what : name);
    r.worst = os.str();
    sy::FailureRecord& f = r.worst_record;
    f = {};
    f.phase = phase;
    f.kind = kind;
    f.index = index;
    f.t = t;
    f.value = value;
    f.bound = value < lo ? lo : value > hi ? hi : NAN;
    f.constraint = what;
  }
}

// The re-checks hold a trajectory to the URDF's nominal joint limits (the NLPs keep the planner's
// position margin and velocity/torque fractions from them at their via points).
void check_joints(Recheck& r, const dynamics::Model& m, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                  const Eigen::VectorXd& tau, FP phase, double t) {
  for (Eigen::Index j = 0; j < q.size(); ++j) {
    const std::string idx = '[' + std::to_string(j) + ']';
    const int i = static_cast<int>(j);
    check(r, q[j], m.q_min[j], m.q_max[j], phase, t, FK::JointPosition, i, "q" + idx);
    check(r, qd[j], -m.qd_max[j], m.qd_max[j], phase, t, FK::JointVelocity, i, "qd" + idx);
    check(r, tau[j], -m.tau_max[j], m.tau_max[j], phase, t, FK::JointTorque, i, "tau" + idx);
  }
}

// Distances of the checked pairs against half the NLP's margin (the nominal margin: the NLP keeps
// the full margin at its via points, as it keeps the position margin from the joint limits).
// `near_grasp`: from the homing-in on, where the allowed_near_grasp pairs are not checked.
class CollisionRecheck {
 public:
  explicit CollisionRecheck(const ScenarioModels& m) : model_(m.collision.get()), fk_(m.chaser) {
    if (!model_) return;
    data_.emplace(*model_);
    for (const collision::CollisionPair& p : model_->pairs()) not_near_grasp_.push_back(p.near_grasp_allowed ? 0 : 1);
  }

  void check_at(Recheck& r, const dynamics::Model& chaser, const Eigen::VectorXd& q, const dynamics::SE3& H_IB,
                const dynamics::SE3& H_IT, bool near_grasp, FP phase, double t) {
    if (!model_) return;
    dynamics::forward_kinematics(chaser, fk_, dynamics::SE3::Identity(), q);
    // Only the pairs that can come below half their margin are computed.
    collision::distances_below(*model_, *data_, fk_, H_IB, H_IT, 0.5, 0.0, near_grasp ? not_near_grasp_ : all_);
    for (size_t k = 0; k < model_->pairs().size(); ++k) {
      const collision::CollisionPair& p = model_->pairs()[k];
      if (!data_->computed[k]) continue;
      const double d = data_->pairs[k].distance, bound = 0.5 * p.margin;
      if (d >= bound) continue;
      std::ostringstream what;
      what << "collision " << p.name << " (" << collision::group_name(p.group) << ", distance " << d
           << " m, nominal margin " << bound << " m)";
      check(r, d, bound, INFINITY, phase, t, FK::Collision, static_cast<int>(k), p.name, what.str());
    }
  }

 private:
  const collision::CollisionModel* model_;
  dynamics::Data fk_;
  std::optional<collision::CollisionData> data_;
  // The pairs checked before (empty: every pair) and from the homing-in on.
  std::vector<char> all_, not_near_grasp_;
};

}  // namespace

namespace detail {

std::vector<double> dense_times(double T, int intervals) {
  std::vector<double> t;
  for (int i = 0; i <= intervals; ++i) t.push_back(T * i / intervals);
  return t;
}

Recheck recheck_rigidization(const RigidizationProblem& p, const Eigen::VectorXd& x, const ScenarioModels& models,
                             int vias, int density) {
  Recheck r;
  const dynamics::Model& chaser = models.chaser;
  CollisionRecheck collisions(models);
  const double t0 = p.start().t;
  for (const RigidizationSample& s : p.sample(x, dense_times(p.duration(), vias * density))) {
    check_joints(r, chaser, s.q, s.qd, s.tau, FP::RigidizationRecheck, t0 + s.t);
    collisions.check_at(r, chaser, s.q, s.H_IB, s.H_IT, true, FP::RigidizationRecheck, t0 + s.t);
    ++r.samples;
  }
  return r;
}

}  // namespace detail

Recheck recheck_approach(const ApproachProblem& p, const Eigen::VectorXd& x, const dynamics::Model& chaser,
                         const PlannerSettings& s, int density, const ScenarioModels* models) {
  return recheck_approach(p.trajectory(x), chaser, s, density, models);
}

Recheck recheck_approach(const ApproachTrajectory& p, const dynamics::Model& chaser, const PlannerSettings& s,
                         int density, const ScenarioModels* models) {
  Recheck r;
  std::optional<CollisionRecheck> collisions;
  if (models) collisions.emplace(*models);
  for (const ApproachSample& a : p.sample(detail::dense_times(p.duration(), s.approach.via_points * density))) {
    check_joints(r, chaser, a.q, a.qd, a.tau, FP::ApproachRecheck, a.t);
    if (collisions) collisions->check_at(r, chaser, a.q, a.H_IB, a.H_IT, false, FP::ApproachRecheck, a.t);
    if (a.t > 0.0) {  // Eqs. 8-10 hold at the camera points t_c = c t_f1 / m, c >= 1
      const FP ph = FP::ApproachRecheck;
      check(r, a.pitch, s.pitch_mid - s.pitch_delta, s.pitch_mid + s.pitch_delta, ph, a.t, FK::FovPitch, -1,
            "fov_pitch");
      check(r, a.depth, kMinDepth, INFINITY, ph, a.t, FK::Depth, -1, "depth");
      check(r, a.pixel_vx, -s.pixel_velocity_max_x, s.pixel_velocity_max_x, ph, a.t, FK::PixelVelocityX, -1,
            "pixel_velocity_x");
      check(r, a.pixel_vy, -s.pixel_velocity_max_y, s.pixel_velocity_max_y, ph, a.t, FK::PixelVelocityY, -1,
            "pixel_velocity_y");
    }
    ++r.samples;
  }
  return r;
}

}  // namespace tumblegrasp::planner
