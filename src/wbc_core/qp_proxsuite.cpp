// ProxSuite's dense ProxQP in the tick, and the QP pipeline around it: line by line
// wbc/solvers/proxsuite_solver.py (_LiveProxQP), wbc/solvers/qp.py (QPWorkspace.fill),
// SafetySolver._check (wbc/solvers/base.py), finish_exact_qp (wbc/solvers/exact_finish.py)
// and the first tests of PriorityOrder (wbc/solvers/priority_order.py). Whatever the core
// does not run is declined (QPOutcome), and the Python tick runs that tick.
#include "qp_proxsuite.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <proxsuite/proxqp/dense/dense.hpp>

#include "kkt.hpp"

namespace wbc_core {
namespace {

namespace pq = proxsuite::proxqp;

constexpr double kInfinity = 1e20;          // wbc.solvers.qp.QP_INFINITY
constexpr int kChunkIterations = 10;        // proxsuite_solver.CHUNK_ITERATIONS
constexpr int kChunkInner = 50;             // proxsuite_solver.CHUNK_INNER_ITERATIONS
constexpr double kGuessTol = 1e-6;          // exact_finish.GUESS_TOL
constexpr double kFeasibleTol = 1e-10;      // exact_finish.FEASIBLE_TOL
constexpr double kMultiplierTolMu = 1e-6;   // exact_finish.MULTIPLIER_TOL_MU
constexpr double kMultiplierRounding = 1e-13;  // exact_finish.MULTIPLIER_ROUNDING
// Smallest accepted condition estimate of E E^T: a singular-value ratio of E above ~1e-3,
// far from Python's rank threshold (rcond, 1e-9).
constexpr double kGramRcond = 1e-6;
// A row (or joint) whose part on ker E is below this (relative) may be fixed by E.
constexpr double kFixedBand = 1e-6;

}  // namespace

// One dense ProxQP and its data (_LiveProxQP): C = [G; I] with the bounds as identity rows.
struct QPMethod::Live {
  int n, n_eq, n_ineq, n_in;
  bool bounded;
  std::unique_ptr<pq::dense::QP<double>> qp;
  Eigen::MatrixXd H, A, C;
  Eigen::VectorXd g, b, l, u;
  bool initialised = false;

  Live(int n_, int n_eq_, bool bounded_, int n_ineq_, const ProxSettings& settings)
      : n(n_), n_eq(n_eq_), n_ineq(n_ineq_), n_in(n_ineq_ + (bounded_ ? n_ : 0)),
        bounded(bounded_) {
    H.resize(n, n);
    g.resize(n);
    A.resize(n_eq, n);
    b.resize(n_eq);
    C = Eigen::MatrixXd::Zero(n_in, n);
    if (bounded) C.bottomRows(n).setIdentity();
    l = Eigen::VectorXd::Zero(n_in);
    u = Eigen::VectorXd::Constant(n_in, kInfinity);
    fresh(settings);
  }

  // _fresh_qp: a new solver with the settings (never warm-started from a failed solve).
  void fresh(const ProxSettings& s) {
    qp = std::make_unique<pq::dense::QP<double>>(n, n_eq, n_in);
    pq::Settings<double>& set = qp->settings;
    set.eps_abs = s.eps_abs;
    set.eps_rel = s.eps_rel;
    set.eps_primal_inf = s.eps_primal_inf;
    set.eps_dual_inf = s.eps_dual_inf;
    set.max_iter = s.max_iter;
    set.max_iter_in = s.max_iter_in;
    set.verbose = false;
    set.initial_guess = pq::InitialGuessStatus::WARM_START_WITH_PREVIOUS_RESULT;
    if (s.chunked) {
      set.max_iter = std::min(kChunkIterations, s.max_iter);
      set.max_iter_in = std::min(kChunkInner, s.max_iter_in);
    }
    initialised = false;
  }

