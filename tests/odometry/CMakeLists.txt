svnav_add_test(odometry SOURCES test_odometry.cpp LABELS unit)
