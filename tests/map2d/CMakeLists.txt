svnav_add_test(map2d SOURCES test_map2d.cpp LABELS unit)

# Update-time micro benchmark (not a test): build/tests/map2d/bench_map2d
add_executable(bench_map2d bench_map2d.cpp)
target_link_libraries(bench_map2d PRIVATE svnav::svnav)
svnav_target_defaults(bench_map2d)
