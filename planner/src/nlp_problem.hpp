#pragma once
// The member definitions of NlpProblem<Problem> (tumblegrasp/planner/nlp.hpp), for the source that
// instantiates them for its problem (approach.cpp, rigidization.cpp: `template class
// NlpProblem<...>;` after the problem's Impl and Workspace::Data are defined).
//
// What the problem's Impl provides: the layout (detail::RowLayout: names, row_info, g_lo, g_hi,
// linear, structure), nvar and ncon; num_cost_residuals(); check_evaluation(x, own_workspace,
// outputs_missing), which throws the problem's Error for a wrong x size, a workspace made from
// another problem or missing derivative outputs, in that order; and evaluate(Data&, ...), which
// fills the outputs sized here. Workspace::Data is constructible from the Impl and has `owner`.

#include <memory>
#include <vector>

#include "tumblegrasp/collision/collision.hpp"
#include "tumblegrasp/planner/nlp.hpp"

namespace tumblegrasp::planner {

namespace detail {

// How the approach's collision rows compute their distances (EvaluationScratch::collision_reuse):
// Exact runs the pruned soft minimum with GJK; Record does the same and freezes the pairs it
// computed per via point and group (collision::freeze_group); Replay evaluates those frozen pairs
// only (collision::frozen_group_soft_minimum); a Replay before any Record is an Error. The
// differenced Hessian records at x and replays at its num_variables() steps of 1e-6 around x
// (problem_tnlp.hpp).
enum class CollisionReuse { Exact, Record, Replay };

// The scratch of one evaluating thread that both problems' Workspace::Data hold: the evaluators
// (constructed from `evaluator_args`), the dense ncon x nvar constraint Jacobian, and, when the
// scenario checks collision pairs, the kinematics (Kinematics, sized from the chaser) and the
// queries' scratch.
template <class Impl, class Evaluators, class Kinematics>
struct EvaluationScratch {
  const Impl* owner;  // the problem it is sized for
  Evaluators ev;
  Eigen::MatrixXd jac_dense;  // ncon x nvar
  std::unique_ptr<Kinematics> collision_kin;
  std::unique_ptr<collision::CollisionData> collision_data;
  CollisionReuse collision_reuse = CollisionReuse::Exact;
  std::vector<collision::FrozenGroup> frozen_groups;  // via point v, group g at v * groups + g

  template <class... Args>
  explicit EvaluationScratch(const Impl& m, const Args&... evaluator_args)
      : owner(&m), ev(evaluator_args...), jac_dense(Eigen::MatrixXd::Zero(m.ncon, m.nvar)) {
    if (m.models.collision) {
      collision_kin = std::make_unique<Kinematics>(m.models.chaser);
      collision_data = std::make_unique<collision::CollisionData>(*m.models.collision);
    }
  }
};

// Sets a workspace's collision reuse (CollisionReuse) for its lifetime, then back to Exact.
template <typename Data>
struct CollisionReuseScope {
  Data& data;  // a Problem::Workspace's scratch (Workspace::data())
  explicit CollisionReuseScope(Data& d) : data(d) {}
  void set(CollisionReuse mode) { data.collision_reuse = mode; }
  ~CollisionReuseScope() { set(CollisionReuse::Exact); }
};

}  // namespace detail

template <class Problem>
NlpProblem<Problem>::Workspace::Workspace(const Problem& problem)
    : d_(std::make_unique<Data>(*static_cast<const NlpProblem&>(problem).impl_)) {}

template <class Problem>
NlpProblem<Problem>::Workspace::Workspace(const Impl& impl) : d_(std::make_unique<Data>(impl)) {}

template <class Problem>
NlpProblem<Problem>::Workspace::~Workspace() = default;

template <class Problem>
template <class... Args>
NlpProblem<Problem>::NlpProblem(const Args&... args)
    : impl_(std::make_unique<Impl>(args...)), workspace_(new Workspace(*impl_)) {}

template <class Problem>
NlpProblem<Problem>::~NlpProblem() = default;

template <class Problem>
int NlpProblem<Problem>::num_variables() const {
  return impl_->nvar;
}

template <class Problem>
int NlpProblem<Problem>::num_constraints() const {
  return impl_->ncon;
}

template <class Problem>
void NlpProblem<Problem>::constraint_bounds(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const {
  lower = impl_->g_lo;
  upper = impl_->g_hi;
}

template <class Problem>
const std::vector<std::string>& NlpProblem<Problem>::constraint_names() const {
  return impl_->names;
}

template <class Problem>
const std::vector<ConstraintRow>& NlpProblem<Problem>::constraint_rows() const {
  return impl_->row_info;
}

template <class Problem>
const JacobianStructure& NlpProblem<Problem>::jacobian_structure() const {
  return impl_->structure;
}

template <class Problem>
const std::vector<bool>& NlpProblem<Problem>::linear_rows() const {
  return impl_->linear;
}

template <class Problem>
int NlpProblem<Problem>::num_cost_residuals() const {
  return impl_->num_cost_residuals();
}

template <class Problem>
void NlpProblem<Problem>::evaluate(const Eigen::VectorXd& x, bool derivatives, double& cost, Eigen::VectorXd& g,
                                   Eigen::VectorXd* grad, Eigen::VectorXd* jac_values,
                                   Eigen::MatrixXd* residual_jacobian) {
  evaluate(*workspace_, x, derivatives, cost, g, grad, jac_values, residual_jacobian);
}

template <class Problem>
void NlpProblem<Problem>::evaluate(Workspace& workspace, const Eigen::VectorXd& x, bool derivatives, double& cost,
                                   Eigen::VectorXd& g, Eigen::VectorXd* grad, Eigen::VectorXd* jac_values,
                                   Eigen::MatrixXd* residual_jacobian) const {
  const Impl& m = *impl_;
  m.check_evaluation(x, workspace.data().owner == &m, derivatives && (!grad || !jac_values));
  if (derivatives) {
    grad->resize(m.nvar);
    jac_values->resize(static_cast<Eigen::Index>(m.structure.rows.size()));
  }
  m.evaluate(workspace.data(), x, derivatives, cost, g, grad, jac_values, derivatives ? residual_jacobian : nullptr);
}

}  // namespace tumblegrasp::planner
