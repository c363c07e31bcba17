// Whole-file reads and typed scalar decoding for the binary point formats (PCD, PLY, .bin).
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>

namespace lightloc::data {

// The bytes of `file`; throws InputError naming the file when it is missing or unreadable.
std::string readFileBytes(const std::filesystem::path& file);

// A scalar's storage: 'F' float, 'I' signed or 'U' unsigned integer, of `size` bytes.
struct ScalarType {
  char kind = 'F';
  size_t size = 4;
  bool big_endian = false;
};

// Decodes one scalar of `type` at `data` (which must hold type.size bytes) as a double.
double decodeScalar(const char* data, const ScalarType& type);

// Whether `type` is one decodeScalar supports (F4, F8, I/U 1, 2, 4, 8).
bool isSupportedScalar(const ScalarType& type);

}  // namespace lightloc::data
