// Device listing and selection, validation reporting, host-device adoption, limits, the pipeline
// cache, the profiler and the reflection check of launcher/shader interfaces.
#include "runtime/context.h"

#include "base/error.h"
#include "ops/elementwise.h"
#include "ops/gemm.h"
#include "ops/tensor/tensor.h"
#include "runtime/buffer.h"
#include "runtime/device_info.h"
#include "runtime/device_requirements.h"
#include "runtime/env.h"
#include "runtime/pipeline.h"
#include "runtime/stream.h"
#include "tests/support/gpu_test.h"
#include "tests/support/host_device.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <string>

namespace lightloc::rt {
namespace {

using test::GpuTest;

ContextOptions quietOptions() {
  ContextOptions o = ContextOptions::fromEnvironment();
  o.pipeline_cache = "off";
  return o;
}

// Every device is described from its own properties; none is assumed to be lavapipe.
TEST(DeviceListTest, ListsDevicesWithLimitsAndWhetherTheyCanRun) {
  const auto devices = listDevices();
  ASSERT_FALSE(devices.empty());
  bool usable = false;
  for (const auto& d : devices) {
    EXPECT_GT(d.limits.subgroup_size, 0u) << d.name;
    EXPECT_GT(d.limits.max_storage_buffer_range, 0u) << d.name;
    EXPECT_GE(d.vk_api_version, VK_API_VERSION_1_1) << d.name;
    if (d.vk_type == VK_PHYSICAL_DEVICE_TYPE_CPU) {
      EXPECT_TRUE(d.unified_memory) << d.name;
    }
    if (d.features.subgroup_size_control && d.features.size_control_in_compute) {
      EXPECT_GE(d.limits.subgroup_size, d.features.min_subgroup_size) << d.name;
      EXPECT_LE(d.limits.subgroup_size, d.features.max_subgroup_size) << d.name;
    }
    usable = usable || missingRequirements(d).empty();
  }
  EXPECT_TRUE(usable) << "no device can run LightLoc-VK";
  // The device tests run on must be one that can.
  const auto chosen = selectDevice(devices, environment().device);
  EXPECT_EQ(joinReasons(missingRequirements(devices[chosen])), "") << devices[chosen].name;
}

TEST(DeviceListTest, SelectionByIndexNameAndErrors) {
  const auto devices = listDevices();
  EXPECT_EQ(selectDevice(devices, "0"), 0u);
  // Selection by a case-insensitive substring of the device's own name.
  std::string upper = devices[0].name.substr(0, 6);
  for (char& ch : upper) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  EXPECT_EQ(devices[selectDevice(devices, upper)].name.substr(0, 6), devices[0].name.substr(0, 6));
  try {
    selectDevice(devices, "no-such-gpu");
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("LIGHTLOC_DEVICE=no-such-gpu"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(devices[0].name), std::string::npos)
        << "should list the devices: " << e.what();
  }
  EXPECT_THROW(selectDevice(devices, "99"), InputError);
}

// The requirements come from the shaders' SPIR-V: sparse_conv's subgroupAny needs VOTE, not only SHUFFLE.
TEST(DeviceRequirementsTest, ReflectedFromTheShaders) {
  const DeviceRequirements& r = shaderRequirements();
  EXPECT_TRUE(r.subgroup_operations & VK_SUBGROUP_FEATURE_BASIC_BIT);
  EXPECT_TRUE(r.subgroup_operations & VK_SUBGROUP_FEATURE_VOTE_BIT) << subgroupOperationNames(r.subgroup_operations);
  EXPECT_TRUE(r.subgroup_operations & VK_SUBGROUP_FEATURE_SHUFFLE_BIT);
  EXPECT_TRUE(r.shader_int64);
  EXPECT_TRUE(r.buffer_int64_atomics);
  EXPECT_TRUE(r.full_subgroups);
  EXPECT_FALSE(r.storage_16bit) << "no shader uses 16-bit storage: it must not be required";
}

TEST(DeviceRequirementsTest, NamesWhatADeviceLacks) {
  const auto devices = listDevices();
  const DeviceDescription d = devices[selectDevice(devices, environment().device)];
  ASSERT_EQ(joinReasons(missingRequirements(d)), "");
  auto reasons = [](DeviceDescription x) { return joinReasons(missingRequirements(x)); };
  DeviceDescription no_vote = d;
  no_vote.features.subgroup_operations &= ~VK_SUBGROUP_FEATURE_VOTE_BIT;
  EXPECT_NE(reasons(no_vote).find("subgroup operations vote"), std::string::npos) << reasons(no_vote);
  DeviceDescription v12 = d;
  v12.vk_api_version = VK_API_VERSION_1_2;
  v12.has_ext_subgroup_size_control = false;
  EXPECT_NE(reasons(v12).find("subgroup size control"), std::string::npos) << reasons(v12);
  v12.has_ext_subgroup_size_control = true;
  EXPECT_EQ(reasons(v12), "") << "VK_EXT_subgroup_size_control serves below 1.3";
  DeviceDescription halves = d;
  halves.features.compute_full_subgroups = false;
  EXPECT_NE(reasons(halves).find("computeFullSubgroups"), std::string::npos) << reasons(halves);
  DeviceDescription no64 = d;
  no64.features.buffer_int64_atomics = false;
  EXPECT_NE(reasons(no64).find("shaderBufferInt64Atomics"), std::string::npos) << reasons(no64);
  DeviceDescription narrow = d;
  narrow.features.max_subgroup_size = d.limits.subgroup_size / 2;
  EXPECT_NE(reasons(narrow).find("subgroup size"), std::string::npos) << reasons(narrow);
}

// The best device is the best one that can run LightLoc-VK; a named one is taken as named.
TEST(DeviceRequirementsTest, SelectionSkipsDevicesThatCannotRun) {
  const auto devices = listDevices();
  DeviceDescription usable = devices[selectDevice(devices, environment().device)];
  usable.index = 0;
  DeviceDescription gpu = usable;
  gpu.index = 1;
  gpu.vk_type = VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU;
  gpu.features.buffer_int64_atomics = false;
  EXPECT_EQ(selectDevice({usable, gpu}, ""), 0u);
  EXPECT_EQ(selectDevice({usable, gpu}, "1"), 1u);
  gpu.features.buffer_int64_atomics = true;
  EXPECT_EQ(selectDevice({usable, gpu}, ""), 1u);
}

TEST(ContextTest, TheMemoryLimitOptionCapsWhatTheContextAllocates) {
  ContextOptions o = quietOptions();
  o.memory_limit_mib = 8;  // as LIGHTLOC_MEMORY_LIMIT_MIB=8 would
  auto ctx = Context::create(o);
  { Buffer fits(*ctx, 4ull << 20, "fits"); }
  try {
    Buffer big(*ctx, 16ull << 20, "scene.memory.descriptors");
    FAIL() << "a 16 MiB buffer was allocated under an 8 MiB limit";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("'scene.memory.descriptors'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("LIGHTLOC_MEMORY_LIMIT_MIB"), std::string::npos) << e.what();
  }
}

TEST(ValidationTest, MisuseIsReportedByTheLayer) {
  ContextOptions o = quietOptions();
  o.validation = true;
  auto ctx = Context::create(o);
  VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  info.size = 0;  // invalid: VUID-VkBufferCreateInfo-size-00912
  info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  VkBuffer buffer = VK_NULL_HANDLE;
  const uint64_t before = ctx->validationMessageCount();
  vkCreateBuffer(ctx->device(), &info, nullptr, &buffer);
  EXPECT_GT(ctx->validationMessageCount(), before) << "the validation layer did not report a zero-sized buffer";
  if (buffer) vkDestroyBuffer(ctx->device(), buffer, nullptr);
}

// With LIGHTLOC_SYNC_VALIDATION=1 (ctest: runtime.sync_validation) the layer's synchronization
// validation is on: two fills of one buffer without a barrier between them are a reported hazard.
TEST(SyncValidationTest, ReportsAWriteAfterWriteHazard) {
  // Its own context with synchronization validation on, whatever the environment asks for.
  ContextOptions o = quietOptions();
  o.validation = true;
  o.sync_validation = true;
  auto ctx = Context::create(o);
  ops::Tensor t(*ctx, "t", 64, 64);
  VkCommandPoolCreateInfo pi{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pi.queueFamilyIndex = ctx->queueFamily();
  VkCommandPool pool;
  ASSERT_EQ(vkCreateCommandPool(ctx->device(), &pi, nullptr, &pool), VK_SUCCESS);
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = pool;
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  VkCommandBuffer cmd;
  ASSERT_EQ(vkAllocateCommandBuffers(ctx->device(), &ai, &cmd), VK_SUCCESS);
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  ASSERT_EQ(vkBeginCommandBuffer(cmd, &bi), VK_SUCCESS);
  const uint64_t before = ctx->validationMessageCount();
  vkCmdFillBuffer(cmd, t.view().buffer->handle(), 0, VK_WHOLE_SIZE, 1u);
  vkCmdFillBuffer(cmd, t.view().buffer->handle(), 0, VK_WHOLE_SIZE, 2u);  // no barrier: WRITE_AFTER_WRITE
  EXPECT_GT(ctx->validationMessageCount(), before) << "synchronization validation did not report the hazard";
  ASSERT_EQ(vkEndCommandBuffer(cmd), VK_SUCCESS);
  vkDestroyCommandPool(ctx->device(), pool, nullptr);
}

class RuntimeTest : public GpuTest {};

TEST_F(RuntimeTest, StorageBindingLimitNamesTheTensor) {
  auto& ctx = context();
  const uint64_t limit = ctx.limits().max_storage_buffer_range;
  ops::Tensor big(ctx, "feature_buffer", limit / (4096 * 4) + 1, 4096);  // one row past the limit
  ASSERT_GT(big.bytes(), limit);
  const auto& p = ctx.pipelines().get(
      {"elementwise", {BindingKind::TexelVec4, BindingKind::TexelVec4, BindingKind::Storage}, 20, {64}});
  Stream s(ctx);
  uint32_t push[5] = {};
  try {
    s.dispatch(p, {big.view(), big.view(), big.view()}, push, 1, 1, "oversized");
    FAIL() << "expected a binding-limit error";
  } catch (const DeviceError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("feature_buffer"), std::string::npos) << msg;
    EXPECT_NE(msg.find("storage-binding limit"), std::string::npos) << msg;
  }
  // The operators themselves split such tensors into chunks that fit.
  ops::fill(s, big, 2.0f);
  s.submitAndWait();
  auto v = big.download();
  EXPECT_EQ(v.back(), 2.0f);
  EXPECT_EQ(v.front(), 2.0f);
}

TEST_F(RuntimeTest, AllocationBeyondDeviceLimitIsRefused) {
  auto& ctx = context();
  const uint64_t cols = 4096, rows = ctx.limits().max_memory_allocation / (cols * 4) + 1;
  try {
    ops::Tensor huge(ctx, "voxel_features", rows, cols);
    FAIL() << "expected an allocation error";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("voxel_features"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ops::Tensor(ctx, "absurd", 1ull << 50, 1ull << 20), InputError);
}

TEST_F(RuntimeTest, PushConstantMismatchIsCaught) {
  auto& ctx = context();
  try {
    ctx.pipelines().get(
        {"elementwise", {BindingKind::TexelVec4, BindingKind::TexelVec4, BindingKind::Storage}, 16, {64}});
    FAIL() << "expected a push-constant size error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("push-constant block is 20 bytes"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ctx.pipelines().get(
                   {"elementwise", {BindingKind::Storage, BindingKind::TexelVec4, BindingKind::Storage}, 20, {64}}),
               Error);
  EXPECT_THROW(ctx.pipelines().get({"no_such_shader", {}, 0, {}}), Error);
}

// Subgroup shaders get full subgroups of limits().subgroup_size; a launcher whose workgroup is
// not whole subgroups is caught when the pipeline is built.
TEST_F(RuntimeTest, SubgroupPipelinesRequireWholeSubgroups) {
  auto& ctx = context();
  const uint32_t sg = ctx.limits().subgroup_size;
  EXPECT_NO_THROW(ctx.pipelines().get({"l1_loss_finish", {BindingKind::Storage, BindingKind::Storage}, 24, {sg}}));
  try {
    ctx.pipelines().get({"l1_loss_finish", {BindingKind::Storage, BindingKind::Storage}, 24, {sg + 1}});
    FAIL() << "expected a whole-subgroup error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not a multiple of the subgroup size"), std::string::npos) << e.what();
  }
}

TEST_F(RuntimeTest, ProfilerTimesEachDispatch) {
  auto& ctx = context();
  ops::Tensor a(ctx, "a", 64, 64), b(ctx, "b", 64, 64), c(ctx, "c", 64, 64);
  Stream s(ctx);
  s.enableTiming(true);
  ops::gemm(s, ops::Transpose::NN, a, b, c);
  ops::fill(s, a, 1.0f);
  EXPECT_EQ(s.pendingDispatches(), 2u);
  s.submitAndWait();
  ASSERT_EQ(s.timings().size(), 2u);
  EXPECT_GT(s.timings()[0].ms, 0.0);
  EXPECT_NE(s.timings()[0].label.find("gemm_NN 64x64x64"), std::string::npos) << s.timings()[0].label;
  EXPECT_DOUBLE_EQ(s.timings()[0].flops, 2.0 * 64 * 64 * 64);
  EXPECT_EQ(s.totalSubmits(), 1u);
}

TEST(PipelineCacheTest, WrittenOnDiskAndReused) {
  const auto dir = test::makeTempDir();
  ContextOptions o = ContextOptions::fromEnvironment();
  o.pipeline_cache = dir.string();
  for (int round = 0; round < 2; ++round) {
    auto ctx = Context::create(o);
    ops::Tensor t(*ctx, "t", 3, 3);
    Stream s(*ctx);
    ops::fill(s, t, 1.0f);
    s.submitAndWait();
    EXPECT_EQ(ctx->validationMessageCount(), 0u);
  }
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    EXPECT_EQ(e.path().extension(), ".bin") << "left a temporary file: " << e.path();
    EXPECT_GT(std::filesystem::file_size(e.path()), 0u);
    ++files;
  }
  EXPECT_EQ(files, 1);
}

