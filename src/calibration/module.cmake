# calibration + rectify modules (include/svnav/stereo_rig.hpp, calibration.hpp, rectify.hpp)
target_sources(svnav PRIVATE ${CMAKE_CURRENT_LIST_DIR}/stereo_rig.cpp)
