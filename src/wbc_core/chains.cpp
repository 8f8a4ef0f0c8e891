// The chains from the base to the EE and to a contact link (chains.hpp).
#include "chains.hpp"

#include <algorithm>
#include <stdexcept>

namespace wbc_core {

Chain chain_of(const pinocchio::Model& model, int ee_joint, int link,
               const std::vector<int>& held) {
  if (ee_joint < 0 || ee_joint >= model.njoints || link < 0 || link >= model.njoints) {
    throw std::out_of_range("chain: joint index out of range");
  }
  std::vector<char> inside(model.njoints, 0);
  // model.supports[j]: the joints from the universe (0) to j, in order.
  for (int end : {ee_joint, link}) {
    if (end <= 0) continue;
    for (const auto j : model.supports[end]) inside[j] = 1;
  }
  inside[0] = 0;
  std::vector<char> is_held(model.nv, 0);
  for (int j : held) {
    if (j >= 0 && j < model.nv) is_held[j] = 1;
  }
  Chain chain;
  for (int j = 1; j < model.njoints; ++j) {
    const int idx = model.joints[j].idx_v(), nv = model.joints[j].nv();
    for (int c = idx; c < idx + nv; ++c) {
      if (inside[j]) {
        chain.columns.push_back(c);
      } else if (!is_held[c]) {
        chain.free_outside.push_back(c);
      }
    }
    if (inside[j]) chain.joints.push_back(j);
  }
  chain.whole = static_cast<int>(chain.columns.size()) == model.nv;
  return chain;
}

bool chain_solvable(const Chain& chain, int rows) {
  return !chain.whole && static_cast<int>(chain.columns.size()) >= rows;
}

bool chain_bounds_clear(const Chain& chain, bool joint_limits,
                        const Eigen::Ref<const Eigen::VectorXd>& lower,
                        const Eigen::Ref<const Eigen::VectorXd>& upper) {
  if (!joint_limits) return true;
  return std::all_of(chain.free_outside.begin(), chain.free_outside.end(),
                     [&](int j) { return lower[j] < 0.0 && upper[j] > 0.0; });
}

}  // namespace wbc_core
