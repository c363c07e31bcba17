# lightloc_data: the sequence model, the manifest and the dataset readers. CPU only: this layer must
# not depend on the GPU runtime (only base/: errors, the atomic file writer, environment reading).
# FindHDF5 probes the C compiler wrapper, so C must be enabled even though this library is C++.
enable_language(C)
# GLOBAL so that tests (which write .h5 fixtures) can link HDF5::HDF5 from their own folder.
find_package(HDF5 REQUIRED COMPONENTS C GLOBAL)

add_library(lightloc_data STATIC
  output_files.cpp
  binary_file.cpp
  child_process.cpp
  generic_reader.cpp
  h5_poses.cpp
  json_fields.cpp
  kitti_reader.cpp
  manifest.cpp
  nclt_reader.cpp
  nuscenes_reader.cpp
  oxford_reader.cpp
  pcd_file.cpp
  ply_file.cpp
  point_cloud.cpp
  pose_io.cpp
  pose_math.cpp
  pose_track.cpp
  reader_support.cpp
  scan_files.cpp
  sequence.cpp
  text_lines.cpp
  warnings.cpp)
target_link_libraries(lightloc_data PUBLIC lightloc_base PRIVATE HDF5::HDF5)
target_link_libraries(lightloc INTERFACE lightloc_data)
