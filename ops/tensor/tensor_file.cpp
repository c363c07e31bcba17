// Tensor file format (version 1), all integers little-endian:
//   "LLVKTNSR" | u32 version | u64 metadata bytes | metadata JSON | u32 tensor count |
//   per tensor: u32 name bytes | name | u32 dtype | u32 ndim | u64 dims[ndim] | u64 data bytes | data |
//   u32 CRC-32 (zlib) of every byte before it.
#include "ops/tensor/tensor_file.h"

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/message_text.h"

#include <zlib.h>

#include <unistd.h>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>

namespace lightloc::ops {

namespace {

constexpr char kMagic[8] = {'L', 'L', 'V', 'K', 'T', 'N', 'S', 'R'};
constexpr uint32_t kVersion = 1;
constexpr uint64_t kMaxTensors = 1u << 20;
static_assert(sizeof(float) == 4);

uint32_t dtypeBytes(DType d) { return d == DType::F32 || d == DType::I32 || d == DType::U32 ? 4 : 0; }

class Writer {
 public:
  template <typename T>
  void put(T v) {
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    bytes.insert(bytes.end(), p, p + sizeof(T));
  }
  void putBytes(const void* p, size_t n) {
    const auto* b = static_cast<const uint8_t*>(p);
    bytes.insert(bytes.end(), b, b + n);
  }
  std::vector<uint8_t> bytes;
};

class Reader {
 public:
  Reader(const std::vector<uint8_t>& b, std::string path) : bytes_(b), path_(std::move(path)) {}
  template <typename T>
  T get(const char* field) {
    T v;
    std::memcpy(&v, take(sizeof(T), field), sizeof(T));
    return v;
  }
  const uint8_t* take(uint64_t n, const char* field) {
    if (n > bytes_.size() - pos_) {
      throw InputError(path_ + ": truncated file: field '" + field + "' needs " + std::to_string(n) +
                       " bytes at offset " + std::to_string(pos_) + ", the file has " + std::to_string(bytes_.size()));
    }
    const uint8_t* p = bytes_.data() + pos_;
    pos_ += n;
    return p;
  }
  size_t pos() const { return pos_; }

