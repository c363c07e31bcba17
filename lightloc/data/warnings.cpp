// Warning sink shared by all readers; guarded so concurrent loadPoints() calls can warn.
#include "lightloc/data/warnings.h"

#include <cstdio>
#include <mutex>

namespace lightloc::data {

namespace {

std::mutex& handlerMutex() {
  static std::mutex mutex;
  return mutex;
}

WarningHandler& currentHandler() {
  static WarningHandler handler;
  return handler;
}

}  // namespace

WarningHandler setWarningHandler(WarningHandler handler) {
  std::lock_guard lock(handlerMutex());
  WarningHandler previous = std::move(currentHandler());
  currentHandler() = std::move(handler);
  return previous;
}

void warn(const std::string& message) {
  std::lock_guard lock(handlerMutex());
  if (currentHandler()) {
    currentHandler()(message);
  } else {
    std::fprintf(stderr, "lightloc: warning: %s\n", message.c_str());
  }
}

}  // namespace lightloc::data
