// The one barrier of the sync policy (docs/architecture.md, "Synchronisation"), recorded by the
// stream between dependent dispatches and by the one-shot transfers around their copies.
#pragma once

#include <vulkan/vulkan.h>

namespace lightloc::rt {

// Records the global memory barrier into `cmd`: every earlier compute or transfer write, in this
// or an earlier submit, before any later compute or transfer read or write, or indirect dispatch's
// read of its workgroup counts.
void recordGlobalBarrier(VkCommandBuffer cmd);

}  // namespace lightloc::rt