 private:
  const std::vector<uint8_t>& bytes_;
  std::string path_;
  size_t pos_ = 0;
};

}  // namespace

uint64_t NamedTensor::numel() const {
  uint64_t n = 1;
  for (uint64_t d : shape) n *= d;
  return n;
}

std::vector<float> NamedTensor::floats() const {
  if (dtype != DType::F32) throw InputError("tensor '" + name + "' is not fp32");
  std::vector<float> v(data.size() / 4);
  if (!v.empty()) std::memcpy(v.data(), data.data(), v.size() * 4);  // an empty tensor's data() may be null
  return v;
}

const NamedTensor& TensorFile::get(const std::string& name, const std::string& source) const {
  for (const auto& t : tensors) {
    if (t.name == name) return t;
  }
  throw InputError(source + ": missing tensor '" + name + "'");
}

void writeTensorFile(const std::filesystem::path& path, const TensorFile& file) {
  Writer w;
  w.putBytes(kMagic, sizeof(kMagic));
  w.put<uint32_t>(kVersion);
  const std::string meta = file.metadata.dump();
  w.put<uint64_t>(meta.size());
  w.putBytes(meta.data(), meta.size());
  w.put<uint32_t>(static_cast<uint32_t>(file.tensors.size()));
  for (const auto& t : file.tensors) {
    if (t.data.size() != t.numel() * dtypeBytes(t.dtype)) {
      throw Error("tensor '" + t.name + "': data size does not match its shape");
    }
    w.put<uint32_t>(static_cast<uint32_t>(t.name.size()));
    w.putBytes(t.name.data(), t.name.size());
    w.put<uint32_t>(static_cast<uint32_t>(t.dtype));
    w.put<uint32_t>(static_cast<uint32_t>(t.shape.size()));
    for (uint64_t d : t.shape) w.put<uint64_t>(d);
    w.put<uint64_t>(t.data.size());
    w.putBytes(t.data.data(), t.data.size());
  }
  w.put<uint32_t>(static_cast<uint32_t>(crc32(0L, w.bytes.data(), static_cast<uInt>(w.bytes.size()))));

  writeFileAtomically(path, std::string_view(reinterpret_cast<const char*>(w.bytes.data()), w.bytes.size()));
}

TensorFile readTensorFile(const std::filesystem::path& path) {
  const std::string p = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(p + ": cannot open");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), {});
  if (bytes.size() < sizeof(kMagic) || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    throw InputError(p + ": not a LightLoc-VK tensor file (bad magic)");
  }
  if (bytes.size() < sizeof(kMagic) + 4 + 4) throw InputError(p + ": truncated file");
  uint32_t stored_crc;
  std::memcpy(&stored_crc, bytes.data() + bytes.size() - 4, 4);
  const uint32_t crc = static_cast<uint32_t>(crc32(0L, bytes.data(), static_cast<uInt>(bytes.size() - 4)));

  Reader r(bytes, p);
  r.take(sizeof(kMagic), "magic");
  const uint32_t version = r.get<uint32_t>("version");
  if (version != kVersion) {
    throw InputError(p + ": tensor file version " + std::to_string(version) + " is not supported (expected " +
                     std::to_string(kVersion) + ")");
  }
  if (crc != stored_crc) throw InputError(p + ": checksum mismatch: the file is corrupt or truncated");
  TensorFile file;
  const uint64_t meta_bytes = r.get<uint64_t>("metadata size");
  const uint8_t* meta = r.take(meta_bytes, "metadata");
  try {
    file.metadata = nlohmann::json::parse(meta, meta + meta_bytes);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(p + ": metadata is not valid JSON: " + e.what());
  }
  const uint32_t count = r.get<uint32_t>("tensor count");
  if (count > kMaxTensors) throw InputError(p + ": absurd tensor count " + std::to_string(count));
  for (uint32_t i = 0; i < count; ++i) {
    NamedTensor t;
    const uint32_t name_bytes = r.get<uint32_t>("tensor name size");
    const uint8_t* name = r.take(name_bytes, "tensor name");
    t.name.assign(reinterpret_cast<const char*>(name), name_bytes);
    const uint32_t dtype = r.get<uint32_t>("dtype");
    if (dtype > static_cast<uint32_t>(DType::U32))
      throw InputError(p + ": tensor " + quoteForMessage(t.name, 60) + ": unknown dtype");
    t.dtype = static_cast<DType>(dtype);
    const uint32_t ndim = r.get<uint32_t>("ndim");
    if (ndim > 8)
      throw InputError(p + ": tensor " + quoteForMessage(t.name, 60) + ": absurd rank " + std::to_string(ndim));
    uint64_t numel = 1;
    for (uint32_t d = 0; d < ndim; ++d) {
      t.shape.push_back(r.get<uint64_t>("shape"));
      // A wrapping product (2^63 x 2 = "0 elements") would pass the size check below with no data.
      if (__builtin_mul_overflow(numel, t.shape.back(), &numel)) {
        throw InputError(p + ": tensor " + quoteForMessage(t.name, 60) + ": shape has more than 2^64 elements");
      }
    }
    const uint64_t data_bytes = r.get<uint64_t>("data size");
    // Divided, not multiplied: numel * 4 may wrap too.
    const uint32_t element_bytes = dtypeBytes(t.dtype);
    if (data_bytes % element_bytes != 0 || data_bytes / element_bytes != numel) {
      throw InputError(p + ": tensor " + quoteForMessage(t.name, 60) + ": data size does not match its shape");
    }
    const uint8_t* data = r.take(data_bytes, "tensor data");
    t.data.assign(data, data + data_bytes);
    file.tensors.push_back(std::move(t));
  }
  if (r.pos() != bytes.size() - 4) throw InputError(p + ": trailing bytes after the last tensor");
  return file;
}

NamedTensor toHost(const Tensor& tensor, const std::string& name) {
  NamedTensor t;
  t.name = name;
  t.dtype = tensor.dtype();
  t.shape = {tensor.rows(), tensor.cols()};
  t.data.resize(tensor.numel() * 4);
  if (tensor.dtype() == DType::F32) {
    auto v = tensor.download();
    std::memcpy(t.data.data(), v.data(), t.data.size());
  } else {
    auto v = tensor.downloadInts();
    std::memcpy(t.data.data(), v.data(), t.data.size());
  }
  return t;
}

void toDevice(const NamedTensor& host, Tensor& tensor, const std::string& source) {
  const uint64_t rows = host.shape.size() == 2 ? host.shape[0] : 1;
  const uint64_t cols = host.shape.empty() ? 1 : host.shape.back();
  if (host.numel() != tensor.numel() || rows != tensor.rows() || cols != tensor.cols() ||
      host.dtype != tensor.dtype()) {
    std::string shape;
    for (uint64_t d : host.shape) shape += (shape.empty() ? "" : " x ") + std::to_string(d);
    throw InputError(source + ": tensor " + quoteForMessage(host.name, 60) + " has shape " + shape + ", expected " +
                     std::to_string(tensor.rows()) + " x " + std::to_string(tensor.cols()) + " for '" + tensor.name() +
                     "'");
  }
  if (host.dtype == DType::F32) {
    tensor.upload(host.floats());
  } else {
    std::vector<int32_t> v(host.numel());
    std::memcpy(v.data(), host.data.data(), host.data.size());
    tensor.uploadInts(v);
  }
}

NamedTensor makeNamedTensor(const std::string& name, std::vector<uint64_t> shape, const std::vector<float>& values) {
  NamedTensor t;
  t.name = name;
  t.shape = std::move(shape);
  if (t.numel() != values.size()) throw Error("makeNamedTensor '" + name + "': shape does not match the values");
  t.data.resize(values.size() * 4);
  std::memcpy(t.data.data(), values.data(), t.data.size());
  return t;
}

}  // namespace lightloc::ops
