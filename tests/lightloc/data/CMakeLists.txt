# Data-layer tests (CPU only): every reader on files written here in the exact format, plus the
# real BALM sample from ../shared/data.
lightloc_add_test(lightloc_data_test
  SOURCES fixtures.cpp generic_reader_test.cpp kitti_reader_test.cpp manifest_test.cpp nclt_reader_test.cpp
          h5_poses_test.cpp nuscenes_reader_test.cpp oxford_reader_test.cpp pose_io_test.cpp
          scan_files_test.cpp
  LIBS lightloc_data HDF5::HDF5)
# Output checks and stale temporaries: a writer killed mid-write (ops' tensor file writer too).
lightloc_add_test(lightloc_output_files_test
  SOURCES fixtures.cpp output_files_test.cpp
  LIBS lightloc_data lightloc_ops HDF5::HDF5)
