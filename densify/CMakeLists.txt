# Densification for embedders: the predictor, the backends, the classical
# fills, the network and its model file. LibTorch is PRIVATE and confined to a
# few .cc files (cnn_backend.cc, network.cc, model_file.cc, torchscript_backend.cc).
# Training, its data and the evaluation protocol are the sub-library in train/
# (s2d::densify_train), which only `s2d train` and `s2d eval` link.
find_package(Torch REQUIRED)
s2d_add_module(densify
  SOURCES
    src/cnn_backend.cc
    src/network.cc
    src/onednn_encoder.cc
    src/model_file.cc
    src/torchscript_backend.cc
    src/depth_predictor.cc
    src/sparse_depth.cc
    src/fills/classical.cc
    src/fills/nearest.cc
    src/fills/delaunay.cc
    src/fills/ipbasic.cc
    src/fills/bilateral.cc
  PUBLIC_DEPS s2d::core
  PRIVATE_DEPS torch opencv_imgproc opencv_imgcodecs opencv_features2d)
# oneDNN (Debian libdnnl-dev, the library LibTorch itself uses) for the
# inference encoder (src/onednn_encoder.cc); without it LibTorch's path runs.
# Debian's dnnl-config.cmake does find_package(OpenCL REQUIRED), which would
# stop the configure where ocl-icd-opencl-dev is missing, so look for OpenCL first.
find_package(OpenCL QUIET)
if(OpenCL_FOUND)
  find_package(dnnl CONFIG QUIET)
endif()
if(dnnl_FOUND)
  target_link_libraries(s2d_densify PRIVATE DNNL::dnnl)
  target_compile_definitions(s2d_densify PRIVATE S2D_HAVE_ONEDNN)
else()
  message(STATUS "s2d: oneDNN not used (needs libdnnl-dev and ocl-icd-opencl-dev); "
                 "the CNN runs LibTorch's slower encoder")
endif()

add_subdirectory(train)

find_package(CLI11 REQUIRED)
# Inference benchmark (not a test): unpool vs fast up-projection, BN folding.
add_executable(s2d_bench_inference bench/bench_inference.cc)
target_include_directories(s2d_bench_inference PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(s2d_bench_inference PRIVATE s2d::densify torch CLI11::CLI11)
# Headroom of learning a choice between the bilateral and Delaunay fills (not a test).
add_executable(s2d_bench_fill_pair bench/bench_fill_pair.cc)
target_include_directories(s2d_bench_fill_pair PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src
                           ${CMAKE_CURRENT_SOURCE_DIR}/train/src)
target_link_libraries(s2d_bench_fill_pair PRIVATE s2d::densify_train CLI11::CLI11)
# Classical fills: speed and accuracy table (not a test), on eval's crop.
add_executable(s2d_bench_fills bench/bench_fills.cc)
target_include_directories(s2d_bench_fills PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src
                           ${CMAKE_CURRENT_SOURCE_DIR}/train/src)
target_link_libraries(s2d_bench_fills PRIVATE s2d::densify_train CLI11::CLI11 opencv_imgproc)
target_compile_definitions(s2d_bench_fills PRIVATE S2D_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
