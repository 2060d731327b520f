# Densification (issue 4). LibTorch is PRIVATE and confined to a few .cc files.
find_package(Torch REQUIRED)
s2d_add_module(densify
  SOURCES src/placeholder.cc
  PUBLIC_DEPS s2d::core
  PRIVATE_DEPS torch)
