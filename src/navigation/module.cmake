# navigation module (include/svnav/navigation.hpp): decision policy with ultrasound priority
target_sources(svnav PRIVATE ${CMAKE_CURRENT_LIST_DIR}/navigation.cpp)
