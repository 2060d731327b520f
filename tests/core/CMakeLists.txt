s2d_add_gtest(core_tests
  SOURCES
    camera_test.cc
    pose_test.cc
    metrics_test.cc
    readers_test.cc
  LIBS s2d::core opencv_imgcodecs opencv_calib3d)

# The synthetic renderer (its own binary: the core readers' tests change often).
s2d_add_gtest(synthetic_tests
  SOURCES synthetic_test.cc
  LIBS s2d::core)
