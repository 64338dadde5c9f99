add_executable(read_run_log main.cpp)
target_link_libraries(read_run_log PRIVATE svnav::svnav)
