# Developer benchmark, built on demand only (speed goals are not unit tests):
#   cmake --build build --target bench_segment_decide && build/tests/navigation/bench_segment_decide
add_executable(bench_segment_decide EXCLUDE_FROM_ALL bench_segment_decide.cpp)
target_link_libraries(bench_segment_decide PRIVATE svnav::svnav)
target_compile_definitions(bench_segment_decide PRIVATE
  SVNAV_OPENCV_DATA_DIR="${SVNAV_OPENCV_DATA_DIR}")
svnav_target_defaults(bench_segment_decide)

svnav_add_test(navigation SOURCES test_navigation.cpp LABELS unit)

# Developer tool, built on demand only: one closed-loop run with a per-frame trace and the frames
# before every collision (what the footprint touched, the sonars, the decisions):
#   cmake --build build --target closed_loop_probe && build/tests/navigation/closed_loop_probe --help
if(TARGET svnav::sim)
  add_executable(closed_loop_probe EXCLUDE_FROM_ALL closed_loop_probe.cpp)
  target_link_libraries(closed_loop_probe PRIVATE svnav::sim)
  svnav_target_defaults(closed_loop_probe)
endif()
