# segmenter module (include/svnav/segmenter.hpp): depth band -> near-obstacle blobs
target_sources(svnav PRIVATE ${CMAKE_CURRENT_LIST_DIR}/segmenter.cpp)
