svnav_add_test(matcher SOURCES test_matcher.cpp test_matcher_reference.cpp test_kernels_reference.cpp
               test_triangulation.cpp LABELS unit)
# test_kernels_reference.cpp drives the private kernels directly.
target_include_directories(test_matcher PRIVATE ${PROJECT_SOURCE_DIR}/src)

# The same kernels test for aarch64 (NEON, SVE; Highway's EMU128 fallback): cross-compiled with
# Debian's g++-aarch64-linux-gnu against libhwy-dev:arm64 (multiarch) and run under qemu-user.
# Timings under emulation mean nothing; the test checks the maps bit for bit.
find_program(SVNAV_AARCH64_CXX aarch64-linux-gnu-g++)
find_program(SVNAV_QEMU_AARCH64 qemu-aarch64)
find_file(SVNAV_AARCH64_HWY libhwy.so PATHS /usr/lib/aarch64-linux-gnu NO_DEFAULT_PATH)
if(SVNAV_AARCH64_CXX AND SVNAV_QEMU_AARCH64 AND SVNAV_AARCH64_HWY)
  set(_arm_exe ${CMAKE_CURRENT_BINARY_DIR}/test_kernels_aarch64)
  set(_arm_inc ${CMAKE_CURRENT_BINARY_DIR}/aarch64_include)
  add_custom_command(OUTPUT ${_arm_exe}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_arm_inc}
    COMMAND ${CMAKE_COMMAND} -E create_symlink /usr/include/hwy ${_arm_inc}/hwy
    COMMAND ${CMAKE_COMMAND} -E create_symlink /usr/include/catch2 ${_arm_inc}/catch2
    COMMAND ${SVNAV_AARCH64_CXX} -std=c++17 -O2 -DCATCH_CONFIG_MAIN -I${PROJECT_SOURCE_DIR}/src
            -I${PROJECT_SOURCE_DIR}/include -I${_arm_inc}
            ${CMAKE_CURRENT_SOURCE_DIR}/test_kernels_reference.cpp
            ${PROJECT_SOURCE_DIR}/src/matcher/kernels.cpp -L/usr/lib/aarch64-linux-gnu -lhwy
            -o ${_arm_exe}
    DEPENDS test_kernels_reference.cpp reference_matcher.hpp
            ${PROJECT_SOURCE_DIR}/src/matcher/kernels.cpp
            ${PROJECT_SOURCE_DIR}/src/matcher/kernels.hpp
    COMMENT "Cross-compiling the matcher kernels test for aarch64"
    VERBATIM)
  add_custom_target(test_kernels_aarch64 ALL DEPENDS ${_arm_exe})
  add_test(NAME "matcher/aarch64 kernels (qemu) match the scalar reference bit for bit"
           COMMAND ${SVNAV_QEMU_AARCH64} -L /usr/aarch64-linux-gnu
                   -E LD_LIBRARY_PATH=/usr/lib/aarch64-linux-gnu ${_arm_exe})
  set_tests_properties("matcher/aarch64 kernels (qemu) match the scalar reference bit for bit"
                       PROPERTIES LABELS "unit")
else()
  message(STATUS "matcher: aarch64 kernels test not built (needs g++-aarch64-linux-gnu, "
                 "qemu-user and libhwy-dev:arm64)")
endif()

