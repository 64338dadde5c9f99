svnav_add_test(camera SOURCES test_camera.cpp LABELS unit)