// What a renderer enables for LightLoc-VK on a Vulkan 1.3 device (docs/architecture.md, "Adoption").
HostEnabledFeatures lightlocFeatures() {
  HostEnabledFeatures h;
  h.shader_int64 = true;
  h.buffer_int64_atomics = true;
  h.subgroup_size_control = true;
  h.compute_full_subgroups = true;
  return h;
}

// A host application that already owns a Vulkan device hands it to LightLoc-VK.
TEST(AdoptionTest, RunsOnTheHostsDeviceAndLeavesItAlive) {
  test::HostDevice host(VK_API_VERSION_1_3, lightlocFeatures());
  {
    auto ctx = Context::adopt(host.external(), quietOptions());
    auto ha = test::randomFloats(6 * 5, 1), hb = test::randomFloats(5 * 7, 2);
    ops::Tensor a = ops::Tensor::fromHost(*ctx, "a", 6, 5, ha), b = ops::Tensor::fromHost(*ctx, "b", 5, 7, hb);
    ops::Tensor c(*ctx, "c", 6, 7);
    Stream s(*ctx);
    ops::gemm(s, ops::Transpose::NN, a, b, c);
    s.submitAndWait();
    std::vector<float> want;
    ops::gemmReference(ops::Transpose::NN, 6, 7, 5, ha, hb, want);
    test::expectClose(c.download(), want, 1e-5, 1e-5, "gemm on the adopted device");
  }
  EXPECT_EQ(vkDeviceWaitIdle(host.device()), VK_SUCCESS) << "the host's device must survive the context";
  EXPECT_EQ(host.validationMessages(), 0u);
}

