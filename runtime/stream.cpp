// Command recording, the barrier policy, descriptor sets and timestamp profiling.
#include "runtime/stream.h"

#include "base/error.h"
#include "runtime/barrier.h"
#include "runtime/context.h"
#include "runtime/env.h"
#include "runtime/memory_budget.h"
#include "runtime/vk_check.h"

#include <algorithm>
#include <cstdio>

namespace lightloc::rt {

namespace {
constexpr uint32_t kSetsPerPool = 512;
constexpr uint32_t kMaxTimedDispatches = 4096;
constexpr uint32_t kMaxMarks = 64;
}  // namespace

Stream::Stream(Context& context) : context_(context), timing_(environment().profile) {
  VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pool_info.queueFamilyIndex = context.queueFamily();
  pool_info.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  LL_VK_CHECK(vkCreateCommandPool(context.device(), &pool_info, nullptr, &pool_));
  VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  alloc.commandPool = pool_;
  alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  alloc.commandBufferCount = 1;
  LL_VK_CHECK(vkAllocateCommandBuffers(context.device(), &alloc, &cmd_));
  VkFenceCreateInfo fence_info{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  LL_VK_CHECK(vkCreateFence(context.device(), &fence_info, nullptr, &fence_));
}

Stream::~Stream() {
  VkDevice dev = context_.device();
  if (in_flight_) {
    // A wait that failed left a submit pending: its buffers must outlive it. A destructor cannot
    // throw, so a second failure (a lost device, where nothing runs any more) is only reported.
    const VkResult r = vkWaitForFences(dev, 1, &fence_, VK_TRUE, UINT64_MAX);
    if (r != VK_SUCCESS) std::fprintf(stderr, "[lightloc] ~Stream: vkWaitForFences failed: %s\n", vkResultName(r));
  }
  // Nothing of this stream runs on the device now; a recording never submitted is freed with the
  // pool (only a pending command buffer blocks vkDestroyCommandPool).
  owners_.clear();
  for (VkDescriptorPool p : descriptor_pools_) vkDestroyDescriptorPool(dev, p, nullptr);
  if (query_pool_) vkDestroyQueryPool(dev, query_pool_, nullptr);
  if (mark_pool_) vkDestroyQueryPool(dev, mark_pool_, nullptr);
  vkDestroyFence(dev, fence_, nullptr);
  vkDestroyCommandPool(dev, pool_, nullptr);
}

void Stream::begin() {
  if (recording_) return;
  waitInFlight();  // the last submit's wait failed: finish it before reusing its command buffer
  VkCommandBufferBeginInfo info{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  info.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  LL_VK_CHECK(vkBeginCommandBuffer(cmd_, &info));
  recording_ = true;
  // Earlier submits (other streams, one-shot fills and copies) wrote memory this recording may
  // touch; a fence wait orders nothing on the device, so start with the same global barrier.
  needs_barrier_ = true;
  if (timing_ && context_.limits().timestamp_period_ns > 0.0f) {
    if (!query_pool_) {
      VkQueryPoolCreateInfo q{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
      q.queryType = VK_QUERY_TYPE_TIMESTAMP;
      q.queryCount = 2 * kMaxTimedDispatches;
      LL_VK_CHECK(vkCreateQueryPool(context_.device(), &q, nullptr, &query_pool_));
      query_capacity_ = q.queryCount;
    }
    vkCmdResetQueryPool(cmd_, query_pool_, 0, query_capacity_);
  }
}

void Stream::retain(const BufferView& view) {
  if (!view.owner) return;  // a borrowed view: its caller keeps the buffer alive (runtime/buffer.h)
  if (view.owner.get() != view.buffer) throw Error("view of tensor '" + view.name() + "' owns another buffer");
  owners_.try_emplace(view.buffer, view.owner);  // once per buffer, however many commands use it
}

void Stream::waitInFlight() {
  if (!in_flight_) return;
  LL_VK_CHECK(vkWaitForFences(context_.device(), 1, &fence_, VK_TRUE, UINT64_MAX));
  in_flight_ = false;
  owners_.clear();  // the submit has completed: nothing on the device uses its buffers any more
  LL_VK_CHECK(vkResetFences(context_.device(), 1, &fence_));
  LL_VK_CHECK(vkResetCommandBuffer(cmd_, 0));
  for (VkDescriptorPool p : descriptor_pools_) LL_VK_CHECK(vkResetDescriptorPool(context_.device(), p, 0));
  current_pool_ = 0;
}

void Stream::discardRecording() noexcept {
  // The recording never reached the queue, so nothing on the device uses its buffers. The command
  // buffer is reset by the next vkBeginCommandBuffer (the pool allows it) and the descriptor
  // pools by the next completed submit.
  recording_ = false;
  owners_.clear();
  pending_timings_.clear();
  pending_dispatches_ = 0;
  pending_marks_ = 0;
}

void Stream::barrierIfNeeded() {
  if (!needs_barrier_) return;
  recordGlobalBarrier(cmd_);
  needs_barrier_ = false;
}

VkDescriptorSet Stream::allocateSet(VkDescriptorSetLayout layout) {
  for (;;) {
    if (current_pool_ == descriptor_pools_.size()) {
      VkDescriptorPoolSize sizes[] = {
          {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 8 * kSetsPerPool},
          {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, 8 * kSetsPerPool},
          {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 2 * kSetsPerPool},
      };
      VkDescriptorPoolCreateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
      info.maxSets = kSetsPerPool;
      info.poolSizeCount = 3;
      info.pPoolSizes = sizes;
      VkDescriptorPool pool = VK_NULL_HANDLE;
      LL_VK_CHECK(vkCreateDescriptorPool(context_.device(), &info, nullptr, &pool));
      descriptor_pools_.push_back(pool);
    }
    VkDescriptorSetAllocateInfo alloc{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    alloc.descriptorPool = descriptor_pools_[current_pool_];
    alloc.descriptorSetCount = 1;
    alloc.pSetLayouts = &layout;
    VkDescriptorSet set = VK_NULL_HANDLE;
    VkResult r = vkAllocateDescriptorSets(context_.device(), &alloc, &set);
    if (r == VK_SUCCESS) return set;
    if (r != VK_ERROR_OUT_OF_POOL_MEMORY && r != VK_ERROR_FRAGMENTED_POOL) checkVk(r, "vkAllocateDescriptorSets");
    ++current_pool_;
  }
}

void Stream::checkBinding(const Pipeline& p, uint32_t index, const BufferView& view) const {
  if (!view.buffer) {
    throw Error("shader '" + p.desc.shader + "' binding " + std::to_string(index) + " has no tensor");
  }
  const DeviceLimits& lim = context_.limits();
  const BindingKind kind = p.desc.bindings[index];
  const std::string where = " (binding " + std::to_string(index) + " of shader '" + p.desc.shader + "')";
  if (view.offset + view.size > view.buffer->size()) {
    throw Error("view of tensor '" + view.name() + "' runs past its end" + where);
  }
  if (kind == BindingKind::Storage || kind == BindingKind::Uniform) {
    if (view.size > lim.max_storage_buffer_range) {
      throw DeviceError("tensor '" + view.name() + "' is " + formatMiB(view.size) +
                        ", larger than the device's storage-binding limit of " +
                        formatMiB(lim.max_storage_buffer_range) + where +
                        "; split it into smaller tensors or process it in chunks");
    }
    if (view.offset % lim.min_storage_offset_alignment) {
      throw Error("view of tensor '" + view.name() + "' starts at a misaligned offset" + where);
    }
  } else {
    const uint64_t texels = view.size / texelBytes(kind);
    if (texels > lim.max_texel_buffer_elements) {
      throw DeviceError("tensor '" + view.name() + "' has " + std::to_string(texels) +
                        " texels, more than the device's texel-binding limit of " +
                        std::to_string(lim.max_texel_buffer_elements) + where + "; process it in chunks");
    }
    if (view.offset % lim.min_texel_offset_alignment) {
      throw Error("view of tensor '" + view.name() + "' starts at a misaligned offset" + where);
    }
  }
}

void Stream::checkBindings(const Pipeline& pipeline, const std::vector<BufferView>& bindings) const {
  const auto& desc = pipeline.desc;
  if (bindings.size() != desc.bindings.size()) {
    throw Error("shader '" + desc.shader + "' takes " + std::to_string(desc.bindings.size()) + " bindings, got " +
                std::to_string(bindings.size()));
  }
  for (uint32_t i = 0; i < bindings.size(); ++i) checkBinding(pipeline, i, bindings[i]);
}

void Stream::dispatch(const Pipeline& pipeline, std::initializer_list<BufferView> bindings, const void* push,
                      uint64_t groups_x, uint64_t groups_y, const std::string& label, double flops) {
  dispatch(pipeline, std::vector<BufferView>(bindings), push, groups_x, groups_y, label, flops);
}

void Stream::dispatch(const Pipeline& pipeline, const std::vector<BufferView>& bindings, const void* push,
                      uint64_t groups_x, uint64_t groups_y, const std::string& label, double flops) {
  const auto& desc = pipeline.desc;
  checkBindings(pipeline, bindings);
  if (groups_x == 0 || groups_y == 0) return;  // nothing to do; launchers handle empty shapes
  const DeviceLimits& lim = context_.limits();
  if (groups_x > lim.max_workgroup_count[0]) {
    throw Error("shader '" + desc.shader + "': " + std::to_string(groups_x) +
                " workgroups along x exceed the device limit");
  }
  const uint64_t gy = std::min<uint64_t>(groups_y, lim.max_workgroup_count[1]);
  const uint64_t gz = (groups_y + gy - 1) / gy;
  if (gz > lim.max_workgroup_count[2]) {
    throw Error("shader '" + desc.shader + "': " + std::to_string(groups_y) +
                " workgroups along y are too many even folded");
  }

  bindForDispatch(pipeline, bindings, push);
  recordTimed(label, flops, [&] {
    vkCmdDispatch(cmd_, static_cast<uint32_t>(groups_x), static_cast<uint32_t>(gy), static_cast<uint32_t>(gz));
  });
}

void Stream::dispatchIndirect(const Pipeline& pipeline, const std::vector<BufferView>& bindings, const void* push,
                              const BufferView& args, const std::string& label, double flops) {
  const auto& desc = pipeline.desc;
  checkBindings(pipeline, bindings);
  if (!args.buffer || args.size < 12 || args.offset % 4 != 0 || args.offset + 12 > args.buffer->capacity()) {
    throw Error("shader '" + desc.shader + "': the indirect workgroup counts '" + args.name() +
                "' must be 12 bytes at a multiple of 4");
  }
  bindForDispatch(pipeline, bindings, push);
  retain(args);
  recordTimed(label, flops, [&] { vkCmdDispatchIndirect(cmd_, args.buffer->handle(), args.offset); });
}

void Stream::bindForDispatch(const Pipeline& pipeline, const std::vector<BufferView>& bindings, const void* push) {
  const auto& desc = pipeline.desc;
  begin();
  for (const BufferView& v : bindings) retain(v);
  VkDescriptorSet set = allocateSet(pipeline.set_layout);
  std::vector<VkWriteDescriptorSet> writes(bindings.size());
  std::vector<VkDescriptorBufferInfo> infos(bindings.size());
  std::vector<VkBufferView> views(bindings.size());
  for (uint32_t i = 0; i < bindings.size(); ++i) {
    const BufferView& v = bindings[i];
    const BindingKind kind = desc.bindings[i];
    // Empty tensors still need a non-empty range; their buffers have at least 16 bytes.
    const uint64_t range = std::min<uint64_t>(std::max<uint64_t>(v.size, 16), v.buffer->capacity() - v.offset);
    VkWriteDescriptorSet& w = writes[i];
    w = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    w.dstSet = set;
    w.dstBinding = i;
    w.descriptorCount = 1;
    w.descriptorType = descriptorType(kind);
    if (texelBytes(kind)) {
      const uint64_t texel = texelBytes(kind);
      views[i] = v.buffer->texelView(texelFormat(kind), v.offset, std::max<uint64_t>(range / texel, 1) * texel);
      w.pTexelBufferView = &views[i];
    } else {
      infos[i] = {v.buffer->handle(), v.offset, range};
      w.pBufferInfo = &infos[i];
    }
  }
  vkUpdateDescriptorSets(context_.device(), static_cast<uint32_t>(writes.size()), writes.data(), 0, nullptr);

  barrierIfNeeded();
  vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.pipeline);
  vkCmdBindDescriptorSets(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.layout, 0, 1, &set, 0, nullptr);
  if (desc.push_constant_bytes) {
    vkCmdPushConstants(cmd_, pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, desc.push_constant_bytes, push);
  }
}

void Stream::recordTimed(const std::string& label, double flops, const std::function<void()>& command) {
  const bool timed = query_pool_ && timing_ && pending_timings_.size() < kMaxTimedDispatches;
  if (timed) {
    vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, query_pool_, 2 * pending_timings_.size());
  }
  command();
  if (timed) {
    vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, query_pool_, 2 * pending_timings_.size() + 1);
    pending_timings_.push_back({label, 0.0, flops});
  }
  needs_barrier_ = true;
  ++pending_dispatches_;
  ++total_dispatches_;
}

void Stream::dispatchLinear(const Pipeline& pipeline, const std::vector<BufferView>& bindings, const void* push,
                            uint64_t groups, const std::string& label, double flops) {
  const uint64_t gx = std::min<uint64_t>(groups, context_.limits().max_workgroup_count[0]);
  dispatch(pipeline, bindings, push, gx, gx ? (groups + gx - 1) / gx : 0, label, flops);
}

void Stream::copy(const BufferView& src, const BufferView& dst) {
  const uint64_t bytes = std::min(src.size, dst.size);
  if (bytes == 0) return;
  begin();
  retain(src);
  retain(dst);
  barrierIfNeeded();
  VkBufferCopy region{src.offset, dst.offset, bytes};
  vkCmdCopyBuffer(cmd_, src.buffer->handle(), dst.buffer->handle(), 1, &region);
  needs_barrier_ = true;
}

void Stream::fill(const BufferView& dst, uint32_t value) {
  if (dst.size == 0) return;
  begin();
  retain(dst);
  barrierIfNeeded();
  vkCmdFillBuffer(cmd_, dst.buffer->handle(), dst.offset, dst.size / 4 * 4, value);
  needs_barrier_ = true;
}

int Stream::recordMark() {
  if (context_.limits().timestamp_period_ns <= 0.0f || pending_marks_ >= kMaxMarks) return -1;
  begin();
  if (!mark_pool_) {
    VkQueryPoolCreateInfo q{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    q.queryType = VK_QUERY_TYPE_TIMESTAMP;
    q.queryCount = kMaxMarks;
    LL_VK_CHECK(vkCreateQueryPool(context_.device(), &q, nullptr, &mark_pool_));
  }
  if (pending_marks_ == 0) vkCmdResetQueryPool(cmd_, mark_pool_, 0, kMaxMarks);
  // Bottom of pipe: written once every earlier command has completed.
  vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, mark_pool_, pending_marks_);
  return static_cast<int>(pending_marks_++);
}

void Stream::submitAndWait() {
  last_timings_.clear();
  last_marks_ms_.clear();
  if (!recording_) {
    waitInFlight();  // a submit whose wait failed before: this call waits for it again
    return;
  }
  VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  to_host.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &to_host, 0, nullptr, 0, nullptr);
  const VkResult ended = vkEndCommandBuffer(cmd_);
  if (ended != VK_SUCCESS) {
    discardRecording();
    checkVk(ended, "vkEndCommandBuffer");
  }
  recording_ = false;
  VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &cmd_;
  VkResult submitted = VK_SUCCESS;
  {
    std::lock_guard<std::mutex> lock(context_.queueMutex());
    submitted = vkQueueSubmit(context_.queue(), 1, &submit, fence_);
  }
  if (submitted != VK_SUCCESS) {
    discardRecording();
    checkVk(submitted, "vkQueueSubmit");
  }
  context_.countSubmit();
  // From here until the fence wait succeeds the device may use the retained buffers.
  in_flight_ = true;
  try {
    waitInFlight();
  } catch (...) {
    // The buffers stay held: begin(), the next submitAndWait() or the destructor waits again.
    pending_timings_.clear();
    pending_dispatches_ = 0;
    pending_marks_ = 0;
    throw;
  }
  ++total_submits_;
  pending_dispatches_ = 0;
  if (pending_marks_ > 0) {
    std::vector<uint64_t> stamps(pending_marks_);
    const uint32_t marks = pending_marks_;
    pending_marks_ = 0;
    LL_VK_CHECK(vkGetQueryPoolResults(context_.device(), mark_pool_, 0, marks, stamps.size() * sizeof(uint64_t),
                                      stamps.data(), sizeof(uint64_t),
                                      VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
    const double period = context_.limits().timestamp_period_ns;
    for (uint64_t t : stamps) last_marks_ms_.push_back(static_cast<double>(t - stamps[0]) * period * 1e-6);
  }

  if (!pending_timings_.empty()) {
    std::vector<uint64_t> stamps(2 * pending_timings_.size());
    LL_VK_CHECK(vkGetQueryPoolResults(context_.device(), query_pool_, 0, static_cast<uint32_t>(stamps.size()),
                                      stamps.size() * sizeof(uint64_t), stamps.data(), sizeof(uint64_t),
                                      VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
    const double period = context_.limits().timestamp_period_ns;
    for (size_t i = 0; i < pending_timings_.size(); ++i) {
      pending_timings_[i].ms = static_cast<double>(stamps[2 * i + 1] - stamps[2 * i]) * period * 1e-6;
    }
    last_timings_.swap(pending_timings_);
    pending_timings_.clear();
    if (environment().profile) {
      for (const auto& t : last_timings_) {
        if (t.flops > 0 && t.ms > 0) {
          std::fprintf(stderr, "[lightloc profile] %-40s %9.3f ms %9.2f GFLOP/s\n", t.label.c_str(), t.ms,
                       t.flops / (t.ms * 1e6));
        } else {
          std::fprintf(stderr, "[lightloc profile] %-40s %9.3f ms\n", t.label.c_str(), t.ms);
        }
      }
    }
  }
}

}  // namespace lightloc::rt
