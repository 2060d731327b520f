find_package(GTest REQUIRED)
include(GoogleTest)

# Shared helpers for every test: paths to ../shared/data and a scratch dir.
# The sample data lies beside the repository (../shared/data). A clone made
# elsewhere (git clone <this repository> /tmp/x) finds it beside the repository it was
# cloned from; S2D_SHARED_DATA_DIR overrides both.
set(S2D_SHARED_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "the sample data (../shared/data)")
if(NOT IS_DIRECTORY "${S2D_SHARED_DATA_DIR}")
  execute_process(COMMAND git -C "${PROJECT_SOURCE_DIR}" remote get-url origin
                  OUTPUT_VARIABLE S2D_ORIGIN OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(S2D_ORIGIN AND IS_DIRECTORY "${S2D_ORIGIN}/../shared/data")
    get_filename_component(S2D_SHARED_DATA_DIR "${S2D_ORIGIN}/../shared/data" ABSOLUTE)
  endif()
endif()
message(STATUS "s2d tests: sample data from ${S2D_SHARED_DATA_DIR}")
add_library(s2d_testing STATIC testing/testing.cc)
target_include_directories(s2d_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(s2d_testing PUBLIC s2d::core GTest::gtest)
target_compile_definitions(s2d_testing PRIVATE
  S2D_SHARED_DATA_DIR="${S2D_SHARED_DATA_DIR}"
  S2D_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Per-case limit; sanitizer builds run several times slower and raise it.
set(S2D_TEST_TIMEOUT 600 CACHE STRING "ctest timeout of each test case, seconds")

# s2d_add_gtest(<name> SOURCES ... LIBS ...): one test binary, its cases
# registered with ctest one by one (so ctest -R and -j work per case).
function(s2d_add_gtest name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE s2d_testing GTest::gtest_main ${ARG_LIBS})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${S2D_TEST_TIMEOUT})
endfunction()

add_subdirectory(core)
add_subdirectory(apps)
add_subdirectory(vo)
add_subdirectory(densify)
add_subdirectory(mapping)
add_subdirectory(install)
add_subdirectory(fuzz)
