// nanobind bindings of the compiled core `_wbc_core` (docs/compiled_core.md). The Python
// references are wbc/robot.py + wbc/kinematics.py (kinematics) and wbc/solvers/kkt.py (kkt).
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include "kinematics.hpp"
#include "kkt.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using wbc_core::Kinematics;

NB_MODULE(_wbc_core, m) {
  m.doc() = "wbc's compiled core: Pinocchio kinematics and the kkt closed-form solve.";
  m.attr("__version__") = "0.1.0";
  m.attr("FAST_RCOND") = wbc_core::kFastRcond;

  nb::class_<Kinematics>(m, "Kinematics")
      .def(nb::init<const std::vector<int>&, const std::vector<int>&,
                    const Eigen::Ref<const wbc_core::RowMatrixXd>&,
                    const Eigen::Ref<const wbc_core::RowMatrixXd>&,
                    const Eigen::Ref<const wbc_core::RowMatrixXd>&,
                    const std::vector<std::string>&, const std::vector<int>&,
                    const std::vector<int>&, const std::vector<int>&,
                    const Eigen::Ref<const wbc_core::RowMatrixXd>&,
                    const std::vector<std::string>&>(),
           "parents"_a, "codes"_a, "axes"_a, "joint_placements"_a, "inertias"_a,
           "joint_names"_a, "frame_joints"_a, "frame_parents"_a, "frame_types"_a,
           "frame_placements"_a, "frame_names"_a)
      .def_prop_ro("nq", &Kinematics::nq)
      .def_prop_ro("nv", &Kinematics::nv)
      .def_prop_ro("njoints", &Kinematics::njoints)
      .def_prop_ro("nframes", &Kinematics::nframes)
      .def("idx_v", &Kinematics::idx_v)
      .def("update", &Kinematics::update, "q"_a)
      .def("joint_placement", &Kinematics::joint_placement, "joint"_a)
      .def("frame_placement", &Kinematics::frame_placement, "frame"_a)
      .def("joint_jacobian", &Kinematics::joint_jacobian, "joint"_a, "reference"_a)
      .def("frame_jacobian", &Kinematics::frame_jacobian, "frame"_a, "reference"_a)
      .def("point_jacobian", &Kinematics::point_jacobian, "joint"_a, "point"_a)
      .def("mass_matrix", &Kinematics::mass_matrix, "q"_a)
      .def("mobility", &Kinematics::mobility, "q"_a, "J"_a);

  m.def(
      "fast_solve",
      [](const wbc_core::MatRef& A, const wbc_core::VecRef& b, const wbc_core::MatRef& C,
         const wbc_core::VecRef& d, double damping) {
        int path = wbc_core::NULL_SPACE;
        auto x = wbc_core::fast_solve(A, b, C, d, damping, &path);
        return nb::make_tuple(x ? nb::cast(*x) : nb::none(), path);
      },
      "A"_a, "b"_a, "C"_a, "d"_a, "damping"_a);
  m.def(
      "constrained_lsq",
      [](const wbc_core::MatRef& A, const wbc_core::VecRef& b, const wbc_core::MatRef& C,
         const wbc_core::VecRef& d, double damping, double rcond) {
        int rank = 0;
        Eigen::VectorXd x = wbc_core::constrained_lsq(A, b, C, d, damping, rcond, &rank);
        return nb::make_tuple(x, rank);
      },
      "A"_a, "b"_a, "C"_a, "d"_a, "damping"_a, "rcond"_a);
  m.def(
      "hard_soft_solve",
      [](const wbc_core::MatRef& A, const wbc_core::VecRef& b, const wbc_core::MatRef& C,
         const wbc_core::VecRef& d, double regularization, double rcond, double threshold,
         double max_damping) {
        auto s = wbc_core::hard_soft_solve(A, b, C, d, regularization, rcond, threshold,
                                           max_damping);
        return nb::make_tuple(s.x, s.path, s.rank, s.extra_damping);
      },
      "A"_a, "b"_a, "C"_a, "d"_a, "regularization"_a, "rcond"_a, "threshold"_a,
      "max_damping"_a);
}
