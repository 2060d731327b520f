s2d_add_gtest(apps_tests
  SOURCES config_test.cc densify_test.cc effective_config_test.cc info_test.cc lidar_test.cc
    scripts_test.cc vo_command_test.cc
  LIBS s2d_apps)
# scripts_test.cc runs scripts that call the built s2d command.
add_dependencies(apps_tests s2d)
target_compile_definitions(apps_tests PRIVATE S2D_COMMAND="$<TARGET_FILE:s2d>")
