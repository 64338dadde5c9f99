svnav_add_test(runlog
  SOURCES test_runlog_records.cpp test_runlog_damage.cpp test_runlog_manifest.cpp
          test_runlog_python.cpp
  LIBS nlohmann_json::nlohmann_json
  LABELS unit)

# Writer throughput on VGA frames (not a test): build/tests/runlog/bench_runlog
add_executable(bench_runlog bench_runlog.cpp)
target_link_libraries(bench_runlog PRIVATE svnav::svnav)
svnav_target_defaults(bench_runlog)
target_compile_definitions(bench_runlog PRIVATE SVNAV_BENCH_DATA_DIR="${SVNAV_OPENCV_DATA_DIR}")
