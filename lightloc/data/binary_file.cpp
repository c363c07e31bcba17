// Whole-file reads and scalar decoding with explicit byte order (PLY may be big-endian).
#include "lightloc/data/binary_file.h"

#include "base/error.h"

#include <bit>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <fstream>

namespace lightloc::data {

static_assert(std::endian::native == std::endian::little, "the binary readers assume a little-endian host");

std::string readFileBytes(const std::filesystem::path& file) {
  if (std::filesystem::is_directory(file)) throw InputError(file.string() + ": is a folder, not a file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string() + ": cannot open file: " + std::strerror(errno));
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(file.string() + ": read error");
  return bytes;
}

bool isSupportedScalar(const ScalarType& type) {
  if (type.kind == 'F') return type.size == 4 || type.size == 8;
  if (type.kind == 'I' || type.kind == 'U') {
    return type.size == 1 || type.size == 2 || type.size == 4 || type.size == 8;
  }
  return false;
}

double decodeScalar(const char* data, const ScalarType& type) {
  unsigned char bytes[8];
  std::memcpy(bytes, data, type.size);
  if (type.big_endian) {
    for (size_t i = 0; i < type.size / 2; ++i) std::swap(bytes[i], bytes[type.size - 1 - i]);
  }
  auto as = [&bytes]<typename T>(T value) {
    std::memcpy(&value, bytes, sizeof(T));
    return static_cast<double>(value);
  };
  switch (type.kind) {
    case 'F': return type.size == 4 ? as(float{}) : as(double{});
    case 'I':
      if (type.size == 1) return as(int8_t{});
      if (type.size == 2) return as(int16_t{});
      if (type.size == 4) return as(int32_t{});
      return as(int64_t{});
    default:
      if (type.size == 1) return as(uint8_t{});
      if (type.size == 2) return as(uint16_t{});
      if (type.size == 4) return as(uint32_t{});
      return as(uint64_t{});
  }
}

}  // namespace lightloc::data
