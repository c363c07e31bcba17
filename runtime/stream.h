// A command stream: records many dispatches and copies into one command buffer, submits once and
// waits. SYNC POLICY (the only one in LightLoc-VK): every command recorded after a command that
// wrote memory is preceded by one global memory barrier (compute/transfer writes -> compute/
// transfer reads and writes), so recorded commands behave as if run one after another; a final
// barrier makes results visible to the host when submitAndWait() returns. Barriers cost nothing
// on lavapipe and little elsewhere; dependent dispatches are the norm in training anyway.
// LIFETIMES: the stream owns them. Every view it binds, copies or fills shares ownership of its
// buffer (runtime/buffer.h); the stream keeps one owner per buffer until the submit that uses it
// has completed (the fence wait in submitAndWait(), or the destructor), so callers may drop
// their tensors right after recording.
#pragma once

#include "runtime/buffer.h"
#include "runtime/pipeline.h"

#include <vulkan/vulkan.h>

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

namespace lightloc::rt {

class Context;

// GPU time of one recorded dispatch (filled when timing is on).
struct DispatchTiming {
  std::string label;
  double ms = 0.0;
  double flops = 0.0;  // as declared by the launcher (0 when not meaningful)
};

class Stream {
 public:
  // A stream on `context`'s queue; timing follows LIGHTLOC_PROFILE unless enableTiming() is called.
  explicit Stream(Context& context);
  ~Stream();
  Stream(const Stream&) = delete;
  Stream& operator=(const Stream&) = delete;

  // Records a dispatch of `groups_x` x `groups_y` workgroups (y may exceed the device limit: it is
  // folded into z, see shaders/common.glsl). Bindings follow pipeline.desc.bindings; each one is
  // checked against the device's binding limits with an error naming the tensor. `push` must point
  // to exactly pipeline.desc.push_constant_bytes bytes. `label` and `flops` feed the profiler.
  void dispatch(const Pipeline& pipeline, std::initializer_list<BufferView> bindings, const void* push,
                uint64_t groups_x, uint64_t groups_y, const std::string& label, double flops = 0.0);
  // Same with the bindings in a vector.
  void dispatch(const Pipeline& pipeline, const std::vector<BufferView>& bindings, const void* push, uint64_t groups_x,
                uint64_t groups_y, const std::string& label, double flops = 0.0);
  // Records a 1-D dispatch of `groups` workgroups, folded over x, y and z as needed
  // (shaders use logicalGroupLinear()).
  void dispatchLinear(const Pipeline& pipeline, const std::vector<BufferView>& bindings, const void* push,
                      uint64_t groups, const std::string& label, double flops = 0.0);
  // Records a dispatch whose workgroup counts (3 uint32: x, y, z) the device reads from `args` when
  // it runs, so that a shader recorded before it can size it (a count of 0 runs nothing). The
  // writer keeps the counts within the device's limits, folding y into z as dispatch() does.
  void dispatchIndirect(const Pipeline& pipeline, const std::vector<BufferView>& bindings, const void* push,
                        const BufferView& args, const std::string& label, double flops = 0.0);
  // Records a buffer-to-buffer copy of min(src.size, dst.size) bytes.
  void copy(const BufferView& src, const BufferView& dst);
  // Records filling `dst` with the 32-bit pattern `value`.
  void fill(const BufferView& dst, uint32_t value);

  // Submits everything recorded since the last submit, waits for it, releases the buffers its
  // commands held, and prints the profile when LIGHTLOC_PROFILE is on. The stream can then record
  // again. When the wait fails the buffers stay held until a later wait succeeds (or ~Stream).
  void submitAndWait();

  // Buffers the stream holds for commands recorded or submitted and not yet completed (one per
  // buffer, however many commands use it; tests and leak hunts read it).
  size_t retainedBuffers() const { return owners_.size(); }

  // Turns GPU timestamps on or off for later dispatches (benchmarks use this).
  void enableTiming(bool on) { timing_ = on; }
  // Timings of the dispatches of the last submit (empty unless timing is on).
  const std::vector<DispatchTiming>& timings() const { return last_timings_; }
  // Records a GPU timestamp written once every command recorded before it has completed; returns
  // its index among this recording's marks, or -1 when the queue has no timestamps (at most 64 per
  // submit). After the submit, markMs()[i] is mark i's time in ms after mark 0 (stages of one
  // submit timed apart without a submit each).
  int recordMark();
  // The marks of the last submit (empty when it recorded none).
  const std::vector<double>& markMs() const { return last_marks_ms_; }
  // Dispatches recorded since the last submit.
  size_t pendingDispatches() const { return pending_dispatches_; }
  // Dispatches and submits since the stream was created.
  uint64_t totalDispatches() const { return total_dispatches_; }
  uint64_t totalSubmits() const { return total_submits_; }
  Context& context() const { return context_; }

 private:
  void begin();
  void barrierIfNeeded();
  VkDescriptorSet allocateSet(VkDescriptorSetLayout layout);
  void checkBinding(const Pipeline& p, uint32_t index, const BufferView& view) const;
  // The binding count and every binding, as checkBinding.
  void checkBindings(const Pipeline& p, const std::vector<BufferView>& bindings) const;
  // The common part of dispatch and dispatchIndirect: descriptors, barrier, pipeline, push constants.
  void bindForDispatch(const Pipeline& pipeline, const std::vector<BufferView>& bindings, const void* push);
  // Records the dispatch command itself between the profiler's timestamps.
  void recordTimed(const std::string& label, double flops, const std::function<void()>& command);
  void retain(const BufferView& view);
  void waitInFlight();
  void discardRecording() noexcept;

  Context& context_;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  std::vector<VkDescriptorPool> descriptor_pools_;
  size_t current_pool_ = 0;
  bool recording_ = false;
  bool needs_barrier_ = false;
  bool timing_ = false;
  VkQueryPool query_pool_ = VK_NULL_HANDLE;
  uint32_t query_capacity_ = 0;
  std::vector<DispatchTiming> pending_timings_, last_timings_;
  VkQueryPool mark_pool_ = VK_NULL_HANDLE;
  uint32_t pending_marks_ = 0;
  std::vector<double> last_marks_ms_;
  // The owners of the buffers that recorded commands use, keyed by buffer so each is held once;
  // a held owner keeps its Buffer (and so its address) alive, so the key cannot be reused.
  std::unordered_map<const Buffer*, std::shared_ptr<Buffer>> owners_;
  bool in_flight_ = false;  // submitted and not yet waited for (a wait that failed)
  size_t pending_dispatches_ = 0;
  uint64_t total_dispatches_ = 0, total_submits_ = 0;
};

}  // namespace lightloc::rt