TEST(AdoptionTest, RequiredHostFeaturesNameFeaturesAndExtensions) {
  test::HostDevice host(VK_API_VERSION_1_3, lightlocFeatures());
  const HostEnabledFeatures at13 = requiredHostFeatures(host.physical(), VK_API_VERSION_1_3);
  EXPECT_TRUE(at13.shader_int64 && at13.buffer_int64_atomics && at13.subgroup_size_control &&
              at13.compute_full_subgroups);
  EXPECT_TRUE(at13.extensions.empty()) << "Vulkan 1.3 has them all in core";
  const HostEnabledFeatures at11 = requiredHostFeatures(host.physical(), VK_API_VERSION_1_1);
  const auto has = [&](const char* e) {
    return std::find(at11.extensions.begin(), at11.extensions.end(), e) != at11.extensions.end();
  };
  EXPECT_TRUE(has(VK_KHR_SHADER_ATOMIC_INT64_EXTENSION_NAME));
  EXPECT_TRUE(has(VK_EXT_SUBGROUP_SIZE_CONTROL_EXTENSION_NAME));
}

// The sparse hash table needs 64-bit atomics: a host that did not enable them is refused at
// adopt, by the feature's name and the device's, not at the first voxelization.
TEST(AdoptionTest, RefusesADeviceWithout64BitAtomicsByName) {
  HostEnabledFeatures h = lightlocFeatures();
  h.buffer_int64_atomics = false;
  test::HostDevice host(VK_API_VERSION_1_3, h);
  try {
    auto ctx = Context::adopt(host.external(), quietOptions());
    FAIL() << "expected a refusal";
  } catch (const DeviceError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("shaderBufferInt64Atomics"), std::string::npos) << msg;
    EXPECT_EQ(msg.find("shaderInt64)"), std::string::npos) << "shaderInt64 was enabled: " << msg;
    EXPECT_NE(msg.find(describeDevice(host.physical(), 0).name), std::string::npos) << msg;
  }
  EXPECT_EQ(host.validationMessages(), 0u);
}

