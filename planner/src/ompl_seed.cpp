#include "ompl_seed.hpp"

#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateValidityChecker.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/datastructures/NearestNeighborsLinear.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/prm/LazyPRM.h>
#include <ompl/geometric/planners/rrt/BiTRRT.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>

#include <chrono>
#include <cmath>
#include <memory>

#include "splitmix.hpp"
#include "tumblegrasp/collision/collision.hpp"
#include "tumblegrasp/core/error.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/camera.hpp"

namespace tumblegrasp::planner::detail {

namespace ob = ompl::base;
namespace og = ompl::geometric;

const char* to_string(OmplAlgorithm a) {
  switch (a) {
    case OmplAlgorithm::RRTConnect: return "RRTConnect";
    case OmplAlgorithm::BiTRRT: return "BiTRRT";
    case OmplAlgorithm::LazyPRM: return "LazyPRM";
  }
  return "?";
}

namespace {

// The planner's only random source. OMPL seeds every RNG it creates from one process-wide seed
// sequence (ompl::RNG::setSeed works only before the first RNG exists), so a result would depend on
// what ran before in the process; the sampler's own generator is reseeded here instead.
class SeededSampler : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint64_t seed) : ob::RealVectorStateSampler(space) {
    rng_.setLocalSeed(static_cast<std::uint_fast32_t>(splitmix_mix(seed) >> 32));
  }
};

// Distances in the same model and workspace types as the re-check.
class Clearance {
 public:
  Clearance(const ScenarioModels& m, const dynamics::SE3& H_IB, const dynamics::SE3& H_IT, double fraction)
      : models_(m), fk_(m.chaser), data_(*m.collision), H_IB_(H_IB), H_IT_(H_IT), fraction_(fraction) {}

  // The camera's view of the Target at the last configuration distances were computed for.
  CameraView<double> view() const {
    const dynamics::SE3& E = fk_.frame_pose[static_cast<size_t>(models_.end_effector_frame)];
    const Eigen::Matrix3d R_IE = H_IB_.R * E.R;
    const Eigen::Vector3d p_IE = H_IB_.R * E.p + H_IB_.p, zero = Eigen::Vector3d::Zero();
    return camera_view<double>(R_IE, p_IE, zero, zero, H_IT_.R, H_IT_.p, zero);
  }

  double operator()(const Eigen::VectorXd& q, std::string* which = nullptr) {
    ++checks;
    dynamics::forward_kinematics(models_.chaser, fk_, dynamics::SE3::Identity(), q);
    const collision::CollisionModel& cm = *models_.collision;
    collision::compute_distances(cm, data_, fk_, H_IB_, H_IT_, false);
    double worst = INFINITY;
    for (size_t k = 0; k < cm.pairs().size(); ++k) {
      const double e = data_.pairs[k].distance - fraction_ * cm.pairs()[k].margin;
      if (std::isnan(e) || e < worst) {  // a NaN distance stays the worst, as keeps_margins has it
        worst = e;
        if (which) *which = cm.pairs()[k].name;
      }
    }
    return worst;
  }
  // True when every pair keeps its margin fraction at q: operator() >= 0, with GJK only for the
  // pairs whose bound does not already show it (collision::distances_below).
  bool keeps_margins(const Eigen::VectorXd& q) {
    ++checks;
    dynamics::forward_kinematics(models_.chaser, fk_, dynamics::SE3::Identity(), q);
    return collision::distances_below(*models_.collision, data_, fk_, H_IB_, H_IT_, fraction_, 0.0) >= 0.0;
  }
  long checks = 0;

 private:
  const ScenarioModels& models_;
  dynamics::Data fk_;
  collision::CollisionData data_;
  dynamics::SE3 H_IB_, H_IT_;
  double fraction_;
};

class Validity : public ob::StateValidityChecker {
 public:
  Validity(const ob::SpaceInformationPtr& si, Clearance& c, int n, const PlannerSettings* view)
      : ob::StateValidityChecker(si), c_(c), q_(n), view_(view) {}
  bool isValid(const ob::State* s) const override {
    const double* v = s->as<ob::RealVectorStateSpace::StateType>()->values;
    for (Eigen::Index j = 0; j < q_.size(); ++j) q_[j] = v[j];
    if (!si_->satisfiesBounds(s) || !c_.keeps_margins(q_)) return false;
    return !view_ || in_view(c_.view(), *view_);
  }
  static bool in_view(const CameraView<double>& c, const PlannerSettings& ps) {
    (void)ps;
    return c.depth >= 2.0 * kMinDepth;
  }

