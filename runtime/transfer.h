// Synchronous host <-> device copies. On unified-memory devices (lavapipe, integrated GPUs) they
// are plain memcpy through the mapping; elsewhere they go through a staging buffer and wait.
// The caller guarantees no submitted work is using the buffer (Stream::submitAndWait returns idle).
#pragma once

#include <cstdint>

namespace lightloc::rt {

class Context;
class Buffer;

// Copies `bytes` from host memory into `buffer` at `offset`.
void writeBuffer(Buffer& buffer, uint64_t offset, const void* data, uint64_t bytes);
// Copies `bytes` of `buffer` at `offset` into host memory.
void readBuffer(const Buffer& buffer, uint64_t offset, void* data, uint64_t bytes);
// Sets the whole buffer to zero bytes (for buffers that are not host-mapped).
void fillBufferZero(Context& context, Buffer& buffer);

}  // namespace lightloc::rt
