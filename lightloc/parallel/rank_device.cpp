// Device choice per rank.
#include "lightloc/parallel/rank_device.h"

#include <sstream>

namespace lightloc::parallel {

std::vector<uint32_t> usableDevices(const std::vector<rt::DeviceDescription>& devices) {
  std::vector<uint32_t> usable;
  for (const rt::DeviceDescription& d : devices) {
    if (rt::missingRequirements(d).empty()) usable.push_back(d.index);
  }
  return usable;
}

std::string rankDeviceSelector(const std::string& requested, int local_rank, int local_size,
                               const std::vector<uint32_t>& usable) {
  if (requested.find(',') != std::string::npos) {
    std::vector<std::string> entries;
    std::stringstream in(requested);
    std::string item;
    while (std::getline(in, item, ',')) {
      if (!item.empty()) entries.push_back(item);
    }
    if (entries.empty()) return "";
    return entries[static_cast<size_t>(local_rank) % entries.size()];
  }
  if (!requested.empty() || local_size <= 1) return requested;
  if (usable.empty()) return "";
  return std::to_string(usable[static_cast<size_t>(local_rank) % usable.size()]);
}

}  // namespace lightloc::parallel
