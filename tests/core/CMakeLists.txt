s2d_add_gtest(core_tests
  SOURCES
    camera_test.cc
    pose_test.cc
    metrics_test.cc
    readers_test.cc
    limits_test.cc
    text_test.cc
  LIBS s2d::core opencv_imgcodecs opencv_calib3d)
# readers_test writes small malformed .h5 files.
find_package(HDF5 REQUIRED COMPONENTS C CXX)
target_include_directories(core_tests SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(core_tests PRIVATE ${HDF5_DEFINITIONS})
target_link_libraries(core_tests PRIVATE ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES})

# The synthetic renderer (its own binary: the core readers' tests change often).
s2d_add_gtest(synthetic_tests
  SOURCES synthetic_test.cc
  LIBS s2d::core opencv_features2d)  # FAST corners on plain walls

# Outputs of a run as one unit (RunOutputs, AtomicWrite leftovers).
s2d_add_gtest(file_util_tests
  SOURCES run_outputs_test.cc
  LIBS s2d::core)

s2d_add_gtest(timing_tests
  SOURCES timing_test.cc
  LIBS s2d::core)
