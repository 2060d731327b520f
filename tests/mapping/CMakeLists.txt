# Mapping tests link PCL themselves only to check that PCL reads our PLY files.
find_package(MPI)
find_package(PCL 1.13 REQUIRED COMPONENTS common io)
s2d_add_gtest(mapping_tests
  SOURCES mapping_test.cc fusion_test.cc
  LIBS s2d::mapping ${PCL_LIBRARIES})
target_include_directories(mapping_tests SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})

# DenseMapper without the app (worker thread, queue policies, re-fusion); its
# own binary so that a -fsanitize=thread build can run just this.
s2d_add_gtest(dense_mapper_tests
  SOURCES dense_mapper_test.cc
  LIBS s2d::mapping opencv_imgcodecs)

# The same tests under ThreadSanitizer (about a minute: a g++ -fsanitize=thread
# build of dense_mapper.cc and its test against this build's libraries).
# Off by default, so that the normal suite stays fast; scripts/sanitize.sh
# SCOPE=tsan runs the script directly.
option(S2D_TSAN_TESTS "Add the ThreadSanitizer run of the DenseMapper tests to ctest" OFF)
if(S2D_TSAN_TESTS)
  add_test(NAME DenseMapperTsan.ConcurrentCallersAreRaceFree
    COMMAND bash ${PROJECT_SOURCE_DIR}/tests/mapping/tsan_dense_mapper.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(DenseMapperTsan.ConcurrentCallersAreRaceFree PROPERTIES TIMEOUT 900)
endif()

# End-to-end densemap tests (the apps pipeline on a short synthetic sequence).
s2d_add_gtest(densemap_tests
  SOURCES densemap_test.cc
  LIBS s2d_apps)
