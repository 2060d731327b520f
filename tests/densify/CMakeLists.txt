# Tests for densify land here.
s2d_add_gtest(densify_fills_tests
  SOURCES
    samplers_test.cc
    fills_test.cc
  LIBS s2d::densify opencv_imgproc)
