# calibration + rectify modules (include/svnav/stereo_rig.hpp, calibration.hpp, rectify.hpp)
target_sources(svnav PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/stereo_rig.cpp
  ${CMAKE_CURRENT_LIST_DIR}/chessboard.cpp
  ${CMAKE_CURRENT_LIST_DIR}/stereo_calibration.cpp
  ${CMAKE_CURRENT_LIST_DIR}/report.cpp
  ${CMAKE_CURRENT_LIST_DIR}/ros_export.cpp
  ${CMAKE_CURRENT_LIST_DIR}/preview.cpp
  ${CMAKE_CURRENT_LIST_DIR}/capture.cpp
  ${CMAKE_CURRENT_LIST_DIR}/rectify.cpp
  ${CMAKE_CURRENT_LIST_DIR}/remap_kernels.cpp)
# The remap kernel uses Google Highway, as the matcher does (src/matcher/module.cmake).
find_package(hwy REQUIRED)
target_link_libraries(svnav PRIVATE hwy::hwy)
