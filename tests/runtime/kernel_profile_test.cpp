// The per-device kernel profile: family by device type and LIGHTLOC_KERNELS-style requests, and
// every row of the tile table within what the kernels and common devices allow. No device needed.
#include "runtime/kernel_profile.h"

#include "base/error.h"

#include <gtest/gtest.h>

namespace lightloc::rt {
namespace {

DeviceDescription device(VkPhysicalDeviceType type, uint32_t vendor) {
  DeviceDescription d;
  d.vk_type = type;
  d.vendor_id = vendor;
  return d;
}

TEST(KernelProfileTest, FamilyFollowsDeviceTypeUnlessRequested) {
  const DeviceDescription cpu = device(VK_PHYSICAL_DEVICE_TYPE_CPU, 0x10005);
  const DeviceDescription nvidia = device(VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU, 0x10DE);
  EXPECT_EQ(kernelProfile(cpu, "").family, KernelFamily::Subgroup);
  EXPECT_EQ(kernelProfile(cpu, "auto").family, KernelFamily::Subgroup);
  EXPECT_EQ(kernelProfile(cpu, "gpu").family, KernelFamily::Tiled);
  EXPECT_EQ(kernelProfile(nvidia, "").family, KernelFamily::Tiled);
  EXPECT_EQ(kernelProfile(nvidia, "cpu").family, KernelFamily::Subgroup);
  EXPECT_THROW(kernelProfile(nvidia, "fast"), InputError);
}

TEST(KernelProfileTest, VendorRows) {
  const KernelProfile nv = kernelProfile(device(VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU, 0x10DE), "");
  EXPECT_EQ(nv.name, "nvidia");
  EXPECT_EQ(nv.gemm.bm, 128u);
  EXPECT_EQ(nv.gemm.bn, 128u);
  EXPECT_EQ(nv.gemm.threads(), 256u);
  EXPECT_EQ(kernelProfile(device(VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU, 0x1002), "").name, "amd");
  EXPECT_EQ(kernelProfile(device(VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU, 0x8086), "").name, "intel");
  EXPECT_EQ(kernelProfile(device(VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU, 0x13B5), "").name, "mobile");
  EXPECT_EQ(kernelProfile(device(VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU, 0x1234), "").name, "gpu");
}

// Every row meets the shaders' constraints (shaders/gemm_tiled.comp, sparse_conv_tiled.comp) and
// the 16 KiB of shared memory every Vulkan device has; 256 threads (the NVIDIA and AMD rows) are
// above Vulkan's minimum of 128 but within what those vendors offer (1,024), and the launchers
// check the device's own limits at dispatch.
TEST(KernelProfileTest, EveryRowIsAValidTile) {
  for (uint32_t vendor : {0x10DEu, 0x1002u, 0x8086u, 0x13B5u, 0x5143u, 0x1010u, 0x1234u}) {
    for (VkPhysicalDeviceType type : {VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU, VK_PHYSICAL_DEVICE_TYPE_CPU}) {
      const KernelProfile p = kernelProfile(device(type, vendor), "gpu");
      SCOPED_TRACE(p.name);
      const GemmTile& g = p.gemm;
      EXPECT_EQ(g.bm % g.tm, 0u);
      EXPECT_EQ(g.bn % g.tn, 0u);
      EXPECT_EQ(g.tm % 4, 0u);
      EXPECT_EQ(g.tn % 4, 0u);
      EXPECT_EQ(g.bk % 4, 0u);
      EXPECT_LE(g.threads(), 256u);
      EXPECT_LE(g.sharedBytes(), 16384u);
      EXPECT_GE(p.split_target_groups, 1u);
      EXPECT_GE(p.max_splits, 1u);
      const SparseConvTile& s = p.sparse;
      EXPECT_GE(s.rows, 8u) << "8-16 rows per tile";
      EXPECT_LE(s.rows, 16u);
      EXPECT_EQ(s.rows % s.rows_per_thread, 0u);
      EXPECT_LE(s.threads(), 128u);
      EXPECT_GE(s.chunk4, 1u);
    }
  }
}

}  // namespace
}  // namespace lightloc::rt
