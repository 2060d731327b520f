s2d_add_module(core
  SOURCES
    src/camera.cc
    src/error.cc
    src/file_util.cc
    src/limits.cc
    src/image_io.cc
    src/pose.cc
    src/progress.cc
    src/plot.cc
    src/metrics.cc
    src/dataset.cc
    src/synthetic.cc
    src/synthetic_render.cc
    src/readers/common.cc
    src/readers/depth_registration.cc
    src/readers/tum.cc
    src/readers/frame_layout.cc
    src/readers/nyu_raw.cc
    src/readers/nyu_h5.cc
    src/readers/kitti.cc
    src/readers/color_depth.cc
    src/readers/image_pairs.cc
  PUBLIC_DEPS Eigen3::Eigen opencv_core opencv_imgproc
  PRIVATE_DEPS opencv_imgcodecs opencv_calib3d)
# Dataset readers: internal header readers/readers.h; HDF5 (NYU .h5 files) stays PRIVATE.
find_package(HDF5 REQUIRED COMPONENTS C CXX)
target_include_directories(s2d_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_include_directories(s2d_core SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(s2d_core PRIVATE ${HDF5_DEFINITIONS})
target_link_libraries(s2d_core PRIVATE ${HDF5_CXX_LIBRARIES} ${HDF5_LIBRARIES})
