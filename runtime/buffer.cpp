// Buffer creation, zero fill and texel-view caching.
#include "runtime/buffer.h"

#include "runtime/context.h"
#include "runtime/transfer.h"
#include "runtime/vk_check.h"

#include <cstring>

namespace lightloc::rt {

Buffer::Buffer(Context& context, uint64_t bytes, std::string name)
    : context_(context), name_(std::move(name)), size_(bytes) {
  const uint64_t alloc_bytes = bytes == 0 ? 16 : (bytes + 15) / 16 * 16;  // empty tensors still bind
  capacity_ = alloc_bytes;
  if (alloc_bytes > context.limits().max_memory_allocation) {
    throw DeviceError("tensor '" + name_ + "' needs " + std::to_string(bytes >> 20) +
                      " MiB, more than the device's largest allocation (" +
                      std::to_string(context.limits().max_memory_allocation >> 20) + " MiB)");
  }
  VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  info.size = alloc_bytes;
  info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT |
               VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT |
               VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT |
               VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT;  // workgroup counts written by a shader
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  LL_VK_CHECK(vkCreateBuffer(context.device(), &info, nullptr, &buffer_));
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(context.device(), buffer_, &req);
  try {
    allocation_ = context.allocator().allocate(req, MemoryUsage::Device, name_);
    LL_VK_CHECK(vkBindBufferMemory(context.device(), buffer_, allocation_.memory, allocation_.offset));
  } catch (...) {
    context.allocator().release(allocation_);
    vkDestroyBuffer(context.device(), buffer_, nullptr);
    throw;
  }
  // Recycled ranges hold old data, and padding must read as zero (ops/tensor/tensor.h).
  if (allocation_.mapped) {
    std::memset(allocation_.mapped, 0, alloc_bytes);
  } else {
    fillBufferZero(context, *this);
  }
}

Buffer::~Buffer() {
  for (auto& [key, view] : views_) vkDestroyBufferView(context_.device(), view, nullptr);
  vkDestroyBuffer(context_.device(), buffer_, nullptr);
  context_.allocator().release(allocation_);
}

VkBufferView Buffer::texelView(VkFormat format, uint64_t offset, uint64_t range) {
  std::lock_guard<std::mutex> lock(views_mutex_);
  auto key = std::make_tuple(format, offset, range);
  if (auto it = views_.find(key); it != views_.end()) return it->second;
  VkBufferViewCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
  info.buffer = buffer_;
  info.format = format;
  info.offset = offset;
  info.range = range;
  VkBufferView view = VK_NULL_HANDLE;
  LL_VK_CHECK(vkCreateBufferView(context_.device(), &info, nullptr, &view));
  views_.emplace(key, view);
  return view;
}

}  // namespace lightloc::rt
