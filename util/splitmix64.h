// SplitMix64 (Steele, Lea, Flood 2014), the project's one small, fully
// specified generator: a seed gives the same draws on every platform and
// standard library (std::uniform_real_distribution does not). Used for the
// envelope draws of the sim, the server's fresh seeds, the eval service's
// per-item seeds and the trainer's per-episode seeds. Header-only, no
// dependencies: every layer may include it.
#pragma once

#include <cstdint>

namespace aeropilot::util {

class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform01() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform01(); }

 private:
  uint64_t state_;
};

// The first output of a generator seeded with `x`: a stateless 64-bit mix
// that decorrelates nearby seeds.
inline uint64_t Mix64(uint64_t x) { return SplitMix64(x).Next(); }

}  // namespace aeropilot::util
