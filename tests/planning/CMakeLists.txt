svnav_add_test(planning SOURCES test_planning.cpp test_unreachable.cpp LABELS unit)

# Planner and planning-map micro benchmark (not a test): build/tests/planning/bench_planner
add_executable(bench_planner bench_planner.cpp)
target_link_libraries(bench_planner PRIVATE svnav::svnav)
svnav_target_defaults(bench_planner)