// A host that declares nothing gets the whole list.
TEST(AdoptionTest, RefusesAPlainDeviceListingEverythingMissing) {
  test::HostDevice host(VK_API_VERSION_1_3, {});
  try {
    auto ctx = Context::adopt(host.external(), quietOptions());
    FAIL() << "expected a refusal";
  } catch (const DeviceError& e) {
    const std::string msg = e.what();
    for (const char* what : {"shaderInt64", "shaderBufferInt64Atomics", "subgroupSizeControl"}) {
      EXPECT_NE(msg.find(what), std::string::npos) << what << " in: " << msg;
    }
  }
}

// An instance at Vulkan 1.1 has neither core structure: the extensions must be declared too.
TEST(AdoptionTest, Vulkan11HostNeedsTheExtensions) {
  HostEnabledFeatures needed;
  {
    test::HostDevice probe(VK_API_VERSION_1_1, {});
    needed = requiredHostFeatures(probe.physical(), VK_API_VERSION_1_1);
  }
  test::HostDevice host(VK_API_VERSION_1_1, needed);
  auto ctx = Context::adopt(host.external(), quietOptions());
  EXPECT_EQ(ctx->description().vk_api_version, VK_API_VERSION_1_1);
  ops::Tensor t(*ctx, "t", 3, 3);
  Stream s(*ctx);
  ops::fill(s, t, 1.0f);
  s.submitAndWait();
  EXPECT_EQ(t.download()[0], 1.0f);
  EXPECT_EQ(host.validationMessages(), 0u);
}

TEST(AdoptionTest, RejectsMissingHandles) { EXPECT_THROW(Context::adopt({}), InputError); }

}  // namespace
}  // namespace lightloc::rt
