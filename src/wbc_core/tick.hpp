// The control tick in one compiled call (docs/compiled_core.md, "The one-call tick").
//
// The free-motion kkt tick of wbc/controller/controller.py: the kinematics, the goal error,
// the EE admittance of Eqs. 44-46 with the Eq. 6 switch (the force-rate filter, the k_h
// estimate, the held contact stiffness, the energy tank, the frontier table, Eq. 16's
// stiffness, the resume gap, the exact ZOH step, the anti-windup), the joint bounds and
// Eq. 47 (the adaptive damping, the direct path else the SVD, the scaling into the bounds).
// Line by line the Python reference; wbc/compiled/tick.py declines every tick this does not
// cover (contacts, the QP methods, ...) before it acts, and moves the state across.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "chains.hpp"
#include "kinematics.hpp"
#include "qp_proxsuite.hpp"

namespace wbc_core {

// Vectors with inline storage (no heap allocation per tick): operational and contact axes
// (at most 6), joints (at most kMaxJoints).
constexpr int kMaxJoints = 64;
using AxisVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 6, 1>;
using JointVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxJoints, 1>;

// One frontier table (wbc/admittance/stability.py): log(k_h/m) grid and log(C_c/m).
struct FrontierTable {
  std::vector<int> axes;
  Eigen::VectorXd log_stiffness, log_damping;
};

// The constants of the tick (wbc/compiled/tick.py builds them from the controller).
struct TickParams {
  int ee_frame = 0;
  std::vector<int> rows;  // operational rows of the 6 x n frame Jacobian (m of them)
  std::vector<int> held;  // joint columns zeroed in J
  bool planar = false;
  double period = 1e-3;
  // EE admittance (EEAdmittanceParameters).
  Eigen::VectorXd mass, nominal_damping, intention_gain, min_damping, max_damping;
  Eigen::VectorXd stiffness_min, stiffness_max, stiffness_initial;
  std::vector<std::vector<int>> group_axes;
  Eigen::VectorXd stiffness_cap, stiffness_numerator;  // VariableStiffness.cap, _numerator
  double zeta = 1.0;
  bool euler = false;
  double rate_beta = 0.0;
  double forgetting = 0.99, covariance_limit = 1e12;
  bool has_max_rise = false;
  double max_rise = 1.5;
  bool stability = true;
  double stability_margin = 0.5;
  bool per_axis_switch = false;
  std::vector<FrontierTable> tables;
  bool has_shown = false;
  Eigen::VectorXd shown_resolution, shown_ceiling;
  double shown_release = 0.0;
  bool has_tank = false;
  double tank_capacity = 0.0, tank_refill = 0.0;
  Eigen::VectorXd tank_ceiling;
  double tank_release = 0.0;
  bool has_resume_gap = false;
  double resume_gap = 0.0;
  double force_limit = 2000.0;
  // Bounds (JointVelocityBounds) and the solve (SafetySolver, kkt).
  bool joint_limits = true;
  Eigen::VectorXd vel_lo, vel_hi, pos_lo, pos_hi;
  double recovery = 0.1;
  double regularization = 1e-6;
  double rcond = 1e-9;
  double damping_threshold = 0.0, damping_max = 0.0;  // AdaptiveDamping (0: off)
  double windup_tolerance = 1e-6;
  // One steady contact (wbc/controller/contact_set.py): V as rows of J* (and of the force).
  std::vector<int> contact_index;
  double constraint_tol = 1e-6;
  // The chain reduction (chains.hpp): solve on the chains to the EE and the contact link.
  bool chains = false;
  // The method (qp_proxsuite.hpp): kkt, or a QP method with its settings.
  int method = METHOD_KKT;
  ProxSettings prox;
};

// Inputs of one tick besides q, qdot and the EE force.
enum TickFlags : int {
  AUTONOMOUS = 1,
  HAS_TASK = 2,      // task_velocity given: it is the EE velocity state
  GOAL_ROTATION = 4, // the goal (or the latched one) has a rotation: m = 6 orientation error
  LATCH = 8,         // latch the EE rotation now (a 6-D goal without one, newly given)
  CONTACT = 16,      // the one active contact is reported again: its force and point
};

// Return codes of Tick::step: the tick ran, or it declined before changing anything.
// TICK_CONTACT_*: the contact's tick needs what the core does not run (a sensor fault, a
// quiet or released contact, the null-space path, the priority levels); nothing changed.
// Tick::reduced() where the tick solved on every joint although the chain leaves some out.
enum ChainDecline : int { CHAIN_BOUND_OUTSIDE = -1, CHAIN_TOO_SHORT = -2 };

enum TickCode : int {
  TICK_OK = 0,
  TICK_NON_FINITE = 1,
  TICK_BAD_INPUT = 2,
  TICK_CONTACT_FAULT = 3,
  TICK_CONTACT_QUIET = 4,
  TICK_CONTACT_NULL_SPACE = 5,
  TICK_CONTACT_LEVELS = 6,
  TICK_QP_FAILED = 7,     // the QP method failed its attempt: Python's kkt fallback
  TICK_QP_NO_FINISH = 8,  // the QP's exact finish needs the active-set method
  TICK_QP_RANK = 9,       // the QP's contact rows are not clearly of full row rank
};

class Tick {
 public:
  Tick(Kinematics& kinematics, TickParams params);

