# Monocular VO. OpenGV and Ceres are PRIVATE: they never reach a public header.
find_package(opengv REQUIRED)
find_package(Ceres REQUIRED)
s2d_add_module(vo
  SOURCES src/orb_features.cc src/geometry.cc src/map.cc src/initializer.cc src/tracker.cc
          src/relocalizer.cc src/local_mapping.cc src/loop_closing.cc src/place_index.cc
          src/pose_graph.cc src/visual_odometry.cc
          src/depth_scale.cc src/keyframes_file.cc
  PUBLIC_DEPS s2d::core
  PRIVATE_DEPS opengv Ceres::ceres opencv_features2d opencv_calib3d opencv_imgproc opencv_video)
