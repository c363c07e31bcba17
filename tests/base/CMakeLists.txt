# base/: the atomic file writer and environment reading (CPU only).
lightloc_add_test(lightloc_base_tests SOURCES atomic_file_test.cpp LIBS lightloc_base)
