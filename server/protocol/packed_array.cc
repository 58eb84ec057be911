#include "server/protocol/packed_array.h"

namespace aeropilot::protocol {

absl::Status CheckPackedShape(std::string_view field, const std::string& bytes, size_t rows,
                              size_t columns, size_t value_size, const char* type) {
  if (bytes.size() == rows * columns * value_size) return absl::OkStatus();
  std::string m(field);
  m += ": " + std::to_string(bytes.size()) + " bytes is not " + std::to_string(rows) + " rows";
  if (columns != 1) m += " x " + std::to_string(columns) + " columns";
  m += " of ";
  m += type;
  return absl::InvalidArgumentError(m);
}

absl::Status PackedU64Count(std::string_view field, const std::string& bytes, size_t* count) {
  if (bytes.size() % sizeof(uint64_t) != 0) {
    return absl::InvalidArgumentError(std::string(field) + ": " + std::to_string(bytes.size()) +
                                      " bytes is not a whole number of uint64 (8 bytes each)");
  }
  *count = bytes.size() / sizeof(uint64_t);
  return absl::OkStatus();
}

}  // namespace aeropilot::protocol
