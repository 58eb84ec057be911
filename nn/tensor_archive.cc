#include "nn/tensor_archive.h"

#include "nn/brief_text.h"

#include <algorithm>
#include <bit>
#include <climits>
#include <cstring>

namespace aeropilot::nn {

static_assert(std::endian::native == std::endian::little, "the archive assumes little-endian");

namespace {

int64_t Count(const std::vector<int64_t>& shape) {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

std::string ShapeText(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? "," : "") + std::to_string(shape[i]);
  return s + "]";
}

}  // namespace

void TensorArchive::AddF32(const std::string& name, std::vector<int64_t> shape, const float* data) {
  Tensor t{"f32", std::move(shape), {}};
  t.bytes.assign(reinterpret_cast<const char*>(data), Count(t.shape) * sizeof(float));
  tensors_[name] = std::move(t);
}

void TensorArchive::AddF64(const std::string& name, std::vector<int64_t> shape, const double* data) {
  Tensor t{"f64", std::move(shape), {}};
  t.bytes.assign(reinterpret_cast<const char*>(data), Count(t.shape) * sizeof(double));
  tensors_[name] = std::move(t);
}

void TensorArchive::AddMatrix(const std::string& name, const MatrixF& m) {
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> row_major = m;
  AddF32(name, {m.rows(), m.cols()}, row_major.data());
}

void TensorArchive::AddVector(const std::string& name, const VectorF& v) {
  AddF32(name, {v.size()}, v.data());
}

void TensorArchive::AddParameters(const std::string& prefix, const Parameters& p) {
  for (size_t l = 0; l < p.weights.size(); ++l) {
    AddMatrix(prefix + "w" + std::to_string(l), p.weights[l]);
    AddVector(prefix + "b" + std::to_string(l), p.biases[l]);
  }
}

absl::StatusOr<const TensorArchive::Tensor*> TensorArchive::Get(
    const std::string& name, const std::string& dtype, const std::vector<int64_t>& shape) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) return absl::InvalidArgumentError("checkpoint: tensor '" + name + "' is missing");
  if (it->second.dtype != dtype)
    return absl::InvalidArgumentError("checkpoint: tensor '" + name + "' is " + it->second.dtype +
                                      ", expected " + dtype);
  if (it->second.shape != shape)
    return absl::InvalidArgumentError("checkpoint: tensor '" + name + "' has shape " +
                                      ShapeText(it->second.shape) + ", expected " + ShapeText(shape));
  return &it->second;
}

absl::Status TensorArchive::Expect(const std::string& name, const std::string& dtype,
                                  const std::vector<int64_t>& shape) const {
  return Get(name, dtype, shape).status();
}

absl::StatusOr<std::vector<int64_t>> TensorArchive::Shape(const std::string& name) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) return absl::InvalidArgumentError("checkpoint: tensor '" + name + "' is missing");
  return it->second.shape;
}

absl::StatusOr<std::vector<float>> TensorArchive::F32(const std::string& name,
                                                      const std::vector<int64_t>& shape) const {
  absl::StatusOr<const Tensor*> t = Get(name, "f32", shape);
  if (!t.ok()) return t.status();
  std::vector<float> out(Count(shape));
  std::memcpy(out.data(), (*t)->bytes.data(), (*t)->bytes.size());
  return out;
}

absl::StatusOr<std::vector<double>> TensorArchive::F64(const std::string& name,
                                                       const std::vector<int64_t>& shape) const {
  absl::StatusOr<const Tensor*> t = Get(name, "f64", shape);
  if (!t.ok()) return t.status();
  std::vector<double> out(Count(shape));
  std::memcpy(out.data(), (*t)->bytes.data(), (*t)->bytes.size());
  return out;
}

absl::StatusOr<MatrixF> TensorArchive::Matrix(const std::string& name, int64_t rows,
                                              int64_t cols) const {
  absl::StatusOr<std::vector<float>> data = F32(name, {rows, cols});
  if (!data.ok()) return data.status();
  return MatrixF(Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      data->data(), rows, cols));
}

absl::StatusOr<VectorF> TensorArchive::Vector(const std::string& name, int64_t n) const {
  absl::StatusOr<std::vector<float>> data = F32(name, {n});
  if (!data.ok()) return data.status();
  return VectorF(Eigen::Map<VectorF>(data->data(), n));
}

absl::Status TensorArchive::ReadParameters(const std::string& prefix, Parameters* p) const {
  Parameters read = *p;
  for (size_t l = 0; l < read.weights.size(); ++l) {
    absl::StatusOr<MatrixF> w = Matrix(prefix + "w" + std::to_string(l), read.weights[l].rows(),
                                       read.weights[l].cols());
    if (!w.ok()) return w.status();
    absl::StatusOr<VectorF> b = Vector(prefix + "b" + std::to_string(l), read.biases[l].size());
    if (!b.ok()) return b.status();
    read.weights[l] = *std::move(w);
    read.biases[l] = *std::move(b);
  }
  *p = std::move(read);
  return absl::OkStatus();
}

