# Installs the build into a temporary prefix and builds tests/install/consumer
# against it (find_package(s2d), s2d::densify / s2d::mapping / s2d::vo).
add_test(NAME install.OutsideConsumerBuildsAndRuns
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_BINARY_DIR}
          ${CMAKE_CURRENT_SOURCE_DIR}/consumer)
set_tests_properties(install.OutsideConsumerBuildsAndRuns PROPERTIES TIMEOUT 600)
