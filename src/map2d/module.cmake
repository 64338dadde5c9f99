# map2d module (include/svnav/map2d.hpp): sonar occupancy grid, map_server/PNG output, IoU.
target_sources(svnav PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/map_output.cpp
  ${CMAKE_CURRENT_LIST_DIR}/occupancy_grid.cpp
  ${CMAKE_CURRENT_LIST_DIR}/raster.cpp)
