// Writes the seed corpus of the h5_poses fuzz target (small valid ground-truth files, HDF5 C API):
//   g++ -std=c++20 tests/fuzz/h5_poses/make_seeds.cpp -I/usr/include/hdf5/serial -lhdf5_serial \
//       -o /tmp/make_h5_seeds && /tmp/make_h5_seeds tests/fuzz/h5_poses/corpus
#include <hdf5.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace {

// One file: `rows` poses (yaw turning, x advancing) as float64 [R | t] rows or float32 R then t;
// `chunked` stores the poses chunked and deflated (the other storage path of libhdf5).
void writeSeed(const std::string& file, int rows, bool as_float32, bool rotation_then_translation, bool chunked) {
  const hid_t f = H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  std::vector<int64_t> times;
  std::vector<double> poses;
  for (int i = 0; i < rows; ++i) {
    times.push_back(1547120789640420 + 100000 * i);
    const double c = std::cos(0.1 * i), s = std::sin(0.1 * i);
    const double r[9] = {c, -s, 0, s, c, 0, 0, 0, 1}, t[3] = {1.5 * i, 0.25, -0.5};
    if (rotation_then_translation) {
      poses.insert(poses.end(), r, r + 9);
      poses.insert(poses.end(), t, t + 3);
    } else {
      for (int k = 0; k < 3; ++k) poses.insert(poses.end(), {r[3 * k], r[3 * k + 1], r[3 * k + 2], t[k]});
    }
  }
  const hsize_t n[1] = {static_cast<hsize_t>(rows)}, nm[2] = {static_cast<hsize_t>(rows), 12};
  const hid_t s1 = H5Screate_simple(1, n, nullptr), s2 = H5Screate_simple(2, nm, nullptr);
  const hid_t d1 = H5Dcreate2(f, "valid_timestamps", H5T_STD_I64LE, s1, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Dwrite(d1, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, times.data());
  const hid_t plist = H5Pcreate(H5P_DATASET_CREATE);
  if (chunked) {
    const hsize_t chunk[2] = {1, 12};
    H5Pset_chunk(plist, 2, chunk);
    H5Pset_deflate(plist, 6);
  }
  const hid_t type = as_float32 ? H5T_IEEE_F32LE : H5T_IEEE_F64LE;
  const hid_t d2 = H5Dcreate2(f, "poses", type, s2, H5P_DEFAULT, plist, H5P_DEFAULT);
  H5Dwrite(d2, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, poses.data());
  H5Pclose(plist);
  H5Dclose(d1);
  H5Dclose(d2);
  H5Sclose(s1);
  H5Sclose(s2);
  H5Fclose(f);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : ".";
  writeSeed(dir + "/oxford_f64_3rows.h5", 3, false, false, false);
  writeSeed(dir + "/qeoxford_f32_2rows.h5", 2, true, true, false);
  writeSeed(dir + "/chunked_deflate_2rows.h5", 2, false, false, true);
  writeSeed(dir + "/one_row.h5", 1, false, false, false);
  return 0;
}
