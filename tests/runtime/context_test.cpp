// Device listing and selection, validation reporting, host-device adoption, limits, the pipeline
// cache, the profiler and the reflection check of launcher/shader interfaces.
#include "runtime/context.h"

#include "ops/elementwise.h"
#include "ops/gemm.h"
#include "ops/tensor.h"
#include "runtime/device_info.h"
#include "runtime/error.h"
#include "runtime/pipeline.h"
#include "runtime/stream.h"
#include "tests/support/gpu_test.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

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

TEST(DeviceListTest, ListsLavapipeWithLimits) {
  const auto devices = listDevices();
  ASSERT_FALSE(devices.empty());
  bool found = false;
  for (const auto& d : devices) {
    EXPECT_GT(d.limits.subgroup_size, 0u) << d.name;
    EXPECT_GT(d.limits.max_storage_buffer_range, 0u) << d.name;
    if (d.name.find("llvmpipe") != std::string::npos) {
      found = true;
      EXPECT_EQ(d.type, "cpu");
      EXPECT_TRUE(d.unified_memory);
    }
  }
  EXPECT_TRUE(found) << "lavapipe (llvmpipe) is not among the Vulkan devices";
}

TEST(DeviceListTest, SelectionByIndexNameAndErrors) {
  const auto devices = listDevices();
  EXPECT_EQ(selectDevice(devices, "0"), 0u);
  EXPECT_EQ(devices[selectDevice(devices, "LLVMPIPE")].name.find("llvmpipe"), 0u);
  try {
    selectDevice(devices, "no-such-gpu");
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("LIGHTLOC_DEVICE=no-such-gpu"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("llvmpipe"), std::string::npos) << "should list the devices: " << e.what();
  }
  EXPECT_THROW(selectDevice(devices, "99"), InputError);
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
    ctx.pipelines().get({"elementwise", {BindingKind::TexelVec4, BindingKind::TexelVec4, BindingKind::Storage}, 16, {64}});
    FAIL() << "expected a push-constant size error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("push-constant block is 20 bytes"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ctx.pipelines().get({"elementwise", {BindingKind::Storage, BindingKind::TexelVec4, BindingKind::Storage}, 20, {64}}),
               Error);
  EXPECT_THROW(ctx.pipelines().get({"no_such_shader", {}, 0, {}}), Error);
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

// A host application that already owns a Vulkan device hands it to LightLoc-VK.
TEST(AdoptionTest, RunsOnTheHostsDeviceAndLeavesItAlive) {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.apiVersion = VK_API_VERSION_1_2;
  VkInstanceCreateInfo ii{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ii.pApplicationInfo = &app;
  VkInstance instance;
  ASSERT_EQ(vkCreateInstance(&ii, nullptr, &instance), VK_SUCCESS);
  uint32_t n = 1;
  VkPhysicalDevice physical;
  ASSERT_NE(vkEnumeratePhysicalDevices(instance, &n, &physical), VK_ERROR_INITIALIZATION_FAILED);
  float prio = 1.0f;
  VkDeviceQueueCreateInfo qi{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  qi.queueFamilyIndex = 0;
  qi.queueCount = 1;
  qi.pQueuePriorities = &prio;
  VkDeviceCreateInfo di{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  di.queueCreateInfoCount = 1;
  di.pQueueCreateInfos = &qi;
  VkDevice device;
  ASSERT_EQ(vkCreateDevice(physical, &di, nullptr, &device), VK_SUCCESS);
  {
    ContextOptions o = quietOptions();
    auto ctx = Context::adopt({instance, physical, device, 0, 0}, o);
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
  EXPECT_EQ(vkDeviceWaitIdle(device), VK_SUCCESS) << "the host's device must survive the context";
  vkDestroyDevice(device, nullptr);
  vkDestroyInstance(instance, nullptr);
}

TEST(AdoptionTest, RejectsMissingHandles) {
  EXPECT_THROW(Context::adopt({}), InputError);
}

}  // namespace
}  // namespace lightloc::rt
