#include "nn/tensor_archive.h"

#include <fcntl.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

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

}  // namespace

absl::StatusOr<TensorArchive> TensorArchive::Parse(std::string_view bytes) {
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
  nlohmann::json header = nlohmann::json::parse(bytes.substr(16, length), nullptr,
                                                /*allow_exceptions=*/false);
  if (header.is_discarded()) return Malformed("header is not JSON");
  if (!header.is_object()) return Malformed("header is not a JSON object");
  const nlohmann::json* format = header.contains("format") ? &header["format"] : nullptr;
  if (!format || !format->is_string() || *format != "aeropilot-checkpoint")
    return Malformed("header.format: expected \"aeropilot-checkpoint\"");
  if (!header.contains("version") || !header["version"].is_number_integer() ||
      header["version"] != kContainerVersion)
    return Malformed("header.version: " +
                     (header.contains("version") ? header["version"].dump() : std::string("missing")) +
                     " is not the supported container version " +
                     std::to_string(kContainerVersion));
  TensorArchive archive;
  if (header.contains("metadata")) {
    if (!header["metadata"].is_object()) return Malformed("header.metadata: not an object");
    archive.metadata_ = header["metadata"];
  }
  if (!header.contains("tensors") || !header["tensors"].is_array())
    return Malformed("header.tensors: missing or not a list");
  const std::string_view data = bytes.substr(16 + length);
  for (size_t i = 0; i < header["tensors"].size(); ++i) {
    const nlohmann::json& entry = header["tensors"][i];
    const std::string where = "header.tensors[" + std::to_string(i) + "]";
    if (!entry.is_object() || !entry.contains("name") || !entry["name"].is_string())
      return Malformed(where + ".name: missing or not a string");
    const std::string name = entry["name"].get<std::string>();
    const std::string tensor = "tensor '" + name + "'";
    Tensor t;
    if (!entry.contains("dtype") || !entry["dtype"].is_string())
      return Malformed(tensor + ": dtype missing or not a string");
    t.dtype = entry["dtype"].get<std::string>();
    int64_t width = 0;
    if (t.dtype == "f32") width = 4;
    else if (t.dtype == "f64") width = 8;
    else return Malformed(tensor + " has dtype " + t.dtype + " (f32 or f64)");
    if (!entry.contains("shape") || !entry["shape"].is_array())
      return Malformed(tensor + ": shape missing or not a list");
    int64_t count = 1;
    for (const auto& d : entry["shape"]) {
      if (!d.is_number_integer() || d.get<int64_t>() < 0)
        return Malformed(tensor + " has a negative or non-integer dim");
      const int64_t dim = d.get<int64_t>();
      if (dim > 0 && count > static_cast<int64_t>(data.size()) / dim)
        return Malformed(tensor + " runs past the end of the data section");
      count *= dim;
      t.shape.push_back(dim);
    }
    if (!entry.contains("offset") || !entry["offset"].is_number_integer())
      return Malformed(tensor + ": offset missing or not an integer");
    const int64_t offset = entry["offset"].get<int64_t>();
    const int64_t size = count * width;
    if (offset < 0 || offset > static_cast<int64_t>(data.size()) ||
        size > static_cast<int64_t>(data.size()) - offset)
      return Malformed(tensor + " runs past the end of the data section (bytes " +
                       std::to_string(offset) + ".." + std::to_string(offset + size) + " of " +
                       std::to_string(data.size()) + ")");
    if (archive.tensors_.count(name)) return Malformed(tensor + " appears twice");
    t.bytes.assign(data.substr(offset, size));
    archive.tensors_[name] = std::move(t);
  }
  return archive;
}

absl::StatusOr<std::string> ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::ErrnoToStatus(errno, "cannot open '" + path + "'");
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) return absl::ErrnoToStatus(errno, "cannot read '" + path + "'");
  return s.str();
}

absl::Status WriteFileAtomically(const std::string& path, std::string_view bytes) {
  const std::string tmp = path + kTemporaryFileSuffix;
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return absl::ErrnoToStatus(errno, "cannot create '" + tmp + "'");
  size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int error = errno;
      ::close(fd);
      return absl::ErrnoToStatus(error, "cannot write '" + tmp + "'");
    }
    written += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const int error = errno;
    ::close(fd);
    return absl::ErrnoToStatus(error, "cannot sync '" + tmp + "'");
  }
  if (::close(fd) != 0) return absl::ErrnoToStatus(errno, "cannot close '" + tmp + "'");
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    return absl::ErrnoToStatus(errno, "cannot rename to '" + path + "'");
  // Make the rename itself durable.
  std::string dir = std::filesystem::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return absl::OkStatus();
}

absl::Status TensorArchive::Save(const std::string& path) const {
  return WriteFileAtomically(path, Serialize());
}

absl::StatusOr<TensorArchive> TensorArchive::Load(const std::string& path) {
  absl::StatusOr<std::string> bytes = ReadFileBytes(path);
  if (!bytes.ok()) return bytes.status();
  absl::StatusOr<TensorArchive> archive = Parse(*bytes);
  if (!archive.ok()) return absl::Status(archive.status().code(), path + ": " + std::string(archive.status().message()));
  return archive;
}

}  // namespace aeropilot::nn
