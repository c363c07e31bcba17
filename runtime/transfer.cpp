// Staging copies for devices whose memory the host cannot map.
#include "runtime/transfer.h"

#include "base/error.h"
#include "runtime/allocator.h"
#include "runtime/barrier.h"
#include "runtime/buffer.h"
#include "runtime/context.h"
#include "runtime/vk_check.h"

#include <cstring>
#include <functional>
#include <string>

namespace lightloc::rt {

namespace {

void checkRange(const Buffer& buffer, uint64_t offset, uint64_t bytes, const char* what) {
  if (offset + bytes > buffer.size()) {
    throw Error(std::string(what) + " of " + std::to_string(bytes) + " bytes at offset " + std::to_string(offset) +
                " is outside tensor '" + buffer.name() + "' (" + std::to_string(buffer.size()) + " bytes)");
  }
}

// Records `record` into a fresh command buffer, submits it and waits. The copy or fill is ordered
// after every earlier submit's writes (a leading barrier: a fence wait orders nothing on the
// device) and its writes are made visible to the host (a trailing barrier) and, through the next
// recording's leading barrier, to later device work.
void runOneShot(Context& ctx, const std::function<void(VkCommandBuffer)>& record) {
  VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pool_info.queueFamilyIndex = ctx.queueFamily();
  pool_info.flags = VK_COMMAND_POOL_CREATE_TRANSIENT_BIT;
  VkCommandPool pool = VK_NULL_HANDLE;
  LL_VK_CHECK(vkCreateCommandPool(ctx.device(), &pool_info, nullptr, &pool));
  VkFence fence = VK_NULL_HANDLE;
  try {
    VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    alloc.commandPool = pool;
    alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    alloc.commandBufferCount = 1;
    VkCommandBuffer cmd = VK_NULL_HANDLE;
    LL_VK_CHECK(vkAllocateCommandBuffers(ctx.device(), &alloc, &cmd));
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    LL_VK_CHECK(vkBeginCommandBuffer(cmd, &begin));
    recordGlobalBarrier(cmd);
    record(cmd);
    VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &to_host, 0, nullptr, 0,
                         nullptr);
    LL_VK_CHECK(vkEndCommandBuffer(cmd));
    VkFenceCreateInfo fence_info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    LL_VK_CHECK(vkCreateFence(ctx.device(), &fence_info, nullptr, &fence));
    VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &cmd;
    {
      std::lock_guard<std::mutex> lock(ctx.queueMutex());
      LL_VK_CHECK(vkQueueSubmit(ctx.queue(), 1, &submit, fence));
      ctx.countSubmit();
    }
    LL_VK_CHECK(vkWaitForFences(ctx.device(), 1, &fence, VK_TRUE, UINT64_MAX));
  } catch (...) {
    if (fence) vkDestroyFence(ctx.device(), fence, nullptr);
    vkDestroyCommandPool(ctx.device(), pool, nullptr);
    throw;
  }
  vkDestroyFence(ctx.device(), fence, nullptr);
  vkDestroyCommandPool(ctx.device(), pool, nullptr);
}

// A host-visible buffer used for one transfer.
struct Staging {
  Context& ctx;
  VkBuffer buffer = VK_NULL_HANDLE;
  Allocation allocation;
  Staging(Context& c, uint64_t bytes, const std::string& name) : ctx(c) {
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = bytes;
    info.usage = VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    LL_VK_CHECK(vkCreateBuffer(ctx.device(), &info, nullptr, &buffer));
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(ctx.device(), buffer, &req);
    allocation = ctx.allocator().allocate(req, MemoryUsage::Staging, name + " (staging)");
    LL_VK_CHECK(vkBindBufferMemory(ctx.device(), buffer, allocation.memory, allocation.offset));
  }
  ~Staging() {
    vkDestroyBuffer(ctx.device(), buffer, nullptr);
    ctx.allocator().release(allocation);
  }
};

}  // namespace

void writeBuffer(Buffer& buffer, uint64_t offset, const void* data, uint64_t bytes) {
  checkRange(buffer, offset, bytes, "upload");
  if (bytes == 0) return;
  if (buffer.mapped()) {
    std::memcpy(static_cast<char*>(buffer.mapped()) + offset, data, bytes);
    return;
  }
  Staging staging(buffer.context(), bytes, buffer.name());
  std::memcpy(staging.allocation.mapped, data, bytes);
  runOneShot(buffer.context(), [&](VkCommandBuffer cmd) {
    VkBufferCopy region{0, offset, bytes};
    vkCmdCopyBuffer(cmd, staging.buffer, buffer.handle(), 1, &region);
  });
}

void readBuffer(const Buffer& buffer, uint64_t offset, void* data, uint64_t bytes) {
  checkRange(buffer, offset, bytes, "download");
  if (bytes == 0) return;
  if (buffer.mapped()) {
    std::memcpy(data, static_cast<const char*>(buffer.mapped()) + offset, bytes);
    return;
  }
  Staging staging(buffer.context(), bytes, buffer.name());
  runOneShot(buffer.context(), [&](VkCommandBuffer cmd) {
    VkBufferCopy region{offset, 0, bytes};
    vkCmdCopyBuffer(cmd, buffer.handle(), staging.buffer, 1, &region);  // runOneShot's barriers order it
  });
  std::memcpy(data, staging.allocation.mapped, bytes);
}

void fillBufferZero(Context& context, Buffer& buffer) {
  runOneShot(context, [&](VkCommandBuffer cmd) { vkCmdFillBuffer(cmd, buffer.handle(), 0, VK_WHOLE_SIZE, 0); });
}

}  // namespace lightloc::rt
