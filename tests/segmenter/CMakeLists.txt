svnav_add_test(segmenter SOURCES test_segmenter.cpp LABELS unit)
