# Tests for densify land here.
s2d_add_gtest(densify_fills_tests
  SOURCES
    samplers_test.cc
    fills_test.cc
  LIBS s2d::densify opencv_imgproc)
# Training / evaluation: uses densify's internal headers and torch.
find_package(Torch REQUIRED)
# train_gpu_test.cc runs scripts/train_gpu.py with Debian's python3.
s2d_add_gtest(densify_training_tests
  SOURCES training_test.cc train_gpu_test.cc
  LIBS s2d::densify_train s2d::vo torch opencv_imgproc opencv_imgcodecs)
target_include_directories(densify_training_tests PRIVATE ${PROJECT_SOURCE_DIR}/densify/src
                           ${PROJECT_SOURCE_DIR}/densify/train/src)
# Network, model file, cnn/torchscript backends; calls
# /usr/bin/python3 (Debian's torch) for the authors'-weights fixture.
s2d_add_gtest(densify_network_tests
  SOURCES network_test.cc
  LIBS s2d::densify torch opencv_imgproc)
target_include_directories(densify_network_tests PRIVATE ${PROJECT_SOURCE_DIR}/densify/src)
# The README's headline claim about the shipped model; public API only.
s2d_add_gtest(densify_shipped_model_tests
  SOURCES shipped_model_test.cc
  LIBS s2d::densify_train)
# Per-pixel confidence and the confidence-limited trusted region.
s2d_add_gtest(densify_confidence_tests
  SOURCES confidence_test.cc
  LIBS s2d::densify_train opencv_imgproc)
