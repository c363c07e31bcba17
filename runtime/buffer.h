// A device buffer (one VkBuffer over a sub-allocated range) and views of byte ranges of it.
#pragma once

#include "runtime/allocator.h"

#include <vulkan/vulkan.h>

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>

namespace lightloc::rt {

class Context;

class Buffer {
 public:
  // Allocates `bytes` of zero-filled device memory named `name` (the name appears in errors).
  Buffer(Context& context, uint64_t bytes, std::string name);
  ~Buffer();
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;

  VkBuffer handle() const { return buffer_; }
  uint64_t size() const { return size_; }
  // Bytes of the VkBuffer (size rounded up to 16, at least 16, so empty tensors can still bind).
  uint64_t capacity() const { return capacity_; }
  const std::string& name() const { return name_; }
  Context& context() const { return context_; }
  // Host pointer to the contents on unified-memory devices, else nullptr (use runtime/transfer.h).
  void* mapped() const { return allocation_.mapped; }

  // Returns a texel view of [offset, offset+range) in `format`, created once and owned by the buffer.
  VkBufferView texelView(VkFormat format, uint64_t offset, uint64_t range);

 private:
  Context& context_;
  std::string name_;
  uint64_t size_ = 0;
  uint64_t capacity_ = 0;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  Allocation allocation_;
  std::mutex views_mutex_;
  std::map<std::tuple<VkFormat, uint64_t, uint64_t>, VkBufferView> views_;
};

// A byte range of a Buffer that shares ownership of it: a Stream that records the view holds the
// owner until the submit that uses it has completed, so the caller may drop its tensors right
// after recording (runtime/stream.h). `buffer` is the raw handle the stream binds; `owner` is
// null only for a borrowed() view, whose Buffer the caller keeps alive itself.
struct BufferView {
  Buffer* buffer = nullptr;
  uint64_t offset = 0;
  uint64_t size = 0;
  std::shared_ptr<Buffer> owner;

  BufferView() = default;
  // A view of [offset, offset + size) of `buffer`, sharing its ownership.
  BufferView(std::shared_ptr<Buffer> buffer_owner, uint64_t view_offset, uint64_t view_size)
      : buffer(buffer_owner.get()), offset(view_offset), size(view_size), owner(std::move(buffer_owner)) {}
  // A view that does not own `buffer` (for a Buffer that is not held by a shared_ptr): the caller
  // keeps the Buffer alive until every submit that uses the view has completed.
  static BufferView borrowed(Buffer& buffer, uint64_t offset, uint64_t size) {
    BufferView v;
    v.buffer = &buffer;
    v.offset = offset;
    v.size = size;
    return v;
  }

  // The name of the underlying buffer, for error messages.
  const std::string& name() const { return buffer->name(); }
};

}  // namespace lightloc::rt