std::string TensorArchive::Serialize() const {
  nlohmann::json header;
  header["format"] = "aeropilot-checkpoint";
  header["version"] = kContainerVersion;
  header["metadata"] = metadata_;
  header["tensors"] = nlohmann::json::array();
  int64_t offset = 0;
  for (const auto& [name, t] : tensors_) {
    header["tensors"].push_back(
        {{"name", name}, {"dtype", t.dtype}, {"shape", t.shape}, {"offset", offset}});
    offset += static_cast<int64_t>(t.bytes.size());
  }
  const std::string text = header.dump();
  std::string out(kArchiveMagic, 8);
  const uint64_t length = text.size();
  out.append(reinterpret_cast<const char*>(&length), sizeof(length));
  out += text;
  for (const auto& [name, t] : tensors_) out += t.bytes;
  return out;
}

namespace {

absl::Status Malformed(const std::string& what) {
  return absl::InvalidArgumentError("checkpoint: " + what);
}

// `value` (bytes, tensors, parameters) over the limit called `name`.
absl::Status OverLimit(const std::string& what, uint64_t value, uint64_t limit,
                       const char* name) {
  return absl::ResourceExhaustedError("checkpoint: " + what + " " + std::to_string(value) +
                                      " exceeds the limit of " + std::to_string(limit) + " (" +
                                      name + ")");
}

std::string Quoted(std::string_view text) { return "'" + BriefText(text) + "'"; }

// The deepest nesting of arrays and objects in JSON text (strings skipped),
// so a header of "[[[[..." is refused before the recursive parse sees it.
int NestingDepth(std::string_view json) {
  int depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (const char c : json) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

}  // namespace

absl::StatusOr<TensorArchive> TensorArchive::Parse(std::string_view bytes,
                                                   const CheckpointLimits& limits) {
  if (bytes.size() > limits.max_bytes)
    return OverLimit("size", bytes.size(), limits.max_bytes, "max_bytes");
  if (bytes.size() < 8 || bytes.substr(0, 8) != std::string_view(kArchiveMagic, 8))
    return Malformed("not an aeropilot checkpoint (bad magic)");
  if (bytes.size() < 16)
    return Malformed("truncated header (" + std::to_string(bytes.size()) +
                     " bytes, the header length alone needs 16)");
  uint64_t length = 0;
  std::memcpy(&length, bytes.data() + 8, sizeof(length));
  if (length > bytes.size() - 16)
    return Malformed("truncated header (the header is " + std::to_string(length) + " bytes, " +
                     std::to_string(bytes.size() - 16) + " follow)");
  if (length > limits.max_header_bytes)
    return OverLimit("header of", length, limits.max_header_bytes, "max_header_bytes");
  const std::string_view header_text = bytes.substr(16, length);
  if (const int depth = NestingDepth(header_text); depth > limits.max_header_depth)
    return OverLimit("header nesting depth", depth, limits.max_header_depth, "max_header_depth");
  nlohmann::json header = nlohmann::json::parse(header_text, nullptr, /*allow_exceptions=*/false);
  if (header.is_discarded()) return Malformed("header is not JSON");
  if (!header.is_object()) return Malformed("header is not a JSON object");
  const nlohmann::json* format = header.contains("format") ? &header["format"] : nullptr;
  if (!format || !format->is_string() || *format != "aeropilot-checkpoint")
    return Malformed("header.format: expected \"aeropilot-checkpoint\"");
  if (!header.contains("version") || !header["version"].is_number_integer() ||
      header["version"] != kContainerVersion)
    return Malformed("header.version: " +
                     (header.contains("version") ? BriefJson(header["version"])
                                                 : std::string("missing")) +
                     " is not the supported container version " +
                     std::to_string(kContainerVersion));
  TensorArchive archive;
  if (header.contains("metadata")) {
    if (!header["metadata"].is_object()) return Malformed("header.metadata: not an object");
    archive.metadata_ = std::move(header["metadata"]);
  }
  if (!header.contains("tensors") || !header["tensors"].is_array())
    return Malformed("header.tensors: missing or not a list");
  const nlohmann::json& entries = header["tensors"];
  if (entries.size() > limits.max_tensors)
    return OverLimit("tensor count", entries.size(), limits.max_tensors, "max_tensors");
  const std::string_view data = bytes.substr(16 + length);
  const uint64_t data_size = data.size();

  // Pass 1: every entry's name, dtype, shape and byte range, checked against
  // the data present, without copying anything.
  struct Entry {
    std::string name;
    Tensor tensor;
    uint64_t offset = 0, size = 0;
  };
  std::vector<Entry> parsed;
  parsed.reserve(entries.size());
  uint64_t decoded = 0;
  for (size_t i = 0; i < entries.size(); ++i) {
    const nlohmann::json& entry = entries[i];
    const std::string where = "header.tensors[" + std::to_string(i) + "]";
    if (!entry.is_object() || !entry.contains("name") || !entry["name"].is_string())
      return Malformed(where + ".name: missing or not a string");
    Entry e;
    e.name = entry["name"].get<std::string>();
    const std::string tensor = "tensor " + Quoted(e.name);
    if (!entry.contains("dtype") || !entry["dtype"].is_string())
      return Malformed(tensor + ": dtype missing or not a string");
    e.tensor.dtype = entry["dtype"].get<std::string>();
    uint64_t width = 0;
    if (e.tensor.dtype == "f32") width = 4;
    else if (e.tensor.dtype == "f64") width = 8;
    else return Malformed(tensor + " has dtype " + BriefText(e.tensor.dtype) + " (f32 or f64)");
    if (!entry.contains("shape") || !entry["shape"].is_array())
      return Malformed(tensor + ": shape missing or not a list");
    if (entry["shape"].size() > 8) return Malformed(tensor + " has more than 8 dimensions");
    uint64_t count = 1;
    bool overflow = false;
    for (const auto& d : entry["shape"]) {
      if (!d.is_number_integer() || (d.is_number_unsigned() && d.get<uint64_t>() > INT64_MAX) ||
          d.get<int64_t>() < 0)
        return Malformed(tensor + " has a negative or non-integer dim, or one beyond int64");
      const int64_t dim = d.get<int64_t>();
      overflow = overflow || __builtin_mul_overflow(count, static_cast<uint64_t>(dim), &count);
      e.tensor.shape.push_back(dim);
    }
    if (overflow || __builtin_mul_overflow(count, width, &e.size))
      return Malformed(tensor + " has shape " + ShapeText(e.tensor.shape) +
                       ", whose byte count overflows 64 bits");
    if (!entry.contains("offset") || !entry["offset"].is_number_integer() ||
        (entry["offset"].is_number_unsigned() && entry["offset"].get<uint64_t>() > INT64_MAX) ||
        entry["offset"].get<int64_t>() < 0)
      return Malformed(tensor + ": offset missing, negative or not an integer");
    e.offset = entry["offset"].get<uint64_t>();
    if (e.offset > data_size || e.size > data_size - e.offset)
      return Malformed(tensor + " runs past the end of the data section (shape " +
                       ShapeText(e.tensor.shape) + ": " + std::to_string(e.size) +
                       " bytes at offset " + std::to_string(e.offset) + "; the section holds " +
                       std::to_string(data_size) + ")");
    decoded += e.size;  // <= data_size per entry and at most max_tensors entries: no overflow
    parsed.push_back(std::move(e));
  }

  // Pass 2: no two tensors share a byte (aliases would let a small input be
  // copied many times over), and no name twice.
  std::vector<const Entry*> by_offset;
  for (const Entry& e : parsed)
    if (e.size > 0) by_offset.push_back(&e);
  std::sort(by_offset.begin(), by_offset.end(),
            [](const Entry* a, const Entry* b) { return a->offset < b->offset; });
  for (size_t i = 1; i < by_offset.size(); ++i) {
    const Entry& prev = *by_offset[i - 1];
    if (by_offset[i]->offset < prev.offset + prev.size)
      return Malformed("tensors " + Quoted(prev.name) + " and " + Quoted(by_offset[i]->name) +
                       " overlap in the data section (bytes from " +
                       std::to_string(by_offset[i]->offset) + "); tensors may not share bytes");
  }
  if (decoded > limits.max_decoded_bytes)
    return OverLimit("tensor data of", decoded, limits.max_decoded_bytes, "max_decoded_bytes");
  for (Entry& e : parsed) {
    if (archive.tensors_.count(e.name)) return Malformed("tensor " + Quoted(e.name) + " appears twice");
    e.tensor.bytes.assign(data.substr(e.offset, e.size));
    archive.tensors_[e.name] = std::move(e.tensor);
  }
  return archive;
}

absl::Status TensorArchive::Save(const std::string& path) const {
  return WriteFileAtomically(path, Serialize());
}

absl::StatusOr<TensorArchive> TensorArchive::Load(const std::string& path,
                                                  const CheckpointLimits& limits) {
  absl::StatusOr<std::string> bytes = ReadFileBytes(path, limits.max_bytes);
  if (!bytes.ok()) return bytes.status();
  absl::StatusOr<TensorArchive> archive = Parse(*bytes, limits);
  if (!archive.ok()) return absl::Status(archive.status().code(), path + ": " + std::string(archive.status().message()));
  return archive;
}

}  // namespace aeropilot::nn
