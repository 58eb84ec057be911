#include "nn/tensor_archive.h"

#include <fcntl.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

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

const TensorArchive::Tensor& TensorArchive::Get(const std::string& name, const std::string& dtype,
                                                const std::vector<int64_t>& shape) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) throw std::runtime_error("checkpoint: tensor '" + name + "' is missing");
  if (it->second.dtype != dtype)
    throw std::runtime_error("checkpoint: tensor '" + name + "' is " + it->second.dtype +
                             ", expected " + dtype);
  if (it->second.shape != shape)
    throw std::runtime_error("checkpoint: tensor '" + name + "' has shape " +
                             ShapeText(it->second.shape) + ", expected " + ShapeText(shape));
  return it->second;
}

std::vector<int64_t> TensorArchive::Shape(const std::string& name) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) throw std::runtime_error("checkpoint: tensor '" + name + "' is missing");
  return it->second.shape;
}

std::vector<float> TensorArchive::F32(const std::string& name,
                                      const std::vector<int64_t>& shape) const {
  const Tensor& t = Get(name, "f32", shape);
  std::vector<float> out(Count(shape));
  std::memcpy(out.data(), t.bytes.data(), t.bytes.size());
  return out;
}

std::vector<double> TensorArchive::F64(const std::string& name,
                                       const std::vector<int64_t>& shape) const {
  const Tensor& t = Get(name, "f64", shape);
  std::vector<double> out(Count(shape));
  std::memcpy(out.data(), t.bytes.data(), t.bytes.size());
  return out;
}

MatrixF TensorArchive::Matrix(const std::string& name, int64_t rows, int64_t cols) const {
  std::vector<float> data = F32(name, {rows, cols});
  return Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      data.data(), rows, cols);
}

VectorF TensorArchive::Vector(const std::string& name, int64_t n) const {
  std::vector<float> data = F32(name, {n});
  return Eigen::Map<VectorF>(data.data(), n);
}

void TensorArchive::ReadParameters(const std::string& prefix, Parameters* p) const {
  for (size_t l = 0; l < p->weights.size(); ++l) {
    auto& w = p->weights[l];
    w = Matrix(prefix + "w" + std::to_string(l), w.rows(), w.cols());
    p->biases[l] = Vector(prefix + "b" + std::to_string(l), p->biases[l].size());
  }
}

std::string TensorArchive::Serialize() const {
  nlohmann::json header;
  header["format"] = "aeropilot-checkpoint";
  header["version"] = 1;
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

TensorArchive TensorArchive::Parse(std::string_view bytes) {
  if (bytes.size() < 16 || bytes.substr(0, 8) != std::string_view(kArchiveMagic, 8))
    throw std::runtime_error("checkpoint: not an aeropilot checkpoint (bad magic)");
  uint64_t length = 0;
  std::memcpy(&length, bytes.data() + 8, sizeof(length));
  if (length > bytes.size() - 16) throw std::runtime_error("checkpoint: truncated header");
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(bytes.substr(16, length));
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("checkpoint: header is not JSON: ") + e.what());
  }
  if (header.value("format", "") != "aeropilot-checkpoint" || header.value("version", 0) != 1)
    throw std::runtime_error("checkpoint: unsupported format or version");
  TensorArchive archive;
  archive.metadata_ = header.value("metadata", nlohmann::json::object());
  const std::string_view data = bytes.substr(16 + length);
  try {
    for (const auto& entry : header.at("tensors")) {
      Tensor t;
      const std::string name = entry.at("name").get<std::string>();
      t.dtype = entry.at("dtype").get<std::string>();
      t.shape = entry.at("shape").get<std::vector<int64_t>>();
      const int64_t offset = entry.at("offset").get<int64_t>();
      int64_t width = 0;
      if (t.dtype == "f32") width = 4;
      else if (t.dtype == "f64") width = 8;
      else throw std::runtime_error("checkpoint: tensor '" + name + "' has dtype " + t.dtype);
      for (int64_t d : t.shape)
        if (d < 0) throw std::runtime_error("checkpoint: tensor '" + name + "' has a negative dim");
      const int64_t size = Count(t.shape) * width;
      if (offset < 0 || offset + size > static_cast<int64_t>(data.size()))
        throw std::runtime_error("checkpoint: tensor '" + name + "' runs past the end");
      t.bytes.assign(data.substr(offset, size));
      archive.tensors_[name] = std::move(t);
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(std::string("checkpoint: bad tensor table: ") + e.what());
  }
  return archive;
}

std::string ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open '" + path + "': " + std::strerror(errno));
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void WriteFileAtomically(const std::string& path, std::string_view bytes) {
  const std::string tmp = path + kTemporaryFileSuffix;
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) throw std::runtime_error("cannot create '" + tmp + "': " + std::strerror(errno));
  size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string why = std::strerror(errno);
      ::close(fd);
      throw std::runtime_error("cannot write '" + tmp + "': " + why);
    }
    written += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0)
    throw std::runtime_error("cannot sync '" + tmp + "': " + std::strerror(errno));
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw std::runtime_error("cannot rename to '" + path + "': " + std::strerror(errno));
  // Make the rename itself durable.
  std::string dir = std::filesystem::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

void TensorArchive::Save(const std::string& path) const { WriteFileAtomically(path, Serialize()); }

TensorArchive TensorArchive::Load(const std::string& path) { return Parse(ReadFileBytes(path)); }

}  // namespace aeropilot::nn
