# s2d_add_module(<name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# One library per module: target s2d_<name>, alias s2d::<name>, public headers in
# <name>/include, installed and exported. Heavy dependencies go in PRIVATE_DEPS so
# they never leak to consumers.
function(s2d_add_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(s2d_${name} ${ARG_SOURCES})
  add_library(s2d::${name} ALIAS s2d_${name})
  set_target_properties(s2d_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME s2d_${name})
  target_include_directories(s2d_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(s2d_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  target_compile_options(s2d_${name} PRIVATE -Wall -Wextra)
  install(TARGETS s2d_${name} EXPORT s2dTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()
