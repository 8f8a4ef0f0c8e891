// The QP methods' solve of one tick, in the core (docs/compiled_core.md, "QP methods").
//
// wbc/solvers/qp.py poses, and wbc/solvers/proxsuite_solver.py solves, the tick's QP
//     min 1/2 x^T H x + g^T x   s.t.   E x = e,   G x >= h,   lower <= x <= upper,
// with H = A^T A + mu I, g = -A^T b (A = J, b the EE velocity state, mu the regularisation
// plus the adaptive damping), E = S and e the contact velocity (Eq. 40's contact rows), G, h
// the non-penetration row, and the joint velocity bounds as identity rows. Here the same QP
// goes to ProxSuite's dense ProxQP through its C++ API: one live solver per structure
// (n, n_eq, bounded, n_ineq), init once, then update and a solve warm-started from its
// previous result, fresh again after a failed solve (as in Python).
//
// Then the pipeline of SafetySolver._constrained (wbc/solvers/base.py) for a QP method, as far
// as the core runs it: the infeasibility check of the priority levels, ProxSuite's attempt and
// its checks, the exact finish on the active set (wbc/solvers/exact_finish.py), and the
// levels met exactly. Anything further (ProxSuite failing: the kkt fallback; an active set
// whose minimiser is not the KKT point: the active-set method; the polish; a fixed row beyond
// its bound: the lexicographic solve) is declined, before the tick changes anything, and the
// Python tick runs it.
#pragma once

#include <functional>
#include <memory>
#include <vector>

#include <Eigen/Core>

namespace wbc_core {

// Which method the tick solves with (TickParams::method).
// METHOD_EXTERNAL: a QP backend outside the core (OSQP, from Python: set_attempt).
enum TickMethod : int { METHOD_KKT = 0, METHOD_PROXSUITE = 1, METHOD_EXTERNAL = 2 };

// A QP backend outside the core, fed from the core's arrays: H, g, E, e, G, h, bounded, lower,
// upper in (the QP above); the answer and its iterations out; true if it solved.
using QPAttempt = std::function<bool(
    const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::MatrixXd& E,
    const Eigen::VectorXd& e, const Eigen::MatrixXd& G, const Eigen::VectorXd& h, bool bounded,
    const Eigen::VectorXd& lower, const Eigen::VectorXd& upper, Eigen::VectorXd* x,
    int* iterations)>;

// ProxSuite's settings (PROXSUITE_DEFAULTS of wbc/solvers/proxsuite_solver.py, overridden by
// the controller's solver options), and whether a time budget chunks the iterations.
struct ProxSettings {
  double eps_abs = 1e-9, eps_rel = 0.0, eps_primal_inf = 1e-12, eps_dual_inf = 1e-12;
  int max_iter = 10000, max_iter_in = 1500;
  bool chunked = true;  // a time budget: one chunk of CHUNK_ITERATIONS (inner: CHUNK_INNER)
};

// What the QP method's solve of one tick came to: the command, or why the core declines.
enum QPOutcome : int {
  QP_OK = 0,
  QP_FAILED = 1,     // ProxSuite did not solve, or its answer fails the checks: kkt fallback
  QP_NO_FINISH = 2,  // the active set's minimiser is not the KKT point: the active-set method
  QP_LEVELS = 3,     // a level is not met exactly (the polish), or the QP is infeasible
  QP_RANK = 4,       // the hard rows are not clearly of full row rank: Python's split
};

class QPMethod {
 public:
  explicit QPMethod(const ProxSettings& settings);
  ~QPMethod();
  QPMethod(const QPMethod&) = delete;
  QPMethod& operator=(const QPMethod&) = delete;

  // One tick's QP (module comment): A (m x n) and b the cost rows, mu the damping, E (k x n,
  // of full row rank) and e the hard rows, G (r x n) and h the rows, the bounds if bounded,
  // constraint_tol the pipeline's acceptance threshold. Writes x on QP_OK.
  int solve(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, double mu,
            const Eigen::MatrixXd& E, const Eigen::VectorXd& e, const Eigen::MatrixXd& G,
            const Eigen::VectorXd& h, bool bounded, const Eigen::VectorXd& lower,
            const Eigen::VectorXd& upper, double constraint_tol, Eigen::VectorXd* x);

  // ProxSuite's iterations in the last solve.
  int iterations() const { return iterations_; }

  // Drop every live solver (SafetySolver.reset): the next solve of each structure is cold.
  void reset();

  // The attempt by an outside backend instead of ProxSuite (METHOD_EXTERNAL).
  void set_attempt(QPAttempt attempt) { attempt_ = std::move(attempt); }

 private:
  struct Live;
  Live& live(int n, int n_eq, bool bounded, int n_ineq);

  ProxSettings settings_;
  std::vector<std::unique_ptr<Live>> live_;
  QPAttempt attempt_;
  int iterations_ = 0;
};

}  // namespace wbc_core
