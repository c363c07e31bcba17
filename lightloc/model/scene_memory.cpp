// Nearest-descriptor lookup of the scene memory, on the host (Eigen blocks).
#include "lightloc/model/scene_memory.h"

#include "base/error.h"
#include "lightloc/model/model_file_checks.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>

namespace lightloc::model {

namespace {

// The `dims` principal axes (channels x dims, by falling variance) of the descriptors' columns,
// from at most 20,000 evenly spaced rows (the covariance of more adds nothing but time). Each
// axis's largest component is positive, so the basis does not depend on the solver's signs.
Eigen::MatrixXf principalAxes(const Eigen::MatrixXf& descriptors, uint64_t dims) {
  const Eigen::Index rows = descriptors.cols();
  const Eigen::Index step = std::max<Eigen::Index>(1, rows / 20000);
  const Eigen::Index used = (rows + step - 1) / step;
  Eigen::MatrixXd sample(descriptors.rows(), used);
  for (Eigen::Index i = 0; i < used; ++i) sample.col(i) = descriptors.col(i * step).cast<double>();
  const Eigen::VectorXd mean = sample.rowwise().mean();
  sample.colwise() -= mean;
  const Eigen::MatrixXd covariance = sample * sample.transpose() / double(std::max<Eigen::Index>(1, used - 1));
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(covariance);
  if (eigen.info() != Eigen::Success) throw Error("scene memory: the PCA of the descriptors did not converge");
  Eigen::MatrixXf axes(descriptors.rows(), static_cast<Eigen::Index>(dims));
  for (Eigen::Index k = 0; k < axes.cols(); ++k) {
    Eigen::VectorXd axis = eigen.eigenvectors().col(descriptors.rows() - 1 - k);  // ascending eigenvalues
    Eigen::Index largest = 0;
    axis.cwiseAbs().maxCoeff(&largest);
    if (axis(largest) < 0) axis = -axis;
    axes.col(k) = axis.cast<float>();
  }
  return axes;
}

}  // namespace

SceneMemory SceneMemory::build(uint64_t channels, uint32_t classes, std::span<const float> descriptors,
                               std::span<const float> coordinates, std::span<const uint32_t> row_class, uint64_t dims) {
  const uint64_t rows = row_class.size();
  if (channels == 0 || classes == 0) throw InputError("scene memory: channels and classes must be positive");
  if (descriptors.size() != rows * channels || coordinates.size() != rows * 3) {
    throw InputError("scene memory: " + std::to_string(rows) + " rows need " + std::to_string(rows * channels) +
                     " descriptor and " + std::to_string(rows * 3) + " coordinate values");
  }
  SceneMemory m;
  m.channels_ = channels;
  m.classes_ = classes;
  m.class_offsets_.assign(classes + 1, 0);
  for (uint64_t r = 0; r < rows; ++r) {
    if (row_class[r] >= classes) {
      throw InputError("scene memory: row " + std::to_string(r) + " has class " + std::to_string(row_class[r]) +
                       " of " + std::to_string(classes));
    }
    ++m.class_offsets_[row_class[r] + 1];
  }
  for (uint32_t c = 0; c < classes; ++c) m.class_offsets_[c + 1] += m.class_offsets_[c];
  std::vector<uint64_t> next(m.class_offsets_.begin(), m.class_offsets_.end() - 1);
  m.descriptors_.resize(static_cast<Eigen::Index>(channels), static_cast<Eigen::Index>(rows));
  m.coordinates_.resize(3, static_cast<Eigen::Index>(rows));
  for (uint64_t r = 0; r < rows; ++r) {
    const auto at = static_cast<Eigen::Index>(next[row_class[r]]++);
    for (uint64_t k = 0; k < channels; ++k)
      m.descriptors_(static_cast<Eigen::Index>(k), at) = descriptors[r * channels + k];
    for (int k = 0; k < 3; ++k) m.coordinates_(k, at) = coordinates[3 * r + static_cast<uint64_t>(k)];
  }
  if (!m.descriptors_.allFinite() || !m.coordinates_.allFinite()) {
    throw InputError("scene memory: a descriptor or coordinate is not finite");
  }
  if (dims > 0 && dims < channels && rows > 0) {
    m.projection_ = principalAxes(m.descriptors_, dims);
    m.descriptors_ = (m.projection_.transpose() * m.descriptors_).eval();
  }
  m.norms_ = m.descriptors_.colwise().squaredNorm().transpose();
  return m;
}

std::vector<float> projectDescriptors(const Eigen::MatrixXf& projection, uint64_t channels,
                                      std::span<const float> descriptors, uint64_t rows) {
  if (descriptors.size() != rows * channels) throw Error("scene memory: query size does not match its channels");
  if (projection.size() == 0) return {descriptors.begin(), descriptors.end()};
  const Eigen::Map<const Eigen::MatrixXf> query(descriptors.data(), static_cast<Eigen::Index>(channels),
                                                static_cast<Eigen::Index>(rows));
  const Eigen::MatrixXf projected = projection.transpose() * query;  // dims x rows = rows x dims row-major
  return {projected.data(), projected.data() + projected.size()};
}

std::vector<float> SceneMemory::project(std::span<const float> descriptors, uint64_t rows) const {
  return projectDescriptors(projection_, channels_, descriptors, rows);
}

std::vector<float> SceneMemory::lookup(std::span<const float> descriptors, uint64_t rows, uint32_t search_class) const {
  if (this->rows() == 0) throw Error("scene memory: lookup in an empty memory");
  const std::vector<float> projected = project(descriptors, rows);
  uint64_t first = 0, last = this->rows();
  if (search_class < classes_ && class_offsets_[search_class + 1] > class_offsets_[search_class]) {
    first = class_offsets_[search_class];
    last = class_offsets_[search_class + 1];
  }
  const auto candidates = static_cast<Eigen::Index>(last - first);
  const auto stored = descriptors_.middleCols(static_cast<Eigen::Index>(first), candidates);
  const auto norms = norms_.segment(static_cast<Eigen::Index>(first), candidates);
  const Eigen::Map<const Eigen::MatrixXf> query(projected.data(), static_cast<Eigen::Index>(dims()),
                                                static_cast<Eigen::Index>(rows));
  std::vector<float> out(3 * rows);
  constexpr Eigen::Index kBlock = 256;  // queries per block: bounds the distance matrix
  for (Eigen::Index b = 0; b < query.cols(); b += kBlock) {
    const Eigen::Index n = std::min(kBlock, query.cols() - b);
    // |s|^2 - 2 s.q per (stored, query); |q|^2 is the same for every candidate of a query.
    const Eigen::MatrixXf d = (-2.0f * (stored.transpose() * query.middleCols(b, n))).colwise() + norms;
    for (Eigen::Index j = 0; j < n; ++j) {
      Eigen::Index best = 0;
      d.col(j).minCoeff(&best);  // the first minimum: the lowest row wins ties
      for (int k = 0; k < 3; ++k)
        out[3 * static_cast<uint64_t>(b + j) + static_cast<uint64_t>(k)] =
            coordinates_(k, static_cast<Eigen::Index>(first) + best);
    }
  }
  return out;
}

void SceneMemory::appendTo(ops::TensorFile& file) const {
  std::vector<float> d(descriptors_.data(), descriptors_.data() + descriptors_.size());
  std::vector<float> c(coordinates_.data(), coordinates_.data() + coordinates_.size());
  file.tensors.push_back(ops::makeNamedTensor("memory.descriptors", {rows(), dims()}, d));
  file.tensors.push_back(ops::makeNamedTensor("memory.coordinates", {rows(), 3}, c));
  if (projection_.size() > 0) {
    // Row-major channels x dims = column-major dims x channels: stored transposed.
    const Eigen::MatrixXf t = projection_.transpose();
    file.tensors.push_back(ops::makeNamedTensor("memory.projection", {channels_, dims()},
                                                std::vector<float>(t.data(), t.data() + t.size())));
  }
  file.metadata["memory"] = {{"rows", rows()}, {"class_offsets", class_offsets_}, {"dims", dims()}};
}

SceneMemory SceneMemory::read(const ops::TensorFile& file, const std::string& source, uint64_t channels,
                              uint32_t classes) {
  if (!file.metadata.contains("memory") || !file.metadata["memory"].is_object()) {
    throw InputError(source + ": a memory-regressor model needs the metadata field 'memory'");
  }
  const nlohmann::json& fields = file.metadata["memory"];
  if (!fields.contains("rows") || !fields.contains("class_offsets") || !fields["class_offsets"].is_array()) {
    throw InputError(source + ": field 'memory' needs 'rows' and 'class_offsets' (whole numbers)");
  }
  // Checked conversions: get<uint64_t>() of a float such as 1e30 is undefined behaviour.
  std::vector<uint64_t> offsets;
  for (const nlohmann::json& offset : fields["class_offsets"]) {
    offsets.push_back(
        jsonWholeNumber<uint64_t>(offset, source + ": memory.class_offsets[" + std::to_string(offsets.size()) + "]"));
  }
  const uint64_t rows = jsonWholeNumber<uint64_t>(fields["rows"], source + ": memory.rows");
  uint64_t dims = channels;
  if (fields.contains("dims")) {
    dims = jsonWholeNumber<uint64_t>(fields["dims"], source + ": memory.dims");
    if (dims == 0 || dims > channels) {
      throw InputError(source + ": field 'memory.dims' is " + std::to_string(dims) +
                       "; it must be 1 to the encoder's " + std::to_string(channels) + " channels");
    }
  }
  const ops::NamedTensor& d = file.get("memory.descriptors", source);
  const ops::NamedTensor& c = file.get("memory.coordinates", source);
  if (d.shape != std::vector<uint64_t>{rows, dims} || c.shape != std::vector<uint64_t>{rows, 3}) {
    throw InputError(source + ": memory tensors must be " + std::to_string(rows) + " x " + std::to_string(dims) +
                     " and " + std::to_string(rows) + " x 3 (memory.dims of the model's encoder width)");
  }
  Eigen::MatrixXf projection;
  if (dims < channels) {
    const ops::NamedTensor& p = file.get("memory.projection", source);
    if (p.shape != std::vector<uint64_t>{channels, dims}) {
      throw InputError(source + ": memory.projection must be " + std::to_string(channels) + " x " +
                       std::to_string(dims));
    }
    const std::vector<float> values = p.floats();
    projection = Eigen::Map<const Eigen::MatrixXf>(values.data(), static_cast<Eigen::Index>(dims),
                                                   static_cast<Eigen::Index>(channels))
                     .transpose();
    if (!projection.allFinite()) throw InputError(source + ": memory.projection has a non-finite value");
  }
  bool ordered = offsets.size() == classes + 1 && offsets.front() == 0 && offsets.back() == rows;
  for (size_t i = 1; ordered && i < offsets.size(); ++i) ordered = offsets[i] >= offsets[i - 1];
  if (!ordered) throw InputError(source + ": memory.class_offsets must rise from 0 to the row count over the classes");
  std::vector<uint32_t> row_class(rows);
  for (uint32_t k = 0; k < classes; ++k)
    for (uint64_t r = offsets[k]; r < offsets[k + 1]; ++r) row_class[r] = k;
  // Stored column-major (dims x rows) = row-major rows x dims, as build() takes it; a projected
  // memory is rebuilt unprojected at its dims and given back its projection.
  SceneMemory m = build(dims, classes, d.floats(), c.floats(), row_class);
  m.channels_ = channels;
  m.projection_ = std::move(projection);
  return m;
}

}  // namespace lightloc::model
