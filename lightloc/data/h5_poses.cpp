// HDF5 C API access with RAII handles; HDF5's own error printing is silenced so failures surface
// as one InputError naming the file. libhdf5 1.10.8 dies (SEGV) on some corrupt files before any
// check of ours can run, so the public reader runs it in a child process (child_process.h) and gets
// the poses back as bytes.
#include "lightloc/data/h5_poses.h"

#include "base/error.h"
#include "lightloc/data/child_process.h"
#include "lightloc/data/pose_math.h"

#include <hdf5.h>

#include <chrono>
#include <cstring>
#include <mutex>
#include <string>

namespace lightloc::data {

namespace {

// Closes an HDF5 identifier with its matching close function.
class H5Handle {
 public:
  H5Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~H5Handle() {
    if (id_ >= 0) close_(id_);
  }
  H5Handle(const H5Handle&) = delete;
  H5Handle& operator=(const H5Handle&) = delete;
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

// Turns HDF5's automatic error printing off for the scope, restoring the caller's handler after.
class QuietHdf5Errors {
 public:
  QuietHdf5Errors() {
    H5Eget_auto2(H5E_DEFAULT, &function_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5Errors() { H5Eset_auto2(H5E_DEFAULT, function_, data_); }

 private:
  H5E_auto2_t function_ = nullptr;
  void* data_ = nullptr;
};

// Reads dataset `name` as `memory_type`, checking its rank, its column count, its storage class and
// its row count against `max_rows`.
template <typename T>
std::vector<T> readDataset(hid_t file_id, const std::filesystem::path& file, const char* name, hid_t memory_type,
                           H5T_class_t expected_class, int rank, hsize_t columns, hsize_t max_rows, hsize_t& rows) {
  const std::string where = file.string() + ": dataset '" + name + "'";
  if (H5Lexists(file_id, name, H5P_DEFAULT) <= 0) throw InputError(where + ": missing");
  H5Handle dataset(H5Dopen2(file_id, name, H5P_DEFAULT), H5Dclose);
  if (!dataset.valid()) throw InputError(where + ": cannot open");
  H5Handle type(H5Dget_type(dataset.get()), H5Tclose);
  if (H5Tget_class(type.get()) != expected_class) {
    throw InputError(where + ": has the wrong type (expected " +
                     std::string(expected_class == H5T_INTEGER ? "integers" : "floating point") + ")");
  }
  // A corrupt type may claim gigabyte-wide elements, which H5Dread would buffer whole for the
  // conversion: no pose value is wider than 8 bytes.
  const size_t element_bytes = H5Tget_size(type.get());
  if (element_bytes == 0 || element_bytes > 8) {
    throw InputError(where + ": elements of " + std::to_string(element_bytes) + " bytes (expected at most 8)");
  }
  H5Handle space(H5Dget_space(dataset.get()), H5Sclose);
  hsize_t dims[2] = {0, 0};
  if (H5Sget_simple_extent_ndims(space.get()) != rank) {
    throw InputError(where + ": expected rank " + std::to_string(rank));
  }
  if (H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0) throw InputError(where + ": unreadable shape");
  if (rank == 2 && dims[1] != columns) {
    throw InputError(where + ": expected " + std::to_string(columns) + " columns, got " + std::to_string(dims[1]));
  }
  // A corrupt (or hostile) header may declare 2^40 rows in a small file: refused before allocating.
  if (dims[0] > max_rows) {
    throw InputError(where + ": " + std::to_string(dims[0]) + " rows are more than the file's size allows (at most " +
                     std::to_string(max_rows) + ")");
  }
  rows = dims[0];
  std::vector<T> values(static_cast<size_t>(rows * (rank == 2 ? columns : 1)));
  // libhdf5 1.10 reads past its own buffer when a compact or contiguous dataset stores fewer bytes
  // than its shape needs (a corrupt layout message): refused before H5Dread.
  H5Handle create(H5Dget_create_plist(dataset.get()), H5Pclose);
  const H5D_layout_t layout = create.valid() ? H5Pget_layout(create.get()) : H5D_LAYOUT_ERROR;
  if (layout != H5D_CHUNKED && layout != H5D_COMPACT && layout != H5D_CONTIGUOUS) {
    throw InputError(where + ": unsupported storage layout (not chunked, compact or contiguous)");
  }
  const hsize_t stored = H5Dget_storage_size(dataset.get()), needed = values.size() * element_bytes;
  if (layout != H5D_CHUNKED && stored < needed) {
    throw InputError(where + ": stores " + std::to_string(stored) + " bytes, its shape needs " +
                     std::to_string(needed));
  }
  if (!values.empty() && H5Dread(dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0) {
    throw InputError(where + ": read failed");
  }
  return values;
}

// Serialises the calls into libhdf5 (not thread-safe) and the forks of readH5Poses.
std::mutex& hdf5Mutex() {
  static std::mutex mutex;
  return mutex;
}

// A pose file is a few megabytes: a reader still busy after this is stuck on a corrupt file.
constexpr std::chrono::seconds kChildTimeout{120};

// The poses as bytes: the count, the timestamps, then each pose's 4x4 matrix (bit-exact doubles).
std::string encodePoses(const H5Poses& poses) {
  const uint64_t n = poses.poses.size();
  std::string bytes(sizeof n + n * (sizeof(int64_t) + 16 * sizeof(double)), '\0');
  char* at = bytes.data();
  std::memcpy(at, &n, sizeof n);
  at += sizeof n;
  std::memcpy(at, poses.timestamps_us.data(), n * sizeof(int64_t));
  at += n * sizeof(int64_t);
  for (const auto& pose : poses.poses) {
    std::memcpy(at, pose.matrix().data(), 16 * sizeof(double));
    at += 16 * sizeof(double);
  }
  return bytes;
}

// Inverse of encodePoses; a reply of the wrong size is refused (it would be our bug, not the file's).
H5Poses decodePoses(const std::string& bytes, const std::filesystem::path& file) {
  uint64_t n = 0;
  if (bytes.size() >= sizeof n) std::memcpy(&n, bytes.data(), sizeof n);
  const uint64_t per_pose = sizeof(int64_t) + 16 * sizeof(double);
  if (bytes.size() < sizeof n || (bytes.size() - sizeof n) / per_pose != n ||
      (bytes.size() - sizeof n) % per_pose != 0) {
    throw Error(file.string() + ": the HDF5 reader process sent a reply of " + std::to_string(bytes.size()) + " bytes");
  }
  H5Poses out;
  out.timestamps_us.resize(n);
  out.poses.resize(n);
  const char* at = bytes.data() + sizeof n;
  std::memcpy(out.timestamps_us.data(), at, n * sizeof(int64_t));
  at += n * sizeof(int64_t);
  for (auto& pose : out.poses) {
    std::memcpy(pose.matrix().data(), at, 16 * sizeof(double));
    at += 16 * sizeof(double);
  }
  return out;
}

// The reader itself; the caller holds hdf5Mutex() (or is the forked child, where no other thread runs).
H5Poses readH5PosesLocked(const std::filesystem::path& file, H5PoseLayout layout) {
  QuietHdf5Errors quiet;
  if (!std::filesystem::exists(file)) throw InputError(file.string() + ": pose file does not exist");
  H5Handle file_id(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file_id.valid()) throw InputError(file.string() + ": not a readable HDF5 file");

  // Every row takes at least a byte of the file, even compressed (pose rows hardly compress 100-fold).
  std::error_code ec;
  const hsize_t max_rows = std::filesystem::file_size(file, ec);
  if (ec) throw InputError(file.string() + ": cannot read the file size: " + ec.message());

  hsize_t time_rows = 0, pose_rows = 0;
  H5Poses out;
  out.timestamps_us = readDataset<int64_t>(file_id.get(), file, "valid_timestamps", H5T_NATIVE_INT64, H5T_INTEGER, 1, 1,
                                           max_rows, time_rows);
  // float32 (QEOxford) converts exactly to double on read.
  const auto values =
      readDataset<double>(file_id.get(), file, "poses", H5T_NATIVE_DOUBLE, H5T_FLOAT, 2, 12, max_rows, pose_rows);
  if (time_rows != pose_rows) {
    throw InputError(file.string() + ": " + std::to_string(time_rows) + " valid_timestamps but " +
                     std::to_string(pose_rows) + " poses");
  }
  if (pose_rows == 0) throw InputError(file.string() + ": no poses");
  for (size_t i = 1; i < out.timestamps_us.size(); ++i) {
    if (out.timestamps_us[i] <= out.timestamps_us[i - 1]) {
      throw InputError(file.string() + ": non-monotonic timestamps: valid_timestamps[" + std::to_string(i) +
                       "] = " + std::to_string(out.timestamps_us[i]) + " is not after " +
                       std::to_string(out.timestamps_us[i - 1]));
    }
  }
  out.poses.reserve(pose_rows);
  for (hsize_t i = 0; i < pose_rows; ++i) {
    const std::string where = file.string() + ": poses row " + std::to_string(i);
    const double* row = values.data() + i * 12;
    out.poses.push_back(layout == H5PoseLayout::kRowMajor3x4 ? poseFromRowMajor3x4(row, where)
                                                             : poseFromRotationThenTranslation(row, where));
  }
  return out;
}

}  // namespace

H5Poses readH5Poses(const std::filesystem::path& file, H5PoseLayout layout) {
  // Checked here too so that the common mistake does not cost a fork.
  if (!std::filesystem::exists(file)) throw InputError(file.string() + ": pose file does not exist");
  std::string reply;
  {
    // Held across the fork: the child's copy of the mutex is then never held by a thread that is
    // gone, and the child calls the reader without taking it.
    std::lock_guard lock(hdf5Mutex());
    try {
      reply = runInChildProcess([&] { return encodePoses(readH5PosesLocked(file, layout)); }, kChildTimeout);
    } catch (const ChildProcessFailure& e) {
      throw InputError(file.string() + ": libhdf5 could not read the file (corrupt HDF5 file): the reading process " +
                       e.what());
    }
  }
  return decodePoses(reply, file);
}

H5Poses readH5PosesInProcess(const std::filesystem::path& file, H5PoseLayout layout) {
  std::lock_guard lock(hdf5Mutex());
  return readH5PosesLocked(file, layout);
}

}  // namespace lightloc::data
