# planning module (include/svnav/planning.hpp): online inflated planning grid, A* planner, path
# follower, recovery behaviours, frontiers and the topological map. The skeleton's thinning is
# OpenCV contrib's ximgproc (Debian libopencv-contrib-dev, a dependency of libopencv-dev).
find_package(OpenCV 4 REQUIRED COMPONENTS ximgproc)
target_sources(svnav PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/planning_map.cpp
  ${CMAKE_CURRENT_LIST_DIR}/planner.cpp
  ${CMAKE_CURRENT_LIST_DIR}/follower.cpp
  ${CMAKE_CURRENT_LIST_DIR}/navigator.cpp
  ${CMAKE_CURRENT_LIST_DIR}/frontiers.cpp
  ${CMAKE_CURRENT_LIST_DIR}/topology.cpp)
target_link_libraries(svnav PRIVATE opencv_ximgproc)
set_property(GLOBAL APPEND PROPERTY SVNAV_PACKAGE_DEPENDENCIES
             "find_dependency(OpenCV 4 COMPONENTS ximgproc)")
