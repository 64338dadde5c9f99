svnav_add_test(core SOURCES test_geometry.cpp test_stereo_rig.cpp LABELS unit)
