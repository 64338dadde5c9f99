# Developer benchmark, built on demand only (speed goals are not unit tests):
#   cmake --build build --target bench_segment_decide && build/tests/navigation/bench_segment_decide
add_executable(bench_segment_decide EXCLUDE_FROM_ALL bench_segment_decide.cpp)
target_link_libraries(bench_segment_decide PRIVATE svnav::svnav)
target_compile_definitions(bench_segment_decide PRIVATE
  SVNAV_OPENCV_DATA_DIR="${SVNAV_OPENCV_DATA_DIR}")
svnav_target_defaults(bench_segment_decide)

svnav_add_test(navigation SOURCES test_navigation.cpp LABELS unit)
