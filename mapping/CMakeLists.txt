# Mapping (issue 5). PCL is PRIVATE; MPI first (Debian's VTK needs MPI::MPI_C).
find_package(MPI)
find_package(PCL 1.13 REQUIRED COMPONENTS common io filters)
s2d_add_module(mapping
  SOURCES src/placeholder.cc
  PUBLIC_DEPS s2d::core
  PRIVATE_DEPS ${PCL_LIBRARIES})
target_include_directories(s2d_mapping SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(s2d_mapping PRIVATE ${PCL_DEFINITIONS})
