// A 2-D fp32 tensor on the device: rows x cols, stored row-major with each row padded to a
// multiple of 4 floats so that shaders read rows as vec4 texels. INVARIANT: padding columns are
// always zero (uploads write them, every kernel stores zeros there), so kernels may read whole
// vec4s without reading garbage. Vectors are 1 x n. The tensor owns its buffer, shared with its
// copies and views (rowSlice, subTensor) and with the BufferViews it hands out, so a view or a
// stream that recorded one keeps the memory alive.
#pragma once

#include "runtime/buffer.h"

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace lightloc::rt {
class Context;
}

namespace lightloc::ops {

enum class DType { F32, I32, U32 };

// Floats (or 32-bit integers) per padded row for `cols` columns.
inline uint64_t paddedStride(uint64_t cols) { return (cols + 3) / 4 * 4; }

// Byte alignment of a subTensor's start: the largest minStorageBufferOffsetAlignment /
// minTexelBufferOffsetAlignment Vulkan allows, so a view binds on every device.
inline constexpr uint64_t kSubTensorAlignmentBytes = 256;

class Tensor {
 public:
  Tensor() = default;
  // Allocates a zero-filled rows x cols tensor called `name` (the name appears in every error).
  Tensor(rt::Context& context, std::string name, uint64_t rows, uint64_t cols, DType dtype = DType::F32);
  // Allocates and uploads `data` (rows * cols values, row-major, unpadded).
  static Tensor fromHost(rt::Context& context, std::string name, uint64_t rows, uint64_t cols,
                         std::span<const float> data);

  bool defined() const { return buffer_ != nullptr; }
  uint64_t rows() const { return rows_; }
  uint64_t cols() const { return cols_; }
  uint64_t stride() const { return stride_; }  // elements per padded row
  uint64_t numel() const { return rows_ * cols_; }
  uint64_t bytes() const { return rows_ * stride_ * 4; }
  DType dtype() const { return dtype_; }
  const std::string& name() const;
  rt::Context& context() const;

  // The whole tensor as a binding; the view shares the buffer, so a stream that records it keeps
  // the memory alive until that submit completes (runtime/stream.h).
  rt::BufferView view() const;
  // Rows [first, first + count) as a binding (for chunked dispatches).
  rt::BufferView rowView(uint64_t first, uint64_t count) const;
  // Rows [first, first + count) as a tensor sharing this tensor's memory (writes are shared).
  Tensor rowSlice(uint64_t first, uint64_t count) const;
  // A rows x cols tensor (its own row stride paddedStride(cols)) over this tensor's memory from
  // element `first_element` on, sharing it (writes are shared). Error naming this tensor when the
  // view does not fit in this tensor's memory, is empty, or starts at a byte offset in the buffer
  // that is not a multiple of kSubTensorAlignmentBytes. The caller keeps the view's padding zero.
  Tensor subTensor(uint64_t first_element, uint64_t rows, uint64_t cols) const;
  // True when this tensor covers only part of its buffer (a rowSlice or subTensor view).
  bool isPartialView() const;
  // Tensor handles (copies and views, this one included) sharing this tensor's buffer, plus a
  // stream's hold while a recording that binds it has not completed; 0 when undefined.
  // ParameterArena uses it to refuse memory that another object also holds.
  long memoryHandles() const { return buffer_.use_count(); }

  // Uploads rows * cols floats (row-major, unpadded); synchronous.
  void upload(std::span<const float> data);
  // Uploads rows * cols 32-bit integers; synchronous.
  void uploadInts(std::span<const int32_t> data);
  // Downloads rows * cols floats (row-major, unpadded); synchronous.
  std::vector<float> download() const;
  // Downloads rows * cols 32-bit integers; synchronous.
  std::vector<int32_t> downloadInts() const;

 private:
  std::shared_ptr<rt::Buffer> buffer_;
  uint64_t offset_ = 0;  // bytes into the buffer where row 0 starts (row slices, sub-tensors)
  uint64_t rows_ = 0, cols_ = 0, stride_ = 0;
  DType dtype_ = DType::F32;
};

}  // namespace lightloc::ops
