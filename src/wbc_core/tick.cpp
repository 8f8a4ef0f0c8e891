// The free-motion kkt tick in one call: line by line wbc/controller/controller.py with
// wbc/admittance/ee_admittance.py (and the laws it calls), wbc/controller/bounds.py and
// SafetySolver._unconstrained (wbc/solvers/base.py). Same operations in the same order, so the
// two agree to round-off (tests/unit/compiled/test_step_differential.py).
#include "tick.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "chains.hpp"
#include "kkt.hpp"
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include "pinocchio/spatial.hpp"

namespace wbc_core {
namespace {

constexpr double kMagnitudeLimit = 1e15;  // wbc.controller.inputs.MAGNITUDE_LIMIT
constexpr double kTankRise = 1.5;         // wbc.admittance.energy_tank.TANK_RISE
constexpr double kSeriesLimit = 1e-3;     // wbc.admittance.discrete._SERIES_LIMIT
constexpr double kResumeTime = 0.02;      // wbc.admittance.resume_gap.RESUME_TIME_CONSTANT
constexpr double kLevelTol = 1e-9;        // wbc.solvers.result.LEVEL_TOL

// Row-major rows with inline storage: J and J* on the operational axes, S, the row.
using SmallRows = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor, 6, kMaxJoints>;
// A 6 x n frame or point Jacobian with inline storage.
using Jacobian6 = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxJoints>;
// The direct path's work matrices fit inline (fast_solve_into): m + K <= 9, and the KKT form
// (m + K > n) has n + K < m + 2K <= 12.
constexpr int kSmall = 12;

// Output layout (wbc/compiled/tick.py, OUTPUT_VECTORS then OUTPUT_SCALARS).
constexpr int kVectors = 12;  // velocity .. delta: m entries each
constexpr int kScalars = 11 + 9;
constexpr int kContactScalars = 3 + 3;  // ticks, contact residual, normal violation, point

bool within_limit(const Eigen::Ref<const Eigen::VectorXd>& v) {
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (!(std::abs(v[i]) <= kMagnitudeLimit)) return false;  // NaN fails too
  }
  return true;
}

double sign(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : (x == 0.0 ? 0.0 : x)); }

// numpy's add.reduce of a short array: the first entry plus the rest summed in order.
double numpy_sum(const Eigen::VectorXd& v) {
  if (v.size() == 0) return 0.0;
  double rest = 0.0;
  for (Eigen::Index i = 1; i < v.size(); ++i) rest += v[i];
  return v[0] + rest;
}

// np.interp(x, xp, fp) for one x (numpy's arr_interp, increasing xp).
double interp(double x, const Eigen::VectorXd& xp, const Eigen::VectorXd& fp) {
  const Eigen::Index len = xp.size();
  if (std::isnan(x)) return x;
  if (x > xp[len - 1]) return fp[len - 1];
  if (x < xp[0]) return fp[0];
  if (x == xp[len - 1]) return fp[len - 1];
  const Eigen::Index j =
      std::upper_bound(xp.data(), xp.data() + len, x) - xp.data() - 1;  // xp[j] <= x < xp[j+1]
  if (xp[j] == x) return fp[j];
  const double slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]);
  double out = slope * (x - xp[j]) + fp[j];
  if (std::isnan(out)) {
    out = slope * (x - xp[j + 1]) + fp[j + 1];
    if (std::isnan(out) && fp[j] == fp[j + 1]) out = fp[j];
  }
  return out;
}

// spring_zoh_scalar of wbc/admittance/discrete.py: (a_x, a_v, b).
void spring_zoh(double mass, double damping, double stiffness, double T, double* a_x,
                double* a_v, double* b) {
  const double s = -0.5 * damping / mass;
  const double d2 = s * s - stiffness / mass;
  const double z = d2 * T * T;
  double C, S;
  if (std::abs(z) < kSeriesLimit) {
    const double decay = std::exp(s * T);
    C = decay * (1.0 + z / 2.0 + z * z / 24.0);
    S = decay * T * (1.0 + z / 6.0 + z * z / 120.0);
  } else if (z > 0.0) {
    const double d = std::sqrt(d2);
    const double e1 = std::exp((stiffness / mass) / (s - d) * T);
    const double e2 = std::exp((s - d) * T);
    C = 0.5 * (e1 + e2);
    S = 0.5 * (e1 - e2) / d;
  } else {
    const double w = std::sqrt(-d2);
    const double decay = std::exp(s * T);
    C = decay * std::cos(w * T);
    S = decay * std::sin(w * T) / w;
  }
  *a_x = -(stiffness / mass) * S;
  *a_v = C + s * S;
  *b = S / mass;
}

// Whether the smallest eigenvalue of the symmetric `gram` is at least t^2: a Cholesky of
// gram - t^2 I succeeds (the adaptive damping's common case, sigma_min >= sigma_0, without
// its eigenvalues; below sigma_0 they are computed as before, and lambda^2 is continuous at
// sigma_0, so a decision within round-off of it changes lambda^2 by round-off only).
template <typename Matrix>
bool eigenvalues_at_least(const Matrix& gram, double t) {
  Matrix shifted = gram;
  shifted.diagonal().array() -= t * t;
  const Eigen::LLT<Matrix> llt(shifted);
  return llt.info() == Eigen::Success;
}

