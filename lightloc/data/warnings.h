// Where the data layer sends warnings (dropped non-finite points, dropped unposed frames).
// Default: one line on stderr. Applications may redirect them, e.g. into their own log.
#pragma once

#include <functional>
#include <string>

namespace lightloc::data {

using WarningHandler = std::function<void(const std::string& message)>;

// Installs `handler` for all later warnings (thread-safe) and returns the previous one; null restores stderr.
WarningHandler setWarningHandler(WarningHandler handler);

// Reports one warning through the current handler; safe to call from several threads.
void warn(const std::string& message);

}  // namespace lightloc::data
