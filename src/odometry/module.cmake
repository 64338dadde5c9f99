# odometry module (include/svnav/odometry.hpp): encoder odometry fused with the compass (EKF)
target_sources(svnav PRIVATE ${CMAKE_CURRENT_LIST_DIR}/odometry.cpp)
