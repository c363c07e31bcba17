// Which Vulkan device each rank drives (docs/scale-out.md): LIGHTLOC_DEVICE as a comma-separated
// list gives local rank i the i-th entry (cycling), a single value is every rank's, and unset in a
// job with several ranks per host means round-robin over the host's usable devices.
#pragma once

#include "runtime/device_info.h"
#include "runtime/device_requirements.h"

#include <string>
#include <vector>

namespace lightloc::parallel {

// The device selector (index or name, as LIGHTLOC_DEVICE takes) for local rank `local_rank` of
// `local_size` on this host, given the environment's `requested` value and the indices of the
// host's usable devices; "" = the best device (single rank, nothing requested, or none usable:
// device choice then names what each device lacks).
std::string rankDeviceSelector(const std::string& requested, int local_rank, int local_size,
                               const std::vector<uint32_t>& usable);
// The indices of the devices that can run LightLoc-VK (no missing requirement).
std::vector<uint32_t> usableDevices(const std::vector<rt::DeviceDescription>& devices);

}  // namespace lightloc::parallel
