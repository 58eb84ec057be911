// The packed arrays of the columnar batches (env.proto, "Columnar batches"):
// a bytes field holding rows of little-endian uint64, float64 or uint8
// values, row-major. Reads and writes go through memcpy, so a field's buffer
// need not be aligned.
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "absl/status/status.h"

namespace aeropilot::protocol {

static_assert(std::endian::native == std::endian::little,
              "the packed arrays are little-endian and copied as they are");

// OK if `bytes` holds exactly rows x columns values of `value_size` bytes,
// else INVALID_ARGUMENT "<field>: 24 bytes is not 3 rows x 4 columns of
// float64" (columns 1: "... is not 3 rows of uint64"). `type` names the
// value type in the message.
absl::Status CheckPackedShape(std::string_view field, const std::string& bytes, size_t rows,
                              size_t columns, size_t value_size, const char* type);

// The number of whole uint64 values in `bytes`, or INVALID_ARGUMENT
// "<field>: 20 bytes is not a whole number of uint64 (8 bytes each)".
absl::Status PackedU64Count(std::string_view field, const std::string& bytes, size_t* count);

// Value `index` of a packed array (the caller checked the shape).
template <class T>
T LoadPacked(const std::string& bytes, size_t index) {
  T v;
  std::memcpy(&v, bytes.data() + index * sizeof(T), sizeof(T));
  return v;
}

// Writes `count` values at value offset `index` of `out` (already sized).
template <class T>
void StorePacked(char* out, size_t index, const T* values, size_t count = 1) {
  std::memcpy(out + index * sizeof(T), values, count * sizeof(T));
}

}  // namespace aeropilot::protocol