  // init the first time, update afterwards (A, C and their sides only where they have rows).
  void load() {
    using proxsuite::nullopt;
    using MatArg = proxsuite::optional<pq::dense::MatRef<double>>;
    using VecArg = proxsuite::optional<pq::dense::VecRef<double>>;
    const MatArg Aa = n_eq ? MatArg(A) : MatArg(nullopt);
    const VecArg ba = n_eq ? VecArg(b) : VecArg(nullopt);
    const MatArg Ca = n_in ? MatArg(C) : MatArg(nullopt);
    const VecArg la = n_in ? VecArg(l) : VecArg(nullopt);
    const VecArg ua = n_in ? VecArg(u) : VecArg(nullopt);
    if (!initialised) {
      qp->init(H, g, Aa, ba, Ca, la, ua);
      initialised = true;
    } else {
      qp->update(H, g, Aa, ba, Ca, la, ua);
    }
  }
};

QPMethod::QPMethod(const ProxSettings& settings) : settings_(settings) {}
QPMethod::~QPMethod() = default;

void QPMethod::reset() { live_.clear(); }

QPMethod::Live& QPMethod::live(int n, int n_eq, bool bounded, int n_ineq) {
  for (const std::unique_ptr<Live>& one : live_) {
    if (one->n == n && one->n_eq == n_eq && one->bounded == bounded && one->n_ineq == n_ineq) {
      return *one;
    }
  }
  live_.push_back(std::make_unique<Live>(n, n_eq, bounded, n_ineq, settings_));
  return *live_.back();
}

int QPMethod::solve(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, double mu,
                    const Eigen::MatrixXd& E, const Eigen::VectorXd& e, const Eigen::MatrixXd& G,
                    const Eigen::VectorXd& h, bool bounded, const Eigen::VectorXd& lower,
                    const Eigen::VectorXd& upper, double tol, Eigen::VectorXd* x) {
  const int n = static_cast<int>(A.cols()), k = static_cast<int>(E.rows());
  const int r = static_cast<int>(G.rows());
  iterations_ = 0;

  // The hard rows of full row rank, clearly (Python's split decides a rank below that, and
  // poses the QP on the reduced rows): the Gram matrix's condition estimate well above 0.
  const Eigen::LLT<Eigen::MatrixXd> gram(E * E.transpose());
  if (k && (gram.info() != Eigen::Success || gram.rcond() < kGramRcond)) return QP_RANK;

  // ---- PriorityOrder._known_infeasible (fixed_row_conflict): with P the projection onto
  // ker E and x0 = E^+ e, a row with g P = 0 takes g x0 at every point of E x = e.
  if (k && (bounded || r)) {
    const Eigen::VectorXd x0 = E.transpose() * gram.solve(e);
    const Eigen::MatrixXd P =
        Eigen::MatrixXd::Identity(n, n) - E.transpose() * gram.solve(E);
    // A row or joint fixed beyond its level (Python: its part on ker E within FIXED_ROW_RTOL,
    // 1e-9) is declined, and so is one that might be: "nearly fixed" is taken wide (below
    // kFixedBand), far above the rounding of the core's projection and of Python's basis.
    for (int i = 0; i < r; ++i) {
      const double row = G.row(i).norm(), free = (G.row(i) * P).norm();
      if (free < kFixedBand * row && G.row(i).dot(x0) < h[i] - tol) return QP_LEVELS;
    }
    if (bounded) {
      for (int j = 0; j < n; ++j) {  // |row j of N| = sqrt(P_jj)
        const bool outside = x0[j] < lower[j] - tol || x0[j] > upper[j] + tol;
        if (outside && P(j, j) < kFixedBand * kFixedBand) return QP_LEVELS;
      }
    }
  }

  // ---- the attempt: ProxSuite's (_LiveProxQP.solve on QPWorkspace.fill's arrays), or an
  // outside backend's on the same arrays
  Eigen::VectorXd answer;
  if (attempt_) {
    Eigen::MatrixXd H = A.transpose() * A;
    H.diagonal().array() += mu;
    const Eigen::VectorXd g = -(A.transpose() * b);
    const Eigen::VectorXd lo = bounded ? lower.cwiseMax(-kInfinity).cwiseMin(kInfinity) : lower;
    const Eigen::VectorXd hi = bounded ? upper.cwiseMax(-kInfinity).cwiseMin(kInfinity) : upper;
    if (!attempt_(H, g, E, e, G, h, bounded, lo, hi, &answer, &iterations_)) return QP_FAILED;
  } else {
    Live& live = this->live(n, k, bounded, r);
    live.H.noalias() = A.transpose() * A;
    live.H.diagonal().array() += mu;
    live.g.noalias() = -(A.transpose() * b);
    live.A = E;
    live.b = e;
    if (r) {
      live.C.topRows(r) = G;
      live.l.head(r) = h;
    }
    if (bounded) {
      live.l.tail(n) = lower.cwiseMax(-kInfinity).cwiseMin(kInfinity);
      live.u.tail(n) = upper.cwiseMax(-kInfinity).cwiseMin(kInfinity);
    }
    live.load();
    live.qp->solve();
    const pq::Info<double>& info = live.qp->results.info;
    iterations_ = static_cast<int>(info.iter);
    if (info.status != pq::QPSolverOutput::PROXQP_SOLVED) {
      // Python continues an unconverged chunk within its time budget, else falls back to
      // kkt; either way its tick. Never warm-start from a failed solve.
      live.fresh(settings_);
      return QP_FAILED;
    }
    answer = live.qp->results.x;
  }

  // ---- SafetySolver._check: finite, the hard rows, the bounds, the rows (to tol)
  if (answer.size() != n || !answer.allFinite()) return QP_FAILED;
  if (k && (E * answer - e).cwiseAbs().maxCoeff() > tol) return QP_FAILED;
  if (bounded) {
    if (((lower.array() - tol) > answer.array()).any()) return QP_FAILED;
    if ((answer.array() > (upper.array() + tol)).any()) return QP_FAILED;
  }
  if (r && ((G * answer).array() < (h.array() - tol)).any()) return QP_FAILED;

  // ---- finish_exact_qp, its first step (minimiser_on_active_set): the rows the answer
  // touches held as equalities with E x = e, kept if feasible with multipliers >= 0.
  int finite_sides = 0;
  if (bounded) {
    for (int j = 0; j < n; ++j) finite_sides += std::isfinite(lower[j]) + std::isfinite(upper[j]);
  }
  const int rows = r + finite_sides;
  Eigen::MatrixXd Gall = Eigen::MatrixXd::Zero(rows, n);
  Eigen::VectorXd hall(rows);
  Gall.topRows(r) = G;
  hall.head(r) = h;
  int next = r;
  if (bounded) {  // inequality_rows: G, then the finite lower sides, then the upper ones
    for (int j = 0; j < n; ++j) {
      if (std::isfinite(lower[j])) Gall(next, j) = 1.0, hall[next++] = lower[j];
    }
    for (int j = 0; j < n; ++j) {
      if (std::isfinite(upper[j])) Gall(next, j) = -1.0, hall[next++] = -upper[j];
    }
  }
  std::vector<int> active;
  const Eigen::VectorXd slack = Gall * answer - hall;
  for (int i = 0; i < rows; ++i) {
    if (slack[i] <= kGuessTol * (1.0 + std::abs(hall[i]))) active.push_back(i);
  }
  const int a = static_cast<int>(active.size());
  RowMatrixXd K(k + a, n);
  Eigen::VectorXd kv(k + a);
  K.topRows(k) = E;
  kv.head(k) = e;
  for (int i = 0; i < a; ++i) {
    K.row(k + i) = Gall.row(active[i]);
    kv[k + i] = hall[active[i]];
  }
  const RowMatrixXd Ar = A;
  // The equality minimiser: the kkt closed form on K (declined where K is far from full rank,
  // where Python's SVD may still find one: then its tick).
  std::optional<Eigen::VectorXd> guess = fast_solve(Ar, b, K, kv, mu);
  if (!guess || !guess->allFinite()) return QP_NO_FINISH;
  if (rows && (Gall * *guess - hall).minCoeff() < -kFeasibleTol) return QP_NO_FINISH;
  if (a) {  // inequality_multipliers: K^T (nu, lambda) = grad f (least squares, K full rank)
    const Eigen::VectorXd gradient = A.transpose() * (A * *guess - b) + mu * *guess;
    const Eigen::VectorXd y =
        (K * K.transpose()).ldlt().solve(K * gradient);
    const double scale = 1.0 + gradient.cwiseAbs().maxCoeff();
    const double size = 1.0 + guess->cwiseAbs().maxCoeff();
    const double floor = -(kMultiplierTolMu * mu * size + kMultiplierRounding * scale);
    if (y.tail(a).minCoeff() < floor) return QP_NO_FINISH;
  }

  // ---- PriorityOrder._hold_levels for a QP: the levels met exactly, else Python's polish.
  // (Met exactly, the projection into the bounds that follows without rows changes nothing.)
  if (r && (h - G * *guess).maxCoeff() > 0.0) return QP_LEVELS;
  if (bounded) {
    if ((lower - *guess).maxCoeff() > 0.0 || (*guess - upper).maxCoeff() > 0.0) return QP_LEVELS;
  }
  *x = *guess;
  return QP_OK;
}

}  // namespace wbc_core
