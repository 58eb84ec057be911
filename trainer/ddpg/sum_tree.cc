#include "trainer/ddpg/sum_tree.h"

namespace aeropilot::ddpg {

SumTree::SumTree(int64_t size) : size_(size), leaves_(1) {
  while (leaves_ < size) leaves_ *= 2;
  nodes_.assign(2 * leaves_, 0.0);
}

void SumTree::Set(int64_t i, double value) {
  int64_t k = leaves_ + i;
  nodes_[k] = value;
  for (k /= 2; k >= 1; k /= 2) nodes_[k] = nodes_[2 * k] + nodes_[2 * k + 1];
}

int64_t SumTree::Find(double mass) const {
  int64_t k = 1;
  while (k < leaves_) {
    const int64_t left = 2 * k;
    // Go right only into mass the right child holds: never into an empty subtree.
    if (mass < nodes_[left] || nodes_[left + 1] <= 0.0) {
      k = left;
    } else {
      mass -= nodes_[left];
      k = left + 1;
    }
  }
  return k - leaves_;
}

}  // namespace aeropilot::ddpg