 private:
  Clearance& c_;
  mutable Eigen::VectorXd q_;
  const PlannerSettings* view_;
};

// LazyPRM's setup gives its nearest-neighbour structure a distance function only when it makes the
// default one itself.
class LinearLazyPRM : public og::LazyPRM {
 public:
  using og::LazyPRM::LazyPRM;
  void use_linear_neighbours() {
    setNearestNeighbors<ompl::NearestNeighborsLinear>();
    nn_->setDistanceFunction([this](const Vertex a, const Vertex b) { return distanceFunction(a, b); });
  }
};

double path_length(const std::vector<Eigen::VectorXd>& p) {
  double L = 0.0;
  for (size_t i = 1; i < p.size(); ++i) L += (p[i] - p[i - 1]).norm();
  return L;
}

// q's first n values into an OMPL state of the joint space.
void set_state(const Eigen::VectorXd& q, int n, ob::ScopedState<ob::RealVectorStateSpace>& s) {
  for (int j = 0; j < n; ++j) s[static_cast<unsigned>(j)] = q[j];
}

// The chaser's joint space (rad) within the margin-tightened joint limits of `ps`, its states drawn
// by a SeededSampler from `seed`.
std::shared_ptr<ob::RealVectorStateSpace> joint_space(const ScenarioModels& models, const PlannerSettings& ps,
                                                      std::uint64_t seed) {
  const int n = models.chaser.n_joints;
  auto space = std::make_shared<ob::RealVectorStateSpace>(static_cast<unsigned>(n));
  ob::RealVectorBounds bounds(static_cast<unsigned>(n));
  const JointLimits lim = planner_joint_limits(models.chaser, ps);
  for (int j = 0; j < n; ++j) {
    bounds.setLow(static_cast<unsigned>(j), lim.q_lo[j]);
    bounds.setHigh(static_cast<unsigned>(j), lim.q_hi[j]);
  }
  space->setBounds(bounds);
  space->setStateSamplerAllocator(
      [seed](const ob::StateSpace* s) -> ob::StateSamplerPtr { return std::make_shared<SeededSampler>(s, seed); });
  return space;
}

// Why q_in (state `start`) or the pre-grasp configuration q_goal (state `goal`) cannot end a path:
// below its margin fraction, outside the bounds, or (`view` set) the Target out of view; "" if both can.
std::string endpoint_failure(Clearance& clear, const ob::SpaceInformation& si, const Eigen::VectorXd& q_in,
                             const ob::State* start, const Eigen::VectorXd& q_goal, const ob::State* goal,
                             const PlannerSettings* view) {
  std::string which;
  if (const double c = clear(q_in, &which); !(c >= 0.0) || !si.satisfiesBounds(start))
    return "OMPL seed: q_in is not valid (" + which + " " + std::to_string(c) + " m below its margin fraction)";
  if (view && !Validity::in_view(clear.view(), *view)) return "OMPL seed: the Target is not in view at q_in";
  if (const double c = clear(q_goal, &which); !(c >= 0.0) || !si.satisfiesBounds(goal))
    return "OMPL seed: the pre-grasp configuration is not valid (" + which + " " + std::to_string(c) +
           " m below its margin fraction)";
  if (view && !Validity::in_view(clear.view(), *view))
    return "OMPL seed: the Target is not in view at the pre-grasp configuration";
  return "";
}

// Planner `a` on problem `pdef`, with linear nearest neighbours (GNAT's k-centres draw from their
// own RNG).
ob::PlannerPtr make_planner(OmplAlgorithm a, const ob::SpaceInformationPtr& si, const ob::ProblemDefinitionPtr& pdef) {
  switch (a) {
    case OmplAlgorithm::RRTConnect: {
      auto p = std::make_shared<og::RRTConnect>(si);
      p->setProblemDefinition(pdef);
      p->setNearestNeighbors<ompl::NearestNeighborsLinear>();
      return p;
    }
    case OmplAlgorithm::BiTRRT: {
      auto p = std::make_shared<og::BiTRRT>(si);
      p->setProblemDefinition(pdef);
      p->setNearestNeighbors<ompl::NearestNeighborsLinear>();
      return p;
    }
    case OmplAlgorithm::LazyPRM: {
      auto p = std::make_shared<LinearLazyPRM>(si);
      p->setProblemDefinition(pdef);
      p->use_linear_neighbours();
      return p;
    }
  }
  return nullptr;
}

