// The kkt closed form: direct path (range-space Cholesky or KKT LU with a condition guard),
// else the SVD null-space path. Line by line the Python reference of wbc/solvers/kkt.py.
#include "kkt.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/SVD>

namespace wbc_core {
namespace {

void check_shapes(const MatRef& A, const VecRef& b, const MatRef& C, const VecRef& d) {
  if (b.size() != A.rows() || d.size() != C.rows() || (C.rows() && C.cols() != A.cols())) {
    throw std::invalid_argument("kkt: inconsistent shapes of A, b, C, d");
  }
}

int numerical_rank(const Eigen::VectorXd& s, double rcond) {
  if (s.size() == 0) return 0;
  int r = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i) r += s[i] > rcond * s[0] ? 1 : 0;
  return r;
}

// SVD split of C: rank, min-norm solution C^+ d and null basis N (K = 0: N = I).
struct Split {
  int rank = 0;
  Eigen::VectorXd x0;
  Eigen::MatrixXd null_basis;
};

Split split(const MatRef& C, const VecRef& d, Eigen::Index n, double rcond) {
  Split out;
  if (C.rows() == 0) {
    out.x0 = Eigen::VectorXd::Zero(n);
    out.null_basis = Eigen::MatrixXd::Identity(n, n);
    return out;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(Eigen::MatrixXd(C), Eigen::ComputeFullU |
                                                                Eigen::ComputeFullV);
  const Eigen::VectorXd& s = svd.singularValues();
  const int r = numerical_rank(s, rcond);
  out.rank = r;
  const Eigen::VectorXd coeff =
      (svd.matrixU().leftCols(r).transpose() * d).cwiseQuotient(s.head(r));
  out.x0 = svd.matrixV().leftCols(r) * coeff;
  out.null_basis = svd.matrixV().rightCols(n - r);
  return out;
}

Eigen::VectorXd null_space_solve(const MatRef& A, const VecRef& b, const Split& sp,
                                 double damping, double rcond) {
  if (sp.null_basis.cols() == 0) return sp.x0;
  const Eigen::MatrixXd AN = A * sp.null_basis;
  const Eigen::VectorXd z = damped_lstsq(AN, b - A * sp.x0, damping, rcond);
  return sp.x0 + sp.null_basis * z;
}

}  // namespace

// damped_lstsq of wbc/linalg.py: V diag(s / (s^2 + eps)) U^T b over the kept singular values.
Eigen::VectorXd damped_lstsq(const Eigen::MatrixXd& M, const Eigen::VectorXd& rhs,
                             double damping, double rcond) {
  if (M.size() == 0) return Eigen::VectorXd::Zero(M.cols());
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(M, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& s = svd.singularValues();
  const int r = numerical_rank(s, rcond);
  Eigen::VectorXd coeff = Eigen::VectorXd::Zero(s.size());
  const Eigen::VectorXd projected = svd.matrixU().transpose() * rhs;
  for (int i = 0; i < r; ++i) coeff[i] = s[i] / (s[i] * s[i] + damping) * projected[i];
  return svd.matrixV() * coeff;
}

double smallest_singular_value(const Eigen::MatrixXd& M) {
  if (M.size() == 0) return std::numeric_limits<double>::infinity();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(M);
  return svd.singularValues()[svd.singularValues().size() - 1];
}

std::optional<Eigen::VectorXd> fast_solve(const MatRef& A, const VecRef& b, const MatRef& C,
                                          const VecRef& d, double damping, int* path) {
  check_shapes(A, b, C, d);
  Eigen::VectorXd x(A.cols());
  if (!fast_solve_into<Eigen::Dynamic, Eigen::Dynamic>(A, b, C, d, damping, x, path)) {
    return std::nullopt;
  }
  return x;
}

Eigen::VectorXd constrained_lsq(const MatRef& A, const VecRef& b, const MatRef& C,
                                const VecRef& d, double damping, double rcond, int* rank) {
  check_shapes(A, b, C, d);
  const Split sp = split(C, d, A.cols(), rcond);
  if (rank) *rank = sp.rank;
  return null_space_solve(A, b, sp, damping, rcond);
}

KKTSolution hard_soft_solve(const MatRef& A, const VecRef& b, const MatRef& C, const VecRef& d,
                            double regularization, double rcond, double threshold,
                            double max_damping) {
  check_shapes(A, b, C, d);
  if (!(regularization >= 0.0) || !(rcond > 0.0 && rcond < 1.0)) {
    throw std::invalid_argument("kkt: need regularization >= 0 and rcond in (0, 1)");
  }
  KKTSolution out;
  std::optional<Split> sp;
  if (threshold > 0.0 && max_damping > 0.0) {
    // lambda^2(sigma_min) = lambda_max^2 (1 - (sigma_min / sigma_0)^2) below sigma_0.
    double sigma_min;
    if (C.rows()) {
      sp = split(C, d, A.cols(), rcond);
      sigma_min = smallest_singular_value(A * sp->null_basis);
    } else {
      sigma_min = smallest_singular_value(Eigen::MatrixXd(A));
    }
    if (sigma_min < threshold) {
      const double ratio = sigma_min / threshold;
      out.extra_damping = max_damping * (1.0 - ratio * ratio);
    }
  }
  const double damping = regularization + out.extra_damping;
  int path = NULL_SPACE;
  if (auto x = fast_solve(A, b, C, d, damping, &path)) {
    out.x = std::move(*x);
    out.path = path;
    out.rank = static_cast<int>(C.rows());
    return out;
  }
  if (!sp) sp = split(C, d, A.cols(), rcond);
  out.x = null_space_solve(A, b, *sp, damping, rcond);
  out.path = NULL_SPACE;
  out.rank = sp->rank;
  return out;
}

}  // namespace wbc_core