// The count-th largest singular value of M (count <= rows), from the eigenvalues of the
// small Gram matrix M M^T (rows x rows) rather than an SVD of M: the adaptive damping reads
// only sigma_min, and lambda^2(sigma) = lambda_max^2 (1 - (sigma/sigma_0)^2) is insensitive to
// the ~1e-8 absolute error this has on a vanishing sigma.
template <typename Matrix>
double singular_value_from_gram(const Matrix& M, Eigen::Index count) {
  if (M.rows() == 0 || M.cols() == 0 || count < 1) return std::numeric_limits<double>::infinity();
  if (M.rows() == 6) {  // m = 6 (the spatial arms): a fixed-size eigensolver, unrolled loops
    Eigen::Matrix<double, 6, 6> gram;
    gram.noalias() = M.lazyProduct(M.transpose());
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(gram,
                                                                       Eigen::EigenvaluesOnly);
    return std::sqrt(std::max(eig.eigenvalues()[6 - count], 0.0));
  }
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6> gram = M * M.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6>>
      eig(gram, Eigen::EigenvaluesOnly);
  const auto& values = eig.eigenvalues();  // increasing
  const double lambda = values[values.size() - count];
  return std::sqrt(std::max(lambda, 0.0));
}

}  // namespace

Tick::Tick(Kinematics& kinematics, TickParams params)
    : kin_(kinematics), p_(std::move(params)) {
  m_ = static_cast<int>(p_.rows.size());
  n_ = kin_.nv();
  k_ = static_cast<int>(p_.contact_index.size());
  if (n_ > kMaxJoints) throw std::invalid_argument("tick: more joints than the core holds");
  if (k_ > 3) throw std::invalid_argument("tick: at most 3 contact axes");
  for (int r : p_.contact_index) {
    if (r < 0 || r >= m_ || r > 2) throw std::invalid_argument("tick: contact axes are 0..2");
  }
  if (m_ < 1 || m_ > 6 || p_.mass.size() != m_) {
    throw std::invalid_argument("tick: 1 to 6 operational axes, one mass each");
  }
  for (int r : p_.rows) {
    if (r < 0 || r > 5) throw std::invalid_argument("tick: operational rows are 0..5");
  }
  for (int j : p_.held) {
    if (j < 0 || j >= n_) throw std::invalid_argument("tick: held joint out of range");
  }
  if (p_.tables.empty()) throw std::invalid_argument("tick: at least one frontier table");
  if (p_.method != METHOD_KKT) qp_ = std::make_unique<QPMethod>(p_.prox);
  if (p_.joint_limits && (p_.vel_lo.size() != n_ || p_.vel_hi.size() != n_ ||
                          p_.pos_lo.size() != n_ || p_.pos_hi.size() != n_)) {
    throw std::invalid_argument("tick: one bound of each kind per joint");
  }
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(m_);
  s_.velocity = s_.position = s_.rate = s_.rate_previous = zero;
  s_.estimate = s_.covariance = s_.previous_position = s_.previous_force = zero;
  s_.held = s_.shown_position = s_.shown_force = zero;
  s_.informative = Eigen::Array<bool, Eigen::Dynamic, 1>::Constant(m_, false);
  s_.assumed = s_.previous_damping = s_.sent = s_.c_vi = zero;
  s_.last_command = Eigen::VectorXd::Zero(n_);
  s_.windup_before = s_.windup_executed = zero;
  s_.normal = s_.contact_velocity = s_.contact_A = s_.contact_b = Eigen::VectorXd::Zero(k_);
  if (p_.chains) {  // one chain per contact link (index 0: the EE's alone), or none at all
    const pinocchio::Model& model = kin_.model();
    if (p_.ee_frame < 0 || p_.ee_frame >= model.nframes) {
      throw std::invalid_argument("tick: EE frame out of range");
    }
    const int ee_joint = static_cast<int>(model.frames[p_.ee_frame].parentJoint);
    for (int link = 0; link < model.njoints; ++link) {
      chains_.push_back(chain_of(model, ee_joint, link, p_.held));
    }
    if (chains_[0].whole) chains_.clear();  // the EE chain is every joint (an arm)
  }
  for (int j = 1; j < kin_.njoints(); ++j) all_joints_.push_back(j);
}

int Tick::output_size() const {
  return n_ + kVectors * m_ + kScalars + kContactScalars + 3 * k_ + 1;  // + QP iterations
}

// State layout: 15 m-vectors (velocity, position, rate, rate_previous, estimate, covariance,
// previous_position, previous_force, held, shown_position, shown_force, informative, assumed,
// previous_damping, sent), c_vi, windup_before, windup_executed (18 in all), last_command (n),
// then the scalars rate_primed, estimate_primed, shown_previous, tank_energy, has_last,
// has_windup; then the contact: has_contact, link, local_point (3), normal, velocity, A, b
// (k each), quiet_time, ticks, force_threshold, hold_time, release_speed.
int Tick::state_size() const { return 18 * m_ + n_ + 6 + 10 + 4 * k_; }

