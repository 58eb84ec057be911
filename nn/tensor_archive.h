// The checkpoint container (docs/checkpoint-format.md): an 8-byte magic
// "APCKPT01", a little-endian uint64 header length, a UTF-8 JSON header, then
// the raw little-endian tensor data. The header carries free-form metadata
// and, per tensor, its name, dtype ("f32" or "f64"), shape and byte offset
// into the data section. Matrices are stored row-major.
//
// Errors: every reader returns absl::InvalidArgumentError (malformed or
// truncated bytes, a tensor missing or of another dtype or shape, a shape
// whose element count overflows, tensors that share bytes),
// absl::ResourceExhaustedError naming the limit of CheckpointLimits that a
// checkpoint exceeds, or the file's errno status, with a message naming the
// tensor, the field, the limit or the path; nothing throws.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include <absl/status/status.h>
#include <absl/status/statusor.h>
#include <nlohmann/json.hpp>

#include "nn/checkpoint_limits.h"
#include "nn/file_bytes.h"
#include "nn/mlp.h"

namespace aeropilot::nn {

inline constexpr char kArchiveMagic[9] = "APCKPT01";
// The container layout's version (header "version"); the contents' version
// is metadata["format_version"] (nn/policy.h).
inline constexpr int kContainerVersion = 1;

class TensorArchive {
 public:
  nlohmann::json& metadata() { return metadata_; }
  const nlohmann::json& metadata() const { return metadata_; }

  // Adding replaces a tensor of the same name.
  void AddF32(const std::string& name, std::vector<int64_t> shape, const float* data);
  void AddF64(const std::string& name, std::vector<int64_t> shape, const double* data);
  void AddMatrix(const std::string& name, const MatrixF& m);  // shape (rows, cols)
  void AddVector(const std::string& name, const VectorF& v);  // shape (n)
  // Adds "<prefix>w<l>" and "<prefix>b<l>" for every layer.
  void AddParameters(const std::string& prefix, const Parameters& p);

  bool Has(const std::string& name) const { return tensors_.count(name) != 0; }
  // The readers fail naming the tensor if it is missing or has another
  // dtype or shape.
  absl::StatusOr<std::vector<float>> F32(const std::string& name,
                                         const std::vector<int64_t>& shape) const;
  absl::StatusOr<std::vector<double>> F64(const std::string& name,
                                          const std::vector<int64_t>& shape) const;
  absl::StatusOr<MatrixF> Matrix(const std::string& name, int64_t rows, int64_t cols) const;
  absl::StatusOr<VectorF> Vector(const std::string& name, int64_t n) const;
  // Reads into `p`, whose shapes must already be set; `p` is unchanged on error.
  absl::Status ReadParameters(const std::string& prefix, Parameters* p) const;
  absl::StatusOr<std::vector<int64_t>> Shape(const std::string& name) const;
  // OK if the tensor exists with this dtype and shape (what a reader checks
  // before it allocates room for it), else the readers' error.
  absl::Status Expect(const std::string& name, const std::string& dtype,
                      const std::vector<int64_t>& shape) const;

  std::string Serialize() const;
  // Fails with the reason on a malformed or truncated buffer, or one over
  // `limits`. Every declared size is checked against the bytes present before
  // anything is allocated for it, and no two tensors may share a byte, so the
  // tensors copied out never exceed the input. The default limits are for a
  // process's own files (the trainer's run state); bytes from elsewhere go
  // through Policy, whose default limits are CheckpointLimits{}.
  static absl::StatusOr<TensorArchive> Parse(std::string_view bytes,
                                             const CheckpointLimits& limits = kOwnFileLimits);

  // Writes atomically: a temporary file beside `path`, fsync, rename.
  absl::Status Save(const std::string& path) const;
  // Parse of a file (a regular file of at most limits.max_bytes); the message
  // starts with the path.
  static absl::StatusOr<TensorArchive> Load(const std::string& path,
                                            const CheckpointLimits& limits = kOwnFileLimits);

 private:
  struct Tensor {
    std::string dtype;
    std::vector<int64_t> shape;
    std::string bytes;
  };
  absl::StatusOr<const Tensor*> Get(const std::string& name, const std::string& dtype,
                                    const std::vector<int64_t>& shape) const;
  nlohmann::json metadata_ = nlohmann::json::object();
  std::map<std::string, Tensor> tensors_;
};

}  // namespace aeropilot::nn
