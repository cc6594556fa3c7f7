#pragma once
/// \file
/// The NLP layer both planner problems share (ApproachProblem, RigidizationProblem): the constraint
/// row record, the Jacobian's sparse structure, and NlpProblem<Problem>, the interface the solver
/// (solve.hpp) sees, with the per-thread evaluation scratch (Workspace).
///
/// A problem derives from NlpProblem<Itself>; its implementation (NlpProblem<Problem>::Impl and
/// NlpProblem<Problem>::Workspace::Data, both specialized in the problem's sources) holds the
/// layout (sizes, bounds, names, rows, structure) and the evaluation. Evaluating does not change
/// the problem: several threads may evaluate one problem, each in a Workspace of its own.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "tumblegrasp/synthesizer/entry.hpp"

namespace tumblegrasp::planner {

/// Sparse structure of a constraint Jacobian (row, column) pairs, constant over the solve.
struct JacobianStructure {
  std::vector<int> rows, cols;
};

/// What one constraint row of an NLP constrains, for failure records (synthesizer::FailureRecord):
/// its kind, the joint index (0-based; -1 for rows of no single joint) and the maneuver time of its
/// via or camera point (s; the terminal rows: t_f1).
struct ConstraintRow {
  synthesizer::FailureKind kind = synthesizer::FailureKind::None;
  int index = -1;
  double t = 0.0;
};

/// The NLP over a problem's free B-spline parameters x: sizes, constraint bounds, names, rows and
/// Jacobian structure (all fixed at construction), and the evaluation of cost and constraints.
/// The member definitions are instantiated for ApproachProblem and RigidizationProblem only.
template <class Problem>
class NlpProblem {
 protected:
  struct Impl;  // the problem's state, defined in its implementation

 public:
  /// The mutable scratch of an evaluation (kinematics or torque evaluators, the dense Jacobian, the
  /// collision queries): evaluating does not change the problem, so several threads may evaluate
  /// one problem, each with its own Workspace. evaluate() without one uses the problem's own (one
  /// thread at a time).
  class Workspace {
   public:
    explicit Workspace(const Problem& problem);
    ~Workspace();
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;
    struct Data;  // defined in the problem's implementation
    Data& data() { return *d_; }

   private:
    friend class NlpProblem;
    explicit Workspace(const Impl& impl);  // the problem's own
    std::unique_ptr<Data> d_;
  };

  NlpProblem(const NlpProblem&) = delete;
  NlpProblem& operator=(const NlpProblem&) = delete;

  int num_variables() const;
  int num_constraints() const;
  /// Lower/upper bounds of the constraints (inequalities as ranges, equalities as equal bounds).
  void constraint_bounds(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const;
  /// Names of the constraints ("terminal.position.x", "via[3].tau[2]", ...) for reports.
  const std::vector<std::string>& constraint_names() const;
  /// What each constraint row constrains (num_constraints() entries, in row order).
  const std::vector<ConstraintRow>& constraint_rows() const;
  /// Nonzeros of the constraint Jacobian: the linear rows (joint positions, rates) only touch the
  /// parameters active at their point; the other rows are dense.
  const JacobianStructure& jacobian_structure() const;
  /// Rows whose Jacobian is constant (linear constraints).
  const std::vector<bool>& linear_rows() const;

  /// Cost and constraints at x. With `derivatives`, also the cost gradient and the Jacobian values
  /// in jacobian_structure() order. With `residual_jacobian` (and derivatives) also the Jacobian
  /// of the cost's least-squares residuals r (num_cost_residuals() x num_variables(),
  /// cost = |r|^2), for a Gauss-Newton Hessian. Throws Error for an x of the wrong size or missing
  /// derivative outputs.
  void evaluate(const Eigen::VectorXd& x, bool derivatives, double& cost, Eigen::VectorXd& g, Eigen::VectorXd* grad,
                Eigen::VectorXd* jac_values, Eigen::MatrixXd* residual_jacobian = nullptr);
  /// evaluate() in the caller's workspace (made from this problem; Error for another's).
  void evaluate(Workspace& workspace, const Eigen::VectorXd& x, bool derivatives, double& cost, Eigen::VectorXd& g,
                Eigen::VectorXd* grad, Eigen::VectorXd* jac_values, Eigen::MatrixXd* residual_jacobian = nullptr) const;
  /// Rows of the cost's least-squares form (the problem's header lists them).
  int num_cost_residuals() const;

 protected:
  /// Makes the problem's Impl from `args` (its constructor's), then the problem's own workspace.
  template <class... Args>
  explicit NlpProblem(const Args&... args);
  ~NlpProblem();

  std::unique_ptr<Impl> impl_;
  std::unique_ptr<Workspace> workspace_;  // the problem's own, for evaluate() without one
};

}  // namespace tumblegrasp::planner
