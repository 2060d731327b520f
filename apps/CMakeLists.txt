find_package(CLI11 REQUIRED)
find_package(yaml-cpp REQUIRED)

# The sub-commands live in a library so that tests can call them too.
add_library(s2d_apps STATIC
  config_registry.cc
  cmd_info.cc
  cmd_synth.cc
  cmd_evaltraj.cc
  cmd_vo.cc
  cmd_train.cc
  cmd_eval.cc
  cmd_densify.cc
  cmd_densemap.cc
  densemap_pipeline.cc
  densemap_eval.cc
  densemap_report.cc
  model_path.cc
  cmd_evalmap.cc
  cmd_lidar.cc)
target_include_directories(s2d_apps PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(s2d_apps PUBLIC s2d::core s2d::vo s2d::densify s2d::densify_train s2d::mapping
  CLI11::CLI11 yaml-cpp opencv_imgcodecs Threads::Threads)
target_compile_definitions(s2d_apps PUBLIC
  S2D_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(s2d main.cc)
target_link_libraries(s2d PRIVATE s2d_apps)
install(TARGETS s2d RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
