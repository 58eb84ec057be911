// A sum tree over a fixed number of non-negative leaf values (Schaul et al.
// 2016, appendix B.2.1): setting a leaf and the total are O(1)/O(log n), and
// Find maps a mass in [0, Total()) to the leaf whose prefix-sum interval
// holds it, so a uniform mass draws leaf i with probability value_i / Total().
// Sums are double and recomputed from the children on every Set (no drift).
#pragma once

#include <cstdint>
#include <vector>

namespace aeropilot::ddpg {

class SumTree {
 public:
  SumTree() = default;
  // Precondition: size > 0. All leaves start at 0.
  explicit SumTree(int64_t size);

  // Precondition: 0 <= i < size(), value >= 0 and finite.
  void Set(int64_t i, double value);
  double Get(int64_t i) const { return nodes_[leaves_ + i]; }
  double Total() const { return nodes_[1]; }
  int64_t size() const { return size_; }

  // The leaf i with prefix(i) <= mass < prefix(i) + value_i, where prefix(i) is
  // the sum of the leaves before i. A mass at or past Total() (rounding) gives
  // the last leaf with a nonzero value. Precondition: Total() > 0.
  int64_t Find(double mass) const;

 private:
  int64_t size_ = 0, leaves_ = 0;  // leaves_: size rounded up to a power of two
  std::vector<double> nodes_;      // 1-based heap: node k has children 2k, 2k+1
};

}  // namespace aeropilot::ddpg
