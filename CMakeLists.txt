cmake_minimum_required(VERSION 3.20)
# C is enabled because PCL's VTK dependency needs MPI::MPI_C (docs/architecture.md, Debian 12).
project(s2d VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(S2D_BUILD_TESTS "Build the GoogleTest suite" ON)
# Shared libraries keep the heavy PRIVATE dependencies (Ceres, PCL, LibTorch) out of
# a consumer's link line: find_package(s2d) then needs only Eigen and OpenCV.
option(BUILD_SHARED_LIBS "Build s2d libraries as shared libraries" ON)
option(S2D_SANITIZE "Build with ASan + UBSan" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

if(S2D_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
# Relative to the binary, so that an installed tree still runs after a move
# (and `cmake --install --prefix P` works for any P).
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR};$ORIGIN")
include(cmake/s2d_helpers.cmake)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d)
find_package(Threads REQUIRED)

add_subdirectory(core)
add_subdirectory(vo)
add_subdirectory(densify)
add_subdirectory(mapping)
add_subdirectory(apps)

if(S2D_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Installable CMake package: find_package(s2d) gives s2d::core, s2d::vo, s2d::densify,
# s2d::densify_train, s2d::mapping.
include(CMakePackageConfigHelpers)
# The shipped model and the configs: `s2d` finds share/s2d/<path> beside its
# binary (apps/model_path.h); find_package(s2d) gives S2D_MODEL_DIR.
set(S2D_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/s2d)
set(S2D_INSTALL_MODELDIR ${S2D_INSTALL_DATADIR}/models)
install(FILES models/s2d_rgbd_r18_upproj_synth.s2dm models/README.md DESTINATION ${S2D_INSTALL_MODELDIR})
install(DIRECTORY configs DESTINATION ${S2D_INSTALL_DATADIR} FILES_MATCHING PATTERN "*.yaml")
install(EXPORT s2dTargets NAMESPACE s2d:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/s2d)
configure_package_config_file(cmake/s2dConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/s2dConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/s2d
  PATH_VARS S2D_INSTALL_MODELDIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/s2dConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/s2dConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/s2dConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/s2d)
