# Mapping; DenseMapper (src/dense_mapper.cc) runs densify's predictors on its
# worker thread, so mapping sits above densify (core <- densify <- mapping), and
# its public header names DepthPredictorOptions. PCL is PRIVATE: src/pcl_ops.cc (filters, kd-trees) and src/tsdf.cc
# (only the marching-cubes tables of its header); MPI first
# (Debian's VTK needs MPI::MPI_C).
find_package(MPI)
find_package(PCL 1.13 REQUIRED COMPONENTS common io filters kdtree)
s2d_add_module(mapping
  SOURCES
    src/dense_map.cc
    src/dense_mapper.cc
    src/ply.cc
    src/pcl_ops.cc
    src/render.cc
    src/tsdf.cc
  PUBLIC_DEPS s2d::core s2d::densify
  PRIVATE_DEPS ${PCL_LIBRARIES} opencv_imgproc Threads::Threads)
target_include_directories(s2d_mapping SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(s2d_mapping PRIVATE ${PCL_DEFINITIONS})
