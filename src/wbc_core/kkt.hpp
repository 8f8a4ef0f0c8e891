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

namespace detail {

// The range-space form in fast_solve_into: x = [A; C]^T y, (Â Â^T + eps diag(I_m, 0)) y =
// [b; d] by Cholesky. Square and Vector: the (m + K) x (m + K) system's types, fixed-size
// where the caller knows m + K (Eigen then unrolls the small loops).
template <typename Square, typename Vector, typename Stacked>
bool range_solve(const Stacked& stacked, Eigen::Index m, const VecRef& b, const VecRef& d,
                 double damping, Eigen::Ref<Eigen::VectorXd> x) {
  Square G;
  G.resize(stacked.rows(), stacked.rows());
  G.noalias() = stacked * stacked.transpose();
  G.diagonal().head(m).array() += damping;
  Vector rhs;
  rhs.resize(stacked.rows());
  rhs << b, d;
  const Eigen::LLT<Square> llt(G);
  if (llt.info() != Eigen::Success || !(llt.rcond() >= kFastRcond)) return false;
  x.noalias() = stacked.transpose() * llt.solve(rhs);
  return true;
}

// The KKT form in fast_solve_into: [[A^T A + eps I, C^T], [C, 0]] [x; lambda] = [A^T b; d]
// by LU, with the types of the (n + K) x (n + K) system.
template <typename Square, typename Vector>
bool kkt_solve(const MatRef& A, const VecRef& b, const MatRef& C, const VecRef& d,
               double damping, Eigen::Ref<Eigen::VectorXd> x) {
  const Eigen::Index K = C.rows(), n = A.cols();
  Square KKT = Square::Zero(n + K, n + K);
  KKT.topLeftCorner(n, n).noalias() = A.transpose() * A;
  KKT.diagonal().head(n).array() += damping;
  KKT.topRightCorner(n, K) = C.transpose();
  KKT.bottomLeftCorner(K, n) = C;
  Vector rhs;
  rhs.resize(n + K);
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

template <int N>
using Fixed = Eigen::Matrix<double, N, N>;
template <int N>
using FixedVector = Eigen::Matrix<double, N, 1>;

}  // namespace detail

// fast_solve into x (sized n by the caller; false: declined, x unspecified), its work
// matrices with inline storage of at most Small rows (m + K, or n + K on the KKT form) and
// Cols columns (n): no heap allocation where the tick's sizes fit (src/wbc_core/tick.cpp),
// and fixed-size systems for the sizes of the shipped arms' ticks (6: a spatial arm's free
// motion; 9, 10: UR5 and Panda with a contact). Eigen::Dynamic for either capacity: heap
// storage, any size. Shapes are the caller's to check.
template <int Small, int Cols>
bool fast_solve_into(const MatRef& A, const VecRef& b, const MatRef& C, const VecRef& d,
                     double damping, Eigen::Ref<Eigen::VectorXd> x, int* path = nullptr) {
  using Square = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, Small, Small>;
  using Vector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, Small, 1>;
  const Eigen::Index m = A.rows(), K = C.rows(), n = A.cols();
  if (m + K <= n) {
    if (path) *path = DIRECT_RANGE;
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor, Small, Cols> stacked(
        m + K, n);
    stacked.topRows(m) = A;
    stacked.bottomRows(K) = C;
    if constexpr (Small != Eigen::Dynamic) {
      if (m + K == 6) {
        return detail::range_solve<detail::Fixed<6>, detail::FixedVector<6>>(stacked, m, b, d,
                                                                            damping, x);
      }
      if (m + K == 9) {
        return detail::range_solve<detail::Fixed<9>, detail::FixedVector<9>>(stacked, m, b, d,
                                                                            damping, x);
      }
    }
    return detail::range_solve<Square, Vector>(stacked, m, b, d, damping, x);
  }
  if (path) *path = DIRECT_KKT;
  if constexpr (Small != Eigen::Dynamic) {
    if (n + K == 9) {
      return detail::kkt_solve<detail::Fixed<9>, detail::FixedVector<9>>(A, b, C, d, damping, x);
    }
    if (n + K == 10) {
      return detail::kkt_solve<detail::Fixed<10>, detail::FixedVector<10>>(A, b, C, d, damping,
                                                                           x);
    }
  }
  return detail::kkt_solve<Square, Vector>(A, b, C, d, damping, x);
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
