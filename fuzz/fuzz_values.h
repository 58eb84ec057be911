// Doubles for fuzz targets that reach the interesting places often: raw bit
// patterns (NaN, infinities, subnormals, anything), values near the bounds of
// an option, and ordinary in-range values.
#pragma once

#include <fuzzer/FuzzedDataProvider.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace aeropilot::fuzz {

inline double ConsumeDouble(FuzzedDataProvider& data, double low, double high) {
  switch (data.ConsumeIntegralInRange<int>(0, 3)) {
    case 0: {  // any bit pattern
      const uint64_t bits = data.ConsumeIntegral<uint64_t>();
      double v;
      std::memcpy(&v, &bits, sizeof v);
      return v;
    }
    case 1: {  // specials and edges
      const double specials[] = {std::numeric_limits<double>::quiet_NaN(),
                                 std::numeric_limits<double>::infinity(),
                                 -std::numeric_limits<double>::infinity(),
                                 std::numeric_limits<double>::max(),
                                 std::numeric_limits<double>::lowest(),
                                 std::numeric_limits<double>::denorm_min(),
                                 0.0,
                                 -0.0,
                                 low,
                                 high,
                                 std::nextafter(low, -INFINITY),
                                 std::nextafter(high, INFINITY)};
      return specials[data.ConsumeIntegralInRange<size_t>(0, std::size(specials) - 1)];
    }
    default:
      return data.ConsumeFloatingPointInRange<double>(low, high);
  }
}

}  // namespace aeropilot::fuzz
