add_executable(drive_a_robot_link main.cpp)
target_link_libraries(drive_a_robot_link PRIVATE svnav::svnav)
