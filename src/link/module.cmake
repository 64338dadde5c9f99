# link module (include/svnav/link.hpp, include/svnav/protocol.h): byte streams, frame decoder,
# RobotLink. frame_stream.cpp has no dependency beyond protocol.h so the libFuzzer target
# (tests/link) can compile it on its own with clang.
target_sources(svnav PRIVATE
  ${CMAKE_CURRENT_LIST_DIR}/frame_stream.cpp
  ${CMAKE_CURRENT_LIST_DIR}/memory_pipe.cpp
  ${CMAKE_CURRENT_LIST_DIR}/serial_port.cpp
  ${CMAKE_CURRENT_LIST_DIR}/robot_link.cpp)
