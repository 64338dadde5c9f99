# drive module (include/svnav/drive.hpp): Perception, DriveSession and DriveLoop, the closed
# loop svnav-drive composes from the other modules
target_sources(svnav PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/perception.cpp
  ${CMAKE_CURRENT_LIST_DIR}/session.cpp
  ${CMAKE_CURRENT_LIST_DIR}/loop.cpp
  ${CMAKE_CURRENT_LIST_DIR}/annotate.cpp)
