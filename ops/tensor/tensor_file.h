// The LightLoc-VK tensor file: named tensors with shape and dtype, a JSON metadata block (config,
// training mean, ...) and a CRC-32 over everything, written to a temporary file and renamed so a
// crash never leaves a corrupt file. Used for module weights and checkpoints (docs/checkpoint.md).
#pragma once

#include "ops/tensor/tensor.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace lightloc::ops {

// One tensor on the host: raw little-endian values of `dtype`, row-major, unpadded.
struct NamedTensor {
  std::string name;
  DType dtype = DType::F32;
  std::vector<uint64_t> shape;
  std::vector<uint8_t> data;

  // Number of elements (product of the shape).
  uint64_t numel() const;
  // The values as floats (dtype must be F32).
  std::vector<float> floats() const;
};

// A whole file: metadata plus tensors, in order.
struct TensorFile {
  nlohmann::json metadata = nlohmann::json::object();
  std::vector<NamedTensor> tensors;

  // The tensor called `name`; throws InputError naming `source` when it is missing.
  const NamedTensor& get(const std::string& name, const std::string& source = "tensor file") const;
};

// Writes `file` atomically (temporary name, fsync, rename).
void writeTensorFile(const std::filesystem::path& path, const TensorFile& file);
// Reads and verifies a tensor file; a truncated, corrupt or foreign file is refused with an
// InputError naming the path and what is wrong.
TensorFile readTensorFile(const std::filesystem::path& path);

// Downloads a device tensor into a NamedTensor with shape {rows, cols}.
NamedTensor toHost(const Tensor& tensor, const std::string& name);
// Uploads a NamedTensor into an existing device tensor of the same shape (errors name both).
void toDevice(const NamedTensor& host, Tensor& tensor, const std::string& source = "tensor file");

// Makes a NamedTensor from floats.
NamedTensor makeNamedTensor(const std::string& name, std::vector<uint64_t> shape, const std::vector<float>& values);

}  // namespace lightloc::ops