# svnav-bench stereo / reproject: one JSON line with the documented keys; clear errors.
if(TARGET svnav-bench)
  set(_bench $<TARGET_FILE:svnav-bench>)
  set(_aloe --left ${SVNAV_OPENCV_DATA_DIR}/aloeL.jpg --right ${SVNAV_OPENCV_DATA_DIR}/aloeR.jpg)
  set(_number "-?[0-9][0-9.]*")  # no groups: CMake regexes allow at most nine
  add_test(NAME "matcher/svnav-bench stereo prints one JSON line"
           COMMAND ${_bench} stereo ${_aloe} --gt ${SVNAV_OPENCV_DATA_DIR}/aloeGT.png --scale 0.25
                   --num-disparities 48 --repeat 2 --sgbm)
  set_tests_properties("matcher/svnav-bench stereo prints one JSON line" PROPERTIES
    LABELS "apps;unit"
    PASS_REGULAR_EXPRESSION "^{\"width\":321,\"height\":278,\"num_disparities\":48,\"window\":9,\"threads\":1,\"repeat\":2,\"simd\":\"[A-Z0-9_]+\",\"svnav_ms\":${_number},\"opencv_bm_ms\":${_number},\"speed_ratio\":${_number},\"svnav_cpu_ms\":${_number},\"opencv_bm_cpu_ms\":${_number},\"cpu_speed_ratio\":${_number},\"density\":${_number},\"bad1\":${_number},\"bad2\":${_number},\"bad2_all\":${_number},\"opencv_bm\":{\"density\":${_number},\"bad1\":${_number},\"bad2\":${_number},\"bad2_all\":${_number}},\"opencv_sgbm\":{\"ms\":${_number},\"density\":${_number},\"bad1\":${_number},\"bad2\":${_number},\"bad2_all\":${_number}}}\n$")
  add_test(NAME "matcher/svnav-bench reproject prints one JSON line"
           COMMAND ${_bench} reproject ${_aloe} --resize 160x120 --num-disparities 16 --repeat 2)
  set_tests_properties("matcher/svnav-bench reproject prints one JSON line" PROPERTIES
    LABELS "apps;unit"
    PASS_REGULAR_EXPRESSION "^{\"width\":160,\"height\":120,\"points\":[0-9]+,\"colour\":\"no\",\"repeat\":2,\"svnav_ms\":${_number},\"opencv_ms\":${_number},\"opencv_int16_ms\":${_number},\"opencv_float_ms\":${_number},\"speed_ratio\":${_number},\"max_rel_error\":0\\.00000[0-9]+}\n$")
  add_test(NAME "matcher/svnav-bench stereo --all-simd prints a row per target and setting"
           COMMAND ${_bench} stereo ${_aloe} --scale 0.25 --repeat 1 --all-simd)
  set_tests_properties("matcher/svnav-bench stereo --all-simd prints a row per target and setting"
    PROPERTIES LABELS "apps;unit"
    PASS_REGULAR_EXPRESSION "^\\| disparities \\| window \\| simd \\|.*\\| 64 \\| 9 \\| [A-Z0-9_]+ \\| ${_number} \\|.*\\| 176 \\| 7 \\| [A-Z0-9_]+ \\| ${_number} \\|")
  add_test(NAME "matcher/svnav-bench pipeline --all-simd prints a row per target"
           COMMAND ${_bench} pipeline --all-simd --frames 2 --scenes 2 --warmup 0)
  set_tests_properties("matcher/svnav-bench pipeline --all-simd prints a row per target"
    PROPERTIES LABELS "apps;unit"
    PASS_REGULAR_EXPRESSION "^\\| simd \\| median_ms \\|.*\\| [A-Z0-9_]+ \\| ${_number} \\| ${_number} \\| ${_number} \\| ${_number} \\| ${_number} \\| ${_number} \\|")
  foreach(bad
      "missing image|stereo --left nowhere.png --right nowhere.png|cannot read image 'nowhere.png'"
      "bad resize|stereo;${_aloe};--resize;640by480|--resize must look like 640x480"
      "bad window|stereo;${_aloe};--window;4|MatcherParams.window must be odd"
      "ground truth of another size|stereo;${_aloe};--gt;${SVNAV_OPENCV_DATA_DIR}/left01.jpg|must have the images' size")
    string(REPLACE "|" ";" parts "${bad}")
    list(GET parts 0 what)
    list(GET parts 1 args)
    list(GET parts 2 message)
    string(REPLACE " " ";" args "${args}")
    add_test(NAME "matcher/svnav-bench rejects ${what}" COMMAND ${_bench} ${args})
    set_tests_properties("matcher/svnav-bench rejects ${what}" PROPERTIES
      LABELS "apps;unit" PASS_REGULAR_EXPRESSION "${message}")
  endforeach()
endif()
