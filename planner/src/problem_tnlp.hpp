#pragma once
// The planner's NLPs as Ipopt TNLPs (private to ipopt_solve.cpp): one TNLP per problem type with
// its evaluation cache and Hessian modes (differenced, lagged differences + SR1, Gauss-Newton +
// SR1, the problem's structured Hessian), and the Lagrangian-gradient helpers they use.

#include <IpTNLP.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <memory>

#include "approach_impl.hpp"
#include "rigidization_impl.hpp"
#include "stall_rule.hpp"
#include "tumblegrasp/planner/solve.hpp"

namespace tumblegrasp::planner::detail {

// out += J^T lambda for a Jacobian given by its structure and values.
template <typename Lambda>
void add_jacobian_transpose(const JacobianStructure& st, const Eigen::VectorXd& jac, const Lambda& lambda,
                            Eigen::VectorXd& out) {
  for (size_t k = 0; k < st.rows.size(); ++k) out[st.cols[k]] += lambda[st.rows[k]] * jac[static_cast<Eigen::Index>(k)];
}

// Symmetric-rank-one update of B from the step s and the change y of the gradient it models, with
// the usual safeguard: skipped when the residual r = y - B s is nearly orthogonal to s.
inline void sr1_update(Eigen::MatrixXd& B, const Eigen::VectorXd& s, const Eigen::VectorXd& y) {
  const Eigen::VectorXd r = y - B * s;
  const double rs = r.dot(s);
  if (s.norm() > 0.0 && std::abs(rs) > 1e-8 * r.norm() * s.norm()) B.noalias() += (r * r.transpose()) / rs;
}

// Gradient of the Lagrangian obj_factor f + lambda^T g at x from one exact derivative evaluation in
// workspace ws; false if the evaluation fails or is not finite.
template <typename Problem>
bool lagrangian_gradient(Problem& p, typename Problem::Workspace& ws, const Eigen::VectorXd& x, double obj_factor,
                         const Eigen::VectorXd& lambda, Eigen::VectorXd& out) {
  double f;
  Eigen::VectorXd g, grad, jac;
  try {
    p.evaluate(ws, x, true, f, g, &grad, &jac);
  } catch (const std::exception&) {
    return false;
  }
  out = obj_factor * grad;
  add_jacobian_transpose(p.jacobian_structure(), jac, lambda, out);
  return out.allFinite();
}

// The `difference` Hessian: forward differences of the exact Lagrangian gradient, symmetrized,
// evaluated in workspace ws. The approach's collision rows freeze their pairs at x and replay them
// at the num_variables() steps (CollisionReuse; no GJK in the differences): each separated pair's
// closest points are re-found from the frozen ones by exact projections, so the curvature is whole
// down to their rounding floor (about 1e-9 m, FrozenGroupTest). The rigidization's rows ignore the
// mode (its structured Hessian freezes its own).
template <typename Problem>
bool difference_hessian_impl(Problem& p, typename Problem::Workspace& ws, const Eigen::VectorXd& x, double obj_factor,
                             const Eigen::VectorXd& lambda, Eigen::MatrixXd& H) {
  const auto n = x.size();
  Eigen::VectorXd g0, gp;
  CollisionReuseScope reuse(ws.data());
  reuse.set(CollisionReuse::Record);
  if (!lagrangian_gradient(p, ws, x, obj_factor, lambda, g0)) return false;
  reuse.set(CollisionReuse::Replay);
  H.resize(n, n);
  Eigen::VectorXd xp = x;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(x[i]));
    xp[i] = x[i] + h;
    if (!lagrangian_gradient(p, ws, xp, obj_factor, lambda, gp)) return false;
    H.col(i) = (gp - g0) / h;
    xp[i] = x[i];
  }
  const Eigen::MatrixXd Ht = H.transpose();
  H = 0.5 * (H + Ht);
  return true;
}

// HessianMode::Structured: the problem's own (ApproachProblem / RigidizationProblem::structured_hessian);
// false if it throws or is not finite.
template <typename Problem>
bool structured_hessian_of(Problem& p, const Eigen::VectorXd& x, double obj_factor, const Eigen::VectorXd& lambda,
                           Eigen::MatrixXd& H) {
  try {
    return p.structured_hessian(x, obj_factor, lambda, H);
  } catch (const std::exception&) {
    return false;
  }
}

