// `lightloc devices`: lists every Vulkan device with its type, driver, subgroup size, the limits
// LightLoc-VK enforces, whether it can run LightLoc-VK (and what it lacks), and marks the one
// LIGHTLOC_DEVICE selects.
#include "runtime/device_info.h"
#include "runtime/device_requirements.h"
#include "runtime/env.h"
#include "runtime/lavapipe_width.h"
#include "runtime/memory_budget.h"
#include "tools/lightloc/command.h"

#include <cstdio>

namespace lightloc::cli {
namespace {

std::function<int()> setupDevices(CLI::App& app) {
  app.description("List the Vulkan devices LightLoc-VK can run on (choose one with LIGHTLOC_DEVICE=<index|name>)");
  return [] {
    const auto devices = rt::listDevices();
    const uint32_t chosen = rt::selectDevice(devices, rt::environment().device);
    for (const auto& d : devices) {
      const auto& l = d.limits;
      std::printf("%s [%u] %s\n", d.index == chosen ? "*" : " ", d.index, d.name.c_str());
      std::printf("      type %s, Vulkan %s, driver %s\n", d.type.c_str(), d.api_version.c_str(), d.driver.c_str());
      std::printf("      subgroup size %u, unified memory %s, device-local memory %s (%s free to LightLoc-VK, %s)\n",
                  l.subgroup_size, d.unified_memory ? "yes" : "no", rt::formatMiB(l.device_local_bytes).c_str(),
                  rt::formatMiB(l.device_local_budget).c_str(),
                  d.has_ext_memory_budget ? "the driver's budget, kept to"
                                          : (std::to_string(static_cast<int>(rt::kHeapShareWithoutBudget * 100)) +
                                             " % of the heap: an estimate, no VK_EXT_memory_budget")
                                                .c_str());
      std::printf("      max storage binding %s, max texel binding %llu texels, max allocation %s\n",
                  rt::formatMiB(l.max_storage_buffer_range).c_str(),
                  static_cast<unsigned long long>(l.max_texel_buffer_elements),
                  rt::formatMiB(l.max_memory_allocation).c_str());
      std::printf("      max workgroups %u x %u x %u, max invocations %u, push constants %u B, timestamps %s\n",
                  l.max_workgroup_count[0], l.max_workgroup_count[1], l.max_workgroup_count[2],
                  l.max_workgroup_invocations, l.max_push_constants, l.timestamp_period_ns > 0 ? "yes" : "no");
      const auto& f = d.features;
      std::printf("      int64 %s, int64 atomics %s, fp16 %s, 16-bit storage %s\n", f.shader_int64 ? "yes" : "no",
                  f.buffer_int64_atomics ? "yes" : "no", f.shader_float16 ? "yes" : "no",
                  f.storage_16bit ? "yes" : "no");
      std::printf("      subgroup operations (compute): %s\n",
                  rt::subgroupOperationNames(f.subgroup_operations).c_str());
      std::printf("      subgroup size control %s, full subgroups %s, sizes %u..%u\n",
                  f.subgroup_size_control && rt::hasSubgroupSizeControlApi(d) ? "yes" : "no",
                  f.compute_full_subgroups ? "yes" : "no", f.min_subgroup_size, f.max_subgroup_size);
      if (d.vk_type == VK_PHYSICAL_DEVICE_TYPE_CPU) {
        std::printf("      lavapipe vector width %s\n", rt::describeLavapipeWidth().c_str());
      }
      const auto missing = rt::missingRequirements(d);
      if (missing.empty())
        std::printf("      can run LightLoc-VK: yes\n");
      else
        std::printf("      can run LightLoc-VK: no, it lacks %s\n", rt::joinReasons(missing).c_str());
    }
    std::printf("(* = the device LightLoc-VK uses; set LIGHTLOC_DEVICE=<index|name substring> to choose)\n");
    return 0;
  };
}

}  // namespace

LIGHTLOC_COMMAND("devices", setupDevices);

}  // namespace lightloc::cli
