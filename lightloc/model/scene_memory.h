// The scene memory: a non-parametric scene coordinate regressor. It keeps the frozen encoder's
// descriptors of the training voxels with their world coordinates, grouped by SCG class, and
// predicts a voxel's world coordinate as that of the stored voxel of the predicted class with the
// nearest descriptor (L2). Measured (docs/training.md, "Is the information there?"): on frozen
// random descriptors this memorises in seconds what the MLP regressor does not learn in a CPU
// budget; the solver copes with its wrong matches (their errors are independent). Saved in the
// model file: tensors "memory.descriptors" (rows x C) and "memory.coordinates" (rows x 3,
// mean-centred metres), "memory.projection" (channels x dims, projected memories only), metadata
// "memory": {"rows", "class_offsets", "dims"}.
#pragma once

#include "ops/tensor/tensor_file.h"

#include <Eigen/Core>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace lightloc::model {

// `rows` descriptors (rows x channels) projected on `projection`'s axes (channels x dims), rows x
// dims row-major; as given when `projection` is empty. Error for a size mismatch.
std::vector<float> projectDescriptors(const Eigen::MatrixXf& projection, uint64_t channels,
                                      std::span<const float> descriptors, uint64_t rows);

class SceneMemory {
 public:
  SceneMemory() = default;

  // Builds from `rows` stored voxels: descriptors (rows x channels), world coordinates (rows x 3,
  // mean-centred metres) and each row's class (< classes); rows are regrouped by class, keeping
  // their order within a class. InputError for mismatched sizes, a bad class or a non-finite value.
  // With 0 < dims < channels the descriptors are stored projected onto their `dims` principal
  // axes (PCA of the stored rows), and queries are projected alike: a search dims/channels as
  // costly that keeps the directions along which the descriptors differ.
  static SceneMemory build(uint64_t channels, uint32_t classes, std::span<const float> descriptors,
                           std::span<const float> coordinates, std::span<const uint32_t> row_class, uint64_t dims = 0);

  // For each of the `rows` query descriptors (rows x channels), the coordinate (rows x 3) of the
  // stored row of class `search_class` with the nearest descriptor; all rows are searched when
  // that class has none. Ties go to the lowest stored row. Error for an empty memory.
  std::vector<float> lookup(std::span<const float> descriptors, uint64_t rows, uint32_t search_class) const;

  // `rows` descriptors (rows x channels) as stored: projected (rows x dims), or as given.
  std::vector<float> project(std::span<const float> descriptors, uint64_t rows) const;

  uint64_t rows() const { return static_cast<uint64_t>(coordinates_.cols()); }
  uint64_t channels() const { return channels_; }  // of the encoder's descriptors (queries)
  uint64_t dims() const { return static_cast<uint64_t>(descriptors_.rows()); }  // of the stored rows
  uint32_t classes() const { return classes_; }
  // Stored rows of class c: [classOffset(c), classOffset(c + 1)).
  uint64_t classOffset(uint32_t c) const { return class_offsets_.at(c); }
  // The stored descriptors, dims x rows (column r = stored row r), grouped by class.
  const Eigen::MatrixXf& descriptors() const { return descriptors_; }
  // The principal axes the descriptors are projected on (channels x dims); empty: not projected.
  const Eigen::MatrixXf& projection() const { return projection_; }
  // The world coordinates (3 x rows, mean-centred metres) of the stored rows.
  const Eigen::Matrix3Xf& coordinates() const { return coordinates_; }
  // The world coordinate (mean-centred metres) of stored row r.
  Eigen::Vector3f coordinate(uint64_t row) const { return coordinates_.col(static_cast<Eigen::Index>(row)); }

  // Appends the tensors and the metadata entry to `file`.
  void appendTo(ops::TensorFile& file) const;
  // Reads what appendTo wrote; InputError naming `source` for a missing or inconsistent part.
  static SceneMemory read(const ops::TensorFile& file, const std::string& source, uint64_t channels, uint32_t classes);

 private:
  uint64_t channels_ = 0;
  uint32_t classes_ = 0;
  Eigen::MatrixXf descriptors_;  // dims x rows, grouped by class
  Eigen::MatrixXf projection_;   // channels x dims principal axes; empty: not projected
  Eigen::VectorXf norms_;        // squared L2 norm of each stored descriptor
  Eigen::Matrix3Xf coordinates_;
  std::vector<uint64_t> class_offsets_;  // classes + 1
};

}  // namespace lightloc::model
