add_executable(quickstart main.cpp)
target_link_libraries(quickstart PRIVATE svnav::svnav)
