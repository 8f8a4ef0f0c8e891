// nanobind bindings of the compiled core `_wbc_core` (docs/compiled_core.md). The Python
// references are wbc/robot.py + wbc/kinematics.py (kinematics) and wbc/solvers/kkt.py (kkt).
#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include "kinematics.hpp"
#include "kkt.hpp"
#include "tick.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using wbc_core::Kinematics;

namespace {

// wbc_core::TickParams from the dict that wbc/compiled/tick.py builds (every key required).
wbc_core::TickParams tick_params(const nb::dict& d) {
  wbc_core::TickParams p;
  auto f = [&](const char* key) { return nb::cast<double>(d[key]); };
  auto b = [&](const char* key) { return nb::cast<bool>(d[key]); };
  auto v = [&](const char* key) { return nb::cast<Eigen::VectorXd>(d[key]); };
  auto ints = [&](const char* key) { return nb::cast<std::vector<int>>(d[key]); };
  p.ee_frame = nb::cast<int>(d["ee_frame"]);
  p.rows = ints("rows");
  p.held = ints("held");
  p.planar = b("planar");
  p.period = f("period");
  p.mass = v("mass");
  p.nominal_damping = v("nominal_damping");
  p.intention_gain = v("intention_gain");
  p.min_damping = v("min_damping");
  p.max_damping = v("max_damping");
  p.stiffness_min = v("stiffness_min");
  p.stiffness_max = v("stiffness_max");
  p.stiffness_initial = v("stiffness_initial");
  p.group_axes = nb::cast<std::vector<std::vector<int>>>(d["group_axes"]);
  p.stiffness_cap = v("stiffness_cap");
  p.stiffness_numerator = v("stiffness_numerator");
  p.zeta = f("zeta");
  p.euler = b("euler");
  p.rate_beta = f("rate_beta");
  p.forgetting = f("forgetting");
  p.covariance_limit = f("covariance_limit");
  p.has_max_rise = b("has_max_rise");
  p.max_rise = f("max_rise");
  p.stability = b("stability");
  p.stability_margin = f("stability_margin");
  p.per_axis_switch = b("per_axis_switch");
  for (nb::handle t : nb::cast<nb::list>(d["tables"])) {
    nb::tuple table = nb::cast<nb::tuple>(t);
    wbc_core::FrontierTable ft;
    ft.axes = nb::cast<std::vector<int>>(table[0]);
    ft.log_stiffness = nb::cast<Eigen::VectorXd>(table[1]);
    ft.log_damping = nb::cast<Eigen::VectorXd>(table[2]);
    p.tables.push_back(std::move(ft));
  }
  p.has_shown = b("has_shown");
  p.shown_resolution = v("shown_resolution");
  p.shown_ceiling = v("shown_ceiling");
  p.shown_release = f("shown_release");
  p.has_tank = b("has_tank");
  p.tank_capacity = f("tank_capacity");
  p.tank_refill = f("tank_refill");
  p.tank_ceiling = v("tank_ceiling");
  p.tank_release = f("tank_release");
  p.has_resume_gap = b("has_resume_gap");
  p.resume_gap = f("resume_gap");
  p.force_limit = f("force_limit");
  p.joint_limits = b("joint_limits");
  p.vel_lo = v("vel_lo");
  p.vel_hi = v("vel_hi");
  p.pos_lo = v("pos_lo");
  p.pos_hi = v("pos_hi");
  p.recovery = f("recovery");
  p.regularization = f("regularization");
  p.rcond = f("rcond");
  p.damping_threshold = f("damping_threshold");
  p.damping_max = f("damping_max");
  p.windup_tolerance = f("windup_tolerance");
  p.contact_index = ints("contact_index");
  p.constraint_tol = f("constraint_tol");
  p.chains = d.contains("chains") && b("chains");  // optional: the chain reduction
  if (d.contains("method")) {  // a QP method (wbc/compiled/tick_setup.py, qp_params)
    p.method = nb::cast<int>(d["method"]);
    p.prox.eps_abs = f("eps_abs");
    p.prox.eps_rel = f("eps_rel");
    p.prox.eps_primal_inf = f("eps_primal_inf");
    p.prox.eps_dual_inf = f("eps_dual_inf");
    p.prox.max_iter = nb::cast<int>(d["max_iter"]);
    p.prox.max_iter_in = nb::cast<int>(d["max_iter_in"]);
    p.prox.chunked = b("chunked");
  }
  return p;
}

}  // namespace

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

  nb::class_<wbc_core::Tick>(m, "Tick")
      .def(
          "__init__",
          [](wbc_core::Tick* self, Kinematics& kinematics, const nb::dict& params) {
            new (self) wbc_core::Tick(kinematics, tick_params(params));
          },
          "kinematics"_a, "params"_a, nb::keep_alive<1, 2>())
      .def_prop_ro("m", &wbc_core::Tick::m)
      .def_prop_ro("n", &wbc_core::Tick::n)
      .def_prop_ro("output_size", &wbc_core::Tick::output_size)
      .def_prop_ro("state_size", &wbc_core::Tick::state_size)
      .def_prop_ro("has_chain", &wbc_core::Tick::has_chain)
      .def_prop_ro("reduced", &wbc_core::Tick::reduced)
      // q, qdot, force and the contact's arrays as given (float64, contiguous: noconvert, so
      // anything else is a TypeError and wbc/controller/compiled_tick.py converts it first).
      .def("step", &wbc_core::Tick::step, "q"_a.noconvert(), "qdot"_a.noconvert(),
           "force"_a.noconvert(), "flags"_a, "goal"_a, "rotation"_a, "task"_a,
           "contact_force"_a.noconvert(), "contact_point"_a.noconvert(), "out"_a.noconvert())
      .def("state", &wbc_core::Tick::state)
      .def("set_state", &wbc_core::Tick::set_state, "state"_a)
      .def("critical", &wbc_core::Tick::critical, "human"_a)
      .def("reset_solver", &wbc_core::Tick::reset_solver)
      .def(
          "set_qp_attempt",
          // attempt(H, g, E, e, G, h, bounded, lower, upper) -> (x, solved, iterations): the
          // QP backend outside the core (OSQP), called within the tick (the GIL is held).
          [](wbc_core::Tick& self, nb::callable attempt) {
            self.set_qp_attempt([attempt](const Eigen::MatrixXd& H, const Eigen::VectorXd& g,
                                          const Eigen::MatrixXd& E, const Eigen::VectorXd& e,
                                          const Eigen::MatrixXd& G, const Eigen::VectorXd& h,
                                          bool bounded, const Eigen::VectorXd& lower,
                                          const Eigen::VectorXd& upper, Eigen::VectorXd* x,
                                          int* iterations) {
              try {  // an error is a failed attempt: the core declines, Python's tick reports
                nb::tuple out =
                    nb::cast<nb::tuple>(attempt(H, g, E, e, G, h, bounded, lower, upper));
                *x = nb::cast<Eigen::VectorXd>(out[0]);
                *iterations = nb::cast<int>(out[2]);
                return nb::cast<bool>(out[1]);
              } catch (const std::exception&) {
                return false;
              }
            });
          },
          "attempt"_a);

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
