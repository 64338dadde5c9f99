# Scorers of maps and clouds against the simulated world's ground truth (svnav::sim map_score.hpp,
# used by svnav-bench map), tested on hand-built maps and clouds.
svnav_add_test(scoring SOURCES test_map_score.cpp LIBS svnav::sim LABELS unit)
target_include_directories(test_scoring PRIVATE ${PROJECT_SOURCE_DIR}/tests/sim)
