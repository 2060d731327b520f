s2d_add_gtest(apps_tests
  SOURCES config_test.cc densify_test.cc effective_config_test.cc info_test.cc lidar_test.cc
    vo_command_test.cc
  LIBS s2d_apps)
