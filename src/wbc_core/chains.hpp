// The joints that matter to a tick (docs/compiled_core.md, "The chain reduction").
//
// On a fixed-base tree the EE Jacobian J (Eq. 20) and a contact Jacobian J* (Eq. 24) have
// nonzero columns only on the joints that support the EE and the contact link: the chain
// from the base to them. The Tick solves on those columns only, with q̇ = 0 on the others,
// where that is exact (chain_exact); the same rules as wbc/controller/chain_solve.py.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "pinocchio/multibody.hpp"

namespace wbc_core {

struct Chain {
  std::vector<int> joints;        // Pinocchio joint ids, increasing (every parent first)
  std::vector<int> columns;       // their velocity indices, increasing
  std::vector<int> free_outside;  // velocity indices outside the chain, not held
  bool whole = true;              // the chain is every joint: nothing to reduce
};

// The chain of the supports of `ee_joint` and of `link` (0: no contact link).
Chain chain_of(const pinocchio::Model& model, int ee_joint, int link,
               const std::vector<int>& held);

// Whether the solve on the chain columns takes the full solve's decisions: the chain has at
// least `rows` (m + K) columns, so that both take the range-space form of the direct path on
// the same Gram matrix, and the adaptive damping reads the same m singular values. Its q̇ is
// then the full one's, padded with zeros, wherever the direct path answers (the rows of J, S
// and the non-penetration row are zero outside the chain: the contact link is on it).
bool chain_solvable(const Chain& chain, int rows);

// Whether the SVD path (the direct path declined) is exact on the chain too: every
// joint-velocity bound outside the chain and not held strictly contains zero (the rule of
// wbc/controller/chain_solve.py). The full SVD leaves ~1e-17 on the zero columns, which a
// recovery bound or a bound at zero there turns into a clipped or scaled command.
bool chain_bounds_clear(const Chain& chain, bool joint_limits,
                        const Eigen::Ref<const Eigen::VectorXd>& lower,
                        const Eigen::Ref<const Eigen::VectorXd>& upper);

}  // namespace wbc_core
