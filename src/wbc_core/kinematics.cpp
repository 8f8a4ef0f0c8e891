// Kinematics with Pinocchio's C++ headers: the model rebuilt from arrays, then the same
// algorithms the Python side calls (computeJointJacobians, updateFramePlacements, crba).
#include "kinematics.hpp"

#include <algorithm>
#include <stdexcept>

#include "pinocchio/algorithm/cholesky.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/frames.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/algorithm/kinematics.hpp"
#include "pinocchio/spatial.hpp"

namespace wbc_core {
namespace {

pinocchio::SE3 placement_from_row(const Eigen::Ref<const RowMatrixXd>& rows, int i) {
  Eigen::Matrix3d R;
  R << rows(i, 0), rows(i, 1), rows(i, 2), rows(i, 3), rows(i, 4), rows(i, 5), rows(i, 6),
      rows(i, 7), rows(i, 8);
  return pinocchio::SE3(R, Eigen::Vector3d(rows(i, 9), rows(i, 10), rows(i, 11)));
}

pinocchio::JointModel joint_model(int code, const Eigen::Vector3d& axis) {
  switch (code) {
    case RX: return pinocchio::JointModelRX();
    case RY: return pinocchio::JointModelRY();
    case RZ: return pinocchio::JointModelRZ();
    case REVOLUTE_UNALIGNED: return pinocchio::JointModelRevoluteUnaligned(axis);
    case PX: return pinocchio::JointModelPX();
    case PY: return pinocchio::JointModelPY();
    case PZ: return pinocchio::JointModelPZ();
    case PRISMATIC_UNALIGNED: return pinocchio::JointModelPrismaticUnaligned(axis);
    default: throw std::invalid_argument("unknown joint code " + std::to_string(code));
  }
}

void require_rows(const Eigen::Ref<const RowMatrixXd>& m, Eigen::Index rows, Eigen::Index cols,
                  const char* name) {
  if (m.rows() != rows || m.cols() != cols) {
    throw std::invalid_argument(std::string(name) + " must be " + std::to_string(rows) + " x " +
                                std::to_string(cols));
  }
}

}  // namespace

Kinematics::Kinematics(const std::vector<int>& parents, const std::vector<int>& codes,
                       const Eigen::Ref<const RowMatrixXd>& axes,
                       const Eigen::Ref<const RowMatrixXd>& joint_placements,
                       const Eigen::Ref<const RowMatrixXd>& inertias,
                       const std::vector<std::string>& joint_names,
                       const std::vector<int>& frame_joints, const std::vector<int>& frame_parents,
                       const std::vector<int>& frame_types,
                       const Eigen::Ref<const RowMatrixXd>& frame_placements,
                       const std::vector<std::string>& frame_names) {
  const auto nj = static_cast<Eigen::Index>(parents.size());
  if (codes.size() != parents.size() || joint_names.size() != parents.size()) {
    throw std::invalid_argument("parents, codes and joint_names must have one entry per joint");
  }
  require_rows(axes, nj, 3, "axes");
  require_rows(joint_placements, nj, 12, "joint_placements");
  require_rows(inertias, nj, 13, "inertias");
  for (Eigen::Index i = 0; i < nj; ++i) {
    if (parents[i] < 0 || parents[i] > i) {
      throw std::invalid_argument("joint parents must precede their children");
    }
    const Eigen::Vector3d axis = axes.row(i).transpose();
    const auto id = model_.addJoint(static_cast<pinocchio::JointIndex>(parents[i]),
                                    joint_model(codes[i], axis),
                                    placement_from_row(joint_placements, static_cast<int>(i)),
                                    joint_names[i]);
    Eigen::Matrix3d I;
    I << inertias(i, 4), inertias(i, 5), inertias(i, 6), inertias(i, 7), inertias(i, 8),
        inertias(i, 9), inertias(i, 10), inertias(i, 11), inertias(i, 12);
    model_.inertias[id] = pinocchio::Inertia(
        inertias(i, 0), Eigen::Vector3d(inertias(i, 1), inertias(i, 2), inertias(i, 3)), I);
  }
  const auto nf = static_cast<Eigen::Index>(frame_joints.size());
  if (frame_parents.size() != frame_joints.size() || frame_types.size() != frame_joints.size() ||
      frame_names.size() != frame_joints.size()) {
    throw std::invalid_argument("frame arrays must have one entry per frame");
  }
  require_rows(frame_placements, nf, 12, "frame_placements");
  for (Eigen::Index k = 0; k < nf; ++k) {
    if (frame_joints[k] < 0 || frame_joints[k] > nj || frame_parents[k] < 0 ||
        frame_parents[k] > k + 1) {
      // Frame k + 1 of the model; a locked joint's frame may name itself as its parent.
      throw std::invalid_argument("frame parents must be known joints and earlier frames");
    }
    // append_inertia = false: the joint inertias above already hold every body.
    model_.addFrame(
        pinocchio::Frame(frame_names[k], static_cast<pinocchio::JointIndex>(frame_joints[k]),
                         static_cast<pinocchio::FrameIndex>(frame_parents[k]),
                         placement_from_row(frame_placements, static_cast<int>(k)),
                         static_cast<pinocchio::FrameType>(frame_types[k])),
        false);
  }
  data_ = pinocchio::Data(model_);
  fresh_joint_.assign(model_.njoints, 1);
  partial_q_ = Eigen::VectorXd::Zero(model_.nq);
}

std::vector<int> Kinematics::idx_v() const {
  std::vector<int> out;
  for (int j = 1; j < model_.njoints; ++j) out.push_back(model_.joints[j].idx_v());
  return out;
}

void Kinematics::check_q(const Eigen::Ref<const Eigen::VectorXd>& q) const {
  if (q.size() != model_.nq) {
    throw std::invalid_argument("q must have " + std::to_string(model_.nq) + " entries");
  }
  if (!q.allFinite()) throw std::invalid_argument("q contains NaN or inf");
}

void Kinematics::check_joint(int joint) const {
  if (joint < 0 || joint >= model_.njoints) throw std::out_of_range("joint index out of range");
}

void Kinematics::check_frame(int frame) const {
  if (frame < 0 || frame >= model_.nframes) throw std::out_of_range("frame index out of range");
}

void Kinematics::update(const Eigen::Ref<const Eigen::VectorXd>& q) {
  check_q(q);
  partial_ = false;
  pinocchio::computeJointJacobians(model_, data_, q);
  pinocchio::updateFramePlacements(model_, data_);
}

void Kinematics::update_chain(const Eigen::Ref<const Eigen::VectorXd>& q,
                              const std::vector<int>& joints, int frame) {
  check_q(q);
  check_frame(frame);
  using Pass = pinocchio::impl::JointJacobiansForwardStep<
      double, 0, pinocchio::JointCollectionDefaultTpl, Eigen::Ref<const Eigen::VectorXd>,
      pinocchio::Data::Matrix6x>;
  std::fill(fresh_joint_.begin(), fresh_joint_.end(), 0);
  fresh_joint_[0] = 1;
  for (int j : joints) {
    if (j < 1 || j >= model_.njoints || !fresh_joint_[model_.parents[j]]) {
      throw std::invalid_argument("update_chain: joints must be increasing, parents first");
    }
    Pass::run(model_.joints[j], data_.joints[j], Pass::ArgsType(model_, data_, q, data_.J));
    fresh_joint_[j] = 1;
  }
  const pinocchio::Frame& f = model_.frames[frame];
  if (!fresh_joint_[f.parentJoint]) {
    throw std::invalid_argument("update_chain: the frame must be on the chain");
  }
  data_.oMf[frame] = data_.oMi[f.parentJoint] * f.placement;  // updateFramePlacements' step
  fresh_frame_ = frame;
  partial_q_ = q;
  partial_ = true;
}

void Kinematics::chain_frame_jacobian(int frame, Eigen::Ref<Matrix6x> J) const {
  J.setZero();
  pinocchio::getFrameJacobian(model_, data_, static_cast<pinocchio::FrameIndex>(frame),
                              pinocchio::LOCAL_WORLD_ALIGNED, J);
}

void Kinematics::chain_point_jacobian(int joint, const Eigen::Vector3d& point,
                                      Eigen::Ref<Matrix6x> J) const {
  // v_p = v_o + omega x (p - o_j): J_v - [p - o_j]x J_omega (wbc/kinematics.py).
  J.setZero();
  pinocchio::getJointJacobian(model_, data_, static_cast<pinocchio::JointIndex>(joint),
                              pinocchio::LOCAL_WORLD_ALIGNED, J);
  const Eigen::Vector3d r = point - data_.oMi[joint].translation();
  J.topRows<3>() -= pinocchio::skew(r) * J.bottomRows<3>();
}

void Kinematics::complete() const {
  partial_ = false;
  pinocchio::computeJointJacobians(model_, data_, partial_q_);
  pinocchio::updateFramePlacements(model_, data_);
}

void Kinematics::need_joint(int joint) const {
  if (partial_ && !fresh_joint_[joint]) complete();
}

void Kinematics::need_frame(int frame) const {
  // A frame's Jacobian reads the columns of its joint's supports: fresh with the joint.
  if (partial_ && frame != fresh_frame_) complete();
}

Eigen::Matrix4d Kinematics::joint_placement(int joint) const {
  check_joint(joint);
  need_joint(joint);
  return data_.oMi[joint].toHomogeneousMatrix();
}

Eigen::Matrix4d Kinematics::frame_placement(int frame) const {
  check_frame(frame);
  need_frame(frame);
  return data_.oMf[frame].toHomogeneousMatrix();
}

Eigen::MatrixXd Kinematics::joint_jacobian(int joint, int reference) const {
  check_joint(joint);
  if (reference < 0 || reference > 2) throw std::invalid_argument("reference must be 0, 1 or 2");
  need_joint(joint);
  Eigen::Matrix<double, 6, Eigen::Dynamic> J = Eigen::MatrixXd::Zero(6, model_.nv);
  pinocchio::getJointJacobian(model_, data_, static_cast<pinocchio::JointIndex>(joint),
                              static_cast<pinocchio::ReferenceFrame>(reference), J);
  return J;
}

Eigen::MatrixXd Kinematics::frame_jacobian(int frame, int reference) const {
  check_frame(frame);
  if (reference < 0 || reference > 2) throw std::invalid_argument("reference must be 0, 1 or 2");
  need_joint(model_.frames[frame].parentJoint);
  Eigen::Matrix<double, 6, Eigen::Dynamic> J = Eigen::MatrixXd::Zero(6, model_.nv);
  // getFrameJacobian reads data.J and data.oMi only (on the frame joint's supports).
  pinocchio::getFrameJacobian(model_, data_,
                              static_cast<pinocchio::FrameIndex>(frame),
                              static_cast<pinocchio::ReferenceFrame>(reference), J);
  return J;
}

Eigen::MatrixXd Kinematics::point_jacobian(int joint, const Eigen::Vector3d& point) const {
  // v_p = v_o + omega x (p - o_j): J_v - [p - o_j]x J_omega (wbc/kinematics.py).
  Eigen::MatrixXd J = joint_jacobian(joint, pinocchio::LOCAL_WORLD_ALIGNED);
  const Eigen::Vector3d r = point - data_.oMi[joint].translation();
  J.topRows<3>() -= pinocchio::skew(r) * J.bottomRows<3>();
  return J;
}

Eigen::MatrixXd Kinematics::mass_matrix(const Eigen::Ref<const Eigen::VectorXd>& q) {
  check_q(q);
  if (partial_) complete();  // crba rewrites placements at its own q: finish the last update
  pinocchio::crba(model_, data_, q);
  data_.M.triangularView<Eigen::StrictlyLower>() =
      data_.M.transpose().triangularView<Eigen::StrictlyLower>();
  return data_.M;
}

Eigen::MatrixXd Kinematics::mobility(const Eigen::Ref<const Eigen::VectorXd>& q,
                                     const Eigen::Ref<const RowMatrixXd>& J) {
  check_q(q);
  if (J.cols() != model_.nv) throw std::invalid_argument("J must have nv columns");
  if (partial_) complete();
  pinocchio::crba(model_, data_, q);
  pinocchio::cholesky::decompose(model_, data_);
  Eigen::MatrixXd X(model_.nv, J.rows());
  for (Eigen::Index k = 0; k < J.rows(); ++k) {
    Eigen::VectorXd row = J.row(k).transpose();
    pinocchio::cholesky::solve(model_, data_, row);
    X.col(k) = row;
  }
  const Eigen::MatrixXd W = J * X;
  return 0.5 * (W + W.transpose());
}

}  // namespace wbc_core
