add_executable(rig_depth main.cpp)
target_link_libraries(rig_depth PRIVATE svnav::svnav)
add_test(NAME rig_depth COMMAND rig_depth 0.30)
set_tests_properties(rig_depth PROPERTIES PASS_REGULAR_EXPRESSION "disparity 115.5")
