// Tensor allocation and padded host transfers.
#include "ops/tensor/tensor.h"

#include "base/error.h"
#include "runtime/context.h"
#include "runtime/transfer.h"

#include <cstring>

namespace lightloc::ops {

namespace {
// 2^40 elements: anything beyond is a corrupted shape, not a real request.
constexpr uint64_t kAbsurdElements = 1ull << 40;
}  // namespace

Tensor::Tensor(rt::Context& context, std::string name, uint64_t rows, uint64_t cols, DType dtype)
    : rows_(rows), cols_(cols), stride_(paddedStride(cols)), dtype_(dtype) {
  if (rows > kAbsurdElements || cols > kAbsurdElements || rows * stride_ > kAbsurdElements) {
    throw InputError("tensor '" + name + "': absurd shape " + std::to_string(rows) + " x " + std::to_string(cols));
  }
  buffer_ = std::make_shared<rt::Buffer>(context, rows * stride_ * 4, std::move(name));
}

Tensor Tensor::fromHost(rt::Context& context, std::string name, uint64_t rows, uint64_t cols,
                        std::span<const float> data) {
  Tensor t(context, std::move(name), rows, cols);
  t.upload(data);
  return t;
}

const std::string& Tensor::name() const {
  static const std::string undefined = "(undefined tensor)";
  return buffer_ ? buffer_->name() : undefined;
}

rt::Context& Tensor::context() const {
  if (!buffer_) throw Error("use of an undefined tensor");
  return buffer_->context();
}

rt::BufferView Tensor::view() const {
  if (!buffer_) throw Error("use of an undefined tensor");
  return {buffer_, offset_, bytes()};
}

rt::BufferView Tensor::rowView(uint64_t first, uint64_t count) const {
  if (!buffer_) throw Error("use of an undefined tensor");
  if (first + count > rows_) {
    throw Error("rows [" + std::to_string(first) + ", " + std::to_string(first + count) + ") are outside tensor '" +
                name() + "' with " + std::to_string(rows_) + " rows");
  }
  return {buffer_, offset_ + first * stride_ * 4, count * stride_ * 4};
}

Tensor Tensor::rowSlice(uint64_t first, uint64_t count) const {
  rt::BufferView v = rowView(first, count);
  Tensor t = *this;
  t.offset_ = v.offset;
  t.rows_ = count;
  return t;
}

Tensor Tensor::subTensor(uint64_t first_element, uint64_t rows, uint64_t cols) const {
  if (!buffer_) throw Error("sub-tensor of an undefined tensor");
  const std::string what = "sub-tensor " + std::to_string(rows) + " x " + std::to_string(cols) + " at element " +
                           std::to_string(first_element) + " of tensor '" + name() + "'";
  if (rows == 0 || cols == 0) throw Error(what + ": empty");
  // Reject absurd requests before multiplying, so that the bounds check cannot overflow.
  const uint64_t available = bytes() / 4;
  if (rows > kAbsurdElements || cols > kAbsurdElements || first_element > available ||
      rows * paddedStride(cols) > available - first_element) {
    throw Error(what + ": outside its " + std::to_string(available) + " elements of memory");
  }
  const uint64_t offset = offset_ + first_element * 4;
  if (offset % kSubTensorAlignmentBytes) {
    throw Error(what + ": starts at byte " + std::to_string(offset) + " of its buffer, not a multiple of " +
                std::to_string(kSubTensorAlignmentBytes));
  }
  Tensor t = *this;
  t.offset_ = offset;
  t.rows_ = rows;
  t.cols_ = cols;
  t.stride_ = paddedStride(cols);
  return t;
}

bool Tensor::isPartialView() const { return buffer_ && (offset_ != 0 || bytes() != buffer_->size()); }

template <typename T>
static void uploadPadded(rt::Buffer& buffer, uint64_t offset, uint64_t rows, uint64_t cols, uint64_t stride,
                         std::span<const T> data) {
  if (data.size() != rows * cols) {
    throw Error("upload to tensor '" + buffer.name() + "' (" + std::to_string(rows) + " x " + std::to_string(cols) +
                ") got " + std::to_string(data.size()) + " values");
  }
  if (stride == cols) {
    rt::writeBuffer(buffer, offset, data.data(), data.size() * 4);
    return;
  }
  std::vector<T> padded(rows * stride, T{});
  for (uint64_t r = 0; r < rows; ++r) std::memcpy(&padded[r * stride], &data[r * cols], cols * 4);
  rt::writeBuffer(buffer, offset, padded.data(), padded.size() * 4);
}

template <typename T>
static std::vector<T> downloadPadded(const rt::Buffer& buffer, uint64_t offset, uint64_t rows, uint64_t cols,
                                     uint64_t stride) {
  std::vector<T> padded(rows * stride);
  rt::readBuffer(buffer, offset, padded.data(), padded.size() * 4);
  if (stride == cols) return padded;
  std::vector<T> out(rows * cols);
  for (uint64_t r = 0; r < rows; ++r) std::memcpy(&out[r * cols], &padded[r * stride], cols * 4);
  return out;
}

void Tensor::upload(std::span<const float> data) {
  uploadPadded<float>(*buffer_, offset_, rows_, cols_, stride_, data);
}
void Tensor::uploadInts(std::span<const int32_t> data) {
  uploadPadded<int32_t>(*buffer_, offset_, rows_, cols_, stride_, data);
}
std::vector<float> Tensor::download() const { return downloadPadded<float>(*buffer_, offset_, rows_, cols_, stride_); }
std::vector<int32_t> Tensor::downloadInts() const {
  return downloadPadded<int32_t>(*buffer_, offset_, rows_, cols_, stride_);
}

}  // namespace lightloc::ops
