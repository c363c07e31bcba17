// Which Vulkan memory type a use gets, as a pure function of the device's memory properties, so
// that the choice for devices not at hand (APUs, Mali, discrete GPUs without ReBAR) is tested.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>

namespace lightloc::rt {

enum class MemoryUsage {
  Device,   // tensors: device-local (host-visible too on unified-memory devices)
  Staging,  // host-visible transfer memory for devices whose device memory is not mappable
};

// A device-local heap smaller than this share of a larger heap is a carve-out: a discrete GPU's
// 256 MiB BAR heap beside its VRAM (without ReBAR), or an AMD APU's 256-512 MiB "VRAM" beside the
// system memory the GPU reads as fast. Tensors would exhaust it, so they do not go there.
constexpr double kCarveOutShare = 0.25;

// The memory type for `usage` among `type_bits`, UINT32_MAX when none fits.
// Device on a discrete GPU (`unified` false): DEVICE_LOCAL outside carve-outs of the VRAM.
// Device on a unified-memory device (CPU, integrated GPU): DEVICE_LOCAL | HOST_VISIBLE | COHERENT,
// cached first (uncached memory is slow for the CPU to read back on Mali and Adreno), outside
// carve-outs of the largest heap; else cached host-visible memory outside them (an APU's system
// memory); else a mapped type of a carve-out; else any DEVICE_LOCAL type. Staging: cached host-visible memory first.
uint32_t chooseMemoryType(const VkPhysicalDeviceMemoryProperties& props, uint32_t type_bits, MemoryUsage usage,
                          bool unified);

// Whether device-local heap `heap` is a carve-out: smaller than kCarveOutShare of the largest
// device-local heap (`of_all_heaps` false) or of the largest heap of any kind (true).
bool isCarveOutHeap(const VkPhysicalDeviceMemoryProperties& props, uint32_t heap, bool of_all_heaps);

}  // namespace lightloc::rt