// The solution path of `pdef` (a PathGeometric) as n-joint configurations.
std::vector<Eigen::VectorXd> solution_path(const ob::ProblemDefinition& pdef, int n) {
  std::vector<Eigen::VectorXd> out;
  const auto* path = pdef.getSolutionPath()->as<og::PathGeometric>();
  for (std::size_t i = 0; i < path->getStateCount(); ++i) {
    const double* v = path->getState(static_cast<unsigned>(i))->as<ob::RealVectorStateSpace::StateType>()->values;
    out.emplace_back(Eigen::Map<const Eigen::VectorXd>(v, n));
  }
  return out;
}

// Deterministic shortcutting of `raw` (OMPL's PathSimplifier picks random pairs): from each kept
// waypoint, jump to the farthest later one joined to it by a motion valid in `si`.
std::vector<Eigen::VectorXd> shortcut(const std::vector<Eigen::VectorXd>& raw, const ob::SpaceInformation& si,
                                      const ob::StateSpacePtr& space, int n) {
  std::vector<Eigen::VectorXd> out;
  ob::ScopedState<ob::RealVectorStateSpace> a(space), b(space);
  std::size_t i = 0;
  out.push_back(raw.front());
  while (i + 1 < raw.size()) {
    std::size_t j = raw.size() - 1;
    set_state(raw[i], n, a);
    for (; j > i + 1; --j) {
      set_state(raw[j], n, b);
      if (si.checkMotion(a.get(), b.get())) break;
    }
    out.push_back(raw[j]);
    i = j;
  }
  return out;
}

// Ends `res`: the validity checks `clear` made and the wall time since t0 (s).
void close_result(OmplSeedResult& res, const Clearance& clear, std::chrono::steady_clock::time_point t0) {
  res.validity_checks = clear.checks;
  res.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

double clearance(const ScenarioModels& models, const Eigen::VectorXd& q, const dynamics::SE3& H_IB,
                 const dynamics::SE3& H_IT, double fraction, std::string* which) {
  if (!models.collision) return INFINITY;
  Clearance c(models, H_IB, H_IT, fraction);
  return c(q, which);
}

OmplSeedResult plan_seed_path(const Scenario& sc, const ScenarioModels& models, const Eigen::Vector3d& omega_T0,
                              const Eigen::VectorXd& q_goal, const OmplSeedOptions& opt) {
  if (!models.collision) throw Error("OMPL seed: the scenario checks no collision pair", ErrorKind::Usage);
  const auto t0 = std::chrono::steady_clock::now();
  OmplSeedResult res;
  const int n = models.chaser.n_joints;
  const dynamics::TargetState at_tf1 =
      dynamics::propagate_target(models.target, target_initial_state(sc, omega_T0), sc.t_approach);
  Clearance clear(models, sc.H_IB0, at_tf1.H_IT, opt.margin_fraction);

  ompl::msg::setLogLevel(ompl::msg::LOG_ERROR);
  const auto space = joint_space(models, sc.planner, opt.seed);
  auto si = std::make_shared<ob::SpaceInformation>(space);
  const PlannerSettings* view = opt.keep_in_view ? &sc.planner : nullptr;
  si->setStateValidityChecker(std::make_shared<Validity>(si, clear, n, view));
  si->setStateValidityCheckingResolution(opt.resolution);
  si->setup();

  ob::ScopedState<ob::RealVectorStateSpace> start(space), goal(space);
  set_state(sc.q_init, n, start);
  set_state(q_goal, n, goal);
  res.failure = endpoint_failure(clear, *si, sc.q_init, start.get(), q_goal, goal.get(), view);
  if (!res.failure.empty()) {
    close_result(res, clear, t0);
    return res;
  }

  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  pdef->setStartAndGoalStates(start, goal);
  const ob::PlannerPtr planner = make_planner(opt.algorithm, si, pdef);
  planner->setup();
  int calls = 0;
  const int cap = opt.max_iterations;
  const ob::PlannerTerminationCondition ptc([&calls, cap]() { return ++calls > cap; });
  const ob::PlannerStatus status = planner->solve(ptc);
  res.iterations = calls;
  if (status != ob::PlannerStatus::EXACT_SOLUTION) {
    res.failure = std::string("OMPL seed: ") + to_string(opt.algorithm) + " found no path (" + status.asString() +
                  ") in " + std::to_string(cap) + " iterations";
    close_result(res, clear, t0);
    return res;
  }
  res.raw_path = solution_path(*pdef, n);
  res.raw_length = path_length(res.raw_path);
  res.path = shortcut(res.raw_path, *si, space, n);
  res.length = path_length(res.path);
  res.solved = true;
  close_result(res, clear, t0);
  return res;
}

}  // namespace tumblegrasp::planner::detail
