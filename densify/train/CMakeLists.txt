# s2d::densify_train: training (`s2d train`), its data sources, the paper's
# augmentation and the evaluation protocol (`s2d eval`). Kept apart from
# s2d::densify so that an embedder that only densifies links none of it. It
# builds the network through densify's internal header network.h (the one
# place that defines it), hence the private include of ../src.
s2d_add_module(densify_train
  SOURCES
    src/augmentation.cc
    src/training_data.cc
    src/training.cc
    src/evaluation.cc
    src/training_pack.cc
  PUBLIC_DEPS s2d::densify
  PRIVATE_DEPS s2d::vo torch opencv_imgproc opencv_imgcodecs opencv_features2d)
target_include_directories(s2d_densify_train PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../src)
