# vo tests: ORB against cv::ORB on real frames, geometry on synthetic
# correspondences, the full pipeline on a rendered synthetic sequence. The
# internal headers live in vo/src.
s2d_add_gtest(vo_tests
  SOURCES
    geometry_test.cc
    orb_features_test.cc
    visual_odometry_test.cc
    real_sequence_test.cc
    depth_scale_test.cc
    keyframes_file_test.cc
    pose_graph_test.cc
    place_index_test.cc
  LIBS s2d::vo s2d::core opencv_features2d opencv_imgproc)
target_include_directories(vo_tests PRIVATE ${PROJECT_SOURCE_DIR}/vo/src)
