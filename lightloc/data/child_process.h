// Runs a piece of work in a forked child process, for libraries that may crash on a corrupt input
// (libhdf5 1.10.8 SEGVs on some corrupt group heaps): a crash there ends the child, not the caller.
#pragma once

#include "base/error.h"

#include <chrono>
#include <functional>
#include <string>

namespace lightloc::data {

// The child died (signal, abnormal exit, timeout, broken reply) before it could report a result;
// what() describes how, e.g. "was killed by signal 11 (Segmentation fault)".
class ChildProcessFailure : public Error {
 public:
  explicit ChildProcessFailure(const std::string& how) : Error(how) {}
};

// Runs `work` in a forked child and returns the bytes it returned. An InputError or other exception
// thrown in the child is rethrown here (as InputError or Error, with its message); a child that dies
// or runs past `timeout` (then killed) gives ChildProcessFailure. The child only runs `work` and
// leaves by _exit, so it runs no destructor or atexit handler of the caller's state; `work` must not
// take a lock that another thread of the caller may hold (only the forking thread exists there).
std::string runInChildProcess(const std::function<std::string()>& work, std::chrono::milliseconds timeout);

}  // namespace lightloc::data
