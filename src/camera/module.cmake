# camera module (include/svnav/camera.hpp): webcam pair, video pair, image sequence pair.
target_sources(svnav PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/image_paths.cpp
  ${CMAKE_CURRENT_LIST_DIR}/sources.cpp)
