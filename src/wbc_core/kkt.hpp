// The kkt method's closed-form solve (wbc/solvers/kkt.py, wbc/solvers/base.py):
//   min 1/2 |A x - b|^2 + 1/2 eps |x|^2  over the least-squares solutions of  C x = d,
// by the direct path (one Cholesky or LU solve, declined below a reciprocal condition
// estimate) else the SVD null-space path, with the adaptive damping of wbc/solvers/damping.py.
#pragma once

#include <optional>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>

namespace wbc_core {

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using MatRef = Eigen::Ref<const RowMatrixXd>;
using VecRef = Eigen::Ref<const Eigen::VectorXd>;

// FAST_RCOND of wbc/solvers/kkt.py: smallest accepted reciprocal condition estimate.
constexpr double kFastRcond = 1e-8;

// Which path produced the minimiser (wbc.compiled.kkt.PATHS).
enum KKTPath : int { DIRECT_RANGE = 0, DIRECT_KKT = 1, NULL_SPACE = 2 };

struct KKTSolution {
  Eigen::VectorXd x;
  int path = NULL_SPACE;
  int rank = 0;               // rank of C (its row count on the direct path)
  double extra_damping = 0;   // lambda^2 of the adaptive damping, included in the solve
};

// FastKKT.solve: the minimiser, or nothing if the system is (nearly) singular.
std::optional<Eigen::VectorXd> fast_solve(const MatRef& A, const VecRef& b, const MatRef& C,
                                          const VecRef& d, double damping, int* path = nullptr);

// fast_solve into x (sized n by the caller; false: declined, x unspecified), its work
// matrices with inline storage of at most Small rows (m + K, or n + K on the KKT form) and
// Cols columns (n): no heap allocation where the tick's sizes fit (src/wbc_core/tick.cpp).
// Eigen::Dynamic for either: heap storage, any size. Shapes are the caller's to check.
template <int Small, int Cols>
bool fast_solve_into(const MatRef& A, const VecRef& b, const MatRef& C, const VecRef& d,
                     double damping, Eigen::Ref<Eigen::VectorXd> x, int* path = nullptr) {
  using Square = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, Small, Small>;
  using Vector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, Small, 1>;
  const Eigen::Index m = A.rows(), K = C.rows(), n = A.cols();
  if (m + K <= n) {
    // Range-space form: x = [A; C]^T y, (Â Â^T + eps diag(I_m, 0)) y = [b; d] (Cholesky).
    if (path) *path = DIRECT_RANGE;
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor, Small, Cols> stacked(
        m + K, n);
    stacked.topRows(m) = A;
    stacked.bottomRows(K) = C;
    Square G = stacked * stacked.transpose();
    G.diagonal().head(m).array() += damping;
    Vector rhs(m + K);
    rhs << b, d;
    const Eigen::LLT<Square> llt(G);
    if (llt.info() != Eigen::Success || !(llt.rcond() >= kFastRcond)) return false;
    x.noalias() = stacked.transpose() * llt.solve(rhs);
    return true;
  }
  // KKT form: [[A^T A + eps I, C^T], [C, 0]] [x; lambda] = [A^T b; d] (LU).
  if (path) *path = DIRECT_KKT;
  Square KKT = Square::Zero(n + K, n + K);
  KKT.topLeftCorner(n, n).noalias() = A.transpose() * A;
  KKT.diagonal().head(n).array() += damping;
  KKT.topRightCorner(n, K) = C.transpose();
  KKT.bottomLeftCorner(K, n) = C;
  Vector rhs(n + K);
  rhs.head(n).noalias() = A.transpose() * b;
  rhs.tail(K) = d;
  const Eigen::PartialPivLU<Square> lu(KKT);
  // An exactly zero pivot is dgesv's info > 0 (Eigen's estimate is not reliable there).
  if ((lu.matrixLU().diagonal().array() == 0.0).any() || !(lu.rcond() >= kFastRcond)) {
    return false;
  }
  const Vector solution = lu.solve(rhs);
  if (!solution.allFinite()) return false;
  x = solution.head(n);
  return true;
}

// damped_lstsq of wbc/linalg.py (Eq. 47's q = J^I p when the direct path declines).
Eigen::VectorXd damped_lstsq(const Eigen::MatrixXd& M, const Eigen::VectorXd& rhs, double damping,
                             double rcond);

// smallest_singular_value of wbc/solvers/damping.py (infinity for an empty matrix).
double smallest_singular_value(const Eigen::MatrixXd& M);

// solve_constrained_lsq: the null-space path (ranks decided by SVD with threshold rcond).
Eigen::VectorXd constrained_lsq(const MatRef& A, const VecRef& b, const MatRef& C,
                                const VecRef& d, double damping, double rcond,
                                int* rank = nullptr);

// SafetySolver._hard_soft + _kkt_closed_form: regularization plus the adaptive damping
// lambda^2(sigma_min(A N)) (threshold 0 disables it), then the direct or null-space path.
KKTSolution hard_soft_solve(const MatRef& A, const VecRef& b, const MatRef& C, const VecRef& d,
                            double regularization, double rcond, double threshold,
                            double max_damping);

}  // namespace wbc_core
