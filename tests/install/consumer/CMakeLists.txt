# A project outside s2d that embeds it through the installed CMake package.
cmake_minimum_required(VERSION 3.20)
project(s2d_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(s2d 0.1 REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE s2d::densify s2d::mapping s2d::vo)
# The shipped model, as installed beside the package.
target_compile_definitions(consumer PRIVATE
  S2D_SHIPPED_MODEL="${S2D_MODEL_DIR}/s2d_rgbd_r18_upproj_synth.s2dm")
# The DenseMapper example that docs/embedding.md shows.
add_executable(embed_example embed_example.cc)
target_link_libraries(embed_example PRIVATE s2d::mapping)
