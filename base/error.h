// Error types shared by every layer. Header only depends on the standard library so that
// code far from Vulkan (dataset readers, solvers) reports errors the same way.
#pragma once

#include <stdexcept>
#include <string>

namespace lightloc {

// Every failure LightLoc-VK reports is an Error; what() names the file, field or tensor involved.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// Bad user input: a file, field or value that cannot be used. The CLI maps it to exit code 2.
class InputError : public Error {
 public:
  explicit InputError(const std::string& message) : Error(message) {}
};

// The device is lost or out of memory, or a Vulkan call failed. The CLI maps it to exit code 3.
class DeviceError : public Error {
 public:
  explicit DeviceError(const std::string& message) : Error(message) {}
};

}  // namespace lightloc