  int m() const { return m_; }
  int n() const { return n_; }
  // Sizes of the flat buffers (see tick.cpp for the layouts; wbc/compiled/tick.py reads them).
  int output_size() const;
  // The chain reduction: whether the robot has a chain that leaves joints out, and the chain
  // columns the last tick solved on (0: the chain is every joint; CHAIN_*: the full solve,
  // because a bound acts off the chain or the chain has fewer than m + K columns).
  bool has_chain() const { return !chains_.empty(); }
  int reduced() const { return reduced_; }
  int state_size() const;

  // One tick. goal: the goal position (3 or m entries); rotation: the goal's (or the latched)
  // rotation, row-major 3 x 3, read with GOAL_ROTATION; task: with HAS_TASK; the contact's
  // world force and point (3 each) with CONTACT. Writes `out`.
  int step(const Eigen::Ref<const Eigen::VectorXd>& q,
           const Eigen::Ref<const Eigen::VectorXd>& qdot,
           const Eigen::Ref<const Eigen::VectorXd>& force, int flags,
           const Eigen::Ref<const Eigen::VectorXd>& goal,
           const Eigen::Ref<const Eigen::VectorXd>& rotation,
           const Eigen::Ref<const Eigen::VectorXd>& task,
           const Eigen::Ref<const Eigen::VectorXd>& contact_force,
           const Eigen::Ref<const Eigen::VectorXd>& contact_point,
           Eigen::Ref<Eigen::VectorXd> out);

  // The admittance and anti-windup state as one flat vector, and back.
  Eigen::VectorXd state() const;
  void set_state(const Eigen::Ref<const Eigen::VectorXd>& state);

  // Testing hooks: the frontier table C_c(k_h) and the ZOH step coefficients.
  Eigen::VectorXd critical(const Eigen::Ref<const Eigen::VectorXd>& human) const;
  AxisVector critical_of(const AxisVector& human) const;

  // Forget the QP method's live solvers (SafetySolver.reset): the next solve starts cold.
  void reset_solver() {
    if (qp_) qp_->reset();
  }
  // The outside QP backend of METHOD_EXTERNAL (OSQP from Python, module.cpp).
  void set_qp_attempt(QPAttempt attempt) {
    if (qp_) qp_->set_attempt(std::move(attempt));
  }

 private:
  struct State {
    AxisVector velocity, position, rate, rate_previous;
    bool rate_primed = false;
    AxisVector estimate, covariance, previous_position, previous_force;
    bool estimate_primed = false;
    AxisVector held, shown_position, shown_force;
    bool shown_previous = false;
    Eigen::Array<bool, Eigen::Dynamic, 1, 0, 6, 1> informative;
    double tank_energy = 0.0;
    AxisVector assumed, previous_damping, sent, c_vi;
    bool has_last = false;
    JointVector last_command;
    bool has_windup = false;
    AxisVector windup_before, windup_executed;
    // The one active contact (ActiveContact and its ContactAdmittance).
    bool has_contact = false;
    int link = 0;
    Eigen::Vector3d local_point = Eigen::Vector3d::Zero();
    AxisVector normal, contact_velocity, contact_A, contact_b;
    double quiet_time = 0.0, ticks = 0.0;
    double force_threshold = 0.0, hold_time = 0.0, release_speed = 0.0;
  };

  Kinematics& kin_;  // shared with the controller's robot view (CompiledRobot)
  TickParams p_;
  int m_, n_, k_;
  State s_;
  std::vector<Chain> chains_;  // per contact link (0: none), empty where nothing is reduced
  int reduced_ = 0;
  std::vector<int> all_joints_;  // 1 .. njoints - 1: the tick's kinematics without a chain
  // C_c of the frontier tables for human, from the last call's if human is the same (as
  // EEAdmittance._critical caches it).
  const AxisVector& critical_cached(const AxisVector& human);
  bool critical_known_ = false;
  AxisVector critical_key_, critical_value_;
  std::unique_ptr<QPMethod> qp_;  // the QP method's live solvers (null for kkt)
};

}  // namespace wbc_core
