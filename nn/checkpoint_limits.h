// The bounds a checkpoint must keep to be decoded (docs/limits.md publishes
// them). Decoding checks each one before it allocates what the bound covers,
// so a checkpoint can make the reader hold at most about
//   max_bytes (the input) + max_decoded_bytes (the tensor copies)
//   + 4 x max_parameters (the actor) + the parsed header (<= max_header_bytes
//   of JSON text, a few times that in memory)
// whatever it declares.
//
// A checkpoint over a limit is refused with absl::ResourceExhaustedError
// whose message names the limit ("checkpoint: 40000000 parameters exceed the
// limit of 4194304 (max_parameters)"); a malformed one (shapes that overflow,
// tensors past the end of the data or sharing bytes) with
// absl::InvalidArgumentError.
#pragma once

#include <cstdint>

namespace aeropilot::nn {

struct CheckpointLimits {
  // The whole checkpoint: the file, or the bytes of a request.
  uint64_t max_bytes = uint64_t{16} << 20;
  // The JSON header's text, and how deeply its arrays and objects nest.
  uint64_t max_header_bytes = uint64_t{1} << 20;
  int max_header_depth = 32;
  // Entries in header.tensors.
  uint64_t max_tensors = 1024;
  // The sum of all tensors' data, copied out of the checkpoint.
  uint64_t max_decoded_bytes = uint64_t{16} << 20;
  // Policies only: the widest layer (input, hidden and output sizes) and
  // the actor's weights plus biases.
  int64_t max_layer_width = 4096;
  int64_t max_parameters = int64_t{4} << 20;
};

// What a reader that only opens its own files (the trainer's run state, with
// its replay buffer) accepts: the container rules still hold (tensors inside
// the data and disjoint, counts that do not overflow, header depth), the sizes
// are those of a machine's memory.
inline constexpr CheckpointLimits kOwnFileLimits{
    .max_bytes = uint64_t{1} << 40,
    .max_header_bytes = uint64_t{64} << 20,
    .max_header_depth = 64,
    .max_tensors = uint64_t{1} << 16,
    .max_decoded_bytes = uint64_t{1} << 40,
    .max_layer_width = int64_t{1} << 20,
    .max_parameters = int64_t{1} << 34,
};

}  // namespace aeropilot::nn
