// The checkpoint container (docs/checkpoint-format.md): an 8-byte magic
// "APCKPT01", a little-endian uint64 header length, a UTF-8 JSON header, then
// the raw little-endian tensor data. The header carries free-form metadata
// and, per tensor, its name, dtype ("f32" or "f64"), shape and byte offset
// into the data section. Matrices are stored row-major.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "nn/mlp.h"

namespace aeropilot::nn {

inline constexpr char kArchiveMagic[9] = "APCKPT01";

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
  // The readers throw std::runtime_error naming the tensor if it is missing
  // or has another dtype or shape.
  std::vector<float> F32(const std::string& name, const std::vector<int64_t>& shape) const;
  std::vector<double> F64(const std::string& name, const std::vector<int64_t>& shape) const;
  MatrixF Matrix(const std::string& name, int64_t rows, int64_t cols) const;
  VectorF Vector(const std::string& name, int64_t n) const;
  // Reads into `p`, whose shapes must already be set.
  void ReadParameters(const std::string& prefix, Parameters* p) const;
  std::vector<int64_t> Shape(const std::string& name) const;

  std::string Serialize() const;
  // Throws std::runtime_error with the reason on a malformed buffer.
  static TensorArchive Parse(std::string_view bytes);

  // Writes atomically: a temporary file beside `path`, fsync, rename.
  void Save(const std::string& path) const;
  static TensorArchive Load(const std::string& path);

 private:
  struct Tensor {
    std::string dtype;
    std::vector<int64_t> shape;
    std::string bytes;
  };
  const Tensor& Get(const std::string& name, const std::string& dtype,
                    const std::vector<int64_t>& shape) const;
  nlohmann::json metadata_ = nlohmann::json::object();
  std::map<std::string, Tensor> tensors_;
};

// Reads a whole file; throws std::runtime_error naming the path on failure.
std::string ReadFileBytes(const std::string& path);
// What WriteFileAtomically appends to `path` for its temporary file; one left
// behind is a write a crash interrupted, safe to delete.
inline constexpr char kTemporaryFileSuffix[] = ".tmp";
// tmp file + fsync + rename + fsync of the directory; throws on failure.
void WriteFileAtomically(const std::string& path, std::string_view bytes);

}  // namespace aeropilot::nn
