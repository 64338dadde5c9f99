# drive module (include/svnav/drive.hpp): Perception, DriveSession and DriveLoop, the closed
# loop svnav-drive composes from the other modules; drive_run.hpp: a whole run (log, loop,
# summary) as svnav-drive runs it
target_sources(svnav PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/perception.cpp
  ${CMAKE_CURRENT_LIST_DIR}/session.cpp
  ${CMAKE_CURRENT_LIST_DIR}/loop.cpp
  ${CMAKE_CURRENT_LIST_DIR}/annotate.cpp
  ${CMAKE_CURRENT_LIST_DIR}/drive_run.cpp)
