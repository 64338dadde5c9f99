svnav_add_test(matcher SOURCES test_matcher.cpp test_triangulation.cpp LABELS unit)
