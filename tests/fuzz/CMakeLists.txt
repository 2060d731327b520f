# Fuzz harnesses, one per reader or parser (fuzz_<name>.cc, each defining
# LLVMFuzzerTestOneInput). The ordinary build links each into a plain driver
# (replay_main.cc) and runs every corpus file once as a ctest test
# "fuzz_replay.<name>.<file>": seeds from ../shared/data plus corpus/<name>/
# (small seeds and every input that ever failed). -DS2D_FUZZ=ON with clang
# also builds libFuzzer binaries s2d_fuzz_<name> (scripts/sanitize.sh).
option(S2D_FUZZ "build libFuzzer harnesses (needs clang)" OFF)
find_package(yaml-cpp REQUIRED)

set(S2D_FUZZ_HARNESSES image intrinsics pose tum_list model_file nyu_h5 velodyne kitti_calib yaml)
set(D "${S2D_SHARED_DATA_DIR}")
set(S2D_FUZZ_SEEDS_image
  "${D}/single_frames/TUM_color.png" "${D}/single_frames/TUM_depth.png"
  "${D}/single_frames/NYU_color.ppm" "${D}/single_frames/NYU_depth.pgm"
  "${D}/single_frames/SUN_color.jpg" "${D}/single_frames/SUN_depth.png"
  "${D}/kitchen_sequence/frame-000000.color.jpg")
set(S2D_FUZZ_SEEDS_intrinsics
  "${D}/box_sequence/intrinsics.K.txt" "${D}/kitchen_sequence/camera-intrinsics.txt")
set(S2D_FUZZ_SEEDS_pose "${D}/box_sequence/frame-000015.pose.txt" "${D}/nyu_five/pose.txt")
set(S2D_FUZZ_SEEDS_nyu_h5 "${D}/nyu_h5/nyudepthv2/val/official/00001.h5")
set(S2D_FUZZ_SEEDS_velodyne "${D}/kitti_three/velodyne/000000.bin")
set(S2D_FUZZ_SEEDS_kitti_calib "${D}/kitti_three/calib/000000.txt")
set(S2D_FUZZ_SEEDS_yaml "${PROJECT_SOURCE_DIR}/configs/synth.yaml")

function(s2d_fuzz_target target name)
  target_sources(${target} PRIVATE fuzz_${name}.cc)
  target_link_libraries(${target} PRIVATE s2d::core opencv_imgcodecs)
  if(name STREQUAL "model_file")
    # The reader alone (torch-free), so the fuzz build need not build torch code.
    target_sources(${target} PRIVATE ${PROJECT_SOURCE_DIR}/densify/src/model_file.cc)
    target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/densify/include)
  elseif(name STREQUAL "yaml")
    target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/apps)
    target_link_libraries(${target} PRIVATE yaml-cpp)
  endif()
endfunction()

foreach(name ${S2D_FUZZ_HARNESSES})
  add_executable(s2d_fuzz_replay_${name} replay_main.cc)
  s2d_fuzz_target(s2d_fuzz_replay_${name} ${name})
  file(GLOB regressions CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}/*")
  set(files ${regressions})
  foreach(seed ${S2D_FUZZ_SEEDS_${name}})
    if(EXISTS "${seed}")
      list(APPEND files "${seed}")
    endif()
  endforeach()
  # For scripts/sanitize.sh: the seeds of the fuzzing runs.
  string(REPLACE ";" "\n" seed_lines "${files}")
  file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/seeds_${name}.txt" "${seed_lines}\n")
  foreach(file ${files})
    get_filename_component(base "${file}" NAME)
    add_test(NAME fuzz_replay.${name}.${base} COMMAND s2d_fuzz_replay_${name} "${file}")
    set_tests_properties(fuzz_replay.${name}.${base} PROPERTIES TIMEOUT 120)
  endforeach()
  if(S2D_FUZZ)
    add_executable(s2d_fuzz_${name})
    s2d_fuzz_target(s2d_fuzz_${name} ${name})
    target_link_options(s2d_fuzz_${name} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()