Eigen::VectorXd Tick::state() const {
  Eigen::VectorXd out(state_size());
  Eigen::Index k = 0;
  auto put = [&](const auto& v) {
    out.segment(k, v.size()) = v;
    k += v.size();
  };
  put(s_.velocity), put(s_.position), put(s_.rate), put(s_.rate_previous);
  put(s_.estimate), put(s_.covariance), put(s_.previous_position), put(s_.previous_force);
  put(s_.held), put(s_.shown_position), put(s_.shown_force);
  put(s_.informative.cast<double>().matrix());
  put(s_.assumed), put(s_.previous_damping), put(s_.sent), put(s_.c_vi);
  put(s_.windup_before), put(s_.windup_executed), put(s_.last_command);
  out[k++] = s_.rate_primed, out[k++] = s_.estimate_primed, out[k++] = s_.shown_previous;
  out[k++] = s_.tank_energy, out[k++] = s_.has_last, out[k++] = s_.has_windup;
  out[k++] = s_.has_contact, out[k++] = s_.link;
  put(s_.local_point);
  put(s_.normal), put(s_.contact_velocity), put(s_.contact_A), put(s_.contact_b);
  out[k++] = s_.quiet_time, out[k++] = s_.ticks, out[k++] = s_.force_threshold;
  out[k++] = s_.hold_time, out[k++] = s_.release_speed;
  return out;
}

void Tick::set_state(const Eigen::Ref<const Eigen::VectorXd>& state) {
  if (state.size() != state_size()) throw std::invalid_argument("tick: wrong state size");
  Eigen::Index k = 0;
  auto get = [&](auto& v) {
    v = state.segment(k, v.size());
    k += v.size();
  };
  get(s_.velocity), get(s_.position), get(s_.rate), get(s_.rate_previous);
  get(s_.estimate), get(s_.covariance), get(s_.previous_position), get(s_.previous_force);
  get(s_.held), get(s_.shown_position), get(s_.shown_force);
  s_.informative = state.segment(k, m_).array() != 0.0;
  k += m_;
  get(s_.assumed), get(s_.previous_damping), get(s_.sent), get(s_.c_vi);
  get(s_.windup_before), get(s_.windup_executed), get(s_.last_command);
  s_.rate_primed = state[k++] != 0.0, s_.estimate_primed = state[k++] != 0.0;
  s_.shown_previous = state[k++] != 0.0, s_.tank_energy = state[k++];
  s_.has_last = state[k++] != 0.0, s_.has_windup = state[k++] != 0.0;
  s_.has_contact = state[k++] != 0.0, s_.link = static_cast<int>(state[k++]);
  s_.local_point = state.segment<3>(k);
  k += 3;
  get(s_.normal), get(s_.contact_velocity), get(s_.contact_A), get(s_.contact_b);
  s_.quiet_time = state[k++], s_.ticks = state[k++], s_.force_threshold = state[k++];
  s_.hold_time = state[k++], s_.release_speed = state[k++];
  if (s_.has_contact && (s_.link < 1 || s_.link >= kin_.njoints())) {
    throw std::invalid_argument("tick: contact link out of range");
  }
}

Eigen::VectorXd Tick::critical(const Eigen::Ref<const Eigen::VectorXd>& human) const {
  Eigen::VectorXd out(m_);
  for (const FrontierTable& t : p_.tables) {
    for (int a : t.axes) {
      const double ratio = std::log(human[a] / p_.mass[a]);
      out[a] = p_.mass[a] * std::exp(interp(ratio, t.log_stiffness, t.log_damping));
    }
  }
  return out;
}

AxisVector Tick::critical_of(const AxisVector& human) const {
  AxisVector out(m_);
  for (const FrontierTable& t : p_.tables) {
    for (int a : t.axes) {
      const double ratio = std::log(human[a] / p_.mass[a]);
      out[a] = p_.mass[a] * std::exp(interp(ratio, t.log_stiffness, t.log_damping));
    }
  }
  return out;
}

const AxisVector& Tick::critical_cached(const AxisVector& human) {
  if (!(critical_known_ && (human.array() == critical_key_.array()).all())) {
    critical_value_ = critical_of(human);
    critical_key_ = human;
    critical_known_ = true;
  }
  return critical_value_;
}

