s2d_add_module(core
  SOURCES
    src/camera.cc
    src/error.cc
    src/file_util.cc
    src/image_io.cc
    src/pose.cc
    src/progress.cc
    src/metrics.cc
    src/dataset.cc
    src/synthetic.cc
    src/synthetic_render.cc
  PUBLIC_DEPS Eigen3::Eigen opencv_core opencv_imgproc
  PRIVATE_DEPS opencv_imgcodecs opencv_calib3d)