// One TNLP per problem type (instantiated per Problem), caching the last evaluation by x.
template <typename Problem>
class ProblemTNLP : public Ipopt::TNLP {
 public:
  ProblemTNLP(Problem& p, const Eigen::VectorXd& x0, const Eigen::VectorXd* lambda0, double max_wall_time,
              HessianMode mode, int hessian_refresh, const SolveWatch* watch = nullptr)
      : p_(p),
        x0_(x0),
        max_wall_(max_wall_time),
        stall_(watch ? watch->stall_iterations : 0),
        start_(std::chrono::steady_clock::now()),
        mode_(mode),
        refresh_(std::max(1, hessian_refresh)) {
    p_.constraint_bounds(g_lo_, g_hi_);
    hessian_ = mode != HessianMode::LimitedMemory;
    if (lambda0 && lambda0->size() == p_.num_constraints()) lambda0_ = *lambda0;
  }

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = p_.num_variables();
    m = p_.num_constraints();
    nnz_jac = static_cast<Ipopt::Index>(p_.jacobian_structure().rows.size());
    nnz_h = hessian_ ? n * (n + 1) / 2 : 0;
    style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m, Ipopt::Number* g_l,
                       Ipopt::Number* g_u) override {
    for (Ipopt::Index i = 0; i < n; ++i) {
      x_l[i] = -2e19;
      x_u[i] = 2e19;
    }
    for (Ipopt::Index i = 0; i < m; ++i) {
      g_l[i] = g_lo_[i];
      g_u[i] = g_hi_[i];
    }
    return true;
  }

  bool get_constraints_linearity(Ipopt::Index m, LinearityType* types) override {
    const auto& lin = p_.linear_rows();
    for (Ipopt::Index i = 0; i < m; ++i) types[i] = lin[static_cast<size_t>(i)] ? LINEAR : NON_LINEAR;
    return true;
  }

  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool init_z, Ipopt::Number* z_L,
                          Ipopt::Number* z_U, Ipopt::Index m, bool init_lambda, Ipopt::Number* lambda) override {
    if (!init_x) return false;
    if (init_lambda && lambda0_.size() != m) return false;
    for (Ipopt::Index i = 0; i < n; ++i) x[i] = x0_[i];
    if (init_z)  // no variable bounds: their multipliers are zero
      for (Ipopt::Index i = 0; i < n; ++i) z_L[i] = z_U[i] = 0.0;
    if (init_lambda)
      for (Ipopt::Index i = 0; i < m; ++i) lambda[i] = lambda0_[i];
    return true;
  }

  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    if (!update(n, x, false)) return false;
    f = cost_;
    return std::isfinite(f);
  }
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number* grad) override {
    if (!update(n, x, true)) return false;
    for (Ipopt::Index i = 0; i < n; ++i) grad[i] = grad_[i];
    return grad_.allFinite();
  }
  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Number* g) override {
    if (!update(n, x, false)) return false;
    for (Ipopt::Index i = 0; i < m; ++i) g[i] = g_[i];
    return g_.allFinite();
  }
  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Index nele, Ipopt::Index* iRow,
                  Ipopt::Index* jCol, Ipopt::Number* values) override {
    if (!values) {
      const auto& s = p_.jacobian_structure();
      for (Ipopt::Index k = 0; k < nele; ++k) {
        iRow[k] = s.rows[static_cast<size_t>(k)];
        jCol[k] = s.cols[static_cast<size_t>(k)];
      }
      return true;
    }
    if (!update(n, x, true)) return false;
    for (Ipopt::Index k = 0; k < nele; ++k) values[k] = jac_[k];
    return jac_.allFinite();
  }

  // Hessian of the Lagrangian (dense lower triangle): by forward differences of its exact gradient,
  // Gauss-Newton + SR1, or the problem's structured Hessian, as the mode says.
  bool eval_h(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number obj_factor, Ipopt::Index m,
              const Ipopt::Number* lambda, bool, Ipopt::Index nele, Ipopt::Index* iRow, Ipopt::Index* jCol,
              Ipopt::Number* values) override {
    if (!hessian_) return false;
    if (!values) {
      Ipopt::Index k = 0;
      for (Ipopt::Index i = 0; i < n; ++i)
        for (Ipopt::Index j = 0; j <= i; ++j) {
          iRow[k] = i;
          jCol[k] = j;
          ++k;
        }
      return k == nele;
    }
    const Eigen::Map<const Eigen::VectorXd> xv(x, n);
    const Eigen::Map<const Eigen::VectorXd> lam(lambda, m);
    if (mode_ == HessianMode::GaussNewton) return gauss_newton_hessian(xv, obj_factor, lam, values);
    if (mode_ != HessianMode::Structured && refresh_ > 1) return lagged_difference_hessian(xv, obj_factor, lam, values);
    Eigen::MatrixXd H;
    const bool ok =
        mode_ == HessianMode::Structured
            ? structured_hessian_of(p_, Eigen::VectorXd(xv), obj_factor, Eigen::VectorXd(lam), H)
            : difference_hessian_impl(p_, workspace(), Eigen::VectorXd(xv), obj_factor, Eigen::VectorXd(lam), H);
    if (!ok) return false;
    Ipopt::Index k = 0;
    for (Ipopt::Index i = 0; i < n; ++i)
      for (Ipopt::Index j = 0; j <= i; ++j) values[k++] = H(i, j);
    ++hessian_evals_;
    return true;
  }

  bool intermediate_callback(Ipopt::AlgorithmMode, Ipopt::Index iter, Ipopt::Number, Ipopt::Number inf_pr,
                             Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Number,
                             Ipopt::Index, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    iterations_ = iter;
    if (stall_.stalled(inf_pr)) {
      stalled_ = true;
      return false;
    }
    return elapsed() < max_wall_;
  }

  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index n, const Ipopt::Number* x, const Ipopt::Number*,
                         const Ipopt::Number*, Ipopt::Index m, const Ipopt::Number*, const Ipopt::Number* lambda,
                         Ipopt::Number, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    x_final_ = Eigen::Map<const Eigen::VectorXd>(x, n);
    lambda_final_ = Eigen::Map<const Eigen::VectorXd>(lambda, m);
  }

  double elapsed() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(); }

  Eigen::VectorXd x_final_, lambda_final_;
  bool stalled_ = false;  // stopped by the stall rule
  int iterations_ = 0, f_evals_ = 0, d_evals_ = 0, hessian_evals_ = 0;
  bool hessian_ = false;

 private:
  // Gauss-Newton for the cost (2 J_r^T J_r from the residual Jacobian the derivative evaluation
  // already made) plus a symmetric-rank-one estimate of the constraints' curvature sum_i lambda_i
  // grad^2 g_i, updated from the change of J^T lambda between the points Ipopt asks at (a structured
  // quasi-Newton method: the cost's curvature is exact to first order, only the constraints' is
  // learnt). No extra evaluations: eval_h reuses the derivatives Ipopt requested at x.
  bool gauss_newton_hessian(const Eigen::Map<const Eigen::VectorXd>& x, double obj_factor,
                            const Eigen::Map<const Eigen::VectorXd>& lambda, Ipopt::Number* values) {
    const auto n = static_cast<Eigen::Index>(x.size());
    if (!update(static_cast<Ipopt::Index>(n), x.data(), true)) return false;
    if (B_.rows() != n) B_.setZero(n, n);
    if (prev_x_.size() == n) {
      const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
      sr1_update(
          B_, x - prev_x_,
          lagrangian_gradient_of(zero, jac_, 0.0, lambda) - lagrangian_gradient_of(zero, prev_jac_, 0.0, lambda));
    }
    prev_x_ = x;
    prev_jac_ = jac_;
    Eigen::MatrixXd H = B_;
    H.noalias() += (2.0 * obj_factor) * (resjac_.transpose() * resjac_);
    Ipopt::Index k = 0;
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = 0; j <= i; ++j) values[k++] = 0.5 * (H(i, j) + H(j, i));
    ++hessian_evals_;
    return H.allFinite();
  }

  // obj_factor grad f + J^T lambda from the cached derivative evaluation (grad, jac).
  Eigen::VectorXd lagrangian_gradient_of(const Eigen::VectorXd& grad, const Eigen::VectorXd& jac, double obj_factor,
                                         const Eigen::Map<const Eigen::VectorXd>& lambda) const {
    Eigen::VectorXd c = obj_factor * grad;
    add_jacobian_transpose(p_.jacobian_structure(), jac, lambda, c);
    return c;
  }

  // `difference` with hessian_refresh K > 1: the differenced Hessian at every K-th call, and in
  // between a symmetric-rank-one update of it from the change of the exact Lagrangian gradient
  // between the points Ipopt asks at (with the current multipliers on both sides). A change of
  // obj_factor (Ipopt's restoration phase) refreshes.
  bool lagged_difference_hessian(const Eigen::Map<const Eigen::VectorXd>& x, double obj_factor,
                                 const Eigen::Map<const Eigen::VectorXd>& lambda, Ipopt::Number* values) {
    const auto n = static_cast<Eigen::Index>(x.size());
    if (!update(static_cast<Ipopt::Index>(n), x.data(), true)) return false;
    const bool refresh = B_.rows() != n || since_refresh_ >= refresh_ || obj_factor != lag_obj_factor_;
    if (refresh) {
      if (!difference_hessian_impl(p_, workspace(), Eigen::VectorXd(x), obj_factor, Eigen::VectorXd(lambda), B_))
        return false;
      since_refresh_ = 0;
      lag_obj_factor_ = obj_factor;
      ++hessian_evals_;
    } else {
      sr1_update(B_, x - prev_x_,
                 lagrangian_gradient_of(grad_, jac_, obj_factor, lambda) -
                     lagrangian_gradient_of(prev_grad_, prev_jac_, obj_factor, lambda));
    }
    ++since_refresh_;
    prev_x_ = x;
    prev_grad_ = grad_;
    prev_jac_ = jac_;
    Ipopt::Index k = 0;
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = 0; j <= i; ++j) values[k++] = 0.5 * (B_(i, j) + B_(j, i));
    return B_.allFinite();
  }

  // Evaluates at x unless cached; derivative requests reuse a cached value-only evaluation's x.
  bool update(Ipopt::Index n, const Ipopt::Number* x, bool derivatives) {
    const Eigen::Map<const Eigen::VectorXd> xv(x, n);
    const bool same = have_ && x_.size() == n && x_ == xv;
    if (same && (!derivatives || have_derivatives_)) return true;
    x_ = xv;
    try {
      p_.evaluate(x_, derivatives, cost_, g_, derivatives ? &grad_ : nullptr, derivatives ? &jac_ : nullptr,
                  derivatives && mode_ == HessianMode::GaussNewton ? &resjac_ : nullptr);
    } catch (const std::exception&) {
      have_ = false;
      return false;  // Ipopt treats this as an evaluation error and backtracks
    }
    have_ = true;
    have_derivatives_ = derivatives;
    (derivatives ? d_evals_ : f_evals_)++;
    return true;
  }

  // The differenced Hessian's workspace (its collision reuse is its own), made at its first use.
  typename Problem::Workspace& workspace() {
    if (!hessian_ws_) hessian_ws_ = std::make_unique<typename Problem::Workspace>(p_);
    return *hessian_ws_;
  }

  Problem& p_;
  std::unique_ptr<typename Problem::Workspace> hessian_ws_;
  Eigen::VectorXd x0_, lambda0_, g_lo_, g_hi_;
  double max_wall_;
  StallRule stall_;
  std::chrono::steady_clock::time_point start_;
  HessianMode mode_;
  int refresh_ = 1, since_refresh_ = 0;
  double lag_obj_factor_ = 0.0;
  Eigen::VectorXd prev_grad_;
  bool have_ = false, have_derivatives_ = false;
  Eigen::VectorXd x_, g_, grad_, jac_;
  Eigen::MatrixXd resjac_;
  double cost_ = 0.0;
  // Gauss-Newton + SR1 state.
  Eigen::MatrixXd B_;
  Eigen::VectorXd prev_x_, prev_jac_;
};

}  // namespace tumblegrasp::planner::detail