int Tick::step(const Eigen::Ref<const Eigen::VectorXd>& q,
               const Eigen::Ref<const Eigen::VectorXd>& qdot,
               const Eigen::Ref<const Eigen::VectorXd>& force_in, int flags,
               const Eigen::Ref<const Eigen::VectorXd>& goal,
               const Eigen::Ref<const Eigen::VectorXd>& rotation,
               const Eigen::Ref<const Eigen::VectorXd>& task,
               const Eigen::Ref<const Eigen::VectorXd>& contact_force,
               const Eigen::Ref<const Eigen::VectorXd>& reported_point,
               Eigen::Ref<Eigen::VectorXd> out) {
  const int m = m_, n = n_, kc = k_;
  const bool with_contact = flags & CONTACT;
  const double T = p_.period;
  const bool autonomous = flags & AUTONOMOUS, has_task = flags & HAS_TASK;
  // ---- stage 1's numeric checks (the Python checks run, and raise, where these fail)
  if (q.size() != n || qdot.size() != n || force_in.size() != m || out.size() != output_size() ||
      (has_task && task.size() != m) || !within_limit(q) || !within_limit(qdot) ||
      !within_limit(force_in) || (has_task && !within_limit(task))) {
    return TICK_BAD_INPUT;
  }
  if (autonomous && goal.size() != (p_.planar ? m : 3)) return TICK_BAD_INPUT;
  if ((flags & GOAL_ROTATION) && rotation.size() != 9) return TICK_BAD_INPUT;
  if (with_contact && (!s_.has_contact || contact_force.size() != 3 ||
                       reported_point.size() != 3 || !within_limit(contact_force) ||
                       !within_limit(reported_point))) {
    return TICK_BAD_INPUT;
  }
  // Everything below may still decline (a contact's tick the core does not run): the state
  // is restored from here, so a declined tick changes nothing.
  const State before_tick = s_;
  AxisVector force = force_in;
  const bool fault = !(std::sqrt(force.dot(force)) <= p_.force_limit);
  if (fault) force.setZero();  // a sensor fault: the sample is not used, the EE is held

  // ---- stage 2: kinematics, J (held joints zeroed), the goal error. Where the robot's
  // chains leave joints out, on the chain to the EE and the contact link only: J and J* are
  // the full update's, bit for bit (their other columns are zero; chains.hpp), and the other
  // placements are brought up to q when a query reads them. On an arm, every joint and the
  // EE frame alone (the other frames, too, the first time a query reads one).
  const Chain* chain = chains_.empty() ? nullptr : &chains_[with_contact ? s_.link : 0];
  kin_.update_chain(q, chain ? chain->joints : all_joints_, p_.ee_frame);
  Jacobian6 J6(6, n);
  kin_.chain_frame_jacobian(p_.ee_frame, J6);  // LOCAL_WORLD_ALIGNED
  SmallRows J(m, n);
  for (int i = 0; i < m; ++i) J.row(i) = J6.row(p_.rows[i]);
  for (int j : p_.held) J.col(j).setZero();
  AxisVector error = AxisVector::Zero(m);
  Eigen::Matrix3d latched = Eigen::Matrix3d::Zero();
  if (autonomous) {
    const pinocchio::SE3& placement = kin_.chain_frame_placement(p_.ee_frame);
    const Eigen::Matrix3d R = placement.rotation();
    const Eigen::Vector3d t = placement.translation();
    if (p_.planar) {
      error[0] = t[0] - goal[0];
      error[1] = t[1] - goal[1];
      if (m == 3) {
        const double theta = std::atan2(R(1, 0), R(0, 0));
        error[2] = std::remainder(theta - goal[2], 2.0 * M_PI);
      }
    } else {
      error.head<3>() = t - goal.head<3>();
      if (m == 6) {
        Eigen::Matrix3d Rg;
        if (flags & LATCH) {
          Rg = latched = R;
        } else {
          Rg = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(rotation.data());
        }
        const Eigen::Matrix3d relative = Rg * R.transpose();
        error.tail<3>() = -pinocchio::log3(relative);
      }
    }
  }

  // ---- stage 3: the EE admittance (Eqs. 44-46 with the Eq. 6 switch)
  const AxisVector displacement = T * (J * qdot);
  AxisVector damping, stiffness = AxisVector::Zero(m), c_ref = AxisVector::Zero(m);
  AxisVector critical_c, stable, estimate, frontier, delta = AxisVector::Ones(m);
  bool delta_scalar = true;
  if (fault) {  // EEAdmittance.hold
    s_.position = s_.position + displacement;
    s_.velocity.setZero();
    estimate = s_.estimate;
    frontier = estimate;
    if (p_.has_shown) frontier = frontier.cwiseMax(s_.held);
    if (p_.has_tank) frontier = s_.assumed.cwiseMax(frontier);
    critical_c = critical_cached(frontier);
    stable = (1.0 + p_.stability_margin) * critical_c;
    damping = s_.previous_damping;
  } else {
    // ForceRateFilter.update
    if (s_.rate_primed) {
      s_.rate = (s_.rate * p_.rate_beta + (force - s_.rate_previous) * ((1.0 - p_.rate_beta) / T))
                    .eval();
    }
    s_.rate_previous = force;
    s_.rate_primed = true;
    s_.position = s_.position + displacement;
    // HumanStiffnessEstimator.update
    if (s_.estimate_primed) {
      for (int i = 0; i < m; ++i) {
        const double phi = s_.previous_position[i] - s_.position[i];
        const double innovation = (force[i] - s_.previous_force[i]) - phi * s_.estimate[i];
        const double cphi = s_.covariance[i] * phi;
        const double gain = cphi / (p_.forgetting + phi * cphi);
        double value = s_.estimate[i] + gain * innovation;
        bool held = false;
        if (p_.has_max_rise) {
          const double ceiling = std::min(s_.estimate[i] * p_.max_rise, p_.stiffness_max[i]);
          held = value > ceiling;
          value = std::min(value, ceiling);
        }
        s_.estimate[i] = std::min(std::max(value, p_.stiffness_min[i]), p_.stiffness_max[i]);
        const double decay = held ? 1.0 : 1.0 - gain * phi;
        s_.covariance[i] =
            std::min(s_.covariance[i] * decay / p_.forgetting, p_.covariance_limit);
      }
    }
    s_.previous_position = s_.position;
    s_.previous_force = force;
    s_.estimate_primed = true;
    estimate = s_.estimate;
    AxisVector human = estimate;
    // ContactStiffness.update
    if (p_.has_shown) {
      if (s_.shown_previous) {
        for (int i = 0; i < m; ++i) {
          const double dp = s_.position[i] - s_.shown_position[i];
          const double df = force[i] - s_.shown_force[i];
          const double shown = dp != 0.0 ? -df / dp : 0.0;
          double held = s_.held[i];
          if (held * std::abs(dp) >= 2.0 * p_.shown_resolution[i] && shown < held) {
            held = held * p_.shown_release;
          }
          const bool informative = std::abs(df) >= p_.shown_resolution[i] && df * dp < 0.0;
          const bool taken = informative && s_.informative[i];
          s_.informative[i] = informative;
          if (taken) held = std::max(held, std::min(shown, p_.shown_ceiling[i]));
          s_.held[i] = held;
        }
      }
      s_.shown_position = s_.position;
      s_.shown_force = force;
      s_.shown_previous = true;
      human = human.cwiseMax(s_.held);
    }
    // EnergyTank.update and TankStiffness.update
    if (p_.has_tank) {
      AxisVector net(m);
      for (int i = 0; i < m; ++i) {
        const double measured = displacement[i] / T;
        net[i] = T * (force[i] * (s_.sent[i] - measured) -
                      p_.tank_refill * s_.previous_damping[i] * s_.velocity[i] * s_.velocity[i]);
      }
      s_.tank_energy = std::min(p_.tank_capacity,
                                std::max(-p_.tank_capacity, s_.tank_energy - numpy_sum(net)));
      AxisVector assumed = s_.assumed;
      if (s_.tank_energy < 0.0) {
        for (int i = 0; i < m; ++i) {
          const double raised =
              std::min(std::max(assumed[i], human[i]) * kTankRise, p_.tank_ceiling[i]);
          if (net[i] > 0.0) assumed[i] = std::max(raised, assumed[i]);
        }
      } else if (s_.tank_energy >= p_.tank_capacity) {
        assumed = assumed * p_.tank_release;
      }
      s_.assumed = assumed.cwiseMax(human);
      human = s_.assumed;
    }
    // intention_damping
    for (int i = 0; i < m; ++i) {
      s_.c_vi[i] = std::min(
          std::max(p_.nominal_damping[i] - p_.intention_gain[i] * (sign(s_.velocity[i]) * s_.rate[i]),
                   p_.min_damping[i]),
          p_.max_damping[i]);
    }
    frontier = human;
    critical_c = critical_cached(human);
    stable = (1.0 + p_.stability_margin) * critical_c;
    if (autonomous) {  // Eq. 16 (VariableStiffness) and Eq. 8
      stiffness = p_.stiffness_cap;
      for (const std::vector<int>& axes : p_.group_axes) {
        double d2 = 0.0;
        for (int i : axes) d2 += error[i] * error[i];
        if (d2 > 0.0) {
          for (int i : axes) {
            const double k = p_.stiffness_numerator[i] / d2;
            if (k < stiffness[i]) stiffness[i] = k;
          }
        }
      }
      for (int i = 0; i < m; ++i) c_ref[i] = 2.0 * p_.zeta * std::sqrt(stiffness[i] * p_.mass[i]);
      damping = c_ref;
    } else {
      damping = s_.c_vi;
    }
    if (p_.stability) {  // switched_damping (Eqs. 2-6, G = I)
      if (p_.per_axis_switch) {
        delta_scalar = false;
        for (int i = 0; i < m; ++i) {
          const bool keep = damping[i] >= stable[i];
          delta[i] = keep ? 1.0 : 0.0;
          if (!keep) damping[i] = stable[i];
        }
      } else {
        const bool keep = (damping.array() >= stable.array()).all();
        delta.setConstant(keep ? 1.0 : 0.0);
        if (!keep) damping = damping.cwiseMax(stable);
      }
    }
    s_.previous_damping = damping;
    if (autonomous && p_.has_resume_gap) {  // resumed_velocity
      AxisVector ahead(m), lead(m), excess(m);
      for (int i = 0; i < m; ++i) {
        const double measured = displacement[i] / T;
        ahead[i] = sign(s_.velocity[i]);
        lead[i] = s_.velocity[i] - measured;
      }
      if (s_.has_last) {
        const AxisVector commanded = T * (J * s_.last_command);
        for (int i = 0; i < m; ++i) {
          const double shortfall = ahead[i] * (commanded[i] / T - displacement[i] / T);
          lead[i] = ahead[i] * std::min(ahead[i] * lead[i], shortfall);
        }
      }
      bool any = false;
      for (int i = 0; i < m; ++i) {
        excess[i] = ahead[i] * lead[i] - p_.resume_gap;
        any = any || excess[i] > 0.0;
      }
      if (any) {
        const double pull = -std::expm1(-T / kResumeTime);
        for (int i = 0; i < m; ++i) {
          s_.velocity[i] = s_.velocity[i] - ahead[i] * pull * std::max(excess[i], 0.0);
        }
      }
    }
    if (has_task) {
      s_.velocity = task;
    } else {  // spring_step: the exact ZOH (or Euler) per axis
      AxisVector next(m);
      for (int i = 0; i < m; ++i) {
        const double mi = p_.mass[i], c = damping[i], k = stiffness[i];
        const double x = autonomous ? error[i] : 0.0, v = s_.velocity[i], f = force[i];
        if (p_.euler) {
          next[i] = v + T / mi * (f - c * v - k * x);
        } else {
          double a_x, a_v, b;
          spring_zoh(mi, c, k, T, &a_x, &a_v, &b);
          next[i] = a_x * x + a_v * v + b * f;
        }
      }
      s_.velocity = next;
    }
    // EEAdmittance.step's check: a non-finite state rolls the tick back (Python then raises).
    if (!std::isfinite(s_.velocity.dot(s_.velocity)) || !std::isfinite(numpy_sum(estimate)) ||
        !std::isfinite(s_.rate.dot(s_.rate))) {
      s_ = before_tick;
      return TICK_NON_FINITE;
    }
    if (s_.has_windup && !has_task) {  // EEAdmittance.hold_back (anti-windup)
      for (int i = 0; i < m; ++i) {
        const double change = s_.velocity[i] - s_.windup_before[i];
        if (change * (s_.windup_before[i] - s_.windup_executed[i]) > 0.0) {
          s_.velocity[i] = s_.windup_before[i];
        }
      }
    }
  }
  const AxisVector velocity = s_.velocity;

  // ---- stage 4: the one steady contact (ContactSet.update for an active contact reported
  // again on its own link, with a point): take, J*, Eq. 21, the non-penetration row.
  Eigen::Vector3d contact_point = Eigen::Vector3d::Zero();
  AxisVector f_c = AxisVector::Zero(kc);
  SmallRows S(0, n), G(0, n);
  AxisVector h(0);
  if (with_contact) {
    const Eigen::Vector3d force3 = contact_force, reported = reported_point;
    if (!(std::sqrt(force3.dot(force3)) <= p_.force_limit)) {  // a sensor fault
      s_ = before_tick;
      return TICK_CONTACT_FAULT;
    }
    for (int i = 0; i < kc; ++i) f_c[i] = force3[p_.contact_index[i]];
    const double magnitude = std::sqrt(f_c.dot(f_c));
    if (magnitude > s_.force_threshold) s_.normal = f_c / magnitude;  // ActiveContact.take
    const Eigen::Matrix4d oMi = kin_.joint_placement(s_.link);
    const Eigen::Matrix3d R = oMi.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = oMi.topRightCorner<3, 1>();
    s_.local_point = R.transpose() * (reported - t);
    contact_point = R * s_.local_point + t;
    Jacobian6 J6star(6, n);
    kin_.chain_point_jacobian(s_.link, contact_point, J6star);
    SmallRows Jstar(m, n);
    for (int i = 0; i < m; ++i) Jstar.row(i) = J6star.row(p_.rows[i]);
    for (int j : p_.held) Jstar.col(j).setZero();
    S.resize(kc, n);
    for (int i = 0; i < kc; ++i) S.row(i) = Jstar.row(p_.contact_index[i]);
    // ContactAdmittance.step
    s_.contact_velocity = s_.contact_velocity.cwiseProduct(s_.contact_A);
    s_.contact_velocity += s_.contact_b.cwiseProduct(f_c);
    const bool quiet_force = std::sqrt(f_c.dot(f_c)) <= s_.force_threshold;
    s_.quiet_time = quiet_force ? s_.quiet_time + T : 0.0;
    s_.ticks += 1.0;
    const double speed = std::sqrt(s_.contact_velocity.dot(s_.contact_velocity));
    const bool released = s_.quiet_time >= s_.hold_time && speed <= s_.release_speed;
    const bool quiet = f_c.dot(f_c) <= s_.force_threshold * s_.force_threshold;
    if (released || quiet || !std::isfinite(speed)) {  // memory, zones, a rollback: Python's
      s_ = before_tick;
      return TICK_CONTACT_QUIET;
    }
    const double bound = std::min(0.0, s_.normal.dot(s_.contact_velocity));
    const Eigen::Matrix<double, 1, Eigen::Dynamic, Eigen::RowMajor, 1, kMaxJoints> row =
        s_.normal.transpose() * S;
    if (row.dot(row) > 0.0) {
      G = row;
      h = AxisVector::Constant(1, std::min(bound, 0.0));
    }
  }

  // ---- stage 5: the bounds and Eq. 47 (SafetySolver._unconstrained). On the chain (at
  // least m + K columns: chain_solvable) the solve sees the chain columns only (Jw, Sw: J and
  // S without their zero columns) and widen() puts its q̇ back with zeros elsewhere, where the
  // full solve's q̇ is zero too; every check after it reads the full q̇ and bounds.
  JointVector lower, upper;
  if (p_.joint_limits) {
    lower = ((p_.pos_lo - q) / T).cwiseMin(p_.recovery).cwiseMax(p_.vel_lo).cwiseMin(p_.vel_hi);
    upper = ((p_.pos_hi - q) / T).cwiseMax(-p_.recovery).cwiseMin(p_.vel_hi).cwiseMax(lower);
  }
  // A QP method's solve (qp_proxsuite.cpp), its outcome as the tick's code.
  auto qp_solve = [&](const auto& A, const AxisVector& b, double mu, const SmallRows& E,
                      const AxisVector& e, const SmallRows& Gr, const AxisVector& hr,
                      const JointVector& lo, const JointVector& hi, JointVector* out_x) {
    Eigen::VectorXd solution;
    const int outcome = qp_->solve(A, b, mu, E, e, Gr, hr, p_.joint_limits, lo, hi,
                                   p_.constraint_tol, &solution);
    if (outcome == QP_OK) *out_x = solution;
    return outcome == QP_OK ? TICK_OK
           : outcome == QP_FAILED ? TICK_QP_FAILED
           : outcome == QP_NO_FINISH ? TICK_QP_NO_FINISH
           : outcome == QP_RANK      ? TICK_QP_RANK
                                     : TICK_CONTACT_LEVELS;
  };
  const int rows = m + (with_contact ? kc : 0);
  const bool solvable = chain && chain_solvable(*chain, rows);
  reduced_ = solvable ? static_cast<int>(chain->columns.size()) : chain ? CHAIN_TOO_SHORT : 0;
  const std::vector<int>* columns = solvable ? &chain->columns : nullptr;
  const int nw = columns ? static_cast<int>(columns->size()) : n;
  const SmallRows Jw = columns ? SmallRows(J(Eigen::all, *columns)) : SmallRows(J);
  const SmallRows Sw = columns ? SmallRows(S(Eigen::all, *columns)) : SmallRows(S);
  auto widen = [&](const JointVector& xw) {
    if (!columns) return JointVector(xw);
    JointVector wide = JointVector::Zero(n);
    for (int i = 0; i < nw; ++i) wide[(*columns)[i]] = xw[i];
    return wide;
  };
  double eps = p_.regularization;
  double alpha = 1.0, scale_kind = 0.0;
  JointVector x;
  bool direct = false;
  if (with_contact) {
    // SafetySolver._hard_soft + _kkt_closed_form (kkt.cpp), then _hold_levels: the direct
    // path that meets the bounds and the row is the command; else Python's levels decide.
    // The adaptive damping on ker S: its basis from a Householder QR of S^T (the SVD's
    // null space wherever S has full row rank, the only case the direct path accepts).
    eps = p_.regularization;
    if (kc > nw) {  // more contact rows than joints: rank-deficient, Python's null space
      s_ = before_tick;
      return TICK_CONTACT_NULL_SPACE;
    }
    if (p_.damping_threshold > 0.0 && p_.damping_max > 0.0) {
      // sigma_min(J N), N a basis of ker S: J N N^T J^T = (J P)(J P)^T with the projection
      // P = I - S^T (S S^T)^-1 S, whose Cholesky also shows S of full row rank.
      const Eigen::LLT<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3>> gram(
          Sw * Sw.transpose());
      double sigma;
      if (gram.info() == Eigen::Success && gram.rcond() >= 1e-6) {
        const Eigen::Index count = std::min<Eigen::Index>(m, nw - kc);
        // J P J^T of full rank m (count == m): its smallest eigenvalue is sigma^2, and one
        // Cholesky tells the common case sigma >= sigma_0. Else (nw - kc < m: the Panda's
        // 4-dimensional ker S) the eigenvalues, which its ticks need (sigma below sigma_0).
        using Gram = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6>;
        if (count == m) {
          const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 3> JSt =
              Jw * Sw.transpose();
          const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, kMaxJoints> JP =
              Jw - gram.solve(JSt.transpose()).transpose() * Sw;
          Gram gram_p(m, m);
          gram_p.noalias() = JP.lazyProduct(JP.transpose());
          sigma = eigenvalues_at_least(gram_p, p_.damping_threshold)
                      ? p_.damping_threshold
                      : singular_value_from_gram(JP, count);
        } else if (count < 1) {  // S takes every column: no null space (Python's infinity)
          sigma = std::numeric_limits<double>::infinity();
        } else {
          // The count (< m) nonzero eigenvalues of J P J^T are those of N^T J^T J N, N an
          // orthonormal basis of ker S (Householder QR of S^T): a count x count eigenproblem
          // (4 x 4 on the Panda) instead of m x m.
          const Eigen::HouseholderQR<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0,
                                                   kMaxJoints, 3>>
              qr(Sw.transpose());
          const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kSmall, kSmall> Q =
              qr.householderQ();
          const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6> JN =
              Jw.lazyProduct(Q.rightCols(count));
          Gram reduced_gram(count, count);
          reduced_gram.noalias() = JN.transpose().lazyProduct(JN);
          const Eigen::SelfAdjointEigenSolver<Gram> eig(reduced_gram, Eigen::EigenvaluesOnly);
          sigma = std::sqrt(std::max(eig.eigenvalues()[0], 0.0));
        }
      } else {  // S far from well conditioned: an orthonormal basis (Householder QR of S^T)
        const Eigen::HouseholderQR<Eigen::MatrixXd> qr(Sw.transpose());
        const Eigen::MatrixXd Q = qr.householderQ();
        sigma = smallest_singular_value(Jw * Q.rightCols(nw - kc));
      }
      if (!(sigma >= p_.damping_threshold)) {
        const double ratio = sigma / p_.damping_threshold;
        eps = p_.regularization + p_.damping_max * (1.0 - ratio * ratio);
      }
    }
    if (qp_) {  // a QP method (qp_proxsuite.cpp): its attempt, checks and exact finish
      const int code = qp_solve(J, velocity, eps, S, s_.contact_velocity, G, h, lower, upper, &x);
      if (code != TICK_OK) {
        s_ = before_tick;
        return code;
      }
    } else {
    JointVector xw(nw);
    direct = fast_solve_into<kSmall, kMaxJoints>(Jw, velocity, Sw, s_.contact_velocity, eps, xw);
    if (!direct || !xw.allFinite()) {
      s_ = before_tick;
      return TICK_CONTACT_NULL_SPACE;
    }
    x = widen(xw);
    double rows_excess = 0.0, bounds_excess = 0.0;
    if (G.rows()) rows_excess = std::max((h - G * x).maxCoeff(), 0.0);
    if (p_.joint_limits) {
      bounds_excess = std::max(std::max((lower - x).maxCoeff(), (x - upper).maxCoeff()), 0.0);
    }
    constexpr double kRoundingTol = 1e-12;  // wbc.solvers.priority.ROUNDING_TOL
    if (rows_excess > kRoundingTol || bounds_excess > kRoundingTol) {
      s_ = before_tick;
      return TICK_CONTACT_LEVELS;
    }
    }
  } else {
  if (p_.damping_threshold > 0.0 && p_.damping_max > 0.0) {
    double sigma;
    if (m <= nw) {
      using Gram = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6>;
      sigma = eigenvalues_at_least(Gram(Jw * Jw.transpose()), p_.damping_threshold)
                  ? p_.damping_threshold
                  : singular_value_from_gram(Jw, m);
    } else {
      sigma = smallest_singular_value(Eigen::MatrixXd(Jw));
    }
    if (!(sigma >= p_.damping_threshold)) {
      const double ratio = sigma / p_.damping_threshold;
      eps = p_.regularization + p_.damping_max * (1.0 - ratio * ratio);
    }
  }
  if (qp_ && p_.joint_limits) {  // a QP method with bounds: its QP without hard rows
    const int code = qp_solve(J, velocity, eps, S, AxisVector(0), G, h, lower, upper, &x);
    if (code != TICK_OK) {
      s_ = before_tick;
      return code;
    }
  } else {
  const SmallRows C0(0, nw);
  const AxisVector d0(0);
  JointVector xw(nw);
  if (fast_solve_into<kSmall, kMaxJoints>(Jw, velocity, C0, d0, eps, xw)) {
    x = widen(xw);
    direct = true;
  } else if (!columns || chain_bounds_clear(*chain, p_.joint_limits, lower, upper)) {
    x = widen(damped_lstsq(Eigen::MatrixXd(Jw), velocity, eps, p_.rcond));
  } else {
    // The SVD leaves round-off (~1e-17) on the full problem's zero columns, which a bound at
    // or beyond zero there turns into a scaled command: the full solve's own result.
    x = damped_lstsq(J, velocity, eps, p_.rcond);
    reduced_ = CHAIN_BOUND_OUTSIDE;
  }
  if (p_.joint_limits) {  // scale_into_bounds
    const bool inside = (x.array() >= lower.array()).all() && (x.array() <= upper.array()).all();
    if (!inside) {
      if ((lower.array() > 0.0).any() || (upper.array() < 0.0).any()) {
        x = x.cwiseMax(lower).cwiseMin(upper);
        alpha = 0.0;
        scale_kind = 2.0;
      } else {
        alpha = 1.0;
        double ratio_hi = 1.0, ratio_lo = 1.0;
        for (int j = 0; j < n; ++j) {
          ratio_hi = std::min(ratio_hi, x[j] > upper[j] ? upper[j] / x[j] : 1.0);
          ratio_lo = std::min(ratio_lo, x[j] < lower[j] ? lower[j] / x[j] : 1.0);
        }
        alpha = std::min(std::min(ratio_hi, ratio_lo), 1.0);
        x = alpha * x;
        const bool in = (x.array() >= lower.array()).all() && (x.array() <= upper.array()).all();
        if (!in) x = x.cwiseMax(lower).cwiseMin(upper);
        scale_kind = 1.0;
      }
    }
  }
  }
  }
  const bool stopped = !std::isfinite(x.dot(x)) && !x.allFinite();  // finite_or_stop
  if (stopped) x.setZero();
  const AxisVector task_error = J * x - velocity;
  const double task_residual = std::sqrt(task_error.dot(task_error));
  double bound_violation = 0.0;
  if (p_.joint_limits) {
    bound_violation = std::max(bound_violation, (lower - x).maxCoeff());
    bound_violation = std::max(bound_violation, (x - upper).maxCoeff());
  }
  double contact_residual = 0.0, normal_violation = 0.0;
  if (with_contact) {
    contact_residual = (S * x - s_.contact_velocity).cwiseAbs().maxCoeff();
    if (G.rows()) normal_violation = std::max(0.0, (h - G * x).maxCoeff());
  }

  // ---- stage 6: the anti-windup record
  const AxisVector executed = J * x;
  s_.last_command = x;
  s_.has_last = true;
  s_.sent = executed;
  const bool limited = task_residual > p_.windup_tolerance;
  s_.has_windup = limited;
  if (limited) {
    s_.windup_before = velocity;
    s_.windup_executed = executed;
  }

  // ---- the outputs
  Eigen::Index k = 0;
  auto put = [&](const auto& v) {
    out.segment(k, v.size()) = v;
    k += v.size();
  };
  put(x), put(velocity), put(damping), put(s_.c_vi), put(c_ref), put(critical_c), put(stable);
  put(stiffness), put(estimate), put(frontier), put(error), put(delta);
  out[k++] = s_.tank_energy;
  out[k++] = alpha;
  out[k++] = scale_kind;
  out[k++] = bound_violation;
  out[k++] = task_residual;
  out[k++] = stopped;
  out[k++] = direct;
  out[k++] = limited;
  out[k++] = fault;
  out[k++] = delta_scalar;
  // The level given way (build_result's _status): 1 recovery, 2 the contact equality.
  out[k++] = bound_violation > kLevelTol ? 1.0
             : (with_contact && contact_residual > p_.constraint_tol) ? 2.0 : 0.0;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out[k++] = latched(r, c);
  }
  out[k++] = s_.ticks;
  out[k++] = contact_residual;
  out[k++] = normal_violation;
  put(contact_point), put(f_c), put(s_.contact_velocity), put(s_.normal);
  out[output_size() - 1] = qp_ ? qp_->iterations() : 0.0;  // the last entry
  return TICK_OK;
}

}  // namespace wbc_core
