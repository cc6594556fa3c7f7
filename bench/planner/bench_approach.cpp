// Cost of one evaluation of the approach NLP (cost + constraints) and of one evaluation with exact
// derivatives (cost gradient + constraint Jacobian), default scenario without its collision
// section, at the initial guess. The ratio of the two is the gradient-to-function cost ratio
// (finite differences would cost 1 + n_var = 43 function evaluations). The same with the section
// (15 x 3 soft-minimum rows over 66 pairs), and the signed distances alone at one via point, give
// the distance evaluations' share of an NLP evaluation; the differenced Hessian without and with
// the rows, what one Ipopt iteration spends most of its time on, and the structured Hessian that
// replaces it.
#include <benchmark/benchmark.h>

#include "evaluation.hpp"
#include "tumblegrasp/dynamics/algorithms.hpp"
#include "tumblegrasp/planner/approach.hpp"
#include "tumblegrasp/planner/solve.hpp"

namespace {

using namespace tumblegrasp::planner;

// The default scenario without its collision section (the rows-free rows of the comparison).
Scenario without_collision(Scenario sc) {
  sc.collision.enabled = false;
  return sc;
}

struct Fixture {
  Scenario sc = without_collision(default_scenario());
  ScenarioModels models = load_models(sc);
  ApproachProblem problem{sc, models, Eigen::Vector3d(0.02, -0.01, 0.015)};
  Eigen::VectorXd x = problem.initial_guess();
  Scenario sc_c = default_scenario();
  ScenarioModels models_c = load_models(sc_c);
  ApproachProblem problem_c{sc_c, models_c, Eigen::Vector3d(0.02, -0.01, 0.015)};
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

void BM_ApproachFunction(benchmark::State& state) {
  auto& f = fixture();
  bench::evaluate_function(state, f.problem, f.x);
}
BENCHMARK(BM_ApproachFunction)->Unit(benchmark::kMicrosecond);

void BM_ApproachFunctionAndDerivatives(benchmark::State& state) {
  auto& f = fixture();
  bench::evaluate_derivatives(state, f.problem, f.x);
}
BENCHMARK(BM_ApproachFunctionAndDerivatives)->Unit(benchmark::kMicrosecond);

void BM_ApproachWithCollisionFunction(benchmark::State& state) {
  auto& f = fixture();
  bench::evaluate_function(state, f.problem_c, f.x);
}
BENCHMARK(BM_ApproachWithCollisionFunction)->Unit(benchmark::kMicrosecond);

void BM_ApproachWithCollisionFunctionAndDerivatives(benchmark::State& state) {
  auto& f = fixture();
  bench::evaluate_derivatives(state, f.problem_c, f.x);
}
BENCHMARK(BM_ApproachWithCollisionFunctionAndDerivatives)->Unit(benchmark::kMicrosecond);

// The differenced Hessian of the Lagrangian, as Ipopt asks for it at every iteration (1 + n_var
// derivative evaluations), with unit multipliers on every row; with the collision rows, their pairs
// frozen at x for the n_var steps (solve.hpp, difference_hessian).
void difference_hessian_of(benchmark::State& state, ApproachProblem& p, const Eigen::VectorXd& x) {
  const Eigen::VectorXd lambda = Eigen::VectorXd::Ones(p.num_constraints());
  for (auto _ : state) benchmark::DoNotOptimize(difference_hessian(p, x, 1.0, lambda));
}
void BM_ApproachDifferenceHessian(benchmark::State& state) {
  auto& f = fixture();
  difference_hessian_of(state, f.problem, f.x);
}
BENCHMARK(BM_ApproachDifferenceHessian)->Unit(benchmark::kMillisecond);

void BM_ApproachWithCollisionDifferenceHessian(benchmark::State& state) {
  auto& f = fixture();
  difference_hessian_of(state, f.problem_c, f.x);
}
BENCHMARK(BM_ApproachWithCollisionDifferenceHessian)->Unit(benchmark::kMillisecond);

// The structured Hessian (ApproachProblem::structured_hessian, planner.solver.hessian: structured)
// at the same point and multipliers, and its largest difference from the differenced one relative
// to the largest entry of the latter (counter rel_diff).
void structured_hessian_of(benchmark::State& state, ApproachProblem& p, const Eigen::VectorXd& x) {
  const Eigen::VectorXd lambda = Eigen::VectorXd::Ones(p.num_constraints());
  Eigen::MatrixXd H;
  for (auto _ : state) benchmark::DoNotOptimize(p.structured_hessian(x, 1.0, lambda, H));
  const Eigen::MatrixXd D = difference_hessian(p, x, 1.0, lambda);
  state.counters["rel_diff"] = (H - D).cwiseAbs().maxCoeff() / D.cwiseAbs().maxCoeff();
}
void BM_ApproachStructuredHessian(benchmark::State& state) {
  auto& f = fixture();
  structured_hessian_of(state, f.problem, f.x);
}
BENCHMARK(BM_ApproachStructuredHessian)->Unit(benchmark::kMillisecond);

void BM_ApproachWithCollisionStructuredHessian(benchmark::State& state) {
  auto& f = fixture();
  structured_hessian_of(state, f.problem_c, f.x);
}
BENCHMARK(BM_ApproachWithCollisionStructuredHessian)->Unit(benchmark::kMillisecond);

// The signed distances of every checked pair at the initial guess's state at t = 7 s (arg 1: with
// gradients), as one collision row group evaluation per via point needs them.
void BM_CollisionDistances(benchmark::State& state) {
  auto& f = fixture();
  const ApproachSample s = f.problem_c.sample(f.x, {7.0})[0];
  const tumblegrasp::collision::CollisionModel& cm = *f.models_c.collision;
  tumblegrasp::collision::CollisionData cd(cm);
  tumblegrasp::dynamics::Data fk(f.models_c.chaser);
  tumblegrasp::dynamics::forward_kinematics(f.models_c.chaser, fk, tumblegrasp::dynamics::SE3::Identity(), s.q);
  for (auto _ : state) {
    tumblegrasp::collision::compute_distances(cm, cd, fk, s.H_IB, s.H_IT, state.range(0) != 0);
    benchmark::DoNotOptimize(cd.pairs.data());
  }
  state.counters["pairs"] = static_cast<double>(cm.pairs().size());
}
BENCHMARK(BM_CollisionDistances)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
