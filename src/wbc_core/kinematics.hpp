// Kinematics of a fixed-base arm with Pinocchio's C++ headers (docs/compiled_core.md).
//
// The pinocchio::Model is rebuilt here from plain arrays that wbc.compiled.model_export takes
// from the loaded Python pin.Model (joint types and axes, placements, inertias, frames), so no
// Python object crosses the boundary and no Pinocchio library is linked.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "pinocchio/multibody.hpp"

namespace wbc_core {

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Matrix6x = Eigen::Matrix<double, 6, Eigen::Dynamic>;

// Joint codes of model_export.JOINT_CODES (revolute/prismatic, aligned or about `axis`).
enum JointCode : int { RX = 0, RY, RZ, REVOLUTE_UNALIGNED, PX, PY, PZ, PRISMATIC_UNALIGNED };

class Kinematics {
 public:
  // One row per joint 1..njoints-1 (the universe is implicit); one row per frame 1..nframes-1.
  //   joint_placements, frame_placements: [R (row-major, 9), t (3)];
  //   inertias: [mass, lever (3), rotational inertia (row-major, 9)].
  Kinematics(const std::vector<int>& parents, const std::vector<int>& codes,
             const Eigen::Ref<const RowMatrixXd>& axes,
             const Eigen::Ref<const RowMatrixXd>& joint_placements,
             const Eigen::Ref<const RowMatrixXd>& inertias,
             const std::vector<std::string>& joint_names, const std::vector<int>& frame_joints,
             const std::vector<int>& frame_parents, const std::vector<int>& frame_types,
             const Eigen::Ref<const RowMatrixXd>& frame_placements,
             const std::vector<std::string>& frame_names);

  int nq() const { return model_.nq; }
  int nv() const { return model_.nv; }
  int njoints() const { return model_.njoints; }
  int nframes() const { return model_.nframes; }
  std::vector<int> idx_v() const;

  // Joint placements, frame placements and joint Jacobians at q (Robot.update).
  void update(const Eigen::Ref<const Eigen::VectorXd>& q);
  // The same at q for `joints` only (a set closed under parents, increasing: a Chain of
  // chains.hpp) and the placement of `frame` on one of them: the tick's kinematics on the
  // chain (Pinocchio's computeJointJacobians pass, joint by joint, so each is bit for bit the
  // full update's). The rest is brought up to q the first time a query reads it, so no
  // query ever sees a placement or a Jacobian column of an earlier q.
  void update_chain(const Eigen::Ref<const Eigen::VectorXd>& q, const std::vector<int>& joints,
                    int frame);
  const pinocchio::Model& model() const { return model_; }
  // For the tick, right after update_chain (src/wbc_core/tick.cpp): the placement of its
  // frame, and LOCAL_WORLD_ALIGNED Jacobians written into J (6 x nv) without allocating, of
  // its frame and of a point on one of its joints (what it left out is not brought up).
  const pinocchio::SE3& chain_frame_placement(int frame) const { return data_.oMf[frame]; }
  void chain_frame_jacobian(int frame, Eigen::Ref<Matrix6x> J) const;
  void chain_point_jacobian(int joint, const Eigen::Vector3d& point, Eigen::Ref<Matrix6x> J) const;
  Eigen::Matrix4d joint_placement(int joint) const;
  Eigen::Matrix4d frame_placement(int frame) const;
  // reference: 0 WORLD, 1 LOCAL, 2 LOCAL_WORLD_ALIGNED (pinocchio::ReferenceFrame).
  Eigen::MatrixXd joint_jacobian(int joint, int reference) const;
  Eigen::MatrixXd frame_jacobian(int frame, int reference) const;
  // LOCAL_WORLD_ALIGNED 6 x n Jacobian of a world point fixed on the body of `joint`.
  Eigen::MatrixXd point_jacobian(int joint, const Eigen::Vector3d& point) const;
  // M(q) by CRBA (both triangles) and J M^-1 J^T by Pinocchio's tree-sparse Cholesky.
  Eigen::MatrixXd mass_matrix(const Eigen::Ref<const Eigen::VectorXd>& q);
  Eigen::MatrixXd mobility(const Eigen::Ref<const Eigen::VectorXd>& q,
                           const Eigen::Ref<const RowMatrixXd>& J);

 private:
  void check_q(const Eigen::Ref<const Eigen::VectorXd>& q) const;
  void check_joint(int joint) const;
  void check_frame(int frame) const;
  // After update_chain: the full update at its q, where a query needs what it left out.
  void need_joint(int joint) const;
  void need_frame(int frame) const;
  void complete() const;
  pinocchio::Model model_;
  mutable pinocchio::Data data_;
  // update_chain's q and what it updated (fresh_joint_: per joint; fresh_frame_: one frame).
  mutable bool partial_ = false;
  Eigen::VectorXd partial_q_;
  std::vector<char> fresh_joint_;
  int fresh_frame_ = -1;
};

}  // namespace wbc_core
